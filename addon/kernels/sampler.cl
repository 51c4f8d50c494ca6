/* The sampler: Sobol-Burley (Burley 2020, "Practical Hash-based Owen Scrambling"), a 4-dimensional Sobol
 * sequence, Owen-scrambled by hashing and shuffled per pixel, with every group of four decisions of a path (a
 * "dimension set") getting its own scramble and shuffle. A path's random numbers are then stratified across the
 * samples of its pixel: the fractions of samples that pick each light, lobe or sub-pixel position are close to
 * their probabilities instead of binomially noisy, while every single sample stays uniform on [0, 1)^n.
 *
 * State per path slot (uint4): xy the current dimension set's seed and shuffled index, or past the table (bounces
 * past SAMPLER_BOUNCES) a MWC64X state (kernels/rng.cl); z the pixel's scramble key (a hash of the render's seed
 * and the pixel);
 * w the sample index << SAMPLER_DIMENSION_BITS | the next dimension. The camera kernel sets z and w for each
 * sample; shade sets the dimension to its bounce's first and then to the BSDF's set (sampler_begin_bounce), so
 * that a decision keeps its dimension whatever the path did before (a scene without lights draws no light
 * numbers). Sample indices wrap at 2^20 samples.
 *
 * Dimensions: the camera's set 0 (pixel filter x, y; lens u, v), then two sets per bounce in shade.cl's draw order:
 * (closure pick, light pick, light u1, u2) and (BSDF lobe, BSDF u1, u2, Russian roulette), then one set per bounce
 * for the second light sample (unused, light pick, light u1, u2) where light groups are split. Within a set, draws are
 * mapped to Sobol components so that the pairs that form a 2D point (a light position, a BSDF direction) get
 * components 0 and 1, whose projection is a (0, 2)-sequence.
 *
 * A ray's time in the shutter (motion blur, kernels/camera.cl) is a dimension of its own, outside the table's
 * numbering so that no other decision moves: component 0 of set SAMPLER_TIME_SET (the first set number past the
 * table, which no path state ever reaches: the tail draws from MWC64X), drawn without touching the path's state
 * (sampler_time). Its scramble and shuffle are the set's own, so the time is stratified over the pixel's samples
 * and independent of the pixel filter's and the lens' positions. Without motion blur it is never drawn.
 *
 * Direction numbers: component 0 is the van der Corput sequence; components 1-3 are Sobol dimensions 2-4 from the
 * primitive polynomials x + 1, x^2 + x + 1, x^3 + x + 1 with initial numbers (1), (1, 3), (1, 3, 1) (Joe and
 * Kuo's table), expanded by the standard recurrence. */
#ifndef CLRT_SAMPLER_CL
#define CLRT_SAMPLER_CL
#include "pocl_builtins.cl"
#include "rng.cl"

#define SAMPLER_DIMENSION_BITS 12
#define SAMPLER_DIMENSION_MASK ((1u << SAMPLER_DIMENSION_BITS) - 1u)
#define SAMPLER_CAMERA_DIMENSIONS 4
#define SAMPLER_BOUNCE_DIMENSIONS 8
#define SAMPLER_BOUNCES 32 /* bounces with stratified dimensions; later ones draw from MWC64X */
/* The second light sample of each bounce where light groups are split (shade.cl): one set per bounce after all
 * the bounces' own sets, so that adding it renumbered none of theirs. */
#define SAMPLER_SECOND_LIGHT_FIRST (SAMPLER_CAMERA_DIMENSIONS + SAMPLER_BOUNCES * SAMPLER_BOUNCE_DIMENSIONS)
#define SAMPLER_DIMENSIONS (SAMPLER_SECOND_LIGHT_FIRST + SAMPLER_BOUNCES * 4)
#define SAMPLER_TIME_SET (SAMPLER_DIMENSIONS / 4) /* motion blur's time (see the header) */
#define SAMPLER_AO_SET (SAMPLER_TIME_SET + 1) /* the Ambient Occlusion pass's direction (sampler_ao) */

__constant uint SOBOL_DIRECTIONS[4][32] = {
    0x80000000u, 0x40000000u, 0x20000000u, 0x10000000u, 0x08000000u, 0x04000000u, 0x02000000u, 0x01000000u,
    0x00800000u, 0x00400000u, 0x00200000u, 0x00100000u, 0x00080000u, 0x00040000u, 0x00020000u, 0x00010000u,
    0x00008000u, 0x00004000u, 0x00002000u, 0x00001000u, 0x00000800u, 0x00000400u, 0x00000200u, 0x00000100u,
    0x00000080u, 0x00000040u, 0x00000020u, 0x00000010u, 0x00000008u, 0x00000004u, 0x00000002u, 0x00000001u,
    0x80000000u, 0xc0000000u, 0xa0000000u, 0xf0000000u, 0x88000000u, 0xcc000000u, 0xaa000000u, 0xff000000u,
    0x80800000u, 0xc0c00000u, 0xa0a00000u, 0xf0f00000u, 0x88880000u, 0xcccc0000u, 0xaaaa0000u, 0xffff0000u,
    0x80008000u, 0xc000c000u, 0xa000a000u, 0xf000f000u, 0x88008800u, 0xcc00cc00u, 0xaa00aa00u, 0xff00ff00u,
    0x80808080u, 0xc0c0c0c0u, 0xa0a0a0a0u, 0xf0f0f0f0u, 0x88888888u, 0xccccccccu, 0xaaaaaaaau, 0xffffffffu,
    0x80000000u, 0xc0000000u, 0x60000000u, 0x90000000u, 0xe8000000u, 0x5c000000u, 0x8e000000u, 0xc5000000u,
    0x68800000u, 0x9cc00000u, 0xee600000u, 0x55900000u, 0x80680000u, 0xc09c0000u, 0x60ee0000u, 0x90550000u,
    0xe8808000u, 0x5cc0c000u, 0x8e606000u, 0xc5909000u, 0x6868e800u, 0x9c9c5c00u, 0xeeee8e00u, 0x5555c500u,
    0x8000e880u, 0xc0005cc0u, 0x60008e60u, 0x9000c590u, 0xe8006868u, 0x5c009c9cu, 0x8e00eeeeu, 0xc5005555u,
    0x80000000u, 0xc0000000u, 0x20000000u, 0x50000000u, 0xf8000000u, 0x74000000u, 0xa2000000u, 0x93000000u,
    0xd8800000u, 0x25400000u, 0x59e00000u, 0xe6d00000u, 0x78080000u, 0xb40c0000u, 0x82020000u, 0xc3050000u,
    0x208f8000u, 0x51474000u, 0xfbea2000u, 0x75d93000u, 0xa0858800u, 0x914e5400u, 0xdbe79e00u, 0x25db6d00u,
    0x58800080u, 0xe54000c0u, 0x79e00020u, 0xb6d00050u, 0x800800f8u, 0xc00c0074u, 0x200200a2u, 0x50050093u
};

HOT_INLINE uint reverse_bits32(uint x)
{
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0F0F0F0Fu) | ((x & 0x0F0F0F0Fu) << 4);
    x = ((x >> 8) & 0x00FF00FFu) | ((x & 0x00FF00FFu) << 8);
    return (x >> 16) | (x << 16);
}

/* Component `component` of Sobol point `index`. Index bits from 24 up only reach output bits below 8, which the
 * 24-bit floats drop (the scramble's flips of a bit depend only on the bits above it), so they are skipped. */
HOT_INLINE uint sobol_component(uint index, int component)
{
    if (component == 0) return reverse_bits32(index);
    uint x = 0u;
    /* A fixed trip count without branches: the compiler unrolls it and vectorizes across work-items. */
    for (int bit = 0; bit < 24; ++bit)
        x ^= SOBOL_DIRECTIONS[component][bit] & (0u - ((index >> bit) & 1u));
    return x;
}

/* Burley's hash-based Owen scramble: a Laine-Karras style permutation of the bit-reversed value, in which every
 * bit is flipped depending only on the bits above it (nested uniform scrambling). */
HOT_INLINE uint owen_scramble(uint x, uint seed)
{
    x = reverse_bits32(x);
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return reverse_bits32(x);
}

/* A 32-bit integer hash (a "lowbias32" style xorshift-multiply mix) for deriving scramble seeds. */
HOT_INLINE uint sampler_hash(uint x)
{
    x ^= x >> 16;
    x *= 0x21f0aaadu;
    x ^= x >> 15;
    x *= 0x735a2d97u;
    x ^= x >> 15;
    return x;
}

HOT_INLINE uint sampler_key(uint seed, uint pixel)
{
    return sampler_hash(seed ^ sampler_hash(pixel + 0x9e3779b9u));
}

/* Which Sobol component each draw of a set uses (see the header): the camera's set keeps its order; a bounce's
 * first set (closure, light pick, light u1, u2) puts the light position on 0, 1; its second (lobe, BSDF u1, u2,
 * roulette) puts the BSDF direction on 0, 1. */
HOT_INLINE int sampler_component(uint dimension)
{
    if (dimension < SAMPLER_CAMERA_DIMENSIONS) return (int)dimension;
    uint d = dimension - SAMPLER_CAMERA_DIMENSIONS;
    uint k = d & 3u;
    if ((d & 4u) == 0u || dimension >= SAMPLER_SECOND_LIGHT_FIRST)
        return (int)((k + 2u) & 3u); /* 0 -> 2, 1 -> 3, 2 -> 0, 3 -> 1 */
    return k == 0u ? 2 : (k == 3u ? 3 : (int)k - 1); /* 0 -> 2, 1 -> 0, 2 -> 1, 3 -> 3 */
}

/* The seed of dimension set `set` of the pixel with key `key`, and the set's shuffled sample index. */
HOT_INLINE uint sampler_set_seed(uint key, uint set)
{
    return sampler_hash(key ^ sampler_hash(set + 0x632be5abu));
}

/* Component `dimension` of a set whose seed and shuffled index are given, in [0, 1) (24 bits, exact in float). */
HOT_INLINE float sobol_burley(uint shuffled, uint dimension, uint set_seed)
{
    int component = sampler_component(dimension);
    uint x = owen_scramble(sobol_component(shuffled, component), sampler_hash(set_seed + (uint)component + 1u));
    return (float)(x >> 8) * (1.0f / 16777216.0f);
}

/* The next random number of a path. Within the table, state xy caches the current set's seed and shuffled
 * index (computed at the set's first dimension, where every jump lands); past it, xy is a MWC64X state seeded
 * from the pixel's key and the sample index. */
HOT_INLINE float rng_uniform(uint4 *state)
{
    uint dimension = state->w & SAMPLER_DIMENSION_MASK;
    uint index = state->w >> SAMPLER_DIMENSION_BITS;
    if (dimension >= SAMPLER_DIMENSIONS) {
        if (dimension == SAMPLER_DIMENSIONS) { /* entering the tail: seed its generator (valid MWC64X states) */
            uint h = sampler_hash(state->z ^ sampler_hash(index + 0x2545f491u));
            state->x = h | 1u;
            state->y = 1u + sampler_hash(h) % (MWC64X_A - 2u);
            state->w += 1u;
        }
        uint2 mwc = state->xy;
        float u = mwc64x_uniform(&mwc);
        state->xy = mwc;
        return u;
    }
    if ((dimension & 3u) == 0u) {
        uint set_seed = sampler_set_seed(state->z, dimension / 4u);
        state->x = set_seed;
        state->y = owen_scramble(index, sampler_hash(set_seed));
    }
    state->w += 1u;
    return sobol_burley(state->y, dimension, state->x);
}

/* Start sample `index` of the pixel with key `key` at dimension 0 (the camera's). */
HOT_INLINE void sampler_begin_sample(uint4 *state, uint index, uint key)
{
    state->z = key;
    state->w = index << SAMPLER_DIMENSION_BITS;
}

/* A ray's time in the shutter, in [0, 1), for sample `index` of the pixel with key `key` (see the header). */
HOT_INLINE float sampler_time(uint key, uint index)
{
    uint set_seed = sampler_set_seed(key, SAMPLER_TIME_SET);
    uint x = owen_scramble(sobol_component(owen_scramble(index, sampler_hash(set_seed)), 0),
                           sampler_hash(set_seed + 1u));
    return (float)(x >> 8) * (1.0f / 16777216.0f);
}

/* The Ambient Occlusion pass's direction at the first hit of sample `index` of the pixel with key `key`, a 2D
 * point in [0, 1)^2: components 0 and 1 of set SAMPLER_AO_SET, past the table as the time's set, drawn without
 * touching the path's state (so no other decision moves), stratified over the pixel's samples. */
HOT_INLINE float2 sampler_ao(uint key, uint index)
{
    uint set_seed = sampler_set_seed(key, SAMPLER_AO_SET);
    uint shuffled = owen_scramble(index, sampler_hash(set_seed));
    uint x = owen_scramble(sobol_component(shuffled, 0), sampler_hash(set_seed + 1u));
    uint y = owen_scramble(sobol_component(shuffled, 1), sampler_hash(set_seed + 2u));
    return (float2)((float)(x >> 8), (float)(y >> 8)) * (1.0f / 16777216.0f);
}

/* Move to the second light sample's set of a bounce, at its dimension 1: the light pick, then the position on
 * components 0 and 1, as the first set's. Its dimension 0 is drawn and dropped: the first draw of a set computes
 * its seed and shuffled index. Past the table the draws simply go on in the tail's generator. */
HOT_INLINE void sampler_begin_second_light(uint4 *state, int bounce)
{
    if (bounce >= SAMPLER_BOUNCES) return;
    uint first = (uint)(SAMPLER_SECOND_LIGHT_FIRST + bounce * 4);
    state->w = (state->w & ~SAMPLER_DIMENSION_MASK) | first;
    (void)rng_uniform(state);
}

/* Move to dimension `offset` of a bounce's decisions (0: the first set, 4: the BSDF's). Past the table each
 * (bounce, offset) seeds a MWC64X stream of its own from the pixel's key and the sample index: entering the tail
 * at its start every time would reseed one stream, and every set of every such bounce would repeat its numbers. */
HOT_INLINE void sampler_begin_bounce(uint4 *state, int bounce, int offset)
{
    if (bounce >= SAMPLER_BOUNCES) {
        uint index = state->w >> SAMPLER_DIMENSION_BITS;
        uint h = sampler_hash(state->z ^ sampler_hash(index + 0x2545f491u) ^
                              sampler_hash((uint)(bounce * SAMPLER_BOUNCE_DIMENSIONS + offset) + 0x68e31da5u));
        state->x = h | 1u;
        state->y = 1u + sampler_hash(h) % (MWC64X_A - 2u);
        state->w = (state->w & ~SAMPLER_DIMENSION_MASK) | (SAMPLER_DIMENSIONS + 1u);
        return;
    }
    uint first = (uint)(SAMPLER_CAMERA_DIMENSIONS + bounce * SAMPLER_BOUNCE_DIMENSIONS + offset);
    state->w = (state->w & ~SAMPLER_DIMENSION_MASK) | first;
}

#endif
