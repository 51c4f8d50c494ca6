/* The light passes (core/passes.py FILM_BUFFERS with `light`): each path slot's sums of the radiance the path adds
 * to Combined, split as Cycles splits it, by the first hit's lobes (diffuse, glossy, transmission: kernels/bsdf.cl
 * bsdf_pass_shares) and by direct (the first hit's light sample, or what the ray of the first bounce finds) or
 * indirect; what the camera ray itself finds is Emission or Environment. shade and trace_shadow_rays add to
 * them beside the path's radiance, never changing it; accumulate_samples adds them to the film. A render that
 * holds no light pass has null pointers here (LIGHT_PASSES, kernel_interface.h) and does none of this. */
#ifndef CLRT_LIGHT_PASSES_CL
#define CLRT_LIGHT_PASSES_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "kernel_interface.h" /* generated: LightPasses (core/kernel_interface.py) */

/* Whether the render holds any light pass (its per-slot shares are there with every one). */
inline bool light_passes_held(const LightPasses *l) { return l->light_diffuse_weight != 0; }

/* Light Group slot k's per-slot sum (null where the render holds none: no such group, or k < 0, no group). */
inline __global float4 *lightgroup_sum(const LightPasses *l, int k)
{
    switch (k) {
    case 0: return l->lightgroup_0;
    case 1: return l->lightgroup_1;
    case 2: return l->lightgroup_2;
    case 3: return l->lightgroup_3;
    case 4: return l->lightgroup_4;
    case 5: return l->lightgroup_5;
    case 6: return l->lightgroup_6;
    case 7: return l->lightgroup_7;
    default: return 0;
    }
}

/* c, added to the path's radiance, from a light, emitter or world of Light Group `group` (-1: none): into its
 * pass, whatever the bounce (a Light Group pass is its group's share of Combined, as in Cycles). */
inline void lightgroup_add(const LightPasses *l, int slot, int group, float3 c)
{
    __global float4 *to = lightgroup_sum(l, group);
    if (to) to[slot] += (float4)(c, 0.0f);
}

/* A new sample in the slot: its sums start at zero. */
inline void light_pass_clear(const LightPasses *l, int slot)
{
    float4 z = (float4)(0.0f);
    if (l->diffuse_direct) l->diffuse_direct[slot] = z;
    if (l->diffuse_indirect) l->diffuse_indirect[slot] = z;
    if (l->glossy_direct) l->glossy_direct[slot] = z;
    if (l->glossy_indirect) l->glossy_indirect[slot] = z;
    if (l->transmission_direct) l->transmission_direct[slot] = z;
    if (l->transmission_indirect) l->transmission_indirect[slot] = z;
    if (l->volume_direct) l->volume_direct[slot] = z;
    if (l->volume_indirect) l->volume_indirect[slot] = z;
    if (l->emission) l->emission[slot] = z;
    if (l->environment) l->environment[slot] = z;
    for (int k = 0; k < MAX_LIGHTGROUPS; ++k) {
        __global float4 *g = lightgroup_sum(l, k);
        if (g) g[slot] = z;
    }
}

/* c, added to the path's radiance, of a path whose first vertex scattered in a medium: Volume Direct where it
 * reached that vertex, else Volume Indirect. */
inline void light_pass_volume(const LightPasses *l, int slot, float3 c, bool direct)
{
    __global float4 *to = direct ? l->volume_direct : l->volume_indirect;
    if (to) to[slot] += (float4)(c, 0.0f);
}

/* c, added to the path's radiance, into the passes: d its diffuse part, g its glossy part, the rest
 * transmission; `direct`: light that reached the first hit. */
inline void light_pass_add(const LightPasses *l, int slot, float3 c, float3 d, float3 g, bool direct)
{
    float4 t = (float4)(c - d - g, 0.0f);
    if (direct) {
        if (l->diffuse_direct) l->diffuse_direct[slot] += (float4)(d, 0.0f);
        if (l->glossy_direct) l->glossy_direct[slot] += (float4)(g, 0.0f);
        if (l->transmission_direct) l->transmission_direct[slot] += t;
    } else {
        if (l->diffuse_indirect) l->diffuse_indirect[slot] += (float4)(d, 0.0f);
        if (l->glossy_indirect) l->glossy_indirect[slot] += (float4)(g, 0.0f);
        if (l->transmission_indirect) l->transmission_indirect[slot] += t;
    }
}

/* c, what the ray of a path with `bounce` bounces found (emission, a light with a size, the world) of Light Group
 * `group` (-1: none, or split by the caller): the camera ray's is Emission (Environment for the world); after
 * that the first bounce's shares split it, direct where that bounce's own ray found it. */
inline void light_pass_found(const LightPasses *l, int slot, int bounce, float3 c, bool world, int group)
{
    if (!light_passes_held(l)) return;
    lightgroup_add(l, slot, group, c);
    if (bounce == 0) {
        __global float4 *to = world ? l->environment : l->emission;
        if (to) to[slot] += (float4)(c, 0.0f);
        return;
    }
#if CLRT_FEATURE_VOLUME
    if (l->light_diffuse_weight[slot].w < 0.0f) { /* the path's first vertex scattered in a medium */
        light_pass_volume(l, slot, c, bounce == 1);
        return;
    }
#endif
    light_pass_add(l, slot, c, c * l->light_diffuse_weight[slot].xyz, c * l->light_glossy_weight[slot].xyz,
                   bounce == 1);
}

#endif
