/* Materials at a hit: the transparency that traversal uses for alpha, the one closure a shading point uses, and
 * that closure's textured surface. See Material and Closure in types.h. */
#ifndef CLRT_MATERIAL_CL
#define CLRT_MATERIAL_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "microfacet.cl"
#include "bsdf.cl"
#include "texture.cl"

/* UV at barycentrics (u, v) of a triangle. */
inline float2 triangle_uv(__global const TriangleShading *sh, float u, float v)
{
    float w = 1.0f - u - v;
    return w * sh->uv01.xy + u * sh->uv01.zw + v * sh->uv2.xy;
}

/* A closure's mixing weight at uv (constant, or times a texture or one minus it). */
inline float closure_weight(__global const Closure *c, __global const TextureInfo *textures,
                            __global const float4 *texels, float2 uv)
{
    float w = c->weight.x;
    int ref = as_int(c->weight.y);
    if (ref != TEXREF_NONE) {
        float t = clamp(texture_float(textures, texels, ref, uv), 0.0f, 1.0f);
        w *= c->weight.z != 0.0f ? 1.0f - t : t;
    }
    return fmax(w, 0.0f);
}

/* The weight of the material's Transparent closures at uv, in [0, 1]: the chance that a ray passes straight
 * through (stochastic transparency, as Cycles' alpha). */
inline float material_transparency(__global const Material *m, __global const Closure *closures,
                                   __global const TextureInfo *textures, __global const float4 *texels, float2 uv)
{
    if (!(m->closures.z & MATERIAL_MAY_BE_TRANSPARENT)) return 0.0f;
    float t = 0.0f;
    for (int k = 0; k < m->closures.y; ++k) {
        __global const Closure *c = &closures[m->closures.x + k];
        if (CLOSURE_KIND_OF(*c) == CLOSURE_TRANSPARENT) t += closure_weight(c, textures, texels, uv);
    }
    return clamp(t, 0.0f, 1.0f);
}

/* The register (SVM_UNBOUND: none) in which a material's shader program leaves closure input k (SVM_INPUT_*). */
inline int closure_input_register(__global const Closure *c, int k)
{
    int4 in = k < 16 ? c->inputs : c->inputs_hi;
    int j = k & 15;
    int word = j < 4 ? in.x : j < 8 ? in.y : j < 12 ? in.z : in.w;
    return (word >> (8 * (k & 3))) & 0xFF;
}

/* A shaded closure's weight: closure_weight, times the factor its material's program computed (reg: the
 * program's registers, 0 for a material without a program). */
inline float shaded_closure_weight(__global const Closure *c, __global const TextureInfo *textures,
                                   __global const float4 *texels, float2 uv, const float4 *reg)
{
    float w = closure_weight(c, textures, texels, uv);
    if (reg) {
        int r = closure_input_register(c, SVM_INPUT_WEIGHT);
        if (r != SVM_UNBOUND) w *= fmax(reg[r % SVM_REGISTERS].x, 0.0f);
    }
    return w;
}

/* Whether a closure is shaded (picked, lit, bounced): Transparent closures are traversal's, Holdout ones only
 * take coverage (material_holdout). */
HOT_INLINE bool closure_is_shaded(__global const Closure *c)
{
    int kind = CLOSURE_KIND_OF(*c);
    return kind != CLOSURE_TRANSPARENT && kind != CLOSURE_HOLDOUT;
}

/* Pick one of the material's shaded closures with probability proportional to its weight at uv. *scale is the
 * path weight that keeps the estimate unbiased: the shaded weights' sum (the weight over the pick probability),
 * so a Holdout's share of a mix adds no light, as Cycles drops the holdout closure. Returns -1 when no closure
 * has weight. `reg`: the material's program registers, or 0. */
inline int pick_closure(__global const Material *m, __global const Closure *closures,
                        __global const TextureInfo *textures, __global const float4 *texels, float2 uv, float u,
                        const float4 *reg, float *scale)
{
    int first = m->closures.x;
    int count = m->closures.y;
    *scale = 0.0f;
    if (count == 1 && closure_is_shaded(&closures[first])) {
        *scale = shaded_closure_weight(&closures[first], textures, texels, uv, reg);
        return *scale > 0.0f ? first : -1;
    }
    float total = 0.0f;
    for (int k = 0; k < count; ++k) {
        __global const Closure *c = &closures[first + k];
        if (closure_is_shaded(c)) total += shaded_closure_weight(c, textures, texels, uv, reg);
    }
    if (!(total > 0.0f)) return -1;
    float target = u * total;
    float run = 0.0f;
    int chosen = -1;
    for (int k = 0; k < count; ++k) {
        __global const Closure *c = &closures[first + k];
        if (!closure_is_shaded(c)) continue;
        float w = shaded_closure_weight(c, textures, texels, uv, reg);
        if (!(w > 0.0f)) continue;
        chosen = first + k; /* the last closure with weight takes what rounding leaves */
        run += w;
        if (target < run) break;
    }
    *scale = total;
    return chosen;
}

/* The weight of the material's Holdout closures at uv (program weights included), as Cycles'
 * surface_shader_apply_holdout sums them: the coverage a camera ray's hit takes from the pixel's alpha. */
inline float material_holdout(__global const Material *m, __global const Closure *closures,
                              __global const TextureInfo *textures, __global const float4 *texels, float2 uv,
                              const float4 *reg)
{
    if (!(m->closures.z & MATERIAL_HAS_HOLDOUT)) return 0.0f;
    float h = 0.0f;
    for (int k = 0; k < m->closures.y; ++k) {
        __global const Closure *c = &closures[m->closures.x + k];
        if (CLOSURE_KIND_OF(*c) == CLOSURE_HOLDOUT) h += shaded_closure_weight(c, textures, texels, uv, reg);
    }
    return h;
}

/* The closure's surface at uv with its textures applied. */
inline Surface textured_surface(__global const Closure *c, __global const TextureInfo *textures,
                                __global const float4 *texels, float2 uv)
{
    Surface s = surface_from_closure(c);
    int4 refs = c->textures;
    if (refs.x != TEXREF_NONE) s.base = fmax(texture_color(textures, texels, refs.x, uv), (float3)(0.0f));
    if (refs.y != TEXREF_NONE) s.alpha = ggx_alpha_of(texture_float(textures, texels, refs.y, uv));
    if (refs.z != TEXREF_NONE) s.metallic = clamp(texture_float(textures, texels, refs.z, uv), 0.0f, 1.0f);
    return s;
}

/* The sign of the bitangent of a triangle's UV frame: -1 where the UV map is mirrored (the UV determinant,
 * taken with the stored geometric normal's winding, is negative). See core/textures.py triangle_tangents(). */
inline float uv_bitangent_sign(const TriangleShading *sh)
{
    float2 d1 = sh->uv01.zw - sh->uv01.xy;
    float2 d2 = sh->uv2.xy - sh->uv01.xy;
    return d1.x * d2.y - d2.x * d1.y < 0.0f ? -1.0f : 1.0f;
}

/* The Normal Map node's tangent-space normal (mapped_normal's work once the colour is known; shader programs
 * call it with a computed colour): ng the stored (unfaced) true normal, tangent the UV frame's dp/du,
 * bitangent_sign its handedness, color the map's (linear) value, ns the shading normal facing the ray. */
inline float3 tangent_space_normal(float3 ng, float3 tangent, float bitangent_sign, float3 color, float strength,
                                   float3 ns)
{
    /* shade.cl faced ns (and ng) towards the ray: against the stored normal means a back face */
    float side = dot(ns, ng) < 0.0f ? -1.0f : 1.0f;
    float3 n = side * ns;
    tangent -= dot(tangent, n) * n;
    if (!(dot(tangent, tangent) > 1e-12f)) return ns;
    tangent = normalize(tangent);
    float3 bitangent = bitangent_sign * cross(n, tangent);
    float3 m = 2.0f * color - 1.0f;
    float3 mapped = m.x * tangent + m.y * bitangent + m.z * n;
    if (!(dot(mapped, mapped) > 1e-12f)) return ns;
    mapped = side * normalize(mapped);
    float3 blended = ns + (mapped - ns) * strength;
    if (!(dot(blended, blended) > 1e-12f)) return ns;
    blended = normalize(blended);
    /* A map can tilt the normal past the true surface; lift it back just above (the facing geometric normal
     * is side * ng), so that the shading frame keeps an upper hemisphere on the incoming side. */
    float3 facing = side * ng;
    float below = dot(blended, facing);
    if (below < 0.01f) blended = normalize(blended + (0.01f - below) * facing);
    return blended;
}

/* The shading normal after the closure's tangent-space normal map, if any (ns faces the incoming ray). As
 * Blender's Normal Map node (Tangent space): the map's colour c (linear, Non-Color) becomes 2c - 1 in the frame
 * (tangent T, bitangent sign * cross(N, T), N) of the surface's front side; on a back face the result is
 * negated, like ns; Strength s then blends it as normalize(ns + s (mapped - ns)). The tangent is the
 * triangle's dp/du (TriangleShading) made orthogonal to the front normal: per triangle, where Blender
 * interpolates MikkTSpace tangents per vertex. Without UVs (no tangent) the normal is left alone, as Cycles
 * does without a tangent attribute. `sh` is the world-space record (hit_shading); handedness is -1 on a mirrored
 * instance, whose world frame flips the bitangent. Finally the normal is kept on the incoming side of the true
 * surface. */
inline float3 mapped_normal(__global const Closure *c, const TriangleShading *sh, float handedness,
                            __global const TextureInfo *textures, __global const float4 *texels, float2 uv,
                            float3 ns)
{
    int ref = c->textures.w;
    if (ref == TEXREF_NONE) return ns;
    float3 tangent = (float3)(sh->uv2.z, sh->uv2.w, sh->ng.w);
    return tangent_space_normal(sh->ng.xyz, tangent, handedness * uv_bitangent_sign(sh),
                                texture_color(textures, texels, ref, uv), fmax(c->coat.w, 0.0f), ns);
}

#endif
