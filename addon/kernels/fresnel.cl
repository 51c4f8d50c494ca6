/* Fresnel reflectance: the exact unpolarised dielectric curve, Schlick's approximation for conductors, the
 * Principled dielectrics' tinted remapping of the exact curve, and the hemispherical average of the exact
 * curve that the Multiscatter GGX compensation needs. How the Principled layers use them: kernels/bsdf.cl. */
#ifndef CLRT_FRESNEL_CL
#define CLRT_FRESNEL_CL
#include "pocl_builtins.cl"

/* Unpolarised Fresnel reflectance at a boundary of relative IOR eta (the far side over the near side; eta < 1
 * when leaving a denser medium: 1 beyond the critical angle). */
inline float fresnel_dielectric(float cos_i, float eta)
{
    float c = fabs(cos_i);
    float g2 = eta * eta - 1.0f + c * c;
    if (g2 <= 0.0f) return 1.0f;
    float g = sqrt(g2);
    float a = (g - c) / (g + c);
    float b = (c * (g + c) - 1.0f) / (c * (g - c) + 1.0f);
    return 0.5f * a * a * (1.0f + b * b);
}

inline float3 fresnel_schlick(float3 f0, float cos_i)
{
    float m = clamp(1.0f - cos_i, 0.0f, 1.0f);
    float m2 = m * m;
    return f0 + (1.0f - f0) * (m2 * m2 * m);
}

inline float f0_of_eta(float eta)
{
    float r = (eta - 1.0f) / (eta + 1.0f);
    return r * r;
}

/* The Principled dielectrics' reflectance: the exact Fresnel curve remapped from [F0, 1] to [F0 * tint, 1]. */
inline float3 fresnel_tinted(float cos_i, float eta, float3 tint)
{
    float f0 = f0_of_eta(eta);
    float f = fresnel_dielectric(cos_i, eta);
    float s = f0 < 1.0f ? clamp((f - f0) / (1.0f - f0), 0.0f, 1.0f) : 1.0f;
    float3 t0 = f0 * tint;
    return t0 + ((float3)(1.0f) - t0) * s;
}

/* The average of 2 cos F(cos, eta) over the hemisphere for the exact dielectric Fresnel: Kulla and Conty's fit
 * (2017, "Revisiting Physically Based Shading at Imageworks"), as Cycles uses it for the same purpose. */
inline float fresnel_dielectric_average(float eta)
{
    if (eta < 1.0f) return 0.997118f + eta * (0.1014f - eta * (0.965241f + eta * 0.130607f));
    return (eta - 1.0f) / (4.08567f + 1.00071f * eta);
}

#endif
