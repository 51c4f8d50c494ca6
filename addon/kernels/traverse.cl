/* Two-level BVH traversal (core/scene_bvh.py): the top-level BVH over instances in world space, then, in each
 * instance a ray's box test reaches, the instance's mesh BVH with the ray moved into object space. Closest hit and
 * any hit; fixed-size stacks at both levels (TLAS_STACK_SIZE and BVH_STACK_SIZE, the deepest mesh BVH, both from
 * the real depths, set by the host with -D); nearer child first at both levels. */
#ifndef CLRT_TRAVERSE_CL
#define CLRT_TRAVERSE_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "kernel_interface.h" /* generated: the kernels' parameters (core/kernel_interface.py) */
#include "material.cl"
#include "instance.cl"
#include "work_list.cl"
#include "round.cl"

#ifndef BVH_STACK_SIZE
#error "BVH_STACK_SIZE must be defined by the host from the BVH depth"
#endif
#ifndef TLAS_STACK_SIZE
#error "TLAS_STACK_SIZE must be defined by the host from the top-level BVH depth"
#endif

/* 1/d with zero components replaced by a huge finite value, so that slab tests never compute 0 * inf. */
HOT_INLINE float3 safe_inverse(float3 d)
{
    const float tiny = 1e-20f;
    float3 s = (float3)(fabs(d.x) < tiny ? copysign(tiny, d.x) : d.x,
                        fabs(d.y) < tiny ? copysign(tiny, d.y) : d.y,
                        fabs(d.z) < tiny ? copysign(tiny, d.z) : d.z);
    return 1.0f / s;
}

/* The slab distances hold no NaN (safe_inverse keeps 1/d finite; corners and origins are finite), so on PoCL plain
 * selects stand in for fmin/fmax, whose NaN rule costs x86 two more instructions each (vcmpunord, blend: a tenth
 * of the closest-hit kernel's samples in perf). Where both compare equal both give the second operand, as PoCL's
 * fmin/fmax do, so the image keeps its bits. GPUs have min/max instructions that follow the NaN rule for free. */
#ifdef CLRT_POCL
#define SLAB_MIN(a, b) ((a) < (b) ? (a) : (b))
#define SLAB_MAX(a, b) ((a) > (b) ? (a) : (b))
#else
#define SLAB_MIN(a, b) fmin(a, b)
#define SLAB_MAX(a, b) fmax(a, b)
#endif

/* Slab test of box [lo, hi] against the ray interval [tmin, tmax]; *t_enter is where the ray enters it. */
HOT_INLINE bool hit_box(float3 org, float3 inv, float3 lo, float3 hi, float tmin, float tmax, float *t_enter)
{
    float3 t0 = (lo - org) * inv;
    float3 t1 = (hi - org) * inv;
    float3 tn = SLAB_MIN(t0, t1);
    float3 tf = SLAB_MAX(t0, t1);
    float enter = SLAB_MAX(SLAB_MAX(tn.x, tn.y), SLAB_MAX(tn.z, tmin));
    float leave = SLAB_MIN(SLAB_MIN(tf.x, tf.y), SLAB_MIN(tf.z, tmax));
    *t_enter = enter;
    return enter <= leave;
}

/* Moller-Trumbore. Written so that NaN (from degenerate triangles) fails every test. */
HOT_INLINE bool hit_triangle(__global const PackedTriangle *tri, float3 org, float3 dir, float tmin, float tmax,
                         float *t, float *u, float *v)
{
    float3 e1 = tri->e1.xyz;
    float3 e2 = tri->e2.xyz;
    float3 p = cross(dir, e2);
    float det = dot(e1, p);
    if (det == 0.0f) return false;
    float inv_det = 1.0f / det;
    float3 s = org - tri->v0.xyz;
    float uu = dot(s, p) * inv_det;
    if (!(uu >= 0.0f && uu <= 1.0f)) return false;
    float3 q = cross(s, e1);
    float vv = dot(dir, q) * inv_det;
    if (!(vv >= 0.0f && uu + vv <= 1.0f)) return false;
    float3 n = tri->plane.xyz;
    float tt = (tri->plane.w - dot(n, org)) / dot(n, dir); /* see PackedTriangle: exact on slivers */
    if (!(tt > tmin && tt < tmax)) return false;
    *t = tt;
    *u = uu;
    *v = vv;
    return true;
}

/* What traversal needs to see through transparent materials (Principled Alpha, Transparent BSDF). */
typedef struct {
    __global const TriangleShading *shading;
    __global const Material *materials;
    __global const Closure *closures;
    __global const TextureInfo *textures;
    __global const float4 *texels;
    __global const int *material_slots;
    int enabled;   /* 0: every triangle is opaque (no material may be transparent) */
    uint seed;     /* this ray's stream of random numbers for stochastic transparency */
} AlphaTest;

/* A uniform float in [0, 1) from two integers (a hash with good avalanche; Jarzynski and Olano's PCG hash). */
HOT_INLINE float hash_uniform(uint a, uint b)
{
    uint s = a * 747796405u + 2891336453u + b * 2654435761u;
    uint w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    w = (w >> 22u) ^ w;
    return (float)(w >> 8) * (1.0f / 16777216.0f);
}

/* Whether a hit on triangle prim of an instance at barycentrics (u, v) stops the ray: always for opaque
 * materials; with probability 1 - transparency otherwise, decided once per ray and triangle. Passing through with
 * probability T and stopping with 1 - T is an unbiased estimate of the alpha blend (the shade kernel divides by
 * 1 - T). */
HOT_INLINE bool hit_is_opaque(const AlphaTest *alpha, __global const PackedTriangle *tri, __global const Instance *inst,
                          int prim, float u, float v)
{
    if (!alpha->enabled) return true;
    __global const TriangleShading *sh = &alpha->shading[prim];
    __global const Material *m = &alpha->materials[instance_material(inst, alpha->material_slots, SHADING_MATERIAL(*sh))];
    if (!(m->closures.z & MATERIAL_MAY_BE_TRANSPARENT)) return true;
    float t = material_transparency(m, alpha->closures, alpha->textures, alpha->texels, triangle_uv(sh, u, v));
    /* Keyed on the triangle's position, not its index, so the decision does not depend on the export's order;
     * and on the instance's placement, so that instances of one mesh decide independently. */
    uint key = as_uint(tri->v0.x) ^ (as_uint(tri->v0.y) * 0x85EBCA6Bu) ^ (as_uint(tri->v0.z) * 0xC2B2AE35u) ^
               (as_uint(tri->e1.x) * 0x27D4EB2Fu) ^ (as_uint(tri->e2.y) * 0x165667B1u);
    if (!(inst->info.z & INSTANCE_IDENTITY))
        key ^= (as_uint(inst->to_world_x.w) * 0x9E3779B1u) ^ (as_uint(inst->to_world_y.w) * 0x7FEB352Du) ^
               (as_uint(inst->to_world_z.w) * 0x846CA68Bu) ^ (as_uint(inst->to_world_x.x) * 0xA3D6B5C1u) ^
               (as_uint(inst->to_world_y.z) * 0x5BD1E995u);
    return hash_uniform(alpha->seed, key) >= t;
}

/* One inner node of either level: test both children's boxes against (tmin, tmax); the nearer hit child becomes
 * *ref and the farther waits on the stack with its entry distance. False when neither box is hit. */
HOT_INLINE bool visit_node(__global const BVHNode *node, float3 org, float3 inv, float tmin, float tmax, int *stack,
                       float *stack_t, int *sp, int *ref)
{
    float t_left, t_right;
    bool left = hit_box(org, inv, node->left_min.xyz, node->left_max.xyz, tmin, tmax, &t_left);
    bool right = hit_box(org, inv, node->right_min.xyz, node->right_max.xyz, tmin, tmax, &t_right);
    int left_ref = as_int(node->left_min.w);
    int right_ref = as_int(node->right_min.w);
    if (left && right) {
        bool left_first = t_left <= t_right;
        stack[*sp] = left_first ? right_ref : left_ref; /* the farther child waits */
        stack_t[*sp] = left_first ? t_right : t_left;
        ++*sp;
        *ref = left_first ? left_ref : right_ref;
        return true;
    }
    if (left || right) {
        *ref = left ? left_ref : right_ref;
        return true;
    }
    return false;
}

/* Pop the next subtree that still starts before the closest hit so far (tmax) into *ref; false when none is left. */
HOT_INLINE bool pop_subtree(const int *stack, const float *stack_t, int *sp, float tmax, int *ref)
{
    do {
        if (*sp == 0) return false;
        --*sp;
    } while (stack_t[*sp] > tmax);
    *ref = stack[*sp];
    return true;
}

/* The closest hit in one mesh BVH from node `root`, with the ray (org, dir) in the mesh's space, against
 * hit->t; returns whether it found one (with any_hit, it stops at the first). */
HOT_INLINE bool trace_mesh(__global const BVHNode *nodes, __global const PackedTriangle *tris, int root, float3 org,
                       float3 dir, float tmin, bool any_hit, const AlphaTest *alpha, __global const Instance *inst,
                       int instance, Hit *hit)
{
    float3 inv = safe_inverse(dir);
    int stack[BVH_STACK_SIZE];
    float stack_t[BVH_STACK_SIZE];
    int sp = 0;
    int ref = root;
    bool found = false;
    for (;;) {
        if (IS_LEAF(ref)) {
            int first = LEAF_FIRST(ref);
            int count = LEAF_COUNT(ref);
#if CLRT_FEATURE_ROUND
            if (inst->info.z & INSTANCE_ROUND) { /* round primitives (kernels/round.cl); their normal rides in the hit */
                for (int k = 0; k < count; ++k) {
                    __global const PackedTriangle *rec = &tris[first + k];
                    float t, u;
                    float3 n;
                    if (hit_round(rec, org, dir, tmin, hit->t, &t, &u, &n)) {
                        int prim = as_int(rec->v0.w);
                        if (!hit_is_opaque(alpha, rec, inst, prim, 0.0f, 0.0f)) continue;
                        hit->t = t;
                        hit->u = u;
                        hit->v = 0.0f;
                        hit->prim = prim;
                        hit->instance = instance;
                        hit->pad0 = as_int(n.x);
                        hit->pad1 = as_int(n.y);
                        hit->pad2 = as_int(n.z);
                        found = true;
                        if (any_hit) return true;
                    }
                }
                if (!pop_subtree(stack, stack_t, &sp, hit->t, &ref)) return found;
                continue;
            }
#endif
            for (int k = 0; k < count; ++k) {
                __global const PackedTriangle *tri = &tris[first + k];
                float t, u, v;
                if (hit_triangle(tri, org, dir, tmin, hit->t, &t, &u, &v)) {
                    int prim = as_int(tri->v0.w);
                    if (!hit_is_opaque(alpha, tri, inst, prim, u, v)) continue;
                    hit->t = t;
                    hit->u = u;
                    hit->v = v;
                    hit->prim = prim;
                    hit->instance = instance;
                    found = true;
                    if (any_hit) return true;
                }
            }
        } else if (visit_node(&nodes[ref], org, inv, tmin, hit->t, stack, stack_t, &sp, &ref)) {
            continue;
        }
        if (!pop_subtree(stack, stack_t, &sp, hit->t, &ref)) return found;
    }
}

/* The closest hit in (tmin, tmax) among the instances of the scene's two-level BVH that rays of kind ray_mask
 * (INSTANCE_VISIBLE_*) see, or prim = -1. With any_hit, stops at the first hit found. `time` in [0, 1] is the
 * ray's time in the shutter: a moving instance (INSTANCE_MOTION) is met where it is then (its TLAS box encloses
 * its whole motion, core/motion.py); the alpha test keys on the stored record. */
HOT_INLINE Hit trace_ray(const SceneBuffers *scene, float3 org, float3 dir, float tmin, float tmax, int ray_mask,
                         bool any_hit, const AlphaTest *alpha, float time)
{
    __global const BVHNode *tlas = scene->tlas, *nodes = scene->nodes;
    __global const Instance *instances = scene->instances;
    __global const PackedTriangle *tris = scene->tris;
    int instance_count = scene->instance_count, tlas_root = scene->tlas_root;
    Hit hit;
    hit.t = tmax;
    hit.u = 0.0f;
    hit.v = 0.0f;
    hit.prim = -1;
    hit.instance = -1;
    if (instance_count == 0) return hit;
    float3 inv = safe_inverse(dir);
    int stack[TLAS_STACK_SIZE];
    float stack_t[TLAS_STACK_SIZE];
    int sp = 0;
    int ref = tlas_root;
    for (;;) {
        if (IS_LEAF(ref)) {
            int first = LEAF_FIRST(ref);
            int count = LEAF_COUNT(ref);
            for (int k = 0; k < count; ++k) {
                __global const Instance *inst = &instances[first + k];
                int flags = inst->info.z;
                if (!(flags & ray_mask)) continue;
                bool found;
                if (flags & INSTANCE_IDENTITY) {
                    found = trace_mesh(nodes, tris, inst->info.x, org, dir, tmin, any_hit, alpha, inst, first + k,
                                       &hit);
                } else if (!CLRT_FEATURE_MOTION || !(flags & INSTANCE_MOTION)) {
                    found = trace_mesh(nodes, tris, inst->info.x, instance_point_to_object(inst, org),
                                       instance_vector_to_object(inst, dir), tmin, any_hit, alpha, inst, first + k,
                                       &hit);
                } else {
                    Instance moved = instance_at_time(inst, scene->motion, time);
                    found = trace_mesh(nodes, tris, inst->info.x, instance_point_to_object_p(&moved, org),
                                       instance_vector_to_object_p(&moved, dir), tmin, any_hit, alpha, inst,
                                       first + k, &hit);
                }
                if (found && any_hit) return hit;
            }
        } else if (visit_node(&tlas[ref], org, inv, tmin, hit.t, stack, stack_t, &sp, &ref)) {
            continue;
        }
        if (!pop_subtree(stack, stack_t, &sp, hit.t, &ref)) return hit;
    }
}

/* The alpha test of a ray that sees every triangle as opaque (a subsurface walk inside its mesh): the scene's
 * shading tables, the test off. */
HOT_INLINE AlphaTest opaque_alpha_test(const SceneBuffers *scene)
{
    AlphaTest a;
    a.shading = scene->shading;
    a.materials = scene->materials;
    a.closures = scene->closures;
    a.textures = scene->textures;
    a.texels = scene->texels;
    a.material_slots = scene->material_slots;
    a.enabled = 0;
    a.seed = 0u;
    return a;
}

/* The alpha test of slot `slot`'s ray (`group` 1: its second shadow ray). alpha_seed is the launch's seed for the
 * wave's first sample; a slot of a later sample of the wave (slot / sample_slots) moves it by that sample's number,
 * and the ray is keyed on its place within its sample, so each ray draws the numbers it would draw in a wave of
 * one sample. */
HOT_INLINE AlphaTest alpha_test(const SceneBuffers *scene, uint alpha_seed, __global const uint *wave_samples,
                                int sample_slots, int slot, int group)
{
    AlphaTest a = opaque_alpha_test(scene);
    a.enabled = scene->has_transparency;
    if (a.enabled) {
        int sub = slot / sample_slots;
        uint seed = alpha_seed + (wave_samples[sub] - wave_samples[0]) * ALPHA_SEED_SAMPLE_STRIDE;
        int ray = slot - sub * sample_slots + group * sample_slots;
        a.seed = seed ^ ((uint)ray * 0x9E3779B9u);
    }
    return a;
}

/* Closest hit for every listed ray (work_list.cl): camera, bounce and test rays all come through here; ray_mask
 * says which kind they are (INSTANCE_VISIBLE_CAMERA or _BOUNCE). */
__kernel void intersect_closest(INTERSECT_CLOSEST_PARAMS)
{
    int i = work_item_slot(work_list, work_count);
    if (i < 0) return;
    SCENE_BUFFERS(scene);
    Ray r = rays[i];
    AlphaTest alpha = alpha_test(&scene, alpha_seed, wave_samples, sample_slots, i, 0);
    hits[i] = trace_ray(&scene, r.origin.xyz, r.direction.xyz, r.origin.w, r.direction.w, ray_mask, false, &alpha,
                        ray_time[i]);
}

/* Occlusion for every listed ray (work_list.cl): 1 when anything that casts shadows lies in (tmin, tmax). */
__kernel void intersect_any(INTERSECT_ANY_PARAMS)
{
    int i = work_item_slot(work_list, work_count);
    if (i < 0) return;
    SCENE_BUFFERS(scene);
    Ray r = rays[i];
    AlphaTest alpha = alpha_test(&scene, alpha_seed, wave_samples, sample_slots, i, 0);
    Hit h = trace_ray(&scene, r.origin.xyz, r.direction.xyz, r.origin.w, r.direction.w, INSTANCE_VISIBLE_SHADOW, true,
                      &alpha, ray_time[i]);
    occluded[i] = h.prim >= 0 ? 1 : 0;
}

#endif
