/* Shadow-ray results and the film: per-sample radiance is summed per pixel; the host divides by the count. Adaptive
 * sampling's convergence test (core/adaptive.py) works on the film too. */
#ifndef CLRT_FILM_CL
#define CLRT_FILM_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "kernel_interface.h" /* generated: the kernels' parameters (core/kernel_interface.py) */
#include "work_list.cl"
#include "traverse.cl"
#include "light_passes.cl"
#if CLRT_FEATURE_VOLUME
#include "instance.cl"
#include "volume.cl"

/* What of a shadow ray gets through: 0 where an opaque surface blocks it, else the product of exp(-sigma_t d)
 * over the media it crosses, starting in `medium` and following the volume-only boundaries it passes (entering
 * through a front face, leaving through a back face), at most VOLUME_MAX_CROSSINGS of them. */
inline float3 shadow_transmittance(const SceneBuffers *scene, const AlphaTest *alpha, Ray r, int medium, float time)
{
    float3 T = (float3)(1.0f);
    float3 o = r.origin.xyz, d = r.direction.xyz;
    float tmin = r.origin.w, tmax = r.direction.w;
    for (int k = 0; k <= VOLUME_MAX_CROSSINGS; ++k) {
        Hit h = trace_ray(scene, o, d, tmin, tmax, INSTANCE_VISIBLE_SHADOW, false, alpha, time);
        Medium m = medium_at(scene->volumes, medium);
        float end = h.prim < 0 ? tmax : h.t;
        if (medium_present(&m)) T *= medium_transmittance(&m, end - tmin);
        if (h.prim < 0) return T;
        if (k == VOLUME_MAX_CROSSINGS) break;
        float handedness;
        Instance inst = instance_for_time(scene->instances, scene->motion, h.instance, time);
        TriangleShading sh = hit_shading(scene->shading, &inst, scene->material_slots, &h, &handedness);
#if CLRT_FEATURE_ROUND
        if (inst.info.z & INSTANCE_ROUND) sh.ng.xyz = round_hit_normal(&inst, &h); /* which side it crosses */
#endif
        int material = SHADING_MATERIAL(sh);
        int flags = scene->materials[material].info.y;
        if (!(flags & MATERIAL_VOLUME_BOUNDARY)) break;
        medium = dot(sh.ng.xyz, d) < 0.0f && (flags & MATERIAL_VOLUME) ? material + 1 : 0;
        tmin = h.t + fmax(1e-5f * h.t, 1e-6f);
    }
    return (float3)(0.0f);
}
#endif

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
#if CLRT_FEATURE_VOLUME
        float3 T = shadow_transmittance(&scene, &alpha, r, paths[i].medium, ray_time[i]);
        if (max3(T) > 0.0f) {
            float3 c = shadow_samples[s].contribution.xyz * T;
            paths[i].radiance.xyz += c;
            if (light_passes_held(&light)) {
                float4 d = light.shadow_light_diffuse[s];
                if (d.w >= 0.0f)
                    light_pass_add(&light, i, c, d.xyz * T, light.shadow_light_glossy[s].xyz * T, d.w > 0.0f);
                else /* a path whose first vertex scattered in a medium: w -2 that vertex's light, else -1 */
                    light_pass_volume(&light, i, c, d.w < -1.5f);
                lightgroup_add(&light, i, (int)light.shadow_light_glossy[s].w - 1, c); /* its light's group */
            }
        }
#else
        Hit h = trace_ray(&scene, r.origin.xyz, r.direction.xyz, r.origin.w, r.direction.w, INSTANCE_VISIBLE_SHADOW,
                          true, &alpha, ray_time[i]);
        if (h.prim < 0) {
            paths[i].radiance.xyz += shadow_samples[s].contribution.xyz;
            if (light_passes_held(&light)) { /* the ray's split, as shade made it (light_passes.cl) */
                float4 d = light.shadow_light_diffuse[s];
                light_pass_add(&light, i, shadow_samples[s].contribution.xyz, d.xyz,
                               light.shadow_light_glossy[s].xyz, d.w > 0.0f);
                lightgroup_add(&light, i, (int)light.shadow_light_glossy[s].w - 1,  /* its light's group */
                               shadow_samples[s].contribution.xyz);
            }
        }
#endif
    }
}

/* The Ambient Occlusion pass's rays (shade.cl write_first_hit_passes), after the shade that made them: each
 * pending one (reach > 0) that meets no shadow caster within its reach sets its slot's AO value to 1, as Cycles'
 * AO pass (1 unoccluded); then it is cleared. Its alpha test is the slot's third ray of the bounce (the shadow
 * rays' seed, group 2). */
__kernel void trace_ao_rays(TRACE_AO_RAYS_PARAMS)
{
    int i = work_item_slot(work_list, work_count);
    if (i < 0) return;
    Ray r = ao_rays[i];
    if (!(r.direction.w > 0.0f)) return;
    SCENE_BUFFERS(scene);
    AlphaTest alpha = alpha_test(&scene, alpha_seed, wave_samples, sample_slots, i, 2);
    Hit h = trace_ray(&scene, r.origin.xyz, r.direction.xyz, r.origin.w, r.direction.w, INSTANCE_VISIBLE_SHADOW, true,
                      &alpha, ray_time[i]);
    first_hit_ao[i] = h.prim < 0 ? (float4)(1.0f, 1.0f, 1.0f, 0.0f) : (float4)(0.0f);
    ao_rays[i].direction.w = 0.0f;
}

/* Adaptive sampling's half of the samples (core/adaptive.py sample_is_class_a): the parity of the sample number's
 * odd bits. */
HOT_INLINE bool sample_is_class_a(uint sample)
{
    return (popcount(sample & 0xAAAAAAAAu) & 1u) != 0u;
}

/* Cryptomatte: one sample's camera-ray id into a pixel's table of (id, weight) pairs, `slots` of them, pair k in
 * t[k / 2] (xy for even k, zw for odd): the id's pair gains weight 1 (a new id takes the first empty pair, id 0;
 * one that finds the table full is dropped, as Cycles' film_write_cryptomatte_slots), then moves up past the
 * pairs of less weight, so the table stays ranked by weight (ties: the one ranked first stays first). An id of
 * 0 (a name the scene has not) is not written. */
HOT_INLINE float2 cryptomatte_pair(__global float4 *const *t, int pixel, int k)
{
    float4 e = t[k >> 1][pixel];
    return (k & 1) ? e.zw : e.xy;
}

HOT_INLINE void cryptomatte_set(__global float4 *const *t, int pixel, int k, float2 pair)
{
    __global float4 *e = t[k >> 1] + pixel;
    if (k & 1) (*e).zw = pair;
    else (*e).xy = pair;
}

inline void cryptomatte_add(float id, int slots, int pixel, __global float4 *t0, __global float4 *t1,
                            __global float4 *t2, __global float4 *t3, __global float4 *t4, __global float4 *t5,
                            __global float4 *t6, __global float4 *t7)
{
    if (id == 0.0f) return;
    __global float4 *const t[8] = {t0, t1, t2, t3, t4, t5, t6, t7};
    int k = 0;
    float weight = 1.0f;
    for (; k < slots; ++k) {
        float2 pair = cryptomatte_pair(t, pixel, k);
        if (pair.x == id) {
            weight += pair.y;
            break;
        }
        if (pair.x == 0.0f) break;
    }
    if (k == slots) return;
    for (; k > 0; --k) {
        float2 above = cryptomatte_pair(t, pixel, k - 1);
        if (above.y >= weight) break;
        cryptomatte_set(t, pixel, k, above);
    }
    cryptomatte_set(t, pixel, k, (float2)(id, weight));
}

/* A wave's samples into the film, one work item per pixel of the wave: each adds the wave's samples of its pixel
 * in sample order (so no two work items add to one pixel, and the sums round as one sample per wave would), and
 * with each the first hit's passes that shade left in the slot (first_hit_*, written where PATH_PRIMARY_HIT;
 * a FirstHit's accumulate may read the sample's number, `sample`: the index passes keep sample 0's), and the
 * light passes' sums of every sample (light_passes.cl). With
 * adaptive sampling a converged pixel (adaptive_aux w, which changes only between waves) took no sample in
 * this wave and adds nothing; the others add twice their class-A samples' radiance to the half-sample sums. Where
 * the film counts samples, each sample added counts 1 in film_sample_count. */
__kernel void accumulate_samples(ACCUMULATE_SAMPLES_PARAMS)
{
    int p = get_global_id(0);
    int stride = params->sample_slots;
    if (p >= stride) return;
    int pixel = params->pixel_offset + p;
    if (pixel >= params->region_width * params->region_height) return;
    bool adaptive = params->adaptive_threshold > 0.0f;
    if (adaptive && adaptive_aux[pixel].w != 0.0f) return; /* converged: its slots made no camera ray */
    for (int i = p; i < params->wave_slots; i += stride) {
        PathState path = paths[i];
        float3 L = path.radiance.xyz;
        if (!(isfinite(L.x) && isfinite(L.y) && isfinite(L.z))) L = (float3)(0.0f); /* a NaN must not spread */
        bool primary_hit = (path.flags & PATH_PRIMARY_HIT) != 0;
        float alpha = (!params->transparent_film || primary_hit) ? 1.0f : 0.0f;
        alpha = fmax(alpha - path.radiance.w, 0.0f); /* less what a Holdout took (shade.cl; 0 without one) */
        film[path.pixel] += (float4)(L, alpha);
        if (L.x == path.radiance.x && L.y == path.radiance.y && L.z == path.radiance.z) {
            ACCUMULATE_LIGHT_PASSES(i, path.pixel) /* the light passes (generated), but not a NaN sample's */
        }
        uint sample = wave_samples[i / stride]; /* the slot's sample number, which accumulate may read */
        if (params->count_samples) film_sample_count[path.pixel] += 1.0f;
        if (adaptive && sample_is_class_a(sample)) adaptive_aux[path.pixel] += (float4)(2.0f * L, 0.0f);
        if (primary_hit) { /* generated from core/passes.py's FILM_BUFFERS (kernels/kernel_interface.h) */
            ACCUMULATE_FIRST_HIT_PASSES(i, path.pixel)
        }
    }
}

/* Adaptive sampling's convergence test, one work item per pixel of the film (core/adaptive.py has the rule): a
 * pixel that converged before stays so; another compares its Combined sums I with its half-sample sums A over
 * its own sample count. The result goes to adaptive_mask; adaptive_filter then spreads it. */
__kernel void adaptive_check(ADAPTIVE_CHECK_PARAMS)
{
    int p = get_global_id(0);
    if (p >= params->region_width * params->region_height) return;
    float4 A = adaptive_aux[p];
    if (A.w != 0.0f) {
        adaptive_mask[p] = 1;
        return;
    }
    float4 I = film[p];
    float inv_n = 1.0f / fmax(film_sample_count[p], 1.0f);
    float difference = (fabs(I.x - A.x) + fabs(I.y - A.y) + fabs(I.z - A.z)) * inv_n;
    float intensity = (I.x + I.y + I.z) * inv_n;
    float normalize_by = intensity < 1.0f ? sqrt(fmax(intensity, 0.0f)) : intensity;
    adaptive_mask[p] = difference / (0.0001f + normalize_by) < params->adaptive_threshold ? 1 : 0;
}

/* A pixel stops only where it and its 8 neighbours (within the film) converged: the x-then-y box filter of the
 * mask, so a noisy region's edge keeps sampling. Writes the converged flag (aux w) and counts the pixels left. */
__kernel void adaptive_filter(ADAPTIVE_FILTER_PARAMS)
{
    int p = get_global_id(0);
    int w = params->region_width, h = params->region_height;
    if (p >= w * h) return;
    int x = p % w, y = p / w;
    bool converged = true;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            int qx = x + dx, qy = y + dy;
            if (qx >= 0 && qx < w && qy >= 0 && qy < h && adaptive_mask[qy * w + qx] == 0) converged = false;
        }
    }
    adaptive_aux[p].w = converged ? 1.0f : 0.0f;
    if (!converged) atomic_inc(unconverged_count);
}

#endif
