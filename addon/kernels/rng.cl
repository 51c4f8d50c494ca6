/* MWC64X (David B. Thomas): a multiply-with-carry generator with lag 1.
 * State (x, c) stands for the number x + c * 2^32; one step maps it to A * x + c, whose low word is the new x
 * and high word the new c. The output is x XOR c of the state before the step. Each path's state is made
 * afresh by path_rng_state from the render seed, the sample number and the frame pixel, so a render is
 * deterministic for a given seed and a sample's noise does not depend on which device, tile or slot renders it. */
#ifndef CLRT_RNG_CL
#define CLRT_RNG_CL

#define MWC64X_A 4294883355u

inline uint mwc64x_next(uint2 *state)
{
    uint x = state->x;
    uint c = state->y;
    uint result = x ^ c;
    uint high = mul_hi(x, MWC64X_A);
    uint low = x * MWC64X_A;
    uint next_x = low + c;
    uint carry = next_x < low ? 1u : 0u; /* the low-word addition overflowed */
    *state = (uint2)(next_x, high + carry);
    return result;
}

/* A 32-bit integer hash with full avalanche (the "lowbias32" constants): neighbouring pixel and sample numbers
 * give unrelated states. */
inline uint hash_u32(uint x)
{
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

/* The generator state of one path: sample `sample` of frame pixel `pixel` (row-major over the whole frame) in a
 * render seeded with `seed`. It avoids the recurrence's fixed points (0, 0) and (2^32 - 1, A - 1) as core/rng.py
 * does: x in [1, 2^32 - 1), c in [1, A - 1). core/rng.py's path_rng_state is the host's copy for the tests. */
inline uint2 path_rng_state(uint seed, uint sample, uint pixel)
{
    uint h = hash_u32(hash_u32(hash_u32(seed ^ 0x2545f491u) ^ (sample + 0x632be5abu)) ^ pixel);
    uint x = hash_u32(h ^ 0xa511e9b3u);
    uint c = hash_u32(h ^ 0x68e31da4u);
    return (uint2)(clamp(x, 1u, 0xfffffffeu), 1u + c % (MWC64X_A - 2u));
}

/* A uniform float in [0, 1): the top 24 bits, so every value is exact in single precision. */
inline float rng_uniform(uint2 *state)
{
    return (float)(mwc64x_next(state) >> 8) * (1.0f / 16777216.0f);
}

#endif
