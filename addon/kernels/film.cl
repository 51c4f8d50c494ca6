/* Shadow-ray results and the film: per-sample radiance is summed per pixel; the host divides by the count. */
#ifndef CLRT_FILM_CL
#define CLRT_FILM_CL

__kernel void add_unoccluded_light(__global const RenderParams *params, __global const int *shadow_active,
                                   __global const int *occluded, __global const ShadowSample *samples,
                                   __global PathState *paths)
{
    int i = get_global_id(0);
    if (i >= params->slot_count) return;
    if (shadow_active[i] && !occluded[i]) paths[i].radiance += samples[i].contribution;
}

__kernel void accumulate_samples(__global const RenderParams *params, __global const PathState *paths,
                                 __global float4 *film)
{
    int i = get_global_id(0);
    if (i >= params->slot_count) return;
    if (params->pixel_offset + i >= params->region_width * params->region_height) return;
    PathState path = paths[i];
    float3 L = path.radiance.xyz;
    if (!(isfinite(L.x) && isfinite(L.y) && isfinite(L.z))) L = (float3)(0.0f); /* a NaN must not spread */
    float alpha = (!params->transparent_film || (path.flags & PATH_PRIMARY_HIT)) ? 1.0f : 0.0f;
    film[path.pixel] += (float4)(L, alpha);
}

#endif
