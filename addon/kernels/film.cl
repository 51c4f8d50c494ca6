/* Shadow-ray results and the film: per-sample radiance is summed per pixel; the host divides by the count. */
#ifndef CLRT_FILM_CL
#define CLRT_FILM_CL

/* The shadow rays of a bounce, traced and resolved in one launch: a ray that reaches its light adds its
 * contribution to the path (intersect_any + add_unoccluded_light without the occlusion buffer between them).
 * A listed slot i holds one or two rays (split light groups, shade.cl): at i and at i + slot_count, their
 * number in samples[i].contribution.w. One work item takes both, so no two add to one path at once. */
__kernel void trace_shadow_rays(SCENE_BVH_ARGS, __global const Ray *rays, __global const int *list,
                                __global const int *count, __global const ShadowSample *samples,
                                __global PathState *paths, int slot_count, ALPHA_ARGS)
{
    int i = work_item_slot(list, count);
    if (i < 0) return;
    int n = (int)samples[i].contribution.w;
    for (int k = 0; k < n; ++k) {
        int s = i + k * slot_count;
        Ray r = rays[s];
        AlphaTest alpha = alpha_test(shading, materials, closures, textures, texels, material_slots,
                                     has_transparency, alpha_seed, s);
        Hit h = trace_ray(tlas, tlas_root, instances, instance_count, nodes, tris, r.origin.xyz, r.direction.xyz,
                          r.origin.w, r.direction.w, INSTANCE_VISIBLE_SHADOW, true, &alpha);
        if (h.prim < 0) paths[i].radiance.xyz += samples[s].contribution.xyz;
    }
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
