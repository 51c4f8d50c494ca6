/* Motion blur: a transform at a ray's time from its two decomposed steps (core/motion.py writes them), as Cycles
 * interpolates motion (util/transform.h): the rotation quaternion by slerp, the scale (a 3x3 that may hold shear)
 * and the translation linearly, then M = R(q) S. A step is four float4: the quaternion (x, y, z, w), then the rows
 * of S with the translation's component in w; the second step's quaternion is on the first's side (the short
 * way). Only code under a motion flag calls these: without motion blur nothing here runs. */
#ifndef CLRT_MOTION_CL
#define CLRT_MOTION_CL
#include "pocl_builtins.cl"
#include "types.h"

/* The rows (3x4, translation in w) of the transform at time t in [0, 1] of the record at m. */
inline void motion_transform(__global const float4 *m, float t, float4 *x, float4 *y, float4 *z)
{
    float4 q0 = m[0], q1 = m[4];
    float c = dot(q0, q1);
    float4 q;
    if (c > 0.9995f) {
        q = normalize(mix(q0, q1, t));
    } else {
        float theta = acos(clamp(c, -1.0f, 1.0f));
        float s = sin(theta);
        q = (sin((1.0f - t) * theta) * q0 + sin(t * theta) * q1) / s;
    }
    float4 s0 = mix(m[1], m[5], t), s1 = mix(m[2], m[6], t), s2 = mix(m[3], m[7], t);
    float qx = q.x, qy = q.y, qz = q.z, qw = q.w;
    float3 r0 = (float3)(1.0f - 2.0f * (qy * qy + qz * qz), 2.0f * (qx * qy - qz * qw), 2.0f * (qx * qz + qy * qw));
    float3 r1 = (float3)(2.0f * (qx * qy + qz * qw), 1.0f - 2.0f * (qx * qx + qz * qz), 2.0f * (qy * qz - qx * qw));
    float3 r2 = (float3)(2.0f * (qx * qz - qy * qw), 2.0f * (qy * qz + qx * qw), 1.0f - 2.0f * (qx * qx + qy * qy));
    /* (R S) row i = sum_k R[i][k] S row k */
    *x = (float4)(r0.x * s0.xyz + r0.y * s1.xyz + r0.z * s2.xyz, s0.w);
    *y = (float4)(r1.x * s0.xyz + r1.y * s1.xyz + r1.z * s2.xyz, s1.w);
    *z = (float4)(r2.x * s0.xyz + r2.y * s1.xyz + r2.z * s2.xyz, s2.w);
}

/* The rows of the inverse of the affine 3x4 (a, b, c); returns the 3x3's determinant. */
inline float affine_inverse(float4 a, float4 b, float4 c, float4 *x, float4 *y, float4 *z)
{
    float3 c0 = cross(b.xyz, c.xyz), c1 = cross(c.xyz, a.xyz), c2 = cross(a.xyz, b.xyz);
    float det = dot(a.xyz, c0);
    float inv = 1.0f / det;
    /* the inverse's columns are c0, c1, c2 / det: its rows are their x, y, z components */
    float3 i0 = (float3)(c0.x, c1.x, c2.x) * inv, i1 = (float3)(c0.y, c1.y, c2.y) * inv,
           i2 = (float3)(c0.z, c1.z, c2.z) * inv;
    float3 t = (float3)(a.w, b.w, c.w);
    *x = (float4)(i0, -dot(i0, t));
    *y = (float4)(i1, -dot(i1, t));
    *z = (float4)(i2, -dot(i2, t));
    return det;
}

/* A moving instance's record at time t: its matrices from its motion record, the rest as stored. */
inline Instance instance_at_time(__global const Instance *stored, __global const float4 *motion, float t)
{
    Instance inst = *stored;
    __global const float4 *m = motion + as_int(stored->scale.y);
    motion_transform(m, t, &inst.to_world_x, &inst.to_world_y, &inst.to_world_z);
    float det = affine_inverse(inst.to_world_x, inst.to_world_y, inst.to_world_z, &inst.to_object_x,
                               &inst.to_object_y, &inst.to_object_z);
    inst.scale.x = fabs(det);
    return inst;
}

#endif
