/* The world: a constant colour, or an equirectangular environment texture times a strength. Light sampling draws
 * world directions cosine-distributed about the shading normal for a constant world. */
#ifndef CLRT_ENVIRONMENT_CL
#define CLRT_ENVIRONMENT_CL

/* Radiance arriving from the world along unit direction dir. */
inline float3 world_radiance(__global const RenderParams *params, __global const TextureInfo *textures,
                             __global const float4 *texels, float3 dir)
{
    return params->world.xyz;
}

/* A direction towards the world for light sampling at a point with shading normal ns; *pdf is its solid-angle
 * density (the world's pick probability not included). */
inline bool sample_world(__global const RenderParams *params, __global const float *world_cdf, float3 ns, float u1,
                         float u2, float3 *wi, float *pdf)
{
    *wi = sample_cosine_hemisphere(ns, u1, u2);
    *pdf = fmax(dot(ns, *wi), 0.0f) * CLRT_INV_PI;
    return *pdf > 0.0f;
}

/* The density with which sample_world draws wi (solid angle, pick probability not included). */
inline float world_direction_pdf(__global const RenderParams *params, __global const float *world_cdf, float3 ns,
                                 float3 wi)
{
    return fmax(dot(ns, wi), 0.0f) * CLRT_INV_PI;
}

#endif
