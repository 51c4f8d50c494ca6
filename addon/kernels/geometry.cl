/* Small vector helpers shared by the kernels. */
#ifndef CLRT_GEOMETRY_CL
#define CLRT_GEOMETRY_CL
#include "pocl_builtins.cl"

#define CLRT_PI 3.14159265358979323846f
#define CLRT_INV_PI 0.31830988618379067154f
#define CLRT_FAR 1e30f

HOT_INLINE float max3(float3 v) { return fmax(v.x, fmax(v.y, v.z)); }
HOT_INLINE float avg3(float3 v) { return (v.x + v.y + v.z) * (1.0f / 3.0f); }

/* (cos, sin) of the angle 2 pi u, for the sampled angles (u a fraction of a turn): the turn is reduced exactly
 * (u - rint(u), then quarter turns), and the rest, |a| <= pi/4, goes to Taylor polynomials of degree 9 and 8
 * (truncation below 3e-9). Within 2.5e-7 of cos and sin over all floats (tests/core/test_geometry.py); PoCL's
 * sincos, a call with its argument reduction, was 5% of the sun + sky scene's time. */
HOT_INLINE float2 unit_circle(float u)
{
    float t = u - rint(u);               /* [-1/2, 1/2] turn, exact */
    float q = rint(4.0f * t);            /* nearest quarter turn, -2..2 */
    float a = (2.0f * CLRT_PI) * (t - 0.25f * q); /* t - q/4 is exact; |a| <= pi/4 */
    float a2 = a * a;
    float s = a * (1.0f + a2 * (-1.0f / 6.0f + a2 * (1.0f / 120.0f
                                                     + a2 * (-1.0f / 5040.0f + a2 * (1.0f / 362880.0f)))));
    float c = 1.0f + a2 * (-0.5f + a2 * (1.0f / 24.0f + a2 * (-1.0f / 720.0f + a2 * (1.0f / 40320.0f))));
    int quarter = (int)q & 3;            /* -1 -> 3, -2 -> 2 */
    float2 r = (float2)(c, s);
    if (quarter == 1) r = (float2)(-s, c);
    else if (quarter == 2) r = (float2)(-c, -s);
    else if (quarter == 3) r = (float2)(s, -c);
    return r;
}

/* Two unit vectors perpendicular to unit n (Duff et al. 2017, "Building an orthonormal basis, revisited"). */
HOT_INLINE void orthonormal_basis(float3 n, float3 *t, float3 *b)
{
    float sign = n.z >= 0.0f ? 1.0f : -1.0f;
    float a = -1.0f / (sign + n.z);
    float bb = n.x * n.y * a;
    *t = (float3)(1.0f + sign * n.x * n.x * a, sign * bb, -sign * n.x);
    *b = (float3)(bb, sign + n.y * n.y * a, -n.y);
}

/* Move a surface point off its surface along the geometric normal n, by an amount that grows with the point's
 * magnitude so that float rounding of the hit point cannot put it back behind the surface (the integer-ulp
 * offset of Waechter and Binder, Ray Tracing Gems ch. 6, with a fixed offset near the origin). */
HOT_INLINE float3 offset_ray_origin(float3 p, float3 n)
{
    const float near_origin = 1.0f / 32.0f;
    const float float_scale = 1.0f / 65536.0f;
    const float int_scale = 256.0f;
    int3 of = convert_int3(int_scale * n);
    int3 pi = as_int3(p);
    int3 moved = pi + select(of, -of, as_int3(p) < 0); /* step away from zero on each axis's sign */
    float3 p_ulp = as_float3(moved);
    float3 p_abs = p + float_scale * n;
    return (float3)(fabs(p.x) < near_origin ? p_abs.x : p_ulp.x,
                    fabs(p.y) < near_origin ? p_abs.y : p_ulp.y,
                    fabs(p.z) < near_origin ? p_abs.z : p_ulp.z);
}

#endif
