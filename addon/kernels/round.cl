/* Round primitives (core/round_primitives.py): the round cone of a curve piece, the union of the spheres (a, ra) and
 * (b, rb) and of the cone tangent to both; a sphere is the piece with a == b. Intersected in the mesh's space with
 * the ray's direction as given (not normalised: t means the same point in world space). Built only with
 * CLRT_FEATURE_ROUND (core/kernel_launch.program_defines). */
#ifndef CLRT_ROUND_CL
#define CLRT_ROUND_CL
#include "pocl_builtins.cl"
#include "types.h"

/* The record's parts (core/round_primitives.pack_round): v0 = (a, index), e1 = (b, ra), e2.x = rb. */
#define ROUND_A(rec) ((rec)->v0.xyz)
#define ROUND_B(rec) ((rec)->e1.xyz)
#define ROUND_RA(rec) ((rec)->e1.w)
#define ROUND_RB(rec) ((rec)->e2.x)

/* Both roots t0 <= t1 of the ray o + t d on sphere (c, r); 0 when it misses. Numerically: the discriminant from
 * the ray's closest approach to the centre (r^2 - |l|^2, not b^2 - ac, which cancels) and the roots by the stable
 * quadratic (Haines et al., Ray Tracing Gems ch. 7). */
HOT_INLINE int sphere_roots(float3 o, float3 d, float3 c, float r, float *t0, float *t1)
{
    float3 f = o - c;
    float dd = dot(d, d);
    float b = dot(f, d);
    float3 l = f - (b / dd) * d;
    float disc = r * r - dot(l, l);
    if (!(disc >= 0.0f)) return 0;
    float q = -b - copysign(sqrt(dd * disc), b);
    float c2 = dot(f, f) - r * r;
    float a0 = q != 0.0f ? c2 / q : 0.0f;
    float a1 = q / dd;
    *t0 = fmin(a0, a1);
    *t1 = fmax(a0, a1);
    return 1;
}

/* Closest hit in (tmin, tmax) of the ray org + t dir with round primitive `rec`: *t, *u the parameter along the
 * piece (0 at a, 1 at b) and *n the outward normal in the mesh's space (unit length). */
HOT_INLINE bool hit_round(__global const PackedTriangle *rec, float3 org, float3 dir, float tmin, float tmax,
                          float *t, float *u, float3 *n)
{
    float3 a = ROUND_A(rec), b = ROUND_B(rec);
    float ra = ROUND_RA(rec), rb = ROUND_RB(rec);
    /* Solve from the ray's point nearest the piece's middle: the quadratics then see distances of the order of
     * the piece, not of the ray's origin (a hair far from the camera keeps its digits). */
    float3 mid = 0.5f * (a + b);
    float dd = dot(dir, dir);
    float shift = dot(mid - org, dir) / dd;
    float3 o = org + shift * dir;
    float lo = tmin - shift, hi = tmax - shift;
    float3 ab = b - a;
    float len = length(ab);
    float best = hi;
    float3 best_n = (float3)(0.0f);
    float best_u = 0.0f;
    bool found = false;
    float t0, t1;
    if (!(len > fabs(ra - rb)) || !(len > 1e-7f * fmax(ra, rb))) {
        /* a sphere, or one end's sphere holds the whole piece */
        float3 c = ra >= rb ? a : b;
        float r = fmax(ra, rb);
        if (sphere_roots(o, dir, c, r, &t0, &t1)) {
            float tt = t0 > lo ? t0 : t1;
            if (tt > lo && tt < best) {
                best = tt;
                best_n = o + tt * dir - c;
                best_u = ra >= rb ? 0.0f : 1.0f;
                found = true;
            }
        }
    } else {
        float3 w = ab / len;
        float sin_t = (ra - rb) / len; /* the cone's half-angle: it narrows from a to b when ra > rb */
        float cos2 = 1.0f - sin_t * sin_t;
        float cos_t = sqrt(cos2);
        float s_a = ra * sin_t, s_b = len + rb * sin_t; /* where the cone touches each sphere, along w from a */
        /* The cone: h cos = ra - s sin, with s along w from a and h the distance from the axis. */
        float3 oa = o - a;
        float s0 = dot(oa, w), sd = dot(dir, w);
        float3 po = oa - s0 * w, pd = dir - sd * w;
        float k0 = ra - sin_t * s0;
        float qa = cos2 * dot(pd, pd) - sd * sd * sin_t * sin_t;
        float qb = cos2 * dot(po, pd) + sin_t * sd * k0;
        float qc = cos2 * dot(po, po) - k0 * k0;
        float disc = qb * qb - qa * qc;
        if (disc >= 0.0f && qa != 0.0f) {
            float q = -qb - copysign(sqrt(disc), qb);
            float r0 = q / qa, r1 = q != 0.0f ? qc / q : r0;
            for (int k = 0; k < 2; ++k) {
                float tt = k == 0 ? fmin(r0, r1) : fmax(r0, r1);
                if (!(tt > lo && tt < best)) continue;
                float s = s0 + tt * sd;
                if (!(s >= s_a && s <= s_b) || ra - sin_t * s < 0.0f) continue;
                float3 radial = oa + tt * dir - s * w;
                best = tt;
                best_n = cos_t * normalize(radial) + sin_t * w;
                best_u = clamp(s / len, 0.0f, 1.0f);
                found = true;
            }
        }
        /* The end caps: each sphere where it is not inside the cone. */
        for (int end = 0; end < 2; ++end) {
            float3 c = end == 0 ? a : b;
            float r = end == 0 ? ra : rb;
            if (!sphere_roots(o, dir, c, r, &t0, &t1)) continue;
            for (int k = 0; k < 2; ++k) {
                float tt = k == 0 ? t0 : t1;
                if (!(tt > lo && tt < best)) continue;
                float s = dot(oa + tt * dir, w);
                if (end == 0 ? s > s_a : s < s_b) continue;
                best = tt;
                best_n = o + tt * dir - c;
                best_u = (float)end;
                found = true;
            }
        }
    }
    if (!found || !(best + shift > tmin && best + shift < tmax)) return false;
    *t = best + shift;
    *u = best_u;
    *n = normalize(best_n);
    return true;
}

#endif
