/* Instances: moving rays into a mesh's own space, and a hit's shading record back into world space. */
#ifndef CLRT_INSTANCE_CL
#define CLRT_INSTANCE_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "motion.cl"

/* The matrices' arithmetic, one body for a stored record (__global, the traversal) and a private copy (shading, a
 * moving instance at the ray's time: kernels/motion.cl). */
#define INSTANCE_POINT_TO_OBJECT(inst, p)                                                                          \
    ((float3)(dot((inst)->to_object_x.xyz, p) + (inst)->to_object_x.w,                                             \
              dot((inst)->to_object_y.xyz, p) + (inst)->to_object_y.w,                                             \
              dot((inst)->to_object_z.xyz, p) + (inst)->to_object_z.w))
#define INSTANCE_VECTOR_TO_OBJECT(inst, v)                                                                         \
    ((float3)(dot((inst)->to_object_x.xyz, v), dot((inst)->to_object_y.xyz, v), dot((inst)->to_object_z.xyz, v)))

HOT_INLINE float3 instance_point_to_object(__global const Instance *inst, float3 p)
{
    return INSTANCE_POINT_TO_OBJECT(inst, p);
}

/* Not normalised: the ray parameter t then means the same point in both spaces. */
HOT_INLINE float3 instance_vector_to_object(__global const Instance *inst, float3 v)
{
    return INSTANCE_VECTOR_TO_OBJECT(inst, v);
}

/* The same for a private record (a moving instance at the ray's time, or a copy of the stored one). */
HOT_INLINE float3 instance_point_to_object_p(const Instance *inst, float3 p)
{
    return INSTANCE_POINT_TO_OBJECT(inst, p);
}

HOT_INLINE float3 instance_vector_to_object_p(const Instance *inst, float3 v)
{
    return INSTANCE_VECTOR_TO_OBJECT(inst, v);
}

HOT_INLINE float3 instance_vector_to_world(const Instance *inst, float3 v)
{
    return (float3)(dot(inst->to_world_x.xyz, v), dot(inst->to_world_y.xyz, v), dot(inst->to_world_z.xyz, v));
}

/* A normal by the inverse transpose of to_world, i.e. the transpose of to_object's 3x3 (not normalised). */
HOT_INLINE float3 instance_normal_to_world(const Instance *inst, float3 n)
{
    return inst->to_object_x.xyz * n.x + inst->to_object_y.xyz * n.y + inst->to_object_z.xyz * n.z;
}

HOT_INLINE float3 normalize_or_zero(float3 v)
{
    float len2 = dot(v, v);
    return len2 > 0.0f ? v * rsqrt(len2) : (float3)(0.0f);
}

/* The material of a triangle slot in an instance. */
HOT_INLINE int instance_material(__global const Instance *inst, __global const int *material_slots, int slot)
{
    return material_slots[inst->info.y + slot];
}

/* The world-space shading record of a hit: normals by the inverse transpose (so a mirrored instance keeps its
 * outward normals; the geometric normal comes from the stored one, not from the mirrored winding), the tangent
 * dp/du by the matrix, the world area (n1.w), the material (n0.w) and this instance's entry of the triangle in
 * the light distribution (n2.w, int bits: first_emitter + the triangle's emissive rank; -1 if it never emits). *handedness is -1 on a mirrored
 * instance, where the UV frame's bitangent flips. An identity instance comes back bit for bit as stored. `inst` is
 * the hit's instance record (a moving one's at the ray's time: shade.cl hit_instance). */
HOT_INLINE TriangleShading hit_shading(__global const TriangleShading *shading, const Instance *inst,
                                   __global const int *material_slots, const Hit *hit, float *handedness)
{
    TriangleShading sh = shading[hit->prim];
    int rank = SHADING_EMITTER(sh);
    int first_emitter = inst->info.w;
    sh.n0.w = as_float(material_slots[inst->info.y + SHADING_MATERIAL(sh)]);
    sh.n2.w = as_float((rank >= 0 && first_emitter >= 0) ? first_emitter + rank : -1);
    *handedness = (inst->info.z & INSTANCE_MIRRORED) ? -1.0f : 1.0f;
    if (inst->info.z & INSTANCE_IDENTITY) return sh;
    sh.n0.xyz = normalize_or_zero(instance_normal_to_world(inst, sh.n0.xyz));
    sh.n1.xyz = normalize_or_zero(instance_normal_to_world(inst, sh.n1.xyz));
    sh.n2.xyz = normalize_or_zero(instance_normal_to_world(inst, sh.n2.xyz));
    float3 ng = instance_normal_to_world(inst, sh.ng.xyz);
    float ng_len = length(ng);
    sh.n1.w *= inst->scale.x * ng_len; /* |cross(A e1, A e2)| = |det A| |A^-T cross(e1, e2)| */
    float3 tangent = normalize_or_zero(instance_vector_to_world(inst, (float3)(sh.uv2.z, sh.uv2.w, sh.ng.w)));
    sh.ng = (float4)(ng_len > 0.0f ? ng / ng_len : (float3)(0.0f), tangent.z);
    sh.uv2.zw = tangent.xy;
    return sh;
}

/* The world-space outward normal of a hit on a round primitive (INSTANCE_ROUND): the traversal left it, in the
 * mesh's space, in the hit's pad fields (kernels/traverse.cl). */
HOT_INLINE float3 round_hit_normal(const Instance *inst, const Hit *hit)
{
    float3 n = (float3)(as_float(hit->pad0), as_float(hit->pad1), as_float(hit->pad2));
    return (inst->info.z & INSTANCE_IDENTITY) ? n : normalize_or_zero(instance_normal_to_world(inst, n));
}

/* The record of instance `index` as a ray at `time` meets it: a copy of it, or a moving one's at that time
 * (motion blur), as hit_shading takes it. */
HOT_INLINE Instance instance_for_time(__global const Instance *instances, __global const float4 *motion, int index,
                                      float time)
{
    __global const Instance *stored = &instances[index];
#if CLRT_FEATURE_MOTION
    if (stored->info.z & INSTANCE_MOTION) return instance_at_time(stored, motion, time);
#endif
    return *stored;
}

#endif
