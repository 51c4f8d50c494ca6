/* The world: a constant colour, or an equirectangular environment texture times a strength (params->world.xyz).
 *
 * Directions turn into the environment's frame with the rows params->world_x/y/z, then into Blender's
 * equirectangular coordinates u = 0.5 - atan2(y, x) / 2pi, v = 0.5 + atan2(z, hypot(x, y)) / pi (v = 1: zenith).
 * The texture is read bilinearly (or Closest, as its flags say), repeating in u and in v as Cycles does (so within
 * half a texel of a pole the top and bottom rows blend: Cycles shows half the top row's value at the zenith).
 *
 * Light sampling: a constant world is not light-sampled (core/light_sampling.py: bounces find it). A textured world
 * draws directions from the luminance table core/environment.py builds (world_cdf: the marginal CDF over the
 * world_map.z rows, then one CDF over the world_map.y cells of each row): a row, a cell in it, a uniform point in
 * the cell; the solid-angle pdf is pdf_uv / (2 pi^2 cos(elevation)). A textured world without a table
 * (world_map.y == 0) falls back to directions cosine-distributed about the shading normal. */
#ifndef CLRT_ENVIRONMENT_CL
#define CLRT_ENVIRONMENT_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"
#include "bsdf.cl"
#include "texture.cl"
#include "lights.cl"

inline float3 world_to_environment(__global const RenderParams *params, float3 dir)
{
    return (float3)(dot(params->world_x.xyz, dir), dot(params->world_y.xyz, dir), dot(params->world_z.xyz, dir));
}

/* The inverse rotation (the transpose of the rows). */
inline float3 environment_to_world(__global const RenderParams *params, float3 d)
{
    return d.x * params->world_x.xyz + d.y * params->world_y.xyz + d.z * params->world_z.xyz;
}

inline float2 equirectangular_uv(float3 d)
{
    return (float2)(0.5f - atan2(d.y, d.x) * (0.5f * CLRT_INV_PI),
                    0.5f + atan2(d.z, hypot(d.x, d.y)) * CLRT_INV_PI);
}

/* RGB of environment texture `index` at uv, repeating both ways (as Cycles reads environment maps). */
inline float3 environment_lookup(__global const TextureInfo *textures, __global const float4 *texels, int index,
                                 float2 uv)
{
    return texture_sample_extended(textures, texels, index, uv, TEXTURE_REPEAT).xyz;
}

inline bool world_has_table(__global const RenderParams *params)
{
    return params->world_map.x >= 0 && params->world_map.y > 0 && params->world_map.z > 0;
}

/* Radiance arriving from the world along unit direction dir. */
inline float3 world_radiance(__global const RenderParams *params, __global const TextureInfo *textures,
                             __global const float4 *texels, float3 dir)
{
    int index = params->world_map.x;
    if (index < 0) return params->world.xyz;
    float2 uv = equirectangular_uv(world_to_environment(params, dir));
    return params->world.xyz * environment_lookup(textures, texels, index, uv);
}

/* A direction towards the world for light sampling at a point with shading normal ns; *pdf is its solid-angle
 * density (the world's pick probability not included). The table ignores ns: directions below the surface come
 * back and the shade kernel drops them. */
inline bool sample_world(__global const RenderParams *params, __global const float *world_cdf, float3 ns, float u1,
                         float u2, float3 *wi, float *pdf)
{
    if (!world_has_table(params)) {
        *wi = sample_cosine_hemisphere(ns, u1, u2);
        *pdf = fmax(dot(ns, *wi), 0.0f) * CLRT_INV_PI;
        return *pdf > 0.0f;
    }
    int width = params->world_map.y;
    int height = params->world_map.z;
    int j = pick_emitter(world_cdf, height, u2);
    float p_row = world_cdf[j + 1] - world_cdf[j];
    __global const float *row = world_cdf + (height + 1) + j * (width + 1);
    int i = pick_emitter(row, width, u1);
    float p_cell = row[i + 1] - row[i];
    if (!(p_row > 0.0f && p_cell > 0.0f)) return false;
    float u = ((float)i + (u1 - row[i]) / p_cell) / (float)width;
    float v = ((float)j + (u2 - world_cdf[j]) / p_row) / (float)height;
    float2 elevation = unit_circle(0.5f * v - 0.25f); /* (cos, sin) of the elevation (v - 1/2) pi */
    float cos_elevation = elevation.x;
    if (!(cos_elevation > 0.0f)) return false;
    float2 phi = unit_circle(0.5f - u);
    float3 d = (float3)(cos_elevation * phi.x, cos_elevation * phi.y, elevation.y);
    *wi = environment_to_world(params, d);
    *pdf = p_row * p_cell * (float)(width * height) / (2.0f * CLRT_PI * CLRT_PI * cos_elevation);
    return *pdf > 0.0f;
}

/* The density with which sample_world draws wi (solid angle, pick probability not included). */
inline float world_direction_pdf(__global const RenderParams *params, __global const float *world_cdf, float3 ns,
                                 float3 wi)
{
    if (!world_has_table(params)) return fmax(dot(ns, wi), 0.0f) * CLRT_INV_PI;
    int width = params->world_map.y;
    int height = params->world_map.z;
    float3 d = world_to_environment(params, wi);
    float len = length(d);
    float cos_elevation = len > 0.0f ? hypot(d.x, d.y) / len : 0.0f;
    if (!(cos_elevation > 0.0f)) return 0.0f;
    float2 uv = equirectangular_uv(d);
    int i = clamp((int)floor(uv.x * (float)width), 0, width - 1);
    int j = clamp((int)floor(uv.y * (float)height), 0, height - 1);
    __global const float *row = world_cdf + (height + 1) + j * (width + 1);
    float p_uv = (world_cdf[j + 1] - world_cdf[j]) * (row[i + 1] - row[i]) * (float)(width * height);
    return p_uv / (2.0f * CLRT_PI * CLRT_PI * cos_elevation);
}

#endif
