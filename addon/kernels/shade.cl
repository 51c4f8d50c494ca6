/* The shade stage of the wavefront: for every live path, add what its hit emits, write one shadow ray towards
 * a light (next-event estimation), and either write the path's next ray or end it. One kernel, staged in inline
 * functions (shade_escaped, shading_point, add_emission, write_first_hit_passes, next_event_estimation,
 * sample_bounce): a new emitter kind goes into next_event_estimation, a new pass into write_first_hit_passes.
 *
 * Bounces count as in Cycles: with Max Bounces B a path gets direct light at its first B + 1 hits. So the
 * vertex at bounce B still samples a bounce direction, and the hit that ray finds only adds what it emits
 * (MIS-weighted against the light sample taken at bounce B) before the path ends. The per-kind limits (diffuse,
 * glossy, transmission) work the same way on their own counts. */
#ifndef CLRT_SHADE_CL
#define CLRT_SHADE_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "kernel_interface.h" /* generated: the kernels' parameters (core/kernel_interface.py) */
#include "geometry.cl"
#include "sampler.cl"
#include "bsdf.cl"
#include "material.cl"
#include "svm.cl"
#include "svm_run.cl"
#include "instance.cl"
#include "work_list.cl"
#include "lights.cl"
#include "environment.cl"
#include "light_passes.cl"
/* The host inlines each file once, at its first include: volume.cl's media are the walk's too (subsurface.cl). */
#if CLRT_FEATURE_VOLUME || CLRT_FEATURE_SUBSURFACE
#include "volume.cl"
#endif
#if CLRT_FEATURE_SUBSURFACE
#include "subsurface.cl"
#endif

/* Light Paths' clamping, as Cycles: light found at the first hit (its light sample, or emission and world reached
 * by the camera ray or the first bounce) is direct, the rest indirect; a contribution whose component sum exceeds
 * three times the limit (Blender's values are per channel) is scaled down to it (magnitudes summed, so a negative
 * light's is clamped alike); 0 turns clamping off.
 * `vertex_bounce` is the bounce count of the vertex whose light sample found it: for emission hit by a ray, the
 * vertex that sent the ray (the path's bounce count minus one). */
inline float3 clamp_contribution(__global const RenderParams *params, float3 c, int vertex_bounce)
{
    float limit = 3.0f * (vertex_bounce > 0 ? params->clamp_indirect : params->clamp_direct);
    float sum = fabs(c.x) + fabs(c.y) + fabs(c.z); /* as Cycles: a negative light's contribution clamps too */
    return (limit > 0.0f && sum > limit) ? c * (limit / sum) : c;
}

inline bool past_bounce_limits(__global const RenderParams *params, const PathState *path)
{
    int4 done = path->lobe_bounces;
    int4 limit = params->max_lobe_bounces;
#if CLRT_FEATURE_VOLUME
    /* past Light Paths > Volume, a path only looks for emission, as past the other limits (Cycles' terminate after
     * transparent, set by each kind's counter) */
    if (path->volume_bounces > params->max_volume_bounces) return true;
#endif
    return path->bounce > params->max_bounces || done.x > limit.x || done.y > limit.y || done.z > limit.z;
}

/* A direction wi leaves the surface on the side its shading normal says (both normals face the incoming ray). */
inline bool consistent_side(float3 ns, float3 ng, float3 wi)
{
    return (dot(ns, wi) > 0.0f) == (dot(ng, wi) > 0.0f);
}

/* Light from the analytic lights with a size that the ray from `origin` along `dir` passes before `tmax`: for a
 * bounce, each MIS-weighted against the light sample that could have found it (the bounce's pdf was last_pdf);
 * for a camera ray (last_pdf 0), the lights visible to the camera, unweighted. */
inline float3 lights_on_ray(__global const RenderParams *params, const SceneBuffers *scene, float3 origin,
                            float4 receiver, float3 dir, float tmax, float last_pdf)
{
    __global const Light *lights = scene->lights;
    float3 sum = (float3)(0.0f);
    bool camera_ray = !(last_pdf > 0.0f);
    for (int k = 0; k < params->analytic_light_count; ++k) {
        float3 L;
        float pdf;
        if (camera_ray && !(LIGHT_FLAGS(lights[k]) & LIGHT_VISIBLE_TO_CAMERA)) continue;
        if (hit_light(&lights[k], origin, dir, tmax, &L, &pdf))
            sum += camera_ray ? L : L * power_heuristic(last_pdf, pdf * emitter_pick_probability(
                                                  params, scene->light_tree, scene->emitter_cdf, scene->emitters, k,
                                                  origin, receiver));
    }
    return sum;
}

/* Light Groups: lights_on_ray's light again, each light's share into its group's pass (lightgroup_add), scaled
 * as the clamp scaled their sum (`total`, what was added to the path: lights_on_ray's L times `throughput`,
 * clamped). Only for renders that hold a Light Group pass, so the sum itself stays lights_on_ray's. */
inline void lightgroup_lights_on_ray(__global const RenderParams *params, const SceneBuffers *scene,
                                     const LightPasses *light, int slot, float3 origin, float4 receiver, float3 dir,
                                     float tmax, float last_pdf, float3 throughput, float3 total)
{
    float3 sum = (float3)(0.0f);
    float3 split[MAX_LIGHTGROUPS];
    for (int g = 0; g < MAX_LIGHTGROUPS; ++g) split[g] = (float3)(0.0f);
    __global const Light *lights = scene->lights;
    bool camera_ray = !(last_pdf > 0.0f);
    for (int k = 0; k < params->analytic_light_count; ++k) {
        float3 L;
        float pdf;
        if (camera_ray && !(LIGHT_FLAGS(lights[k]) & LIGHT_VISIBLE_TO_CAMERA)) continue;
        if (!hit_light(&lights[k], origin, dir, tmax, &L, &pdf)) continue;
        float3 c = camera_ray ? L : L * power_heuristic(last_pdf, pdf * emitter_pick_probability(
                                              params, scene->light_tree, scene->emitter_cdf, scene->emitters, k,
                                              origin, receiver));
        sum += c;
        int group = LIGHT_LIGHTGROUP(&lights[k]);
        if (group >= 0 && group < MAX_LIGHTGROUPS) split[group] += c;
    }
    /* the clamp scales the sum as a whole (clamp_contribution): each group takes its share of what was added */
    float3 unclamped = throughput * sum;
    float whole = fabs(unclamped.x) + fabs(unclamped.y) + fabs(unclamped.z);
    float scale = whole > 0.0f ? (fabs(total.x) + fabs(total.y) + fabs(total.z)) / whole : 0.0f;
    for (int g = 0; g < MAX_LIGHTGROUPS; ++g)
        if (max3(fabs(split[g])) > 0.0f) lightgroup_add(light, slot, g, throughput * split[g] * scale);
}

/* Light Paths > Caustics, as Cycles, on the surface a path vertex evaluates and samples (light sample and bounce
 * alike): Filter Glossy blurs its microfacet lobes by the smallest pdf of the path's bounces so far, and after a
 * diffuse bounce the caustics turned off cut their lobes (kernels/bsdf.cl). Emission at the vertex stays. */
inline void filter_light_path(__global const RenderParams *params, const PathState *path, Surface *surf)
{
    surface_blur(surf, filter_glossy_blur(params->filter_glossy, path->min_ray_pdf));
    if (path->flags & PATH_AFTER_DIFFUSE) surface_cut(surf, params->caustics_off);
}

/* What Caustics remember of a bounce: the smallest pdf so far (a smooth lobe's bounce, a delta in Cycles, passes
 * FLT_MAX), and whether it was diffuse. */
inline void record_bounce(PathState *path, float pdf, int lobe)
{
    path->min_ray_pdf = fmin(path->min_ray_pdf, pdf);
    path->flags = lobe == LOBE_DIFFUSE ? path->flags | PATH_AFTER_DIFFUSE : path->flags & ~PATH_AFTER_DIFFUSE;
}

/* --- The stages of shade(), one inline function each (one launch: they share the path's registers) --- */

/* Camera space as Cycles' (x right, y up, z forward) of an offset d from the camera (a direction for the world). */
inline float3 svm_camera_space(__global const Camera *camera, float3 d)
{
    return (float3)(dot(d, normalize(camera->right.xyz)), dot(d, normalize(camera->up.xyz)),
                    dot(d, camera->forward.xyz));
}

/* The context's fields that come from the path, shared by the world's and the surfaces' contexts: Light Path's
 * depths and ray length, and Bump's unshifted evaluation. */
inline void svm_context_path(SvmContext *ctx, const PathState *path, float ray_length)
{
    ctx->bump_offset = 0;
    ctx->bump_scale = 1.0f;
    ctx->ray_length = ray_length;
    ctx->ray_depth = path->bounce;
    ctx->diffuse_depth = path->lobe_bounces.x;
    ctx->glossy_depth = path->lobe_bounces.y;
    ctx->transmission_depth = path->lobe_bounces.z;
}

/* The world's radiance towards dir: its shader program's, where it has one (run with the world's context, as
 * Cycles shades the background: P the direction, N and I its opposite), else world_radiance. `camera_ray`:
 * Light Path's Is Camera Ray (a camera ray that escaped, not a light sample). */
inline float3 background_radiance(__global const RenderParams *params, __global const Camera *camera,
                                  const SceneBuffers *scene, const PathState *path, float3 dir, bool camera_ray)
{
    int start = CLRT_FEATURE_SVM ? params->world_program.x : -1;
    if (start < 0) return world_radiance(params, scene->textures, scene->texels, dir);
    SvmContext ctx;
    float3 d = normalize(dir);
    ctx.P = ctx.generated = ctx.object = d;
    ctx.N = ctx.Ng = ctx.I = ctx.object_normal = -d;
    ctx.uv = ctx.duvdx = ctx.duvdy = (float2)(0.0f);
    ctx.color_attribute = (float4)(0.0f);
    ctx.round_info = (float2)(0.0f);
    ctx.attributes = 0;
    ctx.attribute_triangles = 0;
    ctx.attribute_prim = -1;
    ctx.attribute_uv = (float2)(0.0f);
    ctx.instance_attributes = 0;
    ctx.instance_attribute_channels = 0;
    ctx.attribute_instance = -1;
    ctx.backfacing = 0;
    ctx.to_object_x = (float3)(1.0f, 0.0f, 0.0f);
    ctx.to_object_y = (float3)(0.0f, 1.0f, 0.0f);
    ctx.to_object_z = (float3)(0.0f, 0.0f, 1.0f);
    ctx.to_object_w = (float3)(0.0f);
    ctx.texspace_center = (float3)(0.0f);
    ctx.texspace_inv_size = (float3)(1.0f);
    ctx.tangent = ctx.stored_ng = (float3)(0.0f);
    ctx.bitangent_sign = 1.0f;
    ctx.camera = svm_camera_space(camera, d);
    ctx.window = (float3)(0.0f);
    ctx.object_location = (float3)(0.0f);
    ctx.object_color = (float3)(1.0f);
    ctx.object_random = 0.0f;
    ctx.dPdx = ctx.dPdy = (float3)(0.0f);
    svm_context_path(&ctx, path, CLRT_FAR);
    ctx.camera_ray = camera_ray;
    ctx.diffuse_ray = !camera_ray && path->bounce > 0 && (path->flags & PATH_AFTER_DIFFUSE);
    ctx.last_bounce = camera_ray ? -1 : path->last_bounce; /* a light sample: no bounce made it */
    float4 reg[SVM_REGISTERS];
    svm_run(scene->programs, start, &ctx, reg, scene->textures, scene->texels);
    return fmax(reg[params->world_program.y % SVM_REGISTERS].xyz, (float3)(0.0f));
}

/* A ray that escaped: the world's radiance, MIS-weighted against the world's light sample when a bounce made the
 * ray (path.world_pdf); nothing for a camera ray on a transparent film. Ends the path. */
inline void shade_escaped(__global const RenderParams *params, __global const Camera *camera,
                          const SceneBuffers *scene, const LightPasses *light, int slot, PathState *path, float3 dir,
                          float last_pdf)
{
    float3 throughput = path->throughput.xyz;
    float weight = last_pdf > 0.0f ? power_heuristic(last_pdf, path->world_pdf) : 1.0f;
    if (path->bounce > 0 && (path->flags & PATH_THROUGH_GLASS)) /* Transparent Glass: the world shows through */
        path->radiance.w += (throughput.x + throughput.y + throughput.z) / 3.0f; /* as Cycles: average(throughput) */
    else if (!(path->bounce == 0 && params->transparent_film)) {
        float3 L = background_radiance(params, camera, scene, path, dir, path->bounce == 0);
        float3 c = clamp_contribution(params, throughput * L * weight, path->bounce - 1);
        path->radiance.xyz += c;
        light_pass_found(light, slot, path->bounce, c, true, params->world_lightgroup);
    }
    path->flags &= ~PATH_ALIVE;
}

/* What the shade stages know of a hit: its world-space record, the closure picked there and the frame. */
typedef struct {
    TriangleShading sh;  /* world space (hit_shading) */
    float2 uv;
    float opaque_scale;  /* 1 / the opacity stochastic alpha let the hit stand with */
    float closure_scale; /* the picked closure's weight over its pick probability */
    Surface surf;        /* the picked closure, Caustics applied; valid when reflects */
    bool reflects;       /* something scatters here */
    float3 ns, ng;       /* shading and geometric normals, both facing the incoming ray */
    float3 p;            /* the hit point */
    float3 emission;     /* what the material emits here (its constant, or its program's) */
    float2 round_info;   /* a round primitive's Point / Hair Info (SvmContext.round_info); zero on triangles */
    float holdout;       /* at a camera ray's hit, the coverage held out (Holdout closures' weight over the
                            opacity traversal let stand, 1 on a holdout object); 0 at later bounces */
    float4 aov[MAX_AOVS]; /* at a camera ray's hit where the render holds Shader AOVs: each slot's value that the
                             material's AOV Output writes (rgb, w 1), 0 where it writes none */
} ShadingPoint;

/* What a material's shader program may read at a hit (kernels/svm.cl SvmContext). */
inline SvmContext svm_context(__global const Camera *camera, __global const RenderParams *params,
                              const Instance *inst, __global const ObjectShading *object,
                              const PathState *path, const ShadingPoint *sp, float3 dir, float t, bool backface,
                              float handedness)
{
    SvmContext ctx;
    ctx.tangent = (float3)(sp->sh.uv2.z, sp->sh.uv2.w, sp->sh.ng.w);
    ctx.stored_ng = sp->sh.ng.xyz;
    ctx.bitangent_sign = handedness * uv_bitangent_sign(&sp->sh);
    ctx.P = sp->p;
    ctx.N = sp->ns;
    ctx.Ng = sp->ng;
    ctx.I = -normalize(dir);
    ctx.uv = sp->uv;
    ctx.backfacing = backface;
    ctx.to_object_x = inst->to_object_x.xyz;
    ctx.to_object_y = inst->to_object_y.xyz;
    ctx.to_object_z = inst->to_object_z.xyz;
    ctx.to_object_w = (float3)(inst->to_object_x.w, inst->to_object_y.w, inst->to_object_z.w);
    ctx.object = svm_to_object(&ctx, sp->p);
    /* Texture Coordinate > Normal: the normal in object space (the inverse of the normal transform) */
    float3 n = sp->ns;
    ctx.object_normal = svm_safe_normalize((float3)(dot(inst->to_world_x.xyz, n), dot(inst->to_world_y.xyz, n),
                                                    dot(inst->to_world_z.xyz, n)));
    ctx.texspace_center = object->texspace_center.xyz;
    ctx.texspace_inv_size = object->texspace_inv_size.xyz;
    ctx.generated = (ctx.object - ctx.texspace_center) * ctx.texspace_inv_size * 0.5f + 0.5f;
    ctx.object_location = (float3)(inst->to_world_x.w, inst->to_world_y.w, inst->to_world_z.w);
    ctx.object_color = object->color.xyz;
    ctx.object_random = object->texspace_center.w;
    /* Camera space as Cycles' (x right, y up, z forward) and the Window (frame) coordinates. */
    float3 d = sp->p - camera->position.xyz;
    float3 right = camera->right.xyz, up = camera->up.xyz, fwd = camera->forward.xyz;
    ctx.camera = svm_camera_space(camera, d);
    float depth = dot(d, fwd);
    float3 q = as_int(camera->position.w) == CAMERA_ORTHOGRAPHIC ? d - camera->shift.xyz
                                                                  : d / (depth != 0.0f ? depth : 1.0f) - camera->shift.xyz;
    ctx.window = (float3)(0.5f + 0.5f * dot(q, right) / dot(right, right), 0.5f + 0.5f * dot(q, up) / dot(up, up),
                          0.0f);
    /* Bump's height samples: the hit point moved by one pixel along the image's x and y (no ray differentials:
     * the pixel's step on the image plane, scaled to the hit's depth for a perspective camera, then slid along
     * the ray onto the tangent plane), as Cycles' dPdx and dPdy of a camera ray; bounce hits use a tangent
     * frame at the same footprint. UV offsets are not known, so UV-driven heights stay flat. */
    bool ortho = as_int(camera->position.w) == CAMERA_ORTHOGRAPHIC;
    float scale = ortho ? 1.0f : fmax(depth, 1e-6f);
    float3 step_x = right * (2.0f / (float)max(params->image_width, 1)) * scale;
    float3 step_y = up * (2.0f / (float)max(params->image_height, 1)) * scale;
    float3 ray_dir = normalize(dir);
    float along = dot(ray_dir, sp->ns);
    if (path->bounce == 0 && fabs(along) > 1e-4f) {
        ctx.dPdx = step_x - ray_dir * (dot(step_x, sp->ns) / along);
        ctx.dPdy = step_y - ray_dir * (dot(step_y, sp->ns) / along);
    } else {
        float3 tx, ty;
        orthonormal_basis(sp->ns, &tx, &ty);
        float footprint = length(step_x) * (ortho ? 1.0f : fmax(t, 1e-6f) / scale);
        ctx.dPdx = tx * footprint;
        ctx.dPdy = ty * footprint;
    }
    ctx.duvdx = ctx.duvdy = (float2)(0.0f);
    ctx.round_info = sp->round_info;
    svm_context_path(&ctx, path, t);
    ctx.camera_ray = path->bounce == 0;
    ctx.diffuse_ray = path->bounce > 0 && (path->flags & PATH_AFTER_DIFFUSE);
    ctx.last_bounce = path->last_bounce;
    return ctx;
}

/* The tangent source of an anisotropic closure at world point p, before surface_orient makes it orthogonal to the
 * normal and rotates it: Cycles' Tangent node, whose radial directions come from the Generated coordinates g
 * (about Z: (-(g.y - 1/2), g.x - 1/2, 0)) taken to world space as a normal (Cycles' object_normal_transform), and
 * whose UV Map direction is the UV map's dp/du (per triangle here; Cycles interpolates MikkTSpace tangents). An
 * unlinked Tangent input is the radial one about Z, as Cycles' default. */
inline float3 closure_tangent(__global const Closure *c, const Instance *inst,
                              __global const ObjectShading *object, const TriangleShading *sh, float3 p)
{
    int source = (int)c->aniso.z;
    if (source == TANGENT_UV_MAP) return (float3)(sh->uv2.z, sh->uv2.w, sh->ng.w);
    float3 g = (instance_point_to_object_p(inst, p) - object->texspace_center.xyz) * object->texspace_inv_size.xyz
               * 0.5f; /* Generated - 1/2 */
    float3 t = source == TANGENT_RADIAL_X ? (float3)(0.0f, -g.z, g.y)
             : source == TANGENT_RADIAL_Y ? (float3)(-g.z, 0.0f, g.x) : (float3)(-g.y, g.x, 0.0f);
    return instance_normal_to_world(inst, t);
}

/* What reaches the viewer wo of the emission of a Principled BSDF under its coat and sheen (Material.info.w names
 * the closure c; export/materials.py marks it only where the material's whole emission is that closure's): Cycles'
 * svm_node_closure_principled scales the emission by the weight left after its layers, the sheen's
 * 1 - max(albedo at wo), the coat's 1 - its albedo at wo (not where Caustics cut the coat's lobe) and the Coat
 * Tint's path-length absorption, the very factors that scale the base below them (bsdf.cl surface_lobes). The
 * closure is built as the picked one is (textures, the program's inputs and normals, Caustics). */
inline float3 emission_through_layers(__global const RenderParams *params, const PathState *path,
                                      __global const Closure *c, __global const TextureInfo *textures,
                                      __global const float4 *texels, const float4 *program_reg,
                                      const ShadingPoint *sp, float handedness, float3 wo)
{
    Surface s = textured_surface(c, textures, texels, sp->uv);
    if (program_reg) svm_apply_surface(c, program_reg, &s);
    float3 n = mapped_normal(c, &sp->sh, handedness, textures, texels, sp->uv, sp->ns);
    if (program_reg) {
        n = svm_normal(c, program_reg, n, sp->ng);
#if CLRT_FEATURE_COAT_NORMAL
        s.coat_normal = svm_coat_normal(c, program_reg, sp->ng);
#endif
    }
    filter_light_path(params, path, &s);
    BsdfVertex v = bsdf_vertex(&s, n, wo);
    float3 f = v.lobes.coat_below * v.lobes.below_tint;
#if CLRT_FEATURE_SHEEN
    if (!s.sheen_bsdf) f *= clamp(1.0f - max3(v.lobes.sheen), 0.0f, 1.0f);
#endif
    return f;
}

/* The hit's shading point: material (its shader program run here, if it has one), the closure picked with the
 * bounce's first random number (sampler set 0), two-sided normals, the normal map, the Light Paths > Caustics
 * filters. */
inline ShadingPoint shading_point(__global const RenderParams *params, __global const Camera *camera,
                                  const SceneBuffers *scene, const PathState *path, const Ray *ray, const Hit *hit,
                                  uint4 *rng, float time)
{
    __global const TriangleShading *shading = scene->shading;
    __global const Closure *closures = scene->closures;
    __global const TextureInfo *textures = scene->textures;
    __global const float4 *texels = scene->texels;
    ShadingPoint sp;
    float3 dir = ray->direction.xyz;
    float handedness;
    /* The hit's instance: a copy of its record, or a moving one's at the ray's time (motion blur) */
    __global const Instance *stored = &scene->instances[hit->instance];
#if CLRT_FEATURE_MOTION
    Instance inst = (stored->info.z & INSTANCE_MOTION) ? instance_at_time(stored, scene->motion, time) : *stored;
#else
    Instance inst = *stored;
#endif
    sp.sh = hit_shading(shading, &inst, scene->material_slots, hit, &handedness);
    __global const Material *mat = &scene->materials[SHADING_MATERIAL(sp.sh)];
    sp.uv = triangle_uv(&shading[hit->prim], hit->u, hit->v);
    float w = 1.0f - hit->u - hit->v;
    float3 ns = w * sp.sh.n0.xyz + hit->u * sp.sh.n1.xyz + hit->v * sp.sh.n2.xyz;
    float3 ng = sp.sh.ng.xyz;
    sp.round_info = (float2)(0.0f);
#if CLRT_FEATURE_ROUND
    if (inst.info.z & INSTANCE_ROUND) { /* a round primitive: the traversal's object-space normal (kernels/round.cl) */
        float3 n = round_hit_normal(&inst, hit);
        ns = ng = n;
        sp.sh.ng.xyz = n;
        sp.uv = (float2)(0.0f);
        /* its info in the record's UV corners 1 and 2 (core/round_primitives.info_uvs): a curve's intercept at
         * the piece's ends, interpolated by the hit's parameter along it; a point's radius */
        __global const TriangleShading *raw = &shading[hit->prim];
        bool strand = raw->uv2.y > 0.0f;
        sp.round_info = (float2)(strand ? mix(raw->uv01.z, raw->uv01.w, hit->u) : raw->uv01.z, raw->uv2.y);
    }
#endif
    ns = dot(ns, ns) > 0.0f ? normalize(ns) : ng;
    bool backface = dot(ng, dir) > 0.0f;
    /* Surfaces are two-sided: face both normals towards the incoming ray. */
    if (backface) ng = -ng;
    if (dot(ns, ng) < 0.0f) ns = -ns;
    sp.ns = ns;
    sp.ng = ng;
    sp.p = ray->origin.xyz + hit->t * dir;
    sp.emission = mat->emission.xyz;
    /* The material's shader program, once per shading point: its registers hold the closure inputs. */
    float4 reg[SVM_REGISTERS];
    int program = CLRT_FEATURE_SVM ? mat->closures.w : -1; /* a constant -1 drops the interpreter */
    if (program >= 0) {
        SvmContext ctx = svm_context(camera, params, &inst, &scene->objects[hit->instance],
                                     path, &sp, dir, hit->t, backface, handedness);
        /* Color Attribute: the triangle's corner colours by the hit's barycentrics, as Cycles interpolates a
         * corner (or point) attribute; triangles past the exported ones (a mesh without colours) read zero. */
        ctx.color_attribute = (float4)(0.0f);
        if (hit->prim < params->corner_color_triangles) {
            __global const float4 *cc = &scene->corner_colors[3 * hit->prim];
            ctx.color_attribute = (1.0f - hit->u - hit->v) * cc[0] + hit->u * cc[1] + hit->v * cc[2];
        }
        ctx.attributes = scene->corner_attributes;
        ctx.attribute_triangles = params->attribute_triangles;
        ctx.attribute_prim = hit->prim;
        ctx.attribute_uv = (float2)(hit->u, hit->v);
        ctx.instance_attributes = scene->instance_attributes;
        ctx.instance_attribute_channels = params->instance_attribute_channels;
        ctx.attribute_instance = hit->instance;
        svm_run(scene->programs, program, &ctx, reg, textures, texels);
        int er = as_int(mat->emission.w);
        if (er >= 0) sp.emission = reg[er % SVM_REGISTERS].xyz; /* signed: negative emission subtracts */
    }
    const float4 *program_reg = program >= 0 ? reg : 0;
    int layered = mat->info.w; /* the closure whose coat and sheen cover the emission (-1: none; Material.info) */
    if (layered >= 0 && max3(fabs(sp.emission)) > 0.0f)
        sp.emission *= emission_through_layers(params, path, &closures[layered], textures, texels, program_reg, &sp,
                                               handedness, -normalize(dir));
    if (path->bounce == 0 && params->aov_mask) { /* Shader AOVs: the program's values, by Material.info.z */
        int packed = mat->info.z;
        for (int k = 0; k < MAX_AOVS; ++k) {
            int r = (packed >> (8 * k)) & 0xFF;
            sp.aov[k] = program_reg && r != SVM_UNBOUND ? (float4)(program_reg[r % SVM_REGISTERS].xyz, 1.0f)
                                                        : (float4)(0.0f);
        }
    }
    /* Traversal let this hit stand with probability 1 - transparency (stochastic alpha): divide by it. */
    float opacity = 1.0f - material_transparency(mat, closures, textures, texels, sp.uv);
    sp.opaque_scale = opacity > 0.0f ? 1.0f / opacity : 0.0f;
    /* Holdout, for camera rays only (Cycles: PATH_RAY_TRANSPARENT_BACKGROUND): a holdout object holds out all
     * that stands (its transparency stays traversal's), a Holdout closure its weight. */
    sp.holdout = 0.0f;
    if (path->bounce == 0)
        sp.holdout = (inst.info.z & INSTANCE_HOLDOUT) ? 1.0f
                   : material_holdout(mat, closures, textures, texels, sp.uv, program_reg) * sp.opaque_scale;
    sampler_begin_bounce(rng, path->bounce, 0);
    int chosen = pick_closure(mat, closures, textures, texels, sp.uv, rng_uniform(rng), program_reg,
                              &sp.closure_scale);
    sp.reflects = chosen >= 0;
    if (sp.reflects) {
        sp.surf = textured_surface(&closures[chosen], textures, texels, sp.uv);
        if (program_reg) svm_apply_surface(&closures[chosen], program_reg, &sp.surf);
        ns = mapped_normal(&closures[chosen], &sp.sh, handedness, textures, texels, sp.uv, ns);
        if (program_reg) {
            float3 bent = svm_normal(&closures[chosen], program_reg, ns, ng);
            if (any(bent != ns)) sp.surf.bump_ng = ns; /* the smooth normal, for bump shadowing */
            ns = bent;
#if CLRT_FEATURE_COAT_NORMAL
            sp.surf.coat_normal = svm_coat_normal(&closures[chosen], program_reg, ng);
#endif
        }
        sp.surf.transmission_eta = backface ? 1.0f / sp.surf.transmission_eta : sp.surf.transmission_eta;
        sp.reflects = surface_reflects(&sp.surf);
        filter_light_path(params, path, &sp.surf);
        if (surface_anisotropic(&sp.surf))
            surface_orient(&sp.surf, ns, closure_tangent(&closures[chosen], &inst,
                                                         &scene->objects[hit->instance], &sp.sh, sp.p));
    }
    sp.ns = ns;
    return sp;
}

/* Emission the ray found at the hit, MIS-weighted against the light sample that could have picked the same
 * emitter (the instance's entry, sh.n2.w) from the ray's origin. */
inline void add_emission(__global const RenderParams *params, const SceneBuffers *scene,
                         const LightPasses *light, int slot, PathState *path, const ShadingPoint *sp, const Ray *ray,
                         const Hit *hit, float last_pdf)
{
    float3 emission = sp->emission;
    if (!(max3(fabs(emission)) > 0.0f)) return; /* negative emission subtracts light, as in Cycles */
    float3 dir = ray->direction.xyz;
    float weight = 1.0f;
    int emitter = SHADING_EMITTER(sp->sh); /* -1: not in the light distribution */
    if (last_pdf > 0.0f && emitter >= 0) { /* this emitter could also have been reached by light sampling */
        float cos_light = fabs(dot(sp->sh.ng.xyz, dir));
        float pick = emitter_pick_probability(params, scene->light_tree, scene->emitter_cdf, scene->emitters, emitter,
                                              ray->origin.xyz, path->light_normal);
        float light_pdf = cos_light > 0.0f ? pick * hit->t * hit->t / (cos_light * SHADING_AREA(sp->sh)) : 0.0f;
        weight = power_heuristic(last_pdf, light_pdf);
    }
    float3 c = clamp_contribution(params, path->throughput.xyz * emission * (weight * sp->opaque_scale),
                                  path->bounce - 1);
    path->radiance.xyz += c;
    light_pass_found(light, slot, path->bounce, c, false, INSTANCE_LIGHTGROUP(scene->instances[hit->instance]));
}

/* World > Mist Pass at a hit: 0 before start, rising to 1 at start + depth with the falloff's exponent, of the
 * distance from the camera (along the view axis for an orthographic camera), as Cycles' Mist pass. */
inline float mist_at(__global const RenderParams *params, __global const Camera *camera, float3 p)
{
    float3 d = p - camera->position.xyz;
    float distance = as_int(camera->position.w) == CAMERA_ORTHOGRAPHIC ? fabs(dot(d, camera->forward.xyz))
                                                                       : length(d);
    float m = clamp((distance - params->mist_start) * params->mist_inv_depth, 0.0f, 1.0f);
    float falloff = params->mist_falloff;
    return falloff == 2.0f ? m * m : falloff == 1.0f ? m : falloff == 0.5f ? sqrt(m) : pow(m, falloff);
}

/* The first hit's data passes: albedo of the picked closure, shading normal, depth along the view axis,
 * world-space position, the UV map, the object's and material's pass indices and 1 - mist, kept in the path's
 * slot; accumulate_samples adds them to the film (several slots of a wave may share a pixel). One line per
 * FILM_BUFFERS entry with a first_hit buffer (core/passes.py; FirstHitPasses is generated from it). */
inline void write_first_hit_passes(__global const RenderParams *params, __global const Camera *camera,
                                   const SceneBuffers *scene, const FirstHitPasses *first_hit, int slot,
                                   PathState *path, const ShadingPoint *sp, const Ray *ray, const Hit *hit,
                                   __global Ray *ao_rays, uint4 sampler_state)
{
    path->flags |= PATH_PRIMARY_HIT;
    if (first_hit->aov_0) first_hit->aov_0[slot] = sp->aov[0]; /* Shader AOVs (shading_point) */
    if (first_hit->aov_1) first_hit->aov_1[slot] = sp->aov[1];
    if (first_hit->aov_2) first_hit->aov_2[slot] = sp->aov[2];
    if (first_hit->aov_3) first_hit->aov_3[slot] = sp->aov[3];
    /* Ambient Occlusion: a cosine-weighted ray about the shading normal, World > Ambient Occlusion's Distance
     * long, as Cycles' AO pass; trace_ao_rays (film.cl) traces it and sets the slot's value to 1 if it gets out */
    if (first_hit->ao) first_hit->ao[slot] = (float4)(0.0f);
    if (first_hit->ao) {
        float2 u = sampler_ao(sampler_state.z, sampler_state.w >> SAMPLER_DIMENSION_BITS);
        float3 wi = sample_cosine_hemisphere(sp->ns, u.x, u.y);
        Ray r;
        r.origin = (float4)(offset_ray_origin(sp->p, dot(sp->ng, wi) > 0.0f ? sp->ng : -sp->ng), 0.0f);
        r.direction = (float4)(wi, params->ao_distance);
        ao_rays[slot] = r;
    }
    /* a buffer the render does not hold (no pass asked for reads it) is null: nothing to write */
    if (first_hit->albedo) first_hit->albedo[slot] = (float4)(sp->reflects ? sp->surf.base : (float3)(0.0f), 1.0f);
    if (first_hit->normal) first_hit->normal[slot] = (float4)(sp->ns, 1.0f);
    /* t and the view cosine apart: the film multiplies them where it adds them, as a GPU compiler may fuse; a
     * panoramic camera's depth is the distance, as Cycles' */
    float view_cos = CAMERA_IS_PANORAMA(as_int(camera->position.w)) ? 1.0f : dot(ray->direction.xyz,
                                                                                  camera->forward.xyz);
    if (first_hit->depth) first_hit->depth[slot] = (float2)(hit->t, view_cos);
    if (first_hit->position) first_hit->position[slot] = (float4)(sp->p, 1.0f);
    /* a mesh without UVs has a zero tangent (uv2.zw, ng.w): Cycles writes 0 0 0 there, 1 in the third channel
     * where the mesh has a UV map */
    bool has_uv = sp->sh.uv2.z != 0.0f || sp->sh.uv2.w != 0.0f || sp->sh.ng.w != 0.0f;
    if (first_hit->uv) first_hit->uv[slot] = has_uv ? (float4)(sp->uv, 1.0f, 0.0f) : (float4)(0.0f);
    if (first_hit->index)
        first_hit->index[slot] = (float2)(scene->objects[hit->instance].texspace_inv_size.w,
                                          (float)scene->materials[SHADING_MATERIAL(sp->sh)].info.x);
    if (first_hit->mist) first_hit->mist[slot] = 1.0f - mist_at(params, camera, sp->p);
    /* Cryptomatte: the hashes of the object's, its asset's (top parent's) and the material's names */
    if (first_hit->crypto_object_0) first_hit->crypto_object_0[slot] = scene->cryptomatte_instance[hit->instance].x;
    if (first_hit->crypto_asset_0) first_hit->crypto_asset_0[slot] = scene->cryptomatte_instance[hit->instance].y;
    if (first_hit->crypto_material_0)
        first_hit->crypto_material_0[slot] = scene->cryptomatte_material[SHADING_MATERIAL(sp->sh)];
    /* the light passes' colours: the picked closure's, times its weight over its pick probability */
    float3 diffuse = (float3)(0.0f), glossy = (float3)(0.0f), transmission = (float3)(0.0f);
    if (sp->reflects && (first_hit->diffuse_color || first_hit->glossy_color || first_hit->transmission_color)) {
        BsdfVertex bv = bsdf_vertex(&sp->surf, sp->ns, -ray->direction.xyz);
        surface_pass_colors(&sp->surf, &bv, &diffuse, &glossy, &transmission);
    }
    float3 weight = path->throughput.xyz * (sp->closure_scale * sp->opaque_scale);
    if (first_hit->diffuse_color) first_hit->diffuse_color[slot] = (float4)(diffuse * weight, 0.0f);
    if (first_hit->glossy_color) first_hit->glossy_color[slot] = (float4)(glossy * weight, 0.0f);
    if (first_hit->transmission_color) first_hit->transmission_color[slot] = (float4)(transmission * weight, 0.0f);
}

/* Next-event estimation: one light sample (the light tree or the distant group, chosen at p), its contribution
 * weighed by MIS against the bounce that could find the same light. Returns whether a shadow ray was written:
 * *shadow the ray (it stops short of the sampled point as seen from its offset origin), *contribution what
 * reaches the path if it is unoccluded (rgb) and the sampled emitter's Light Group (w, -1: none). */
inline bool next_event_estimation(__global const RenderParams *params, __global const Camera *camera,
                                  const SceneBuffers *scene, const PathState *path, const ShadingPoint *sp,
                                  const BsdfVertex *bv, float3 throughput, float4 receiver, int group, uint4 *rng,
                                  Ray *shadow, float4 *contribution)
{
    if (params->emitter_count <= 0) return false;
    float3 p = sp->p, ns = sp->ns, ng = sp->ng;
    /* The light is chosen at p; a bounce that finds it recomputes the choice at its ray's origin, p moved
     * off the surface by a few ulps (offset_ray_origin), which changes the probability by as little. */
    float pick;
    int chosen_emitter = choose_emitter(params, scene->light_tree, scene->emitter_cdf, p, receiver, rng_uniform(rng),
                                        group, &pick);
    __global const Emitter *em = &scene->emitters[max(chosen_emitter, 0)];
    int kind = chosen_emitter >= 0 ? EMITTER_KIND(*em) : -1;
    float u1 = rng_uniform(rng);
    float u2 = rng_uniform(rng);
    float3 wi = (float3)(0.0f);
    float distance = CLRT_FAR;
    float3 incident = (float3)(0.0f); /* radiance over pdf, MIS weight included; without the cosine */
    float3 f = (float3)(0.0f);        /* the BSDF towards wi */
    bool found = false;
    if (kind == EMITTER_LIGHT || kind == EMITTER_SUN) {
        LightSample ls;
        found = sample_light(&scene->lights[EMITTER_INDEX(*em)], p, u1, u2, &ls);
        wi = ls.wi;
        distance = ls.distance;
        float bsdf_pdf;
        if (found) {
            f = bsdf_eval_at(&sp->surf, bv, ns, wi, &bsdf_pdf);
            /* A light with a size can also be found by the bounce (lights_on_ray): weigh the two; a delta
             * light (no size, pdf 0) only by light sampling. */
            float mis = ls.pdf > 0.0f ? power_heuristic(pick * ls.pdf, bsdf_pdf) : 1.0f;
            incident = ls.weight * (mis / pick);
        }
    } else if (kind >= 0) {
        float dir_pdf = 0.0f;
        float3 radiance;
        if (kind == EMITTER_TRIANGLE) {
            found = sample_emissive_triangle(em, p, u1, u2, &wi, &distance, &dir_pdf);
            radiance = scene->materials[EMITTER_INDEX(*em)].emission.xyz;
        } else { /* EMITTER_WORLD */
            found = sample_world(params, scene->world_cdf, ns, u1, u2, &wi, &dir_pdf);
            radiance = found ? background_radiance(params, camera, scene, path, wi, false) : (float3)(0.0f);
        }
        float light_pdf = pick * dir_pdf;
        if (found) {
            float bsdf_pdf; /* the chance that the bounce finds this emitter in wi: MIS weight */
            f = bsdf_eval_at(&sp->surf, bv, ns, wi, &bsdf_pdf);
            incident = radiance * (power_heuristic(light_pdf, bsdf_pdf) / light_pdf);
        }
    }
    float cos_surface = fabs(dot(ns, wi));
    if (!(found && cos_surface > 0.0f && consistent_side(ns, ng, wi))) return false;
    float3 c = clamp_contribution(params, throughput * f * cos_surface * incident, path->bounce);
    if (!(max3(fabs(c)) > 0.0f)) return false; /* a light of negative strength subtracts: keep its sample */
    float3 so = offset_ray_origin(p, dot(ng, wi) > 0.0f ? ng : -ng);
    /* The shadow ray must stop short of the sampled point as seen from the offset origin, not from p: the
     * offset moves the origin towards the light by up to a few hundred ulps, which for a nearby emitter is more
     * than a relative margin of the distance. For an emissive triangle, measure to its plane along wi (the ray
     * from so meets the plane there, beside the sampled point). */
    float reach = distance;
    if (distance < CLRT_FAR) {
        float3 target = p + wi * distance;
        reach = dot(target - so, wi);
        if (kind == EMITTER_TRIANGLE) {
            float3 ne = cross(em->e1.xyz, em->e2.xyz);
            float along = dot(wi, ne);
            if (along != 0.0f) reach = dot(target - so, ne) / along;
        }
    }
    shadow->origin = (float4)(so, 0.0f);
    shadow->direction = (float4)(wi, reach * (1.0f - 1e-4f));
    *contribution = (float4)(c, (float)EMITTER_LIGHTGROUP(*em));
    return true;
}

#if CLRT_FEATURE_VOLUME
/* --- Participating media (kernels/volume.cl): only in builds for scenes with a volume --- */

/* The distance along origin + t dir at which the ray meets light k, known to lie in (lo, hi]: bisection on
 * hit_light, which reports only whether the ray meets the light before its tmax. */
inline float light_hit_distance(__global const Light *light, float3 origin, float3 dir, float lo, float hi)
{
    float3 L;
    float pdf;
    for (int k = 0; k < 32; ++k) {
        float mid = 0.5f * (lo + hi);
        if (hit_light(light, origin, dir, mid, &L, &pdf)) hi = mid;
        else lo = mid;
    }
    return hi;
}

/* lights_on_ray for the part [t0, t1) of a ray in a medium: each light it passes there, weighed by the weight of
 * reaching it unscattered (medium_pass_weight) relative to `entry`, the throughput where the segment began. */
inline float3 lights_on_volume_ray(__global const RenderParams *params, const SceneBuffers *scene, float3 origin,
                                   float4 receiver, float3 dir, float t0, float t1, float last_pdf,
                                   const Medium *medium, bool in_medium, float3 channel_p, bool sampled)
{
    __global const Light *lights = scene->lights;
    float3 sum = (float3)(0.0f);
    bool camera_ray = !(last_pdf > 0.0f);
    for (int k = 0; k < params->analytic_light_count; ++k) {
        float3 L, L0;
        float pdf, pdf0;
        if (camera_ray && !(LIGHT_FLAGS(lights[k]) & LIGHT_VISIBLE_TO_CAMERA)) continue;
        if (!hit_light(&lights[k], origin, dir, t1, &L, &pdf)) continue;
        if (t0 > 0.0f && hit_light(&lights[k], origin, dir, t0, &L0, &pdf0)) continue; /* an earlier segment's */
        float3 w = (float3)(1.0f);
        if (in_medium) {
            float d = t1 >= CLRT_FAR ? CLRT_FAR : light_hit_distance(&lights[k], origin, dir, t0, t1);
            w = medium_pass_weight(medium, channel_p, sampled, d - t0);
        }
        sum += w * (camera_ray ? L : L * power_heuristic(last_pdf, pdf * emitter_pick_probability(
                                             params, scene->light_tree, scene->emitter_cdf, scene->emitters, k,
                                             origin, receiver)));
    }
    return sum;
}

/* Next-event estimation at a scatter point p of a ray along dir in a medium of anisotropy g: as
 * next_event_estimation with the phase function for the BSDF (no cosine, no side) and no normal for light
 * selection. The world is not light-sampled from a medium (its bounce then weighs 1: PathState.world_pdf 0). */
inline bool volume_next_event(__global const RenderParams *params, const SceneBuffers *scene, const PathState *path,
                              float3 p, float3 dir, float g, float3 throughput, int group, uint4 *rng, Ray *shadow,
                              float3 *contribution)
{
    if (params->emitter_count <= 0) return false;
    float4 receiver = (float4)(0.0f);
    float pick;
    int chosen_emitter = choose_emitter(params, scene->light_tree, scene->emitter_cdf, p, receiver, rng_uniform(rng),
                                        group, &pick);
    __global const Emitter *em = &scene->emitters[max(chosen_emitter, 0)];
    int kind = chosen_emitter >= 0 ? EMITTER_KIND(*em) : -1;
    float u1 = rng_uniform(rng);
    float u2 = rng_uniform(rng);
    float3 wi = (float3)(0.0f);
    float distance = CLRT_FAR;
    float3 incident = (float3)(0.0f);
    float phase = 0.0f;
    bool found = false;
    if (kind == EMITTER_LIGHT || kind == EMITTER_SUN) {
        LightSample ls;
        found = sample_light(&scene->lights[EMITTER_INDEX(*em)], p, u1, u2, &ls);
        if (found) {
            wi = ls.wi;
            distance = ls.distance;
            phase = hg_phase(dot(dir, wi), g);
            float mis = ls.pdf > 0.0f ? power_heuristic(pick * ls.pdf, phase) : 1.0f;
            incident = ls.weight * (mis / pick);
        }
    } else if (kind == EMITTER_TRIANGLE) {
        float dir_pdf = 0.0f;
        found = sample_emissive_triangle(em, p, u1, u2, &wi, &distance, &dir_pdf);
        float light_pdf = pick * dir_pdf;
        if (found && light_pdf > 0.0f) {
            phase = hg_phase(dot(dir, wi), g);
            incident = scene->materials[EMITTER_INDEX(*em)].emission.xyz *
                       (power_heuristic(light_pdf, phase) / light_pdf);
        }
    }
    if (!found) return false;
    float3 c = clamp_contribution(params, throughput * phase * incident, path->bounce);
    if (!(max3(fabs(c)) > 0.0f)) return false;
    /* The shadow ray starts at p itself (no surface to offset from), so the sampled distance is its reach; the
     * surface's next_event_estimation re-measures it only because its origin moves off the surface. */
    shadow->origin = (float4)(p, 0.0f);
    shadow->direction = (float4)(wi, distance * (1.0f - 1e-4f));
    *contribution = c;
    return true;
}
#endif

/* The BSDF-sampled bounce (sampler set 1: lobe, direction, Russian roulette): writes the next ray and updates the
 * path's throughput, MIS pdfs and bounce counts; false ends the path. */
inline bool sample_bounce(__global const RenderParams *params, const SceneBuffers *scene, PathState *path,
                          const ShadingPoint *sp, const BsdfVertex *bv, float3 throughput, float4 receiver,
                          float local_share, uint4 *rng, Ray *next)
{
    float3 ns = sp->ns, ng = sp->ng;
    sampler_begin_bounce(rng, path->bounce, 4);
    float u0 = rng_uniform(rng);
    float u1 = rng_uniform(rng);
    float u2 = rng_uniform(rng);
    float3 wi, weight;
    float bsdf_pdf;
    int lobe;
    bool sharp;
    bool alive = bsdf_sample_at(&sp->surf, bv, ns, u0, u1, u2, &wi, &weight, &bsdf_pdf, &lobe, &sharp);
    alive = alive && consistent_side(ns, ng, wi); /* a shading normal can point below the true surface */
    throughput *= weight;
    if (alive && path->bounce + 1 >= params->rr_start_bounce) {
        /* Russian roulette as Cycles (path_state_continuation_probability): survival on the square root of the
         * throughput, from the ray after the second bounce (rr_start_bounce 2: Cycles' Min Bounces 0 plus the one
         * it adds internally). Clamped light depends on these odds (a survivor's throughput is divided by them),
         * so Light Paths > Clamping matches Cycles only with the same roulette (tests/blender/test_light_paths). */
        float survive = fmin(sqrt(max3(throughput)), 1.0f);
        alive = rng_uniform(rng) < survive;
        throughput /= survive;
    }
    if (!alive) return false;
    next->origin = (float4)(offset_ray_origin(sp->p, dot(ng, wi) > 0.0f ? ng : -ng), 0.0f);
    next->direction = (float4)(wi, CLRT_FAR);
    path->throughput = (float4)(throughput, bsdf_pdf);
    path->light_normal = receiver;
    path->world_pdf = (1.0f - local_share) * params->world.w * world_direction_pdf(params, scene->world_cdf, ns, wi);
    if (params->transparent_glass >= 0.0f) { /* Film > Transparent Glass: still only smooth enough refractions */
        /* (CLRT's smoothest lobe has GGX_MIN_ALPHA: a threshold of 0 keeps smooth glass transparent, as Cycles') */
        bool glass = lobe == LOBE_TRANSMISSION && sp->surf.alpha <= fmax(params->transparent_glass, GGX_MIN_ALPHA) &&
                     (path->bounce == 0 || (path->flags & PATH_THROUGH_GLASS));
        path->flags = glass ? (path->flags | PATH_THROUGH_GLASS) : (path->flags & ~PATH_THROUGH_GLASS);
    }
    path->bounce += 1;
    record_bounce(path, sharp ? FLT_MAX : bsdf_pdf, lobe);
    path->last_bounce = lobe | (sharp ? LAST_BOUNCE_SINGULAR : 0);
    if (lobe == LOBE_DIFFUSE) path->lobe_bounces.x += 1;
    else if (lobe == LOBE_GLOSSY) path->lobe_bounces.y += 1;
    else path->lobe_bounces.z += 1;
    return true;
}

#if CLRT_FEATURE_VOLUME
/* Where a segment's direct light is sampled, and with what throughput (xyz; w its distance along the ray): one
 * sample of the mixture of distance sampling and equiangular sampling towards a local light, as Cycles' volume
 * MIS (each strategy with probability 1/2, its weight 2 x the power heuristic). The direct estimate is made only
 * where the path scatters on the segment (its shadow ray uses the slot the vertex owns; a path that passes on to
 * a surface needs it there), so it is divided by the probability of scattering on it, P_s: distance sampling's
 * point, given a scatter, has the density p_d(t) / P_s, and its estimate is the scatter's own (throughput
 * `scattered`, entry x sigma_s T / p_d) x 2 w; equiangular's is entry x sigma_s T(t) / (p_eq(t) P_s) x 2 w. The
 * light aimed at is drawn from the segment's start (choose_emitter); lights without a position (suns, emissive
 * triangles, none) leave distance sampling alone (weight 1). Either way the light sample itself is
 * volume_next_event's, which picks its own light, so the estimate stays unbiased for every light. */
inline float4 volume_direct_point(__global const RenderParams *params, const SceneBuffers *scene, const Ray *ray,
                                  float t0, float t1, float t_scatter, const Medium *medium, float3 channel_p,
                                  float3 entry, float3 scattered, float3 u)
{
    float4 direct = (float4)(scattered, t_scatter);
    if (params->analytic_light_count <= 0) return direct;
    float3 dir = ray->direction.xyz;
    float3 o = ray->origin.xyz + t0 * dir;
    float pick;
    int e = choose_emitter(params, scene->light_tree, scene->emitter_cdf, o, (float4)(0.0f), u.x,
                           params->split_light_groups ? LIGHT_GROUP_LOCAL : LIGHT_GROUPS_MIXED, &pick);
    if (e < 0 || EMITTER_KIND(scene->emitters[e]) != EMITTER_LIGHT) return direct;
    float3 c = scene->lights[EMITTER_INDEX(scene->emitters[e])].position.xyz;
    float length = t1 - t0;
    float4 eq;
    if (!equiangular_setup(o, dir, c, length, &eq)) return direct;
    float P_s = length >= CLRT_FAR ? 1.0f : 1.0f - dot(channel_p, medium_transmittance(medium, length));
    if (!(P_s > 0.0f)) return direct;
    if (u.y < 0.5f) { /* distance sampling's point: the scatter itself */
        float s = t_scatter - t0;
        float w = power_heuristic(medium_scatter_pdf(medium, channel_p, s) / P_s, equiangular_pdf(eq, s));
        direct.xyz = scattered * (2.0f * w);
        return direct;
    }
    float s = clamp(equiangular_sample(eq, u.z), 0.0f, fmin(length, CLRT_FAR));
    float p_eq = equiangular_pdf(eq, s);
    if (!(p_eq > 0.0f)) return (float4)(0.0f, 0.0f, 0.0f, t_scatter);
    float w = power_heuristic(p_eq, medium_scatter_pdf(medium, channel_p, s) / P_s);
    direct.xyz = entry * medium->sigma_s * medium_transmittance(medium, s) * (2.0f * w / (p_eq * P_s));
    direct.w = t0 + s;
    return direct;
}

/* A scatter event at distance t along the ray in a medium of anisotropy g, as a path vertex: one light sample (two
 * with split light groups: shadow[0..1], c their contributions, *shadows how many) with the phase function, taken
 * at the distance direct.w along the ray with the throughput direct.xyz (volume_direct_point), then a
 * phase-sampled bounce from t into *next (a bounce and a volume bounce, Light Paths > Volume); false ends the
 * path. */
inline bool volume_scatter(__global const RenderParams *params, const SceneBuffers *scene, PathState *path,
                           const Ray *ray, float t, float g, uint4 *rng, Ray *shadow, float3 *c, int *shadows,
                           Ray *next, float4 direct)
{
    float3 dir = normalize(ray->direction.xyz);
    float3 p = ray->origin.xyz + t * ray->direction.xyz;
    float3 throughput = path->throughput.xyz;
    float3 pd = ray->origin.xyz + direct.w * ray->direction.xyz; /* where the light sample is taken */
    if (path->bounce == 0) path->flags |= PATH_PRIMARY_HIT; /* the film's alpha: the medium stands in front */
    sampler_begin_bounce(rng, path->bounce, 0);
    (void)rng_uniform(rng); /* the closure pick's number: a medium has one phase function */
    int split = params->split_light_groups;
    *shadows = 0;
    if (volume_next_event(params, scene, path, pd, dir, g, direct.xyz, split ? LIGHT_GROUP_LOCAL : LIGHT_GROUPS_MIXED,
                          rng, &shadow[0], &c[0]))
        *shadows = 1;
    if (split) {
        sampler_begin_second_light(rng, path->bounce);
        if (volume_next_event(params, scene, path, pd, dir, g, direct.xyz, LIGHT_GROUP_DISTANT, rng,
                              &shadow[*shadows], &c[*shadows]))
            *shadows += 1;
    }
    sampler_begin_bounce(rng, path->bounce, 4);
    (void)rng_uniform(rng); /* the lobe's number */
    float u1 = rng_uniform(rng);
    float u2 = rng_uniform(rng);
    float pdf;
    float3 wi = hg_sample(dir, g, u1, u2, &pdf); /* sampled exactly: phase / pdf = 1 */
    if (path->bounce + 1 >= params->rr_start_bounce) {
        float survive = fmin(sqrt(max3(throughput)), 1.0f);
        if (!(rng_uniform(rng) < survive)) return false;
        throughput /= survive;
    }
    if (!(pdf > 0.0f)) return false;
    next->origin = (float4)(p, 0.0f);
    next->direction = (float4)(wi, CLRT_FAR);
    path->throughput = (float4)(throughput, pdf);
    path->light_normal = (float4)(0.0f);
    path->world_pdf = 0.0f;
    path->flags &= ~PATH_THROUGH_GLASS; /* a scatter is no refraction (Transparent Glass) */
    path->bounce += 1;
    path->volume_bounces += 1;
    record_bounce(path, pdf, -1);
    path->last_bounce = 3; /* not diffuse, glossy or transmission (Light Path node) */
    return true;
}
#endif

#if CLRT_FEATURE_SUBSURFACE
/* Subsurface scattering at a shading point whose surface has a Subsurface Weight w (kernels/subsurface.cl): with
 * probability p = w x the diffuse strategy's, the path walks inside the mesh and the shading point becomes the
 * walk's exit (a white Lambertian surface there, *view the direction it is seen from, *weight the diffuse base's
 * weight w k_diffuse over p times the walk's); otherwise the BSDF keeps 1 - w of its diffuse base and *weight is
 * 1 / (1 - p). One choice between the two estimators, as a closure pick, so the image is their weighted sum. After
 * a diffuse bounce the share scatters as the diffuse base (Cycles: a BSSRDF after a diffuse ancestor is diffuse),
 * and so it does where a channel's mean free path is below SUBSURFACE_MIN_RADIUS (Cycles: that channel alone; the
 * export warns).
 * False: the walk did not come out (the path ends). */
inline bool subsurface_choose(const SceneBuffers *scene, const PathState *path, ShadingPoint *sp, const Hit *hit,
                              const uint4 *rng, float time, float3 *view, float3 *weight)
{
    Surface *s = &sp->surf;
    *weight = (float3)(1.0f);
    float3 r = s->subsurface_radius;
    if (!(s->subsurface > 0.0f) || path->lobe_bounces.x > 0 || !(fmin(r.x, fmin(r.y, r.z)) >= SUBSURFACE_MIN_RADIUS))
        return true;
    float3 wo = *view;
    BsdfVertex bv = bsdf_vertex(s, sp->ns, wo);
    Lobes l = bv.lobes;
    float p = s->subsurface * l.p_diffuse;
    uint4 srng = *rng;
    sampler_begin_subsurface(&srng, path->bounce);
    if (!(rng_uniform(&srng) < p)) {
        s->diffuse_share = 1.0f - s->subsurface;
        *weight = (float3)(1.0f / (1.0f - p));
        return true;
    }
    float3 k_diffuse = (float3)(l.dielectric * l.layer_below);
    if (l.tinted) k_diffuse *= l.below_tint;
    float3 entry_weight = k_diffuse * (s->subsurface / p);
    float u1 = rng_uniform(&srng);
    float u2 = rng_uniform(&srng);
    float3 d;
    if (!subsurface_entry(s, sp->ns, wo, u1, u2, &d) || !(dot(sp->ng, d) < 0.0f)) return false;
    Instance inst = instance_for_time(scene->instances, scene->motion, hit->instance, time);
    SubsurfaceExit walk;
    if (!subsurface_walk(scene, hit->instance, &inst, sp->p, sp->ng, d, s, path->throughput.xyz * entry_weight,
                         &srng, &walk))
        return false;
    Hit exit = walk.hit;
    float3 out = walk.dir;
    float handedness;
    sp->sh = hit_shading(scene->shading, &inst, scene->material_slots, &exit, &handedness);
    float b = 1.0f - exit.u - exit.v;
    float3 ns = b * sp->sh.n0.xyz + exit.u * sp->sh.n1.xyz + exit.v * sp->sh.n2.xyz;
    float3 ng = sp->sh.ng.xyz;
    ns = dot(ns, ns) > 0.0f ? normalize(ns) : ng;
    if (dot(ng, out) < 0.0f) ng = -ng; /* both normals face the outside, where the walk leaves */
    if (dot(ns, ng) < 0.0f) ns = -ns;
    sp->p = walk.origin + exit.t * out;
    sp->ns = ns;
    sp->ng = ng;
    sp->uv = triangle_uv(&scene->shading[exit.prim], exit.u, exit.v);
    subsurface_exit_surface(s);
    *view = out;
    *weight = entry_weight * walk.weight;
    return true;
}
#endif

/* A shadow ray's split into the light passes (shadow entry s of slot `slot`), which trace_shadow_rays adds if it
 * reaches its light: at the first hit by the BSDF's shares towards the light (direct light), later by the
 * first bounce's (indirect); and its light's Light Group `group` (-1: none). */
inline void light_pass_shadow(const LightPasses *light, int slot, int s, const PathState *path,
                              const ShadingPoint *sp, const BsdfVertex *bv, float3 wi, float3 c, int group)
{
    if (!light_passes_held(light)) return;
    float3 diffuse, glossy;
    if (path->bounce == 0) {
        float pdf;
        bsdf_pass_shares(&sp->surf, bv, sp->ns, wi, bsdf_eval_at(&sp->surf, bv, sp->ns, wi, &pdf), &diffuse,
                         &glossy);
    } else {
        diffuse = light->light_diffuse_weight[slot].xyz;
        glossy = light->light_glossy_weight[slot].xyz;
    }
    light->shadow_light_diffuse[s] = (float4)(c * diffuse, path->bounce == 0 ? 1.0f : 0.0f);
    /* w: its light's Light Group + 1 (0: none), which trace_shadow_rays adds it to */
    light->shadow_light_glossy[s] = (float4)(c * glossy, (float)(group + 1));
#if CLRT_FEATURE_VOLUME
    /* w -1: a path whose first vertex scattered in a medium, Volume Indirect (film.cl) */
    if (path->bounce > 0 && light->light_diffuse_weight[slot].w < 0.0f) light->shadow_light_diffuse[s].w = -1.0f;
#endif
}

/* The shade stage: for every live path, the light it passed (analytic lights with a size), the world if it
 * escaped, else what its hit emits, the first hit's passes, one shadow ray (next-event estimation) and the next
 * ray or the end of the path. */
__kernel void shade(SHADE_PARAMS)
{
    int i = work_item_slot(work_list, work_count); /* a live path's slot (work_list.cl) */
    if (i < 0) return;
    SCENE_BUFFERS(scene);

    PathState path = paths[i];
    Ray ray = rays[i];
    Hit hit = hits[i];
    float3 dir = ray.direction.xyz;
    float last_pdf = path.throughput.w; /* of the bounce that made this ray; 0 for camera rays */
    LIGHT_PASSES(light); /* generated (kernel_interface.h): null pointers where the render holds no light pass */
    if (path.bounce == 0 && light_passes_held(&light)) light_pass_clear(&light, i);
    if (path.bounce == 0) { /* no AO ray pending unless this shade makes one (write_first_hit_passes) */
        FIRST_HIT_PASSES(first_hit);
        if (first_hit.ao) ao_rays[i].direction.w = 0.0f;
    }
#if CLRT_FEATURE_VOLUME
    /* The ray's segment in its medium, from its start (origin.w: a ray that passed a volume boundary keeps its
     * vertex as origin, for MIS, and starts past the boundary) to the hit: a free-flight distance, and a scatter
     * there becomes this bounce's vertex (volume_scatter). */
    {
        float t0 = ray.origin.w;
        float t1 = hit.prim < 0 ? CLRT_FAR : hit.t;
        Medium medium = medium_at(scene.volumes, path.medium);
        bool in_medium = medium_present(&medium);
        float3 entry = path.throughput.xyz;
        float3 channel_p = (float3)(1.0f / 3.0f);
        bool sampled = false, scatters = false;
        float t_scatter = t1;
        float3 u_direct = (float3)(0.0f); /* the direct light's: equiangular light pick, strategy, distance */
        if (in_medium) {
            sampled = max3(medium.sigma_s) > 0.0f && !past_bounce_limits(params, &path);
            float3 weight;
            if (sampled) {
                uint4 vrng = rng_states[i];
                sampler_begin_volume(&vrng, path.bounce, as_uint(t0));
                float uc = rng_uniform(&vrng);
                float ud = rng_uniform(&vrng);
                u_direct.x = rng_uniform(&vrng);
                u_direct.y = rng_uniform(&vrng);
                u_direct.z = rng_uniform(&vrng);
                rng_states[i] = vrng;
                channel_p = medium_channel_probabilities(&medium, entry);
                float ts;
                scatters = medium_sample_distance(&medium, t1 - t0, channel_p, uc, ud, &ts, &weight);
                t_scatter = t0 + ts;
            } else {
                weight = medium_transmittance(&medium, t1 - t0); /* scattering past the limits: absorption */
            }
            path.throughput.xyz = entry * weight;
        }
        if (max3(fabs(medium.emission)) > 0.0f) { /* emitted along the whole segment (medium_emission) */
            float3 c = clamp_contribution(params, entry * medium_emission(&medium, t1 - t0), path.bounce - 1);
            path.radiance.xyz += c;
            light_pass_found(&light, i, path.bounce, c, false, -1); /* in no Light Group (unsupported.py) */
        }
        if (params->analytic_light_count > 0) {
            float3 L = lights_on_volume_ray(params, &scene, ray.origin.xyz, path.light_normal, dir, t0,
                                            scatters ? t_scatter : t1, last_pdf, &medium, in_medium, channel_p,
                                            sampled);
            float3 c = clamp_contribution(params, entry * L, path.bounce - 1);
            path.radiance.xyz += c;
            light_pass_found(&light, i, path.bounce, c, false, -1); /* in no Light Group (unsupported.py) */
        }
        if (scatters) {
            uint4 rng = rng_states[i];
            if (path.bounce == 0 && light_passes_held(&light)) { /* a volume path: in no surface light pass */
                light.light_diffuse_weight[i] = (float4)(0.0f, 0.0f, 0.0f, -1.0f);
                light.light_glossy_weight[i] = (float4)(0.0f);
            }
            Ray shadow[2], next;
            float3 c[2];
            int shadows;
            int vertex_bounce = path.bounce;
            float4 direct = volume_direct_point(params, &scene, &ray, t0, t1, t_scatter, &medium, channel_p, entry,
                                                path.throughput.xyz, u_direct);
            bool alive = volume_scatter(params, &scene, &path, &ray, t_scatter, medium.g, &rng, shadow, c, &shadows,
                                        &next, direct);
            for (int k = 0; k < shadows; ++k) { /* slot i, then i + slot_count (film.cl) */
                int s = i + k * params->slot_count;
                shadow_rays[s] = shadow[k];
                shadow_samples[s].contribution = (float4)(c[k], k == 0 ? (float)shadows : 0.0f);
                if (light_passes_held(&light)) {
                    /* as a surface's indirect light sample: split by the first bounce's shares; a path whose first
                     * vertex scattered in a medium is in no surface light pass but Volume Direct (w -2: this is that
                     * vertex) or Volume Indirect (w -1; film.cl) */
                    float4 dw = vertex_bounce == 0 ? (float4)(0.0f, 0.0f, 0.0f, -1.0f) : light.light_diffuse_weight[i];
                    light.shadow_light_diffuse[s] = (float4)(c[k] * dw.xyz, vertex_bounce == 0 ? -2.0f :
                                                                           dw.w < 0.0f ? -1.0f : 0.0f);
                    light.shadow_light_glossy[s] = (float4)(vertex_bounce == 0 ? (float3)(0.0f) :
                                                            c[k] * light.light_glossy_weight[i].xyz, 0.0f);
                }
            }
            if (shadows > 0) shadow_active[i] = 1;
            if (alive) rays[i] = next;
            if (!alive) {
                path.flags &= ~PATH_ALIVE;
                active[i] = 0;
            }
            rng_states[i] = rng;
            paths[i] = path;
            return;
        }
        if (hit.prim >= 0) { /* a volume-only material's boundary: pass it, entering or leaving its medium */
            float handedness;
            Instance inst = instance_for_time(scene.instances, scene.motion, hit.instance, ray_time[i]);
            TriangleShading sh = hit_shading(scene.shading, &inst, scene.material_slots, &hit, &handedness);
#if CLRT_FEATURE_ROUND
            if (inst.info.z & INSTANCE_ROUND) sh.ng.xyz = round_hit_normal(&inst, &hit); /* which side it crosses */
#endif
            int material = SHADING_MATERIAL(sh);
            int flags = scene.materials[material].info.y;
            if (flags & MATERIAL_VOLUME_BOUNDARY) {
                bool entering = dot(sh.ng.xyz, dir) < 0.0f;
                path.medium = entering && (flags & MATERIAL_VOLUME) ? material + 1 : 0;
                ray.origin.w = hit.t + fmax(1e-5f * hit.t, 1e-6f);
                ray.direction.w = CLRT_FAR;
                rays[i] = ray;
                paths[i] = path;
                return;
            }
        }
    }
#else
    if (params->analytic_light_count > 0) {
        float3 L = lights_on_ray(params, &scene, ray.origin.xyz, path.light_normal, dir,
                                 hit.prim < 0 ? CLRT_FAR : hit.t, last_pdf);
        float3 c = clamp_contribution(params, path.throughput.xyz * L, path.bounce - 1);
        path.radiance.xyz += c;
        light_pass_found(&light, i, path.bounce, c, false, -1); /* by Light Group below */
        if (params->lightgroups && light_passes_held(&light))
            lightgroup_lights_on_ray(params, &scene, &light, i, ray.origin.xyz, path.light_normal, dir,
                                     hit.prim < 0 ? CLRT_FAR : hit.t, last_pdf, path.throughput.xyz, c);
    }
#endif
    if (hit.prim < 0) { /* escaped to the world */
        shade_escaped(params, camera, &scene, &light, i, &path, dir, last_pdf);
        active[i] = 0;
        paths[i] = path;
        return;
    }

    uint4 rng = rng_states[i];
    ShadingPoint sp = shading_point(params, camera, &scene, &path, &ray, &hit, &rng, ray_time[i]);
    if (sp.holdout > 0.0f) { /* a camera ray's Holdout: the film's alpha loses it (film.cl), Combined gets none */
        path.radiance.w = sp.holdout * ((path.throughput.x + path.throughput.y + path.throughput.z) / 3.0f);
        if (sp.holdout >= 1.0f) { /* all held out: no light, no data passes, the path ends, as Cycles */
            path.flags &= ~PATH_ALIVE;
            active[i] = 0;
            rng_states[i] = rng;
            paths[i] = path;
            return;
        }
    }
    bool past_last_bounce = past_bounce_limits(params, &path);
    add_emission(params, &scene, &light, i, &path, &sp, &ray, &hit, last_pdf);
    if (path.bounce == 0) {
        FIRST_HIT_PASSES(first_hit); /* generated: every first_hit_* parameter (kernels/kernel_interface.h) */
        write_first_hit_passes(params, camera, &scene, &first_hit, i, &path, &sp, &ray, &hit, ao_rays, rng);
    }

    bool alive = !(past_last_bounce || !sp.reflects); /* else the ray only looked for emission, or nothing
                                                         scatters here */
    float3 view = -dir; /* where the vertex is seen from */
#if CLRT_FEATURE_SUBSURFACE
    float3 subsurface_weight = (float3)(1.0f);
    if (alive) alive = subsurface_choose(&scene, &path, &sp, &hit, &rng, ray_time[i], &view, &subsurface_weight);
#endif
    if (alive) {
        float3 throughput = path.throughput.xyz * (sp.closure_scale * sp.opaque_scale);
#if CLRT_FEATURE_SUBSURFACE
        throughput *= subsurface_weight;
#endif
        BsdfVertex bv = bsdf_vertex(&sp.surf, sp.ns, view); /* what its light samples and bounce share */
        float4 receiver = (float4)(sp.ns, surface_transmits(&sp.surf) ? 1.0f : 0.0f);
        /* With split groups a bounce that reaches the world was the world's group's own choice. */
        float local_share = params->split_light_groups ? 0.0f : local_light_share(params, light_tree, sp.p, receiver);
        Ray shadow;
        float4 c; /* rgb the light sample's contribution, w its Light Group */
        int split = params->split_light_groups;
        int shadows = 0; /* this vertex's shadow rays: slot i, then slot i + slot_count (film.cl) */
        if (next_event_estimation(params, camera, &scene, &path, &sp, &bv, throughput, receiver,
                                  split ? LIGHT_GROUP_LOCAL : LIGHT_GROUPS_MIXED, &rng, &shadow, &c)) {
            shadow_rays[i] = shadow;
            shadow_samples[i].contribution = (float4)(c.xyz, 1.0f);
            light_pass_shadow(&light, i, i, &path, &sp, &bv, shadow.direction.xyz, c.xyz, (int)c.w);
            shadows = 1;
        }
        if (split) {
            sampler_begin_second_light(&rng, path.bounce);
            if (next_event_estimation(params, camera, &scene, &path, &sp, &bv, throughput, receiver,
                                      LIGHT_GROUP_DISTANT, &rng, &shadow, &c)) {
                int s = i + shadows * params->slot_count;
                shadow_rays[s] = shadow;
                shadow_samples[s].contribution = (float4)(c.xyz, 0.0f);
                light_pass_shadow(&light, i, s, &path, &sp, &bv, shadow.direction.xyz, c.xyz, (int)c.w);
                shadows += 1;
            }
        }
        if (shadows > 0) {
            shadow_samples[i].contribution.w = (float)shadows;
            shadow_active[i] = 1;
        }
        Ray next;
        alive = sample_bounce(params, &scene, &path, &sp, &bv, throughput, receiver, local_share, &rng, &next);
        if (alive) rays[i] = next;
        if (alive && path.bounce == 1 && light_passes_held(&light)) { /* the first bounce: keep its split */
            float pdf;
            float3 wi = next.direction.xyz;
            float3 diffuse, glossy;
            bsdf_pass_shares(&sp.surf, &bv, sp.ns, wi, bsdf_eval_at(&sp.surf, &bv, sp.ns, wi, &pdf), &diffuse,
                             &glossy);
            light.light_diffuse_weight[i] = (float4)(diffuse, 0.0f);
            light.light_glossy_weight[i] = (float4)(glossy, 0.0f);
        }
    }
    if (!alive) {
        path.flags &= ~PATH_ALIVE;
        active[i] = 0;
    }
    rng_states[i] = rng;
    paths[i] = path;
}

#endif
