/* Shadow-ray results and the film: per-sample radiance is summed per pixel; the host divides by the count. */
#ifndef CLRT_FILM_CL
#define CLRT_FILM_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "kernel_interface.h" /* generated: the kernels' parameters (core/kernel_interface.py) */
#include "work_list.cl"
#include "traverse.cl"
#include "light_passes.cl"

/* The shadow rays of a bounce, traced and resolved in one launch: a ray that reaches its light adds its
 * contribution to the path (intersect_any + add_unoccluded_light without the occlusion buffer between them).
 * A listed slot i holds one or two rays (split light groups, shade.cl): at i and at i + slot_count, their
 * number in samples[i].contribution.w. One work item takes both, so no two add to one path at once. */
__kernel void trace_shadow_rays(TRACE_SHADOW_RAYS_PARAMS)
{
    int i = work_item_slot(work_list, work_count);
    if (i < 0) return;
    SCENE_BUFFERS(scene);
    LIGHT_PASSES(light); /* generated (kernel_interface.h): null pointers where the render holds no light pass */
    int n = (int)shadow_samples[i].contribution.w;
    for (int k = 0; k < n; ++k) {
        int s = i + k * slot_count;
        Ray r = shadow_rays[s];
        AlphaTest alpha = alpha_test(&scene, alpha_seed, wave_samples, sample_slots, i, k);
        Hit h = trace_ray(&scene, r.origin.xyz, r.direction.xyz, r.origin.w, r.direction.w, INSTANCE_VISIBLE_SHADOW,
                          true, &alpha);
        if (h.prim < 0) {
            paths[i].radiance.xyz += shadow_samples[s].contribution.xyz;
            if (light_passes_held(&light)) { /* the ray's split, as shade made it (light_passes.cl) */
                float4 d = light.shadow_light_diffuse[s];
                light_pass_add(&light, i, shadow_samples[s].contribution.xyz, d.xyz,
                               light.shadow_light_glossy[s].xyz, d.w > 0.0f);
            }
        }
    }
}

/* A wave's samples into the film, one work item per pixel of the wave: each adds the wave's samples of its pixel
 * in sample order (so no two work items add to one pixel, and the sums round as one sample per wave would), and
 * with each the first hit's passes that shade left in the slot (first_hit_*, written where PATH_PRIMARY_HIT;
 * a FirstHit's accumulate may read the sample's number, `sample`: the index passes keep sample 0's), and the
 * light passes' sums of every sample (light_passes.cl). */
__kernel void accumulate_samples(ACCUMULATE_SAMPLES_PARAMS)
{
    int p = get_global_id(0);
    int stride = params->sample_slots;
    if (p >= stride) return;
    if (params->pixel_offset + p >= params->region_width * params->region_height) return;
    for (int i = p; i < params->wave_slots; i += stride) {
        PathState path = paths[i];
        float3 L = path.radiance.xyz;
        if (!(isfinite(L.x) && isfinite(L.y) && isfinite(L.z))) L = (float3)(0.0f); /* a NaN must not spread */
        bool primary_hit = (path.flags & PATH_PRIMARY_HIT) != 0;
        float alpha = (!params->transparent_film || primary_hit) ? 1.0f : 0.0f;
        film[path.pixel] += (float4)(L, alpha);
        if (L.x == path.radiance.x && L.y == path.radiance.y && L.z == path.radiance.z) {
            ACCUMULATE_LIGHT_PASSES(i, path.pixel) /* the light passes (generated), but not a NaN sample's */
        }
        if (primary_hit) { /* generated from core/passes.py's FILM_BUFFERS (kernels/kernel_interface.h) */
            uint sample = wave_samples[i / stride]; /* the slot's sample number, which accumulate may read */
            ACCUMULATE_FIRST_HIT_PASSES(i, path.pixel)
        }
    }
}

#endif
