/* GENERATED from the table in core/kernel_interface.py by `scripts/generate_kernel_interface.py`:
 * edit the table, not this file (tests/core/test_kernel_interface.py checks that they agree).
 *
 * Each kernel's parameter list, and SceneBuffers: the scene's buffers and counts in one private struct
 * that device helpers take as `const SceneBuffers *`. */
#ifndef CLRT_KERNEL_INTERFACE_H
#define CLRT_KERNEL_INTERFACE_H
#include "pocl_builtins.cl"
#include "types.h"

/* The scene group: every SCENE_KERNELS kernel takes it whole. */
typedef struct {
    __global const BVHNode *tlas; /* top-level BVH nodes over the instances (core/scene_bvh.py) */
    int tlas_root; /* the top-level BVH's root reference */
    __global const Instance *instances; /* Instance records, top-level order */
    int instance_count; /* Instance records */
    __global const BVHNode *nodes; /* every mesh's BVH nodes, one after another */
    __global const PackedTriangle *tris; /* every mesh's packed triangles, BVH order */
    __global const TriangleShading *shading; /* per-triangle normals, UVs, tangents, material slot, emissive rank */
    __global const int *material_slots; /* each instance's material per slot */
    __global const Material *materials; /* Material records */
    __global const Closure *closures; /* Closure records */
    __global const float4 *programs; /* shader programs (kernels/svm_run.cl), the world's last */
    __global const ObjectShading *objects; /* texture space and Object Info per instance, Instance order */
    __global const TextureInfo *textures; /* texture layouts (core/textures.py) */
    __global const float4 *texels; /* every texture's texels */
    __global const float4 *corner_colors; /* Color Attribute: three per triangle (a placeholder without) */
    __global const float4 *corner_attributes; /* named attributes: three per triangle and channel */
    __global const float4 *instance_attributes; /* Object attributes: one per instance and channel */
    __global const Light *lights; /* analytic lights (core/lights.py) */
    __global const Emitter *emitters; /* the light distribution's entries (core/light_sampling.py) */
    __global const float *emitter_cdf; /* the distant group's CDF */
    __global const LightTreeNode *light_tree; /* the local group's light tree */
    __global const float *world_cdf; /* the world map's importance table (core/environment.py) */
    __global const float4 *volumes; /* homogeneous media: the world's, then each material's (VOLUME_ROWS each) */
    int has_transparency; /* whether any material has a Transparent closure (alpha test) */
    __global const float4 *motion; /* moving instances' transforms at the shutter's start and end (core/motion.py) */
    __global const float2 *cryptomatte_instance; /* Cryptomatte (object id, asset id) per instance, Instance order */
    __global const float *cryptomatte_material; /* Cryptomatte id per material */
} SceneBuffers;

/* Inside a kernel that takes the scene group: a SceneBuffers named s from its parameters. */
#define SCENE_BUFFERS(s)                            \
    SceneBuffers s;                                 \
    s.tlas = tlas;                                  \
    s.tlas_root = tlas_root;                        \
    s.instances = instances;                        \
    s.instance_count = instance_count;              \
    s.nodes = nodes;                                \
    s.tris = tris;                                  \
    s.shading = shading;                            \
    s.material_slots = material_slots;              \
    s.materials = materials;                        \
    s.closures = closures;                          \
    s.programs = programs;                          \
    s.objects = objects;                            \
    s.textures = textures;                          \
    s.texels = texels;                              \
    s.corner_colors = corner_colors;                \
    s.corner_attributes = corner_attributes;        \
    s.instance_attributes = instance_attributes;    \
    s.lights = lights;                              \
    s.emitters = emitters;                          \
    s.emitter_cdf = emitter_cdf;                    \
    s.light_tree = light_tree;                      \
    s.world_cdf = world_cdf;                        \
    s.volumes = volumes;                            \
    s.has_transparency = has_transparency;          \
    s.motion = motion;                              \
    s.cryptomatte_instance = cryptomatte_instance;  \
    s.cryptomatte_material = cryptomatte_material

/* The first hit's per-slot pass buffers (core/passes.py FILM_BUFFERS with first_hit), as shade's
 * write_first_hit_passes takes them: first_hit->name[slot] is the wave buffer first_hit_<name>. */
typedef struct {
    __global float4 *albedo; /* the first hit's albedo until the film takes it */
    __global float4 *normal; /* the first hit's shading normal */
    __global float2 *depth; /* the first hit's (t, view cosine) */
    __global float4 *position; /* the first hit's world-space position */
    __global float4 *uv; /* the first hit's (u, v, has UVs) */
    __global float2 *index; /* the first hit's (object, material) pass index */
    __global float *mist; /* 1 - the first hit's mist */
    __global float4 *diffuse_color; /* the first hit's diffuse albedo times its weight */
    __global float4 *glossy_color; /* the first hit's glossy albedo times its weight */
    __global float4 *transmission_color; /* the first hit's transmission albedo times its weight */
    __global float4 *ao; /* the first hit's ambient occlusion (rgb 1: its AO ray got out) */
    __global float4 *aov_0; /* the first hit's AOV slot 0 value (rgb or x), w 1 */
    __global float4 *aov_1; /* the first hit's AOV slot 1 value (rgb or x), w 1 */
    __global float4 *aov_2; /* the first hit's AOV slot 2 value (rgb or x), w 1 */
    __global float4 *aov_3; /* the first hit's AOV slot 3 value (rgb or x), w 1 */
    __global float *crypto_object_0; /* the first hit's Cryptomatte object id */
    __global float *crypto_material_0; /* the first hit's Cryptomatte material id */
    __global float *crypto_asset_0; /* the first hit's Cryptomatte asset id */
} FirstHitPasses;

/* Inside shade: a FirstHitPasses named f from its parameters; a buffer the render does not hold
 * (its bit of params->first_hit_passes clear, core/passes.py first_hit_bit) is a null pointer. */
#define FIRST_HIT_PASSES(f)                                                                      \
    FirstHitPasses f;                                                                            \
    f.albedo = (params->first_hit_passes & 1) ? first_hit_albedo : 0;                            \
    f.normal = (params->first_hit_passes & 2) ? first_hit_normal : 0;                            \
    f.depth = (params->first_hit_passes & 4) ? first_hit_depth : 0;                              \
    f.position = (params->first_hit_passes & 8) ? first_hit_position : 0;                        \
    f.uv = (params->first_hit_passes & 16) ? first_hit_uv : 0;                                   \
    f.index = (params->first_hit_passes & 32) ? first_hit_index : 0;                             \
    f.mist = (params->first_hit_passes & 64) ? first_hit_mist : 0;                               \
    f.diffuse_color = (params->first_hit_passes & 128) ? first_hit_diffuse_color : 0;            \
    f.glossy_color = (params->first_hit_passes & 256) ? first_hit_glossy_color : 0;              \
    f.transmission_color = (params->first_hit_passes & 512) ? first_hit_transmission_color : 0;  \
    f.ao = (params->first_hit_passes & 1024) ? first_hit_ao : 0;                                 \
    f.aov_0 = (params->first_hit_passes & 2048) ? first_hit_aov_0 : 0;                           \
    f.aov_1 = (params->first_hit_passes & 4096) ? first_hit_aov_1 : 0;                           \
    f.aov_2 = (params->first_hit_passes & 8192) ? first_hit_aov_2 : 0;                           \
    f.aov_3 = (params->first_hit_passes & 16384) ? first_hit_aov_3 : 0;                          \
    f.crypto_object_0 = (params->first_hit_passes & 32768) ? first_hit_crypto_object_0 : 0;      \
    f.crypto_material_0 = (params->first_hit_passes & 65536) ? first_hit_crypto_material_0 : 0;  \
    f.crypto_asset_0 = (params->first_hit_passes & 131072) ? first_hit_crypto_asset_0 : 0

/* Inside accumulate_samples, for a sample whose camera ray hit: each first-hit buffer's value of
 * `slot` (v) added to its film buffer at `pixel` as core/passes.py's FirstHit.accumulate says, for
 * the buffers the render holds. */
#define ACCUMULATE_FIRST_HIT_PASSES(slot, pixel)                                                                                                                                                                                                                                                                                                           \
    if (params->first_hit_passes & 1) { float4 v = first_hit_albedo[slot]; film_albedo[pixel] += v; }                                                                                                                                                                                                                                                      \
    if (params->first_hit_passes & 2) { float4 v = first_hit_normal[slot]; film_normal[pixel] += v; }                                                                                                                                                                                                                                                      \
    if (params->first_hit_passes & 4) { float2 v = first_hit_depth[slot]; film_depth[pixel] += (float2)(v.x * v.y, 1.0f); }                                                                                                                                                                                                                                \
    if (params->first_hit_passes & 8) { float4 v = first_hit_position[slot]; film_position[pixel] += v; }                                                                                                                                                                                                                                                  \
    if (params->first_hit_passes & 16) { float4 v = first_hit_uv[slot]; film_uv[pixel] += v; }                                                                                                                                                                                                                                                             \
    if (params->first_hit_passes & 32) { float2 v = first_hit_index[slot]; film_index[pixel] += (sample == 0u ? v : (float2)(0.0f)); }                                                                                                                                                                                                                     \
    if (params->first_hit_passes & 64) { float v = first_hit_mist[slot]; film_mist[pixel] += v; }                                                                                                                                                                                                                                                          \
    if (params->first_hit_passes & 128) { float4 v = first_hit_diffuse_color[slot]; film_diffuse_color[pixel] += v; }                                                                                                                                                                                                                                      \
    if (params->first_hit_passes & 256) { float4 v = first_hit_glossy_color[slot]; film_glossy_color[pixel] += v; }                                                                                                                                                                                                                                        \
    if (params->first_hit_passes & 512) { float4 v = first_hit_transmission_color[slot]; film_transmission_color[pixel] += v; }                                                                                                                                                                                                                            \
    if (params->first_hit_passes & 1024) { float4 v = first_hit_ao[slot]; film_ao[pixel] += v; }                                                                                                                                                                                                                                                           \
    if (params->first_hit_passes & 2048) { float4 v = first_hit_aov_0[slot]; film_aov_0[pixel] += v; }                                                                                                                                                                                                                                                     \
    if (params->first_hit_passes & 4096) { float4 v = first_hit_aov_1[slot]; film_aov_1[pixel] += v; }                                                                                                                                                                                                                                                     \
    if (params->first_hit_passes & 8192) { float4 v = first_hit_aov_2[slot]; film_aov_2[pixel] += v; }                                                                                                                                                                                                                                                     \
    if (params->first_hit_passes & 16384) { float4 v = first_hit_aov_3[slot]; film_aov_3[pixel] += v; }                                                                                                                                                                                                                                                    \
    if (params->first_hit_passes & 32768) { float v = first_hit_crypto_object_0[slot]; cryptomatte_add(v, params->cryptomatte_object_slots, pixel, film_crypto_object_0, film_crypto_object_1, film_crypto_object_2, film_crypto_object_3, film_crypto_object_4, film_crypto_object_5, film_crypto_object_6, film_crypto_object_7); }                      \
    if (params->first_hit_passes & 65536) { float v = first_hit_crypto_material_0[slot]; cryptomatte_add(v, params->cryptomatte_material_slots, pixel, film_crypto_material_0, film_crypto_material_1, film_crypto_material_2, film_crypto_material_3, film_crypto_material_4, film_crypto_material_5, film_crypto_material_6, film_crypto_material_7); }  \
    if (params->first_hit_passes & 131072) { float v = first_hit_crypto_asset_0[slot]; cryptomatte_add(v, params->cryptomatte_asset_slots, pixel, film_crypto_asset_0, film_crypto_asset_1, film_crypto_asset_2, film_crypto_asset_3, film_crypto_asset_4, film_crypto_asset_5, film_crypto_asset_6, film_crypto_asset_7); }

/* The light passes' per-slot sums (core/passes.py FILM_BUFFERS with light) and what the light passes keep
 * beside them, as shade and trace_shadow_rays take them: light->name[slot] is the wave buffer
 * light_<name>. */
typedef struct {
    __global float4 *diffuse_direct; /* this sample's diffuse direct light so far */
    __global float4 *diffuse_indirect; /* this sample's diffuse indirect light so far */
    __global float4 *glossy_direct; /* this sample's glossy direct light so far */
    __global float4 *glossy_indirect; /* this sample's glossy indirect light so far */
    __global float4 *transmission_direct; /* this sample's transmission direct light so far */
    __global float4 *transmission_indirect; /* this sample's transmission indirect light so far */
    __global float4 *volume_direct; /* this sample's volume direct light so far */
    __global float4 *volume_indirect; /* this sample's volume indirect light so far */
    __global float4 *emission; /* what the camera ray found emitting */
    __global float4 *environment; /* the world the camera ray found */
    __global float4 *lightgroup_0; /* this sample's light from Light Group slot 0 */
    __global float4 *lightgroup_1; /* this sample's light from Light Group slot 1 */
    __global float4 *lightgroup_2; /* this sample's light from Light Group slot 2 */
    __global float4 *lightgroup_3; /* this sample's light from Light Group slot 3 */
    __global float4 *lightgroup_4; /* this sample's light from Light Group slot 4 */
    __global float4 *lightgroup_5; /* this sample's light from Light Group slot 5 */
    __global float4 *lightgroup_6; /* this sample's light from Light Group slot 6 */
    __global float4 *lightgroup_7; /* this sample's light from Light Group slot 7 */
    __global float4 *light_diffuse_weight; /* the first bounce's diffuse share of the path weight (rgb) */
    __global float4 *light_glossy_weight; /* the first bounce's glossy share of the path weight (rgb) */
    __global float4 *shadow_light_diffuse; /* a shadow ray's diffuse part (rgb), w 1: direct light */
    __global float4 *shadow_light_glossy; /* a shadow ray's glossy part (rgb) */
} LightPasses;

/* Inside shade and trace_shadow_rays: a LightPasses named l from their parameters; a sum the render does
 * not hold (its bit of params->light_passes clear, core/passes.py light_bit) is a null pointer, and
 * so is everything where it holds none. */
#define LIGHT_PASSES(l)                                                                           \
    LightPasses l;                                                                                \
    l.diffuse_direct = (params->light_passes & 1) ? light_diffuse_direct : 0;                     \
    l.diffuse_indirect = (params->light_passes & 2) ? light_diffuse_indirect : 0;                 \
    l.glossy_direct = (params->light_passes & 4) ? light_glossy_direct : 0;                       \
    l.glossy_indirect = (params->light_passes & 8) ? light_glossy_indirect : 0;                   \
    l.transmission_direct = (params->light_passes & 16) ? light_transmission_direct : 0;          \
    l.transmission_indirect = (params->light_passes & 32) ? light_transmission_indirect : 0;      \
    l.volume_direct = (params->light_passes & 64) ? light_volume_direct : 0;                      \
    l.volume_indirect = (params->light_passes & 128) ? light_volume_indirect : 0;                 \
    l.emission = (params->light_passes & 256) ? light_emission : 0;                               \
    l.environment = (params->light_passes & 512) ? light_environment : 0;                         \
    l.lightgroup_0 = (params->light_passes & 1024) ? light_lightgroup_0 : 0;                      \
    l.lightgroup_1 = (params->light_passes & 2048) ? light_lightgroup_1 : 0;                      \
    l.lightgroup_2 = (params->light_passes & 4096) ? light_lightgroup_2 : 0;                      \
    l.lightgroup_3 = (params->light_passes & 8192) ? light_lightgroup_3 : 0;                      \
    l.lightgroup_4 = (params->light_passes & 16384) ? light_lightgroup_4 : 0;                     \
    l.lightgroup_5 = (params->light_passes & 32768) ? light_lightgroup_5 : 0;                     \
    l.lightgroup_6 = (params->light_passes & 65536) ? light_lightgroup_6 : 0;                     \
    l.lightgroup_7 = (params->light_passes & 131072) ? light_lightgroup_7 : 0;                    \
    l.light_diffuse_weight = params->light_passes ? (__global float4 *)light_diffuse_weight : 0;  \
    l.light_glossy_weight = params->light_passes ? (__global float4 *)light_glossy_weight : 0;    \
    l.shadow_light_diffuse = params->light_passes ? (__global float4 *)shadow_light_diffuse : 0;  \
    l.shadow_light_glossy = params->light_passes ? (__global float4 *)shadow_light_glossy : 0

/* Inside accumulate_samples, for every sample: each light sum of `slot` added to its film buffer at
 * `pixel`, for the sums the render holds. */
#define ACCUMULATE_LIGHT_PASSES(slot, pixel)                                                                \
    if (params->light_passes & 1) film_diffuse_direct[pixel] += light_diffuse_direct[slot];                 \
    if (params->light_passes & 2) film_diffuse_indirect[pixel] += light_diffuse_indirect[slot];             \
    if (params->light_passes & 4) film_glossy_direct[pixel] += light_glossy_direct[slot];                   \
    if (params->light_passes & 8) film_glossy_indirect[pixel] += light_glossy_indirect[slot];               \
    if (params->light_passes & 16) film_transmission_direct[pixel] += light_transmission_direct[slot];      \
    if (params->light_passes & 32) film_transmission_indirect[pixel] += light_transmission_indirect[slot];  \
    if (params->light_passes & 64) film_volume_direct[pixel] += light_volume_direct[slot];                  \
    if (params->light_passes & 128) film_volume_indirect[pixel] += light_volume_indirect[slot];             \
    if (params->light_passes & 256) film_emission[pixel] += light_emission[slot];                           \
    if (params->light_passes & 512) film_environment[pixel] += light_environment[slot];                     \
    if (params->light_passes & 1024) film_lightgroup_0[pixel] += light_lightgroup_0[slot];                  \
    if (params->light_passes & 2048) film_lightgroup_1[pixel] += light_lightgroup_1[slot];                  \
    if (params->light_passes & 4096) film_lightgroup_2[pixel] += light_lightgroup_2[slot];                  \
    if (params->light_passes & 8192) film_lightgroup_3[pixel] += light_lightgroup_3[slot];                  \
    if (params->light_passes & 16384) film_lightgroup_4[pixel] += light_lightgroup_4[slot];                 \
    if (params->light_passes & 32768) film_lightgroup_5[pixel] += light_lightgroup_5[slot];                 \
    if (params->light_passes & 65536) film_lightgroup_6[pixel] += light_lightgroup_6[slot];                 \
    if (params->light_passes & 131072) film_lightgroup_7[pixel] += light_lightgroup_7[slot];

/* generate_camera_rays */
#define GENERATE_CAMERA_RAYS_PARAMS       \
    __global const RenderParams *params,  \
    __global const Camera *camera,        \
    __global const float *filter_table,   \
    __global uint4 *rng_states,           \
    __global Ray *rays,                   \
    __global float *ray_time,             \
    __global int *active,                 \
    __global PathState *paths,            \
    __global int *shadow_active,          \
    __global const uint *wave_samples,    \
    __global const float4 *adaptive_aux,  \
    uint sampler_seed

/* intersect_closest */
#define INTERSECT_CLOSEST_PARAMS                  \
    __global const BVHNode *tlas,                 \
    int tlas_root,                                \
    __global const Instance *instances,           \
    int instance_count,                           \
    __global const BVHNode *nodes,                \
    __global const PackedTriangle *tris,          \
    __global const TriangleShading *shading,      \
    __global const int *material_slots,           \
    __global const Material *materials,           \
    __global const Closure *closures,             \
    __global const float4 *programs,              \
    __global const ObjectShading *objects,        \
    __global const TextureInfo *textures,         \
    __global const float4 *texels,                \
    __global const float4 *corner_colors,         \
    __global const float4 *corner_attributes,     \
    __global const float4 *instance_attributes,   \
    __global const Light *lights,                 \
    __global const Emitter *emitters,             \
    __global const float *emitter_cdf,            \
    __global const LightTreeNode *light_tree,     \
    __global const float *world_cdf,              \
    __global const float4 *volumes,               \
    int has_transparency,                         \
    __global const float4 *motion,                \
    __global const float2 *cryptomatte_instance,  \
    __global const float *cryptomatte_material,   \
    __global const Ray *rays,                     \
    __global const float *ray_time,               \
    __global Hit *hits,                           \
    __global const uint *wave_samples,            \
    __global const int *work_list,                \
    __global const int *work_count,               \
    int ray_mask,                                 \
    uint alpha_seed,                              \
    int sample_slots

/* intersect_any */
#define INTERSECT_ANY_PARAMS                      \
    __global const BVHNode *tlas,                 \
    int tlas_root,                                \
    __global const Instance *instances,           \
    int instance_count,                           \
    __global const BVHNode *nodes,                \
    __global const PackedTriangle *tris,          \
    __global const TriangleShading *shading,      \
    __global const int *material_slots,           \
    __global const Material *materials,           \
    __global const Closure *closures,             \
    __global const float4 *programs,              \
    __global const ObjectShading *objects,        \
    __global const TextureInfo *textures,         \
    __global const float4 *texels,                \
    __global const float4 *corner_colors,         \
    __global const float4 *corner_attributes,     \
    __global const float4 *instance_attributes,   \
    __global const Light *lights,                 \
    __global const Emitter *emitters,             \
    __global const float *emitter_cdf,            \
    __global const LightTreeNode *light_tree,     \
    __global const float *world_cdf,              \
    __global const float4 *volumes,               \
    int has_transparency,                         \
    __global const float4 *motion,                \
    __global const float2 *cryptomatte_instance,  \
    __global const float *cryptomatte_material,   \
    __global const Ray *rays,                     \
    __global const float *ray_time,               \
    __global const uint *wave_samples,            \
    __global const int *work_list,                \
    __global const int *work_count,               \
    __global int *occluded,                       \
    uint alpha_seed,                              \
    int sample_slots

/* shade */
#define SHADE_PARAMS                                \
    __global const RenderParams *params,            \
    __global const Camera *camera,                  \
    __global const BVHNode *tlas,                   \
    int tlas_root,                                  \
    __global const Instance *instances,             \
    int instance_count,                             \
    __global const BVHNode *nodes,                  \
    __global const PackedTriangle *tris,            \
    __global const TriangleShading *shading,        \
    __global const int *material_slots,             \
    __global const Material *materials,             \
    __global const Closure *closures,               \
    __global const float4 *programs,                \
    __global const ObjectShading *objects,          \
    __global const TextureInfo *textures,           \
    __global const float4 *texels,                  \
    __global const float4 *corner_colors,           \
    __global const float4 *corner_attributes,       \
    __global const float4 *instance_attributes,     \
    __global const Light *lights,                   \
    __global const Emitter *emitters,               \
    __global const float *emitter_cdf,              \
    __global const LightTreeNode *light_tree,       \
    __global const float *world_cdf,                \
    __global const float4 *volumes,                 \
    int has_transparency,                           \
    __global const float4 *motion,                  \
    __global const float2 *cryptomatte_instance,    \
    __global const float *cryptomatte_material,     \
    __global uint4 *rng_states,                     \
    __global Ray *rays,                             \
    __global const float *ray_time,                 \
    __global const Hit *hits,                       \
    __global int *active,                           \
    __global PathState *paths,                      \
    __global Ray *shadow_rays,                      \
    __global int *shadow_active,                    \
    __global ShadowSample *shadow_samples,          \
    __global float4 *first_hit_albedo,              \
    __global float4 *first_hit_normal,              \
    __global float2 *first_hit_depth,               \
    __global float4 *first_hit_position,            \
    __global float4 *first_hit_uv,                  \
    __global float2 *first_hit_index,               \
    __global float *first_hit_mist,                 \
    __global float4 *first_hit_diffuse_color,       \
    __global float4 *first_hit_glossy_color,        \
    __global float4 *first_hit_transmission_color,  \
    __global float4 *first_hit_ao,                  \
    __global float4 *first_hit_aov_0,               \
    __global float4 *first_hit_aov_1,               \
    __global float4 *first_hit_aov_2,               \
    __global float4 *first_hit_aov_3,               \
    __global float *first_hit_crypto_object_0,      \
    __global float *first_hit_crypto_material_0,    \
    __global float *first_hit_crypto_asset_0,       \
    __global Ray *ao_rays,                          \
    __global float4 *light_diffuse_direct,          \
    __global float4 *light_diffuse_indirect,        \
    __global float4 *light_glossy_direct,           \
    __global float4 *light_glossy_indirect,         \
    __global float4 *light_transmission_direct,     \
    __global float4 *light_transmission_indirect,   \
    __global float4 *light_volume_direct,           \
    __global float4 *light_volume_indirect,         \
    __global float4 *light_emission,                \
    __global float4 *light_environment,             \
    __global float4 *light_lightgroup_0,            \
    __global float4 *light_lightgroup_1,            \
    __global float4 *light_lightgroup_2,            \
    __global float4 *light_lightgroup_3,            \
    __global float4 *light_lightgroup_4,            \
    __global float4 *light_lightgroup_5,            \
    __global float4 *light_lightgroup_6,            \
    __global float4 *light_lightgroup_7,            \
    __global float4 *light_diffuse_weight,          \
    __global float4 *light_glossy_weight,           \
    __global float4 *shadow_light_diffuse,          \
    __global float4 *shadow_light_glossy,           \
    __global const int *work_list,                  \
    __global const int *work_count

/* trace_shadow_rays */
#define TRACE_SHADOW_RAYS_PARAMS                   \
    __global const RenderParams *params,           \
    __global const BVHNode *tlas,                  \
    int tlas_root,                                 \
    __global const Instance *instances,            \
    int instance_count,                            \
    __global const BVHNode *nodes,                 \
    __global const PackedTriangle *tris,           \
    __global const TriangleShading *shading,       \
    __global const int *material_slots,            \
    __global const Material *materials,            \
    __global const Closure *closures,              \
    __global const float4 *programs,               \
    __global const ObjectShading *objects,         \
    __global const TextureInfo *textures,          \
    __global const float4 *texels,                 \
    __global const float4 *corner_colors,          \
    __global const float4 *corner_attributes,      \
    __global const float4 *instance_attributes,    \
    __global const Light *lights,                  \
    __global const Emitter *emitters,              \
    __global const float *emitter_cdf,             \
    __global const LightTreeNode *light_tree,      \
    __global const float *world_cdf,               \
    __global const float4 *volumes,                \
    int has_transparency,                          \
    __global const float4 *motion,                 \
    __global const float2 *cryptomatte_instance,   \
    __global const float *cryptomatte_material,    \
    __global const float *ray_time,                \
    __global PathState *paths,                     \
    __global const Ray *shadow_rays,               \
    __global const ShadowSample *shadow_samples,   \
    __global float4 *light_diffuse_direct,         \
    __global float4 *light_diffuse_indirect,       \
    __global float4 *light_glossy_direct,          \
    __global float4 *light_glossy_indirect,        \
    __global float4 *light_transmission_direct,    \
    __global float4 *light_transmission_indirect,  \
    __global float4 *light_volume_direct,          \
    __global float4 *light_volume_indirect,        \
    __global float4 *light_emission,               \
    __global float4 *light_environment,            \
    __global float4 *light_lightgroup_0,           \
    __global float4 *light_lightgroup_1,           \
    __global float4 *light_lightgroup_2,           \
    __global float4 *light_lightgroup_3,           \
    __global float4 *light_lightgroup_4,           \
    __global float4 *light_lightgroup_5,           \
    __global float4 *light_lightgroup_6,           \
    __global float4 *light_lightgroup_7,           \
    __global const float4 *light_diffuse_weight,   \
    __global const float4 *light_glossy_weight,    \
    __global const float4 *shadow_light_diffuse,   \
    __global const float4 *shadow_light_glossy,    \
    __global const uint *wave_samples,             \
    __global const int *work_list,                 \
    __global const int *work_count,                \
    uint alpha_seed,                               \
    int sample_slots,                              \
    int slot_count

/* trace_ao_rays */
#define TRACE_AO_RAYS_PARAMS                      \
    __global const RenderParams *params,          \
    __global const BVHNode *tlas,                 \
    int tlas_root,                                \
    __global const Instance *instances,           \
    int instance_count,                           \
    __global const BVHNode *nodes,                \
    __global const PackedTriangle *tris,          \
    __global const TriangleShading *shading,      \
    __global const int *material_slots,           \
    __global const Material *materials,           \
    __global const Closure *closures,             \
    __global const float4 *programs,              \
    __global const ObjectShading *objects,        \
    __global const TextureInfo *textures,         \
    __global const float4 *texels,                \
    __global const float4 *corner_colors,         \
    __global const float4 *corner_attributes,     \
    __global const float4 *instance_attributes,   \
    __global const Light *lights,                 \
    __global const Emitter *emitters,             \
    __global const float *emitter_cdf,            \
    __global const LightTreeNode *light_tree,     \
    __global const float *world_cdf,              \
    __global const float4 *volumes,               \
    int has_transparency,                         \
    __global const float4 *motion,                \
    __global const float2 *cryptomatte_instance,  \
    __global const float *cryptomatte_material,   \
    __global const float *ray_time,               \
    __global float4 *first_hit_ao,                \
    __global Ray *ao_rays,                        \
    __global const uint *wave_samples,            \
    __global const int *work_list,                \
    __global const int *work_count,               \
    uint alpha_seed,                              \
    int sample_slots

/* gather_work_lists */
#define GATHER_WORK_LISTS_PARAMS       \
    __global const int *active,        \
    __global int *shadow_active,       \
    __global const int *served,        \
    __global const int *served_count,  \
    __global int *live,                \
    __global int *live_count,          \
    __global int *shadow_list,         \
    __global int *shadow_count,        \
    int slot_count,                    \
    int from_list

/* accumulate_samples */
#define ACCUMULATE_SAMPLES_PARAMS                         \
    __global const RenderParams *params,                  \
    __global const PathState *paths,                      \
    __global const float4 *first_hit_albedo,              \
    __global const float4 *first_hit_normal,              \
    __global const float2 *first_hit_depth,               \
    __global const float4 *first_hit_position,            \
    __global const float4 *first_hit_uv,                  \
    __global const float2 *first_hit_index,               \
    __global const float *first_hit_mist,                 \
    __global const float4 *first_hit_diffuse_color,       \
    __global const float4 *first_hit_glossy_color,        \
    __global const float4 *first_hit_transmission_color,  \
    __global const float4 *first_hit_ao,                  \
    __global const float4 *first_hit_aov_0,               \
    __global const float4 *first_hit_aov_1,               \
    __global const float4 *first_hit_aov_2,               \
    __global const float4 *first_hit_aov_3,               \
    __global const float *first_hit_crypto_object_0,      \
    __global const float *first_hit_crypto_material_0,    \
    __global const float *first_hit_crypto_asset_0,       \
    __global const float4 *light_diffuse_direct,          \
    __global const float4 *light_diffuse_indirect,        \
    __global const float4 *light_glossy_direct,           \
    __global const float4 *light_glossy_indirect,         \
    __global const float4 *light_transmission_direct,     \
    __global const float4 *light_transmission_indirect,   \
    __global const float4 *light_volume_direct,           \
    __global const float4 *light_volume_indirect,         \
    __global const float4 *light_emission,                \
    __global const float4 *light_environment,             \
    __global const float4 *light_lightgroup_0,            \
    __global const float4 *light_lightgroup_1,            \
    __global const float4 *light_lightgroup_2,            \
    __global const float4 *light_lightgroup_3,            \
    __global const float4 *light_lightgroup_4,            \
    __global const float4 *light_lightgroup_5,            \
    __global const float4 *light_lightgroup_6,            \
    __global const float4 *light_lightgroup_7,            \
    __global const uint *wave_samples,                    \
    __global float4 *film,                                \
    __global float4 *film_albedo,                         \
    __global float4 *film_normal,                         \
    __global float2 *film_depth,                          \
    __global float4 *film_position,                       \
    __global float4 *film_uv,                             \
    __global float2 *film_index,                          \
    __global float *film_mist,                            \
    __global float4 *film_diffuse_color,                  \
    __global float4 *film_glossy_color,                   \
    __global float4 *film_transmission_color,             \
    __global float4 *film_diffuse_direct,                 \
    __global float4 *film_diffuse_indirect,               \
    __global float4 *film_glossy_direct,                  \
    __global float4 *film_glossy_indirect,                \
    __global float4 *film_transmission_direct,            \
    __global float4 *film_transmission_indirect,          \
    __global float4 *film_volume_direct,                  \
    __global float4 *film_volume_indirect,                \
    __global float4 *film_emission,                       \
    __global float4 *film_environment,                    \
    __global float4 *film_lightgroup_0,                   \
    __global float4 *film_lightgroup_1,                   \
    __global float4 *film_lightgroup_2,                   \
    __global float4 *film_lightgroup_3,                   \
    __global float4 *film_lightgroup_4,                   \
    __global float4 *film_lightgroup_5,                   \
    __global float4 *film_lightgroup_6,                   \
    __global float4 *film_lightgroup_7,                   \
    __global float4 *film_ao,                             \
    __global float4 *film_aov_0,                          \
    __global float4 *film_aov_1,                          \
    __global float4 *film_aov_2,                          \
    __global float4 *film_aov_3,                          \
    __global float *film_sample_count,                    \
    __global float4 *film_crypto_object_0,                \
    __global float4 *film_crypto_object_1,                \
    __global float4 *film_crypto_object_2,                \
    __global float4 *film_crypto_object_3,                \
    __global float4 *film_crypto_object_4,                \
    __global float4 *film_crypto_object_5,                \
    __global float4 *film_crypto_object_6,                \
    __global float4 *film_crypto_object_7,                \
    __global float4 *film_crypto_material_0,              \
    __global float4 *film_crypto_material_1,              \
    __global float4 *film_crypto_material_2,              \
    __global float4 *film_crypto_material_3,              \
    __global float4 *film_crypto_material_4,              \
    __global float4 *film_crypto_material_5,              \
    __global float4 *film_crypto_material_6,              \
    __global float4 *film_crypto_material_7,              \
    __global float4 *film_crypto_asset_0,                 \
    __global float4 *film_crypto_asset_1,                 \
    __global float4 *film_crypto_asset_2,                 \
    __global float4 *film_crypto_asset_3,                 \
    __global float4 *film_crypto_asset_4,                 \
    __global float4 *film_crypto_asset_5,                 \
    __global float4 *film_crypto_asset_6,                 \
    __global float4 *film_crypto_asset_7,                 \
    __global float4 *adaptive_aux

/* adaptive_check */
#define ADAPTIVE_CHECK_PARAMS                 \
    __global const RenderParams *params,      \
    __global const float4 *film,              \
    __global const float *film_sample_count,  \
    __global const float4 *adaptive_aux,      \
    __global int *adaptive_mask

/* adaptive_filter */
#define ADAPTIVE_FILTER_PARAMS            \
    __global const RenderParams *params,  \
    __global float4 *adaptive_aux,        \
    __global const int *adaptive_mask,    \
    __global int *unconverged_count

#endif
