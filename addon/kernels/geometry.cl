/* Small vector helpers shared by the kernels. */
#ifndef CLRT_GEOMETRY_CL
#define CLRT_GEOMETRY_CL

#define CLRT_PI 3.14159265358979323846f
#define CLRT_INV_PI 0.31830988618379067154f
#define CLRT_FAR 1e30f

HOT_INLINE float max3(float3 v) { return fmax(v.x, fmax(v.y, v.z)); }
HOT_INLINE float avg3(float3 v) { return (v.x + v.y + v.z) * (1.0f / 3.0f); }

/* (cos, sin) of the angle 2 pi u: one sincos, so the argument reduction that PoCL's sin and cos would each repeat
 * is done once (a few percent of the shade kernel on PoCL). */
HOT_INLINE float2 unit_circle(float u)
{
    float c;
    float s = sincos(2.0f * CLRT_PI * u, &c);
    return (float2)(c, s);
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
