/* Procedural texture nodes with Cycles' definitions: White Noise, Noise (five fractal types), Voronoi, Wave,
 * Gradient, Checker, Brick and Magic, each in 1D-4D where Blender offers it.
 *
 * Written for CLRT from the mathematics of Blender 5.0's Cycles kernels (intern/cycles/kernel/svm/noise.h,
 * fractal_noise.h, noisetex.h, voronoi.h (as changed in 4.5: PCG hashes of integer cells), wave.h, gradient.h,
 * checker.h, brick.h, magic.h, white_noise.h and intern/cycles/util/hash.h), so that the same inputs give the
 * same values as Cycles; tests/core/test_svm_textures.py holds them to a float64 numpy reference
 * (tests/core/svm_texture_reference.py), and tests/blender/test_svm_textures.py holds that reference to Cycles
 * renders (and CLRT's, through the shader programs).
 *
 * Entry points, one per node, callable from a shader VM with its inputs read from registers. Every input is the
 * node socket's own value (the VM applies no scale or clamp of its own); modes are the NOISE_*, VORONOI_*,
 * WAVE_* and GRADIENT_* constants of types.h. `dims` is the node's Dimensions (1-4): `w` is used for 1D and 4D,
 * `vector` for 2D (xy), 3D and 4D.
 *
 *   float white_noise_texture(int dims, float3 vector, float w, float3 *color)
 *       -> Value; *color = Color.
 *   float noise_texture(int dims, int type, int normalize, float3 vector, float w, float scale, float detail,
 *                       float roughness, float lacunarity, float offset, float gain, float distortion,
 *                       int want_color, float3 *color)
 *       -> Fac; *color = Color when want_color (two more fractal evaluations), else left unwritten.
 *   float noise_fractal(float4 p, int dims, int type, float detail, float roughness, float lacunarity,
 *                       float offset, float gain, int normalize)
 *       -> the fractal alone at p (first `dims` components), no scale/distortion/clamp, for other nodes to
 *          reuse (Wave's distortion calls noise_fbm, its fBm case, directly).
 *   void voronoi_texture(int dims, int feature, int metric, int normalize, float3 vector, float w, float scale,
 *                        float detail, float roughness, float lacunarity, float smoothness, float exponent,
 *                        float randomness, float *distance, float3 *color, float3 *position, float *w_out,
 *                        float *radius)
 *       -> all five outputs (the ones the feature does not produce are 0, as in Cycles).
 *   float wave_texture(int type, int direction, int profile, float3 vector, float scale, float distortion,
 *                      float detail, float detail_scale, float detail_roughness, float phase)
 *       -> Fac (Color is Fac in grey). `direction` is the bands or the rings direction, whichever `type` uses.
 *   float gradient_texture(int type, float3 vector)          -> Fac (Color is Fac in grey).
 *   float checker_texture(float3 vector, float3 color1, float3 color2, float scale, float3 *color) -> Fac.
 *   float brick_texture(float3 vector, float3 color1, float3 color2, float3 mortar, float scale,
 *                       float mortar_size, float mortar_smooth, float bias, float brick_width, float row_height,
 *                       float offset_amount, int offset_frequency, float squash_amount, int squash_frequency,
 *                       float3 *color)                     -> Fac.
 *   float magic_texture(int depth, float3 vector, float scale, float distortion, float3 *color) -> Fac.
 *
 * Contraction of a * b + c into fma is off in this file: the noise seeds' offsets (100 + 100 * hash) and the
 * octave coordinates become lattice positions, where one ulp is visible after lacunarity^detail, so every
 * product and sum rounds on its own, as the C++ Cycles kernel and the numpy reference do. Restored at the end.
 */
#ifndef CLRT_SVM_TEXTURES_CL
#define CLRT_SVM_TEXTURES_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "svm.cl"

#pragma OPENCL FP_CONTRACT OFF

/* ---- Hashes (util/hash.h): Bob Jenkins' lookup3 final()/mix() on 1-4 words, seeded with 0xdeadbeef plus
 * (words << 2) + 13; floats are hashed by their bit patterns, and a hash maps to [0, 1] by / 0xFFFFFFFF. ---- */

#define TEX_HASH_SEED(words) (0xdeadbeefu + ((uint)(words) << 2) + 13u)

inline void tex_hash_final(uint *a, uint *b, uint *c)
{
    *c ^= *b; *c -= rotate(*b, 14u);
    *a ^= *c; *a -= rotate(*c, 11u);
    *b ^= *a; *b -= rotate(*a, 25u);
    *c ^= *b; *c -= rotate(*b, 16u);
    *a ^= *c; *a -= rotate(*c, 4u);
    *b ^= *a; *b -= rotate(*a, 14u);
    *c ^= *b; *c -= rotate(*b, 24u);
}

inline void tex_hash_mix(uint *a, uint *b, uint *c)
{
    *a -= *c; *a ^= rotate(*c, 4u);  *c += *b;
    *b -= *a; *b ^= rotate(*a, 6u);  *a += *c;
    *c -= *b; *c ^= rotate(*b, 8u);  *b += *a;
    *a -= *c; *a ^= rotate(*c, 16u); *c += *b;
    *b -= *a; *b ^= rotate(*a, 19u); *a += *c;
    *c -= *b; *c ^= rotate(*b, 4u);  *b += *a;
}

inline uint tex_hash1(uint x)
{
    uint a = TEX_HASH_SEED(1), b = a, c = a;
    a += x;
    tex_hash_final(&a, &b, &c);
    return c;
}

inline uint tex_hash2(uint x, uint y)
{
    uint a = TEX_HASH_SEED(2), b = a, c = a;
    a += x;
    b += y;
    tex_hash_final(&a, &b, &c);
    return c;
}

inline uint tex_hash3(uint x, uint y, uint z)
{
    uint a = TEX_HASH_SEED(3), b = a, c = a;
    a += x;
    b += y;
    c += z;
    tex_hash_final(&a, &b, &c);
    return c;
}

inline uint tex_hash4(uint x, uint y, uint z, uint w)
{
    uint a = TEX_HASH_SEED(4), b = a, c = a;
    a += x;
    b += y;
    c += z;
    tex_hash_mix(&a, &b, &c);
    a += w;
    tex_hash_final(&a, &b, &c);
    return c;
}

inline float tex_unit(uint h) { return (float)h * (1.0f / (float)0xFFFFFFFFu); }

inline float hash_f1(float x) { return tex_unit(tex_hash1(as_uint(x))); }
inline float hash_f2(float x, float y) { return tex_unit(tex_hash2(as_uint(x), as_uint(y))); }
inline float hash_f3(float x, float y, float z) { return tex_unit(tex_hash3(as_uint(x), as_uint(y), as_uint(z))); }
inline float hash_f4(float4 k)
{
    return tex_unit(tex_hash4(as_uint(k.x), as_uint(k.y), as_uint(k.z), as_uint(k.w)));
}

/* A colour from a 1-4D point (hash_float{,2,3,4}_to_float3): the point's own hash, then the point extended or
 * permuted so the three channels are independent. */
inline float3 hash_color(float4 k, int dims)
{
    if (dims == 1) return (float3)(hash_f1(k.x), hash_f2(k.x, 1.0f), hash_f2(k.x, 2.0f));
    if (dims == 2) return (float3)(hash_f2(k.x, k.y), hash_f3(k.x, k.y, 1.0f), hash_f3(k.x, k.y, 2.0f));
    if (dims == 3)
        return (float3)(hash_f3(k.x, k.y, k.z), hash_f4((float4)(k.xyz, 1.0f)), hash_f4((float4)(k.xyz, 2.0f)));
    return (float3)(hash_f4(k), hash_f4(k.zxwy), hash_f4(k.wzyx));
}

/* PCG 2D/3D/4D (Jarzynski and Olano, "Hash Functions for GPU Rendering", JCGT 2020) as Cycles' util/hash.h
 * has them since Blender 4.5 for Voronoi's integer cells: signed 32-bit wrap-around arithmetic (done here in
 * uint, the same bits), an arithmetic shift, and the sign bit cleared. */
inline uint pcg_shift(uint v) { return v ^ (uint)(as_int(v) >> 16); }

inline uint2 pcg2d(int2 k)
{
    uint2 v = as_uint2(k) * 1664525u + 1013904223u;
    v.x += v.y * 1664525u;
    v.y += v.x * 1664525u;
    v = (uint2)(pcg_shift(v.x), pcg_shift(v.y));
    v.x += v.y * 1664525u;
    v.y += v.x * 1664525u;
    return v & 0x7FFFFFFFu;
}

inline uint4 pcg3d(int4 k) /* xyz; w unused */
{
    uint4 v = as_uint4(k) * 1664525u + 1013904223u;
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v = (uint4)(pcg_shift(v.x), pcg_shift(v.y), pcg_shift(v.z), 0u);
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    return v & 0x7FFFFFFFu;
}

inline uint4 pcg4d(int4 k)
{
    uint4 v = as_uint4(k) * 1664525u + 1013904223u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    v = (uint4)(pcg_shift(v.x), pcg_shift(v.y), pcg_shift(v.z), pcg_shift(v.w));
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    return v & 0x7FFFFFFFu;
}

/* hash_int{2,3,4}_to_float{2,3,4}: a PCG word over (float)0x7FFFFFFF, which is 2^31 in float32. */
inline float4 pcg_unit(uint4 h) { return convert_float4(h) * (1.0f / 2147483648.0f); }

/* The feature point of Voronoi cell k (its corner's integer coordinates, unused components 0), in the unit
 * cell: 1D hash_float_to_float of the corner's float bits; 2D-4D PCG of the integer corner. */
inline float4 voronoi_cell_point(float4 k, int dims)
{
    if (dims == 1) return (float4)(hash_f1(k.x), 0.0f, 0.0f, 0.0f);
    int4 c = convert_int4(k);
    if (dims == 2) {
        uint2 h = pcg2d(c.xy);
        return (float4)(pcg_unit((uint4)(h, 0u, 0u)).xy, 0.0f, 0.0f);
    }
    if (dims == 3) return (float4)(pcg_unit(pcg3d((int4)(c.xyz, 0))).xyz, 0.0f);
    return pcg_unit(pcg4d(c));
}

/* The colour of Voronoi cell k: 1D hash_float_to_float3; 2D PCG 3D of (x, y, 0); 3D PCG 3D; 4D PCG 4D's xyz. */
inline float3 voronoi_cell_color(float4 k, int dims)
{
    if (dims == 1) return hash_color(k, 1);
    int4 c = convert_int4(k);
    if (dims == 2) return pcg_unit(pcg3d((int4)(c.xy, 0, 0))).xyz;
    if (dims == 3) return pcg_unit(pcg3d((int4)(c.xyz, 0))).xyz;
    return pcg_unit(pcg4d(c)).xyz;
}

/* ---- Perlin gradient noise (noise.h, after Ken Perlin's improved noise as OSL has it): quintic fade, gradients
 * chosen by the lattice corner's hash, multilinear blend; each dimension then scaled by OSL's measured factor so
 * the result spans about [-1, 1]. ---- */

inline float tex_fade(float t) { return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f); }

inline float tex_signed(float v, uint bit) { return bit ? -v : v; }

/* The gradient of corner hash h dotted with the offset (x, y, z, w) from that corner, for 1-4 dimensions. */
inline float perlin_grad(uint h, int dims, float x, float y, float z, float w)
{
    if (dims == 1) {
        h &= 15u;
        return tex_signed(1.0f + (float)(h & 7u), h & 8u) * x;
    }
    if (dims == 2) {
        h &= 7u;
        float u = h < 4u ? x : y;
        float v = 2.0f * (h < 4u ? y : x);
        return tex_signed(u, h & 1u) + tex_signed(v, h & 2u);
    }
    if (dims == 3) {
        h &= 15u;
        float u = h < 8u ? x : y;
        float v = h < 4u ? y : ((h == 12u || h == 14u) ? x : z);
        return tex_signed(u, h & 1u) + tex_signed(v, h & 2u);
    }
    h &= 31u;
    float u = h < 24u ? x : y;
    float v = h < 16u ? y : z;
    float s = h < 8u ? z : w;
    return tex_signed(u, h & 1u) + tex_signed(v, h & 2u) + tex_signed(s, h & 4u);
}

inline uint perlin_corner_hash(int4 c, int dims)
{
    if (dims == 1) return tex_hash1((uint)c.x);
    if (dims == 2) return tex_hash2((uint)c.x, (uint)c.y);
    if (dims == 3) return tex_hash3((uint)c.x, (uint)c.y, (uint)c.z);
    return tex_hash4((uint)c.x, (uint)c.y, (uint)c.z, (uint)c.w);
}

/* Unscaled Perlin noise of the first `dims` components of p. The corners are blended along x first, then y, z
 * and w, as noise.h's bi/tri/quad_mix do. */
float perlin_noise(float4 p, int dims)
{
    float4 cellf = floor(p);
    int4 cell = convert_int4(cellf);
    float4 f = p - cellf;
    float4 t = (float4)(tex_fade(f.x), tex_fade(f.y), tex_fade(f.z), tex_fade(f.w));
    int corners = 1 << dims;
    float v[16];
    for (int i = 0; i < corners; i++) {
        int4 o = (int4)(i & 1, (i >> 1) & 1, (i >> 2) & 1, (i >> 3) & 1);
        float4 d = f - convert_float4(o);
        v[i] = perlin_grad(perlin_corner_hash(cell + o, dims), dims, d.x, d.y, d.z, d.w);
    }
    for (int axis = 0; axis < dims; axis++) {
        float ta = axis == 0 ? t.x : axis == 1 ? t.y : axis == 2 ? t.z : t.w;
        int pairs = corners >> (axis + 1);
        for (int i = 0; i < pairs; i++) v[i] = mix(v[2 * i], v[2 * i + 1], ta);
    }
    return v[0];
}

/* snoise_{1,2,3,4}d: signed noise in about [-1, 1]. Coordinates repeat every 100000 (fmod, sign of p kept) so
 * large coordinates keep their precision; the factors are OSL's (noise_scale1-4). */
float signed_noise(float4 p, int dims)
{
    p = fmod(p, 100000.0f);
    float r = perlin_noise(p, dims);
    return r * (dims == 1 ? 0.25f : dims == 2 ? 0.6616f : dims == 3 ? 0.9820f : 0.8344f);
}

/* ---- Fractals over signed noise (fractal_noise.h). `detail` counts octaves after the first; its fraction
 * blends in one more. p is scaled by lacunarity per octave and the amplitude by roughness. ---- */

float noise_fbm(float4 p, int dims, float detail, float roughness, float lacunarity, int normalize)
{
    float fscale = 1.0f, amp = 1.0f, maxamp = 0.0f, sum = 0.0f;
    int octaves = (int)detail;
    for (int i = 0; i <= octaves; i++) {
        sum += signed_noise(fscale * p, dims) * amp;
        maxamp += amp;
        amp *= roughness;
        fscale *= lacunarity;
    }
    float rmd = detail - floor(detail);
    if (rmd != 0.0f) {
        float sum2 = sum + signed_noise(fscale * p, dims) * amp;
        return normalize ? mix(0.5f * sum / maxamp + 0.5f, 0.5f * sum2 / (maxamp + amp) + 0.5f, rmd)
                         : mix(sum, sum2, rmd);
    }
    return normalize ? 0.5f * sum / maxamp + 0.5f : sum;
}

float noise_multifractal(float4 p, int dims, float detail, float roughness, float lacunarity)
{
    float value = 1.0f, pwr = 1.0f;
    int octaves = (int)detail;
    for (int i = 0; i <= octaves; i++) {
        value *= pwr * signed_noise(p, dims) + 1.0f;
        pwr *= roughness;
        p *= lacunarity;
    }
    float rmd = detail - floor(detail);
    if (rmd != 0.0f) value *= rmd * pwr * signed_noise(p, dims) + 1.0f;
    return value;
}

float noise_hetero_terrain(float4 p, int dims, float detail, float roughness, float lacunarity, float offset)
{
    float pwr = roughness;
    float value = offset + signed_noise(p, dims); /* the first octave is unscaled */
    p *= lacunarity;
    int octaves = (int)detail;
    for (int i = 1; i <= octaves; i++) {
        value += (signed_noise(p, dims) + offset) * pwr * value;
        pwr *= roughness;
        p *= lacunarity;
    }
    float rmd = detail - floor(detail);
    if (rmd != 0.0f) value += rmd * ((signed_noise(p, dims) + offset) * pwr * value);
    return value;
}

float noise_hybrid_multifractal(float4 p, int dims, float detail, float roughness, float lacunarity, float offset,
                                float gain)
{
    float pwr = 1.0f, value = 0.0f, weight = 1.0f;
    int octaves = (int)detail;
    for (int i = 0; weight > 0.001f && i <= octaves; i++) {
        weight = fmin(weight, 1.0f);
        float signal = (signed_noise(p, dims) + offset) * pwr;
        pwr *= roughness;
        value += weight * signal;
        weight *= gain * signal;
        p *= lacunarity;
    }
    float rmd = detail - floor(detail);
    if (rmd != 0.0f && weight > 0.001f) {
        weight = fmin(weight, 1.0f);
        value += rmd * weight * ((signed_noise(p, dims) + offset) * pwr);
    }
    return value;
}

/* Ridged multifractal has no fractional octave in Cycles. */
float noise_ridged_multifractal(float4 p, int dims, float detail, float roughness, float lacunarity, float offset,
                                float gain)
{
    float pwr = roughness;
    float signal = offset - fabs(signed_noise(p, dims));
    signal *= signal;
    float value = signal;
    int octaves = (int)detail;
    for (int i = 1; i <= octaves; i++) {
        p *= lacunarity;
        float weight = clamp(signal * gain, 0.0f, 1.0f);
        signal = offset - fabs(signed_noise(p, dims));
        signal *= signal;
        signal *= weight;
        value += signal * pwr;
        pwr *= roughness;
    }
    return value;
}

float noise_fractal(float4 p, int dims, int type, float detail, float roughness, float lacunarity, float offset,
                    float gain, int normalize)
{
    switch (type) {
    case NOISE_MULTIFRACTAL: return noise_multifractal(p, dims, detail, roughness, lacunarity);
    case NOISE_HYBRID_MULTIFRACTAL:
        return noise_hybrid_multifractal(p, dims, detail, roughness, lacunarity, offset, gain);
    case NOISE_RIDGED_MULTIFRACTAL:
        return noise_ridged_multifractal(p, dims, detail, roughness, lacunarity, offset, gain);
    case NOISE_HETERO_TERRAIN: return noise_hetero_terrain(p, dims, detail, roughness, lacunarity, offset);
    default: return noise_fbm(p, dims, detail, roughness, lacunarity, normalize);
    }
}

/* noisetex.h's seed offsets: 100 + 100 * hash, per component (1D: hash of the seed alone; 2D-4D: of (seed, i)). */
inline float4 noise_seed_offset(float seed, int dims)
{
    if (dims == 1) return (float4)(100.0f + hash_f1(seed) * 100.0f, 0.0f, 0.0f, 0.0f);
    float4 o = (float4)(0.0f);
    o.x = 100.0f + hash_f2(seed, 0.0f) * 100.0f;
    o.y = 100.0f + hash_f2(seed, 1.0f) * 100.0f;
    if (dims >= 3) o.z = 100.0f + hash_f2(seed, 2.0f) * 100.0f;
    if (dims == 4) o.w = 100.0f + hash_f2(seed, 3.0f) * 100.0f;
    return o;
}

/* The point a node's (vector, w) is for `dims`: 1D (w), 2D (x, y), 3D (x, y, z), 4D (x, y, z, w). */
inline float4 texture_point(int dims, float3 vector, float w)
{
    if (dims == 1) return (float4)(w, 0.0f, 0.0f, 0.0f);
    if (dims == 2) return (float4)(vector.x, vector.y, 0.0f, 0.0f);
    if (dims == 3) return (float4)(vector, 0.0f);
    return (float4)(vector, w);
}

/* The Noise Texture node (noisetex.h): detail clamped to [0, 15], roughness to >= 0; distortion displaces each
 * component by signed noise at a seeded offset (seeds 0..dims-1); Color's green and blue are the fractal at the
 * next two seeds' offsets. */
float noise_texture(int dims, int type, int normalize, float3 vector, float w, float scale, float detail,
                    float roughness, float lacunarity, float offset, float gain, float distortion, int want_color,
                    float3 *color)
{
    detail = clamp(detail, 0.0f, 15.0f);
    roughness = fmax(roughness, 0.0f);
    float4 p = texture_point(dims, vector * scale, w * scale);
    if (distortion != 0.0f) {
        float4 d = (float4)(0.0f);
        d.x = signed_noise(p + noise_seed_offset(0.0f, dims), dims) * distortion;
        if (dims >= 2) d.y = signed_noise(p + noise_seed_offset(1.0f, dims), dims) * distortion;
        if (dims >= 3) d.z = signed_noise(p + noise_seed_offset(2.0f, dims), dims) * distortion;
        if (dims == 4) d.w = signed_noise(p + noise_seed_offset(3.0f, dims), dims) * distortion;
        p += d;
    }
    float fac = noise_fractal(p, dims, type, detail, roughness, lacunarity, offset, gain, normalize);
    if (want_color) {
        float seed = dims == 1 ? 1.0f : (float)dims; /* the first seed after the distortion's */
        *color = (float3)(
            fac,
            noise_fractal(p + noise_seed_offset(seed, dims), dims, type, detail, roughness, lacunarity, offset, gain,
                          normalize),
            noise_fractal(p + noise_seed_offset(seed + 1.0f, dims), dims, type, detail, roughness, lacunarity,
                          offset, gain, normalize));
    }
    return fac;
}

/* ---- White Noise (white_noise.h): the hash of the point's bits. ---- */

float white_noise_texture(int dims, float3 vector, float w, float3 *color)
{
    float4 p = texture_point(dims, vector, w);
    *color = hash_color(p, dims);
    if (dims == 1) return hash_f1(p.x);
    if (dims == 2) return hash_f2(p.x, p.y);
    if (dims == 3) return hash_f3(p.x, p.y, p.z);
    return hash_f4(p);
}

/* ---- Voronoi (voronoi.h, after Inigo Quilez's cellular noise; Smooth F1 after Omar Emara's GSoC 2019 notes):
 * one feature point per unit cell, at the cell corner plus randomness times the cell's hashed point
 * (voronoi_cell_point: PCG on integer cells for 2D-4D since Blender 4.5). The neighbourhood is +-1 cells (+-2 for
 * Smooth F1) on each of the `dims` axes. ---- */

inline float voronoi_metric(float4 d, int dims, int metric, float exponent)
{
    d = fabs(d);
    if (dims == 1) return d.x; /* every metric is |a - b| on a line */
    if (metric == VORONOI_MANHATTAN) return d.x + d.y + d.z + d.w;
    if (metric == VORONOI_CHEBYCHEV) return fmax(fmax(d.x, d.y), fmax(d.z, d.w));
    if (metric == VORONOI_MINKOWSKI) {
        float s = pow(d.x, exponent) + pow(d.y, exponent);
        if (dims >= 3) s += pow(d.z, exponent);
        if (dims == 4) s += pow(d.w, exponent);
        return pow(s, 1.0f / exponent);
    }
    return sqrt(d.x * d.x + d.y * d.y + d.z * d.z + d.w * d.w);
}

/* The cell offset of neighbour n of a (2r+1)^dims block, x fastest (voronoi.h's loop order: i, then j, k, u). */
inline float4 voronoi_offset(int n, int dims, int r)
{
    int side = 2 * r + 1;
    float4 o = (float4)(0.0f);
    o.x = (float)(n % side - r);
    if (dims >= 2) o.y = (float)((n / side) % side - r);
    if (dims >= 3) o.z = (float)((n / (side * side)) % side - r);
    if (dims == 4) o.w = (float)((n / (side * side * side)) % side - r);
    return o;
}

inline int voronoi_block(int dims, int r)
{
    int side = 2 * r + 1, count = side;
    for (int i = 1; i < dims; i++) count *= side;
    return count;
}

typedef struct {
    float distance;
    float3 color;
    float4 position; /* xyz: Position, w: W (1D keeps its coordinate in w, as voronoi_position does) */
} VoronoiOctave;

inline float4 voronoi_as_position(float4 p, int dims)
{
    if (dims == 1) return (float4)(0.0f, 0.0f, 0.0f, p.x);
    if (dims == 2) return (float4)(p.x, p.y, 0.0f, 0.0f);
    if (dims == 3) return (float4)(p.xyz, 0.0f);
    return p;
}

/* F1, F2 or Smooth F1 of one octave at coord. */
VoronoiOctave voronoi_octave(float4 coord, int dims, int feature, int metric, float exponent, float randomness,
                             float smoothness)
{
    float4 cell = floor(coord);
    float4 in_cell = coord - cell;
    VoronoiOctave out;
    if (feature == VORONOI_SMOOTH_F1) {
        float sd = 0.0f;
        float3 sc = (float3)(0.0f);
        float4 sp = (float4)(0.0f);
        int count = voronoi_block(dims, 2);
        for (int n = 0; n < count; n++) {
            float4 o = voronoi_offset(n, dims, 2);
            float4 point = o + voronoi_cell_point(cell + o, dims) * randomness;
            float d = voronoi_metric(point - in_cell, dims, metric, exponent);
            /* the first cell is taken whole (Blender 4.5+: h = 1), the others blended in smoothly */
            float h = n == 0 ? 1.0f : smoothstep(0.0f, 1.0f, 0.5f + 0.5f * (sd - d) / smoothness);
            float correction = smoothness * h * (1.0f - h);
            sd = mix(sd, d, h) - correction;
            correction /= 1.0f + 3.0f * smoothness;
            sc = mix(sc, voronoi_cell_color(cell + o, dims), h) - correction;
            sp = mix(sp, point, h) - correction;
        }
        out.distance = sd;
        out.color = sc;
        out.position = voronoi_as_position(cell + sp, dims);
        return out;
    }
    float d1 = 8.0f, d2 = 8.0f;
    float4 o1 = (float4)(0.0f), o2 = (float4)(0.0f), p1 = (float4)(0.0f), p2 = (float4)(0.0f);
    int count = voronoi_block(dims, 1);
    for (int n = 0; n < count; n++) {
        float4 o = voronoi_offset(n, dims, 1);
        float4 point = o + voronoi_cell_point(cell + o, dims) * randomness;
        float d = voronoi_metric(point - in_cell, dims, metric, exponent);
        if (d < d1) {
            d2 = d1; o2 = o1; p2 = p1;
            d1 = d; o1 = o; p1 = point;
        }
        else if (d < d2) {
            d2 = d; o2 = o; p2 = point;
        }
    }
    bool f2 = feature == VORONOI_F2;
    out.distance = f2 ? d2 : d1;
    out.color = voronoi_cell_color(cell + (f2 ? o2 : o1), dims);
    out.position = voronoi_as_position((f2 ? p2 : p1) + cell, dims);
    return out;
}

/* Distance to the nearest cell edge: 1D between the neighbours' midpoints; 2D-4D from the closest point's
 * vector, over the planes bisecting it and each other point (pairs closer than 0.01 skipped), Euclidean. */
float voronoi_edge_distance(float4 coord, int dims, float randomness)
{
    float4 cell = floor(coord);
    float4 in_cell = coord - cell;
    if (dims == 1) {
        float mid = hash_f1(cell.x) * randomness;
        float left = -1.0f + hash_f1(cell.x - 1.0f) * randomness;
        float right = 1.0f + hash_f1(cell.x + 1.0f) * randomness;
        return fmin(fabs((mid + left) / 2.0f - in_cell.x), fabs((mid + right) / 2.0f - in_cell.x));
    }
    int count = voronoi_block(dims, 1);
    float best = 8.0f;
    float4 closest = (float4)(0.0f);
    for (int n = 0; n < count; n++) {
        float4 o = voronoi_offset(n, dims, 1);
        float4 v = o + voronoi_cell_point(cell + o, dims) * randomness - in_cell;
        float d = dot(v, v);
        if (d < best) {
            best = d;
            closest = v;
        }
    }
    best = 8.0f;
    for (int n = 0; n < count; n++) {
        float4 o = voronoi_offset(n, dims, 1);
        float4 v = o + voronoi_cell_point(cell + o, dims) * randomness - in_cell;
        float4 perpendicular = v - closest;
        float len2 = dot(perpendicular, perpendicular);
        if (len2 > 0.0001f) best = fmin(best, dot((closest + v) / 2.0f, perpendicular / sqrt(len2)));
    }
    return best;
}

/* N-Sphere Radius: half the distance from the closest point to its own closest neighbour point (searched around
 * the closest point's cell), Euclidean whatever the metric. */
float voronoi_nsphere_radius(float4 coord, int dims, float randomness)
{
    float4 cell = floor(coord);
    float4 in_cell = coord - cell;
    int count = voronoi_block(dims, 1);
    float best = 8.0f;
    float4 closest = (float4)(0.0f), closest_offset = (float4)(0.0f);
    for (int n = 0; n < count; n++) {
        float4 o = voronoi_offset(n, dims, 1);
        float4 point = o + voronoi_cell_point(cell + o, dims) * randomness;
        float d = length(point - in_cell);
        if (d < best) {
            best = d;
            closest = point;
            closest_offset = o;
        }
    }
    best = 8.0f;
    float4 neighbour = (float4)(0.0f);
    for (int n = 0; n < count; n++) {
        float4 o = voronoi_offset(n, dims, 1);
        if (o.x == 0.0f && o.y == 0.0f && o.z == 0.0f && o.w == 0.0f) continue;
        o += closest_offset;
        float4 point = o + voronoi_cell_point(cell + o, dims) * randomness;
        float d = length(closest - point);
        if (d < best) {
            best = d;
            neighbour = point;
        }
    }
    return length(neighbour - closest) / 2.0f;
}

/* The Voronoi Texture node (voronoi.h svm_node_tex_voronoi with fractal_voronoi_x_fx and
 * fractal_voronoi_distance_to_edge): detail in [0, 15], roughness and randomness in [0, 1], smoothness halved and
 * clamped to [0, 0.5]; octaves i <= detail are added with amplitude roughness^i at lacunarity^i, the fractional
 * one blended by detail's fraction; Normalize divides by the amplitude sum (and the largest distance possible).
 * Detail or roughness 0 means one plain octave; Smooth F1 with smoothness 0 is F1. */
void voronoi_texture(int dims, int feature, int metric, int normalize, float3 vector, float w, float scale,
                     float detail, float roughness, float lacunarity, float smoothness, float exponent,
                     float randomness, float *distance, float3 *color, float3 *position, float *w_out,
                     float *radius)
{
    detail = clamp(detail, 0.0f, 15.0f);
    roughness = clamp(roughness, 0.0f, 1.0f);
    randomness = clamp(randomness, 0.0f, 1.0f);
    smoothness = clamp(smoothness / 2.0f, 0.0f, 0.5f);
    float4 coord = texture_point(dims, vector * scale, w * scale);
    *distance = 0.0f;
    *color = (float3)(0.0f);
    *position = (float3)(0.0f);
    *w_out = 0.0f;
    *radius = 0.0f;
    bool single = detail == 0.0f || roughness == 0.0f; /* Blender 4.5+: lacunarity 0 is not a single octave */
    if (feature == VORONOI_SMOOTH_F1 && smoothness == 0.0f) feature = VORONOI_F1; /* as Cycles: no 0 / 0 */
    int last = (int)ceil(detail);
    float rmd = detail - floor(detail);
    if (feature == VORONOI_N_SPHERE_RADIUS) {
        *radius = voronoi_nsphere_radius(coord, dims, randomness);
        return;
    }
    if (feature == VORONOI_DISTANCE_TO_EDGE) {
        float span = 0.5f + 0.5f * randomness;
        float amplitude = 1.0f, max_amplitude = span, octave_scale = 1.0f, dist = 8.0f;
        for (int i = 0; i <= last; i++) {
            float od = voronoi_edge_distance(coord * octave_scale, dims, randomness);
            if (single) {
                dist = od;
                break;
            }
            if ((float)i <= detail) {
                max_amplitude = mix(max_amplitude, span / octave_scale, amplitude);
                dist = mix(dist, fmin(dist, od / octave_scale), amplitude);
                octave_scale *= lacunarity;
                amplitude *= roughness;
            }
            else if (rmd != 0.0f) {
                max_amplitude = mix(max_amplitude, mix(max_amplitude, span / octave_scale, amplitude), rmd);
                float blended = mix(dist, fmin(dist, od / octave_scale), amplitude);
                dist = mix(dist, fmin(dist, blended), rmd);
            }
        }
        *distance = normalize ? dist / max_amplitude : dist;
        return;
    }
    float amplitude = 1.0f, max_amplitude = 0.0f, octave_scale = 1.0f;
    float dist = 0.0f;
    float3 col = (float3)(0.0f);
    float4 pos = (float4)(0.0f);
    for (int i = 0; i <= last; i++) {
        VoronoiOctave o = voronoi_octave(coord * octave_scale, dims, feature, metric, exponent, randomness,
                                         smoothness);
        if (single) {
            max_amplitude = 1.0f;
            dist = o.distance;
            col = o.color;
            pos = o.position;
            break;
        }
        if ((float)i <= detail) {
            max_amplitude += amplitude;
            dist += o.distance * amplitude;
            col += o.color * amplitude;
            pos = mix(pos, o.position / octave_scale, amplitude);
            octave_scale *= lacunarity;
            amplitude *= roughness;
        }
        else if (rmd != 0.0f) {
            max_amplitude = mix(max_amplitude, max_amplitude + amplitude, rmd);
            dist = mix(dist, dist + o.distance * amplitude, rmd);
            col = mix(col, col + o.color * amplitude, rmd);
            pos = mix(pos, mix(pos, o.position / octave_scale, amplitude), rmd);
        }
    }
    if (normalize) {
        /* The largest F1 distance for this metric: from a cell centre to a corner of the randomness box. */
        float span = 0.5f + 0.5f * randomness;
        float4 corner = (float4)(span, dims >= 2 ? span : 0.0f, dims >= 3 ? span : 0.0f, dims == 4 ? span : 0.0f);
        float max_distance = voronoi_metric(corner, dims, metric, exponent) * (feature == VORONOI_F2 ? 2.0f : 1.0f);
        dist /= max_amplitude * max_distance;
        col /= max_amplitude;
    }
    pos = scale != 0.0f ? pos / scale : (float4)(0.0f);
    *distance = dist;
    *color = col;
    *position = pos.xyz;
    *w_out = pos.w;
}

/* ---- Wave (wave.h): bands or rings along an axis, a phase, fBm distortion (lacunarity 2, normalized). ---- */

float wave_texture(int type, int direction, int profile, float3 vector, float scale, float distortion,
                   float detail, float detail_scale, float detail_roughness, float phase)
{
    float3 p = (vector * scale + 0.000001f) * 0.999999f; /* keeps unit coordinates off band edges */
    float n;
    if (type == WAVE_BANDS) {
        n = direction == WAVE_DIRECTION_X   ? p.x * 20.0f
            : direction == WAVE_DIRECTION_Y ? p.y * 20.0f
            : direction == WAVE_DIRECTION_Z ? p.z * 20.0f
                                            : (p.x + p.y + p.z) * 10.0f;
    }
    else {
        float3 rp = p;
        if (direction == WAVE_DIRECTION_X) rp.x = 0.0f;
        else if (direction == WAVE_DIRECTION_Y) rp.y = 0.0f;
        else if (direction == WAVE_DIRECTION_Z) rp.z = 0.0f;
        n = length(rp) * 20.0f;
    }
    n += phase;
    if (distortion != 0.0f)
        n += distortion * (noise_fbm((float4)(p * detail_scale, 0.0f), 3, detail, detail_roughness, 2.0f, 1) * 2.0f
                           - 1.0f);
    if (profile == WAVE_SINE) return 0.5f + 0.5f * sin(n - M_PI_F / 2.0f);
    n /= 2.0f * M_PI_F;
    if (profile == WAVE_SAW) return n - floor(n);
    return fabs(n - floor(n + 0.5f)) * 2.0f;
}

/* ---- Gradient (gradient.h), clamped to [0, 1]. ---- */

float gradient_texture(int type, float3 p)
{
    float f;
    if (type == GRADIENT_LINEAR) f = p.x;
    else if (type == GRADIENT_QUADRATIC) {
        float r = fmax(p.x, 0.0f);
        f = r * r;
    }
    else if (type == GRADIENT_EASING) {
        float r = clamp(p.x, 0.0f, 1.0f);
        f = 3.0f * r * r - 2.0f * r * r * r;
    }
    else if (type == GRADIENT_DIAGONAL) f = (p.x + p.y) * 0.5f;
    else if (type == GRADIENT_RADIAL) f = atan2(p.y, p.x) / (2.0f * M_PI_F) + 0.5f;
    else {
        /* 0.999999 so a unit vector gives exactly 0 */
        float r = fmax(0.999999f - length(p), 0.0f);
        f = type == GRADIENT_QUADRATIC_SPHERE ? r * r : r;
    }
    return clamp(f, 0.0f, 1.0f);
}

/* ---- Checker (checker.h): parity of the integer cells; coordinates nudged off exact integers. ---- */

float checker_texture(float3 vector, float3 color1, float3 color2, float scale, float3 *color)
{
    float3 p = (vector * scale + 0.000001f) * 0.999999f;
    int xi = abs((int)floor(p.x)), yi = abs((int)floor(p.y)), zi = abs((int)floor(p.z));
    float f = ((xi % 2 == yi % 2) == (zi % 2)) ? 1.0f : 0.0f;
    *color = f == 1.0f ? color1 : color2;
    return f;
}

/* ---- Brick (brick.h): rows of bricks with offset and squash every n rows, mortar by distance to the brick's
 * edge, and a per-brick tint from an integer hash. ---- */

inline float brick_hash(uint n)
{
    n = (n + 1013u) & 0x7fffffffu;
    n = (n >> 13) ^ n;
    uint nn = (n * (n * n * 60493u + 19990303u) + 1376312589u) & 0x7fffffffu;
    return 0.5f * ((float)nn / 1073741824.0f);
}

float brick_texture(float3 vector, float3 color1, float3 color2, float3 mortar, float scale, float mortar_size,
                    float mortar_smooth, float bias, float brick_width, float row_height, float offset_amount,
                    int offset_frequency, float squash_amount, int squash_frequency, float3 *color)
{
    float3 p = vector * scale;
    int row = (int)floor(p.y / row_height);
    float offset = 0.0f;
    if (offset_frequency && squash_frequency) {
        brick_width *= (row % squash_frequency) ? 1.0f : squash_amount;
        offset = (row % offset_frequency) ? 0.0f : brick_width * offset_amount;
    }
    int brick = (int)floor((p.x + offset) / brick_width);
    float x = (p.x + offset) - brick_width * (float)brick;
    float y = p.y - row_height * (float)row;
    float tint = clamp(brick_hash((uint)((row << 16) + (brick & 0xFFFF))) + bias, 0.0f, 1.0f);
    float edge = fmin(fmin(x, y), fmin(brick_width - x, row_height - y));
    float f;
    if (edge >= mortar_size) f = 0.0f;
    else if (mortar_smooth == 0.0f) f = 1.0f;
    else {
        float t = clamp((1.0f - edge / mortar_size) / mortar_smooth, 0.0f, 1.0f);
        f = t * t * (3.0f - 2.0f * t);
    }
    float3 c1 = f != 1.0f ? (1.0f - tint) * color1 + tint * color2 : color1;
    *color = c1 * (1.0f - f) + mortar * f;
    return f;
}

/* ---- Magic (magic.h): nested sines and cosines, `depth` levels deep. ---- */

float magic_texture(int depth, float3 vector, float scale, float distortion, float3 *color)
{
    /* fmod by 2 pi first keeps large coordinates finite and precise */
    float px = fmod(vector.x, 2.0f * M_PI_F), py = fmod(vector.y, 2.0f * M_PI_F), pz = fmod(vector.z, 2.0f * M_PI_F);
    float x = sin((px + py + pz) * 5.0f * scale);
    float y = cos((-px + py - pz) * 5.0f * scale);
    float z = -cos((-px - py + pz) * 5.0f * scale);
    if (depth > 0) {
        x *= distortion;
        y *= distortion;
        z *= distortion;
        y = -cos(x - y + z) * distortion;
        if (depth > 1) x = cos(x - y - z) * distortion;
        if (depth > 2) z = sin(-x - y - z) * distortion;
        if (depth > 3) x = -cos(-x + y - z) * distortion;
        if (depth > 4) y = -sin(-x + y + z) * distortion;
        if (depth > 5) y = -cos(-x + y + z) * distortion;
        if (depth > 6) x = cos(x + y + z) * distortion;
        if (depth > 7) z = sin(x + y - z) * distortion;
        if (depth > 8) x = -cos(-x - y + z) * distortion;
        if (depth > 9) y = -sin(x - y + z) * distortion;
    }
    if (distortion != 0.0f) {
        float d = 2.0f * distortion;
        x /= d;
        y /= d;
        z /= d;
    }
    *color = (float3)(0.5f - x, 0.5f - y, 0.5f - z);
    return (color->x + color->y + color->z) / 3.0f;
}

/* ---- The shader VM's texture opcodes (types.h SVM_TEX_*): decode one instruction's registers and variant and
 * call the node's function (svm_run.cl's interpreter calls svm_texture). ---- */

#ifdef CLRT_SVM_OUTLINED
__attribute__((noinline)) /* one copy, beside the interpreter's (svm_run.cl) */
#else
inline
#endif
float4 svm_texture(int4 header, const float4 *reg, __global const float4 *data, int data_count,
                          const SvmContext *ctx)
{
    int op = header.x & 0xFF;
    int v = header.x >> 8;
    float3 vector = svm_operand(header, data, reg, 0).xyz;
#define IN(k) svm_operand(header, data, reg, (k) + 1) /* the node's inputs after the Vector, as types.h orders them */
#define INF(k) IN(k).x
    bool want_color = (v >> SVM_TEX_COLOR_BIT) & 1;
    float3 color = (float3)(0.0f);
    float f = 0.0f;
    switch (op) {
    case SVM_TEX_WHITE_NOISE:
        f = white_noise_texture(v & 7, vector, INF(0), &color);
        break;
    case SVM_TEX_NOISE:
        f = noise_texture(v & 7, (v >> 3) & 7, (v >> 6) & 1, vector, INF(0), INF(1), INF(2), INF(3), INF(4), INF(5),
                          INF(6), INF(7), want_color, &color);
        break;
    case SVM_TEX_VORONOI: {
        float distance, w_out, radius;
        float3 position;
        voronoi_texture(v & 7, (v >> 3) & 7, (v >> 6) & 3, (v >> 8) & 1, vector, INF(0), INF(1), INF(2), INF(3),
                        INF(4), INF(5), INF(6), INF(7), &distance, &color, &position, &w_out, &radius);
        int which = (v >> 9) & 7;
        if (which == SVM_VORONOI_OUT_COLOR) return (float4)(color, 0.0f);
        if (which == SVM_VORONOI_OUT_POSITION) return (float4)(position, 0.0f);
        f = which == SVM_VORONOI_OUT_W ? w_out : which == SVM_VORONOI_OUT_RADIUS ? radius : distance;
        return (float4)(f);
    }
    case SVM_TEX_WAVE:
        f = wave_texture(v & 1, (v >> 1) & 3, (v >> 3) & 3, vector, INF(0), INF(1), INF(2), INF(3), INF(4), INF(5));
        break;
    case SVM_TEX_GRADIENT:
        f = gradient_texture(v & 7, vector);
        break;
    case SVM_TEX_CHECKER:
        f = checker_texture(vector, IN(0).xyz, IN(1).xyz, INF(2), &color);
        break;
    case SVM_TEX_BRICK: {
        float4 amounts = data_count > 1 ? data[1] : (float4)(0.0f);
        f = brick_texture(vector, IN(0).xyz, IN(1).xyz, IN(2).xyz, INF(3), INF(4), INF(5), INF(6), INF(7), INF(8),
                          amounts.x, v & 127, amounts.y, (v >> 9) & 127, &color);
        break;
    }
    case SVM_TEX_MAGIC:
        f = magic_texture(v & 15, vector, INF(0), INF(1), &color);
        break;
    default:
        return (float4)(0.0f);
    }
#undef INF
#undef IN
    return want_color ? (float4)(color, 0.0f) : (float4)(f);
}

#pragma OPENCL FP_CONTRACT DEFAULT

#endif
