/* The GGX (Trowbridge-Reitz) microfacet lobe: its distribution, Smith's masking and the sampling of visible
 * normals, with alpha = roughness^2 as Blender.
 *
 * GGX_r = D(h) G2 / (4 cos_o cos_i), h = normalize(wo + wi): Trowbridge-Reitz D with alpha = roughness^2 (as
 * Blender), Smith's height-correlated G2 = 1 / (1 + Lambda(wo) + Lambda(wi)), single scattering (Cycles' "GGX":
 * rough surfaces lose what would scatter between microfacets), unless the closure asks for Multiscatter GGX.
 * GGX_t (Walter et al. 2007) = D(h) G2 eta^2 |wi.h| wo.h / (cos_o |cos_i| (wo.h + eta wi.h)^2), h the refraction
 * half vector along -(wo + eta wi) turned to the +n side, zero unless wo.h > 0 > wi.h. eta = transmission_eta =
 * n(wi side) / n(wo side): the IOR when the camera ray enters, 1 / IOR when it leaves (set by shade.cl).
 * Radiance convention: like Cycles, GGX_t carries no 1 / eta^2 radiance scaling (it is the adjoint, "importance"
 * form): f(wo, wi) = eta^2 f(wi, wo) with the sides swapped (tests/core/test_glass.py); a refraction sampled
 * through a visible normal has weight (1 - R) sqrt(base) G2 / G1 over its pick probability (1 for smooth white
 * glass), and the eta^2 of entering and the 1 / eta^2 of leaving a closed object, which a radiance form would
 * apply, cancel anyway.
 *
 * Alpha is clamped to GGX_MIN_ALPHA, so a smooth surface is a very sharp GGX lobe rather than a delta.
 *
 * Anisotropic GGX (the _aniso functions): alpha_x along the local frame's x (the tangent), alpha_y along y,
 * D(h) = 1 / (pi ax ay ((hx / ax)^2 + (hy / ay)^2 + hz^2)^2), Lambda(w) = (sqrt(1 + (ax^2 wx^2 + ay^2 wy^2) / wz^2)
 * - 1) / 2, and the visible normals sampled in the stretched frame (Heitz 2018 is written for two alphas). With
 * ax = ay they are the isotropic lobe; the isotropic functions stay separate so isotropic closures keep their
 * arithmetic. */
#ifndef CLRT_MICROFACET_CL
#define CLRT_MICROFACET_CL
#include "pocl_builtins.cl"
#include "geometry.cl"

#define GGX_MIN_ALPHA 1e-3f

inline float ggx_alpha_of(float roughness)
{
    float r = clamp(roughness, 0.0f, 1.0f);
    return fmax(r * r, GGX_MIN_ALPHA);
}

/* GGX distribution of the local unit microfacet normal h. sin^2 comes from h's x and y rather than 1 - cos^2:
 * near a sharp lobe's peak, 1 - cos^2 in float32 is off by a good part of alpha^2 (12% of D at alpha 1e-3). */
inline float ggx_d(float3 h, float alpha)
{
    float a2 = alpha * alpha;
    float d = (h.x * h.x + h.y * h.y) + h.z * h.z * a2;
    return a2 / (CLRT_PI * d * d);
}

/* Smith's Lambda for GGX, of a direction with local z = cos_t (either side). */
inline float ggx_lambda(float cos_t, float alpha)
{
    float c2 = cos_t * cos_t;
    float tan2 = fmax(1.0f - c2, 0.0f) / c2;
    return 0.5f * (sqrt(1.0f + alpha * alpha * tan2) - 1.0f);
}


/* Anisotropic GGX distribution of the local unit microfacet normal h (alpha_x along x, alpha_y along y). */
inline float ggx_d_aniso(float3 h, float ax, float ay)
{
    float x = h.x / ax, y = h.y / ay;
    float d = x * x + y * y + h.z * h.z;
    return 1.0f / (CLRT_PI * ax * ay * d * d);
}

/* Smith's Lambda for anisotropic GGX, of a local direction w (either side). */
inline float ggx_lambda_aniso(float3 w, float ax, float ay)
{
    float t2 = (ax * ax * w.x * w.x + ay * ay * w.y * w.y) / (w.z * w.z);
    return 0.5f * (sqrt(1.0f + t2) - 1.0f);
}

/* Visible-normal sampling of anisotropic GGX (Heitz 2018, "Sampling the GGX distribution of visible normals"): wo
 * stretched by (ax, ay, 1), a point of the hemisphere's projection sampled, its normal unstretched by the same
 * alphas; a microfacet normal distributed as G1(wo) max(0, wo.h) D(h) / cos_o, for a local wo with z > 0. */
inline float3 ggx_sample_visible_normal_aniso(float3 wo, float ax, float ay, float u1, float u2)
{
    float3 vh = normalize((float3)(ax * wo.x, ay * wo.y, wo.z));
    float len2 = vh.x * vh.x + vh.y * vh.y;
    float3 t1 = len2 > 0.0f ? (float3)(-vh.y, vh.x, 0.0f) * rsqrt(len2) : (float3)(1.0f, 0.0f, 0.0f);
    float3 t2 = cross(vh, t1);
    float2 cs = sqrt(u1) * unit_circle(u2);
    float p1 = cs.x;
    float p2 = cs.y;
    float s = 0.5f * (1.0f + vh.z);
    p2 = (1.0f - s) * sqrt(fmax(1.0f - p1 * p1, 0.0f)) + s * p2;
    float3 nh = p1 * t1 + p2 * t2 + sqrt(fmax(1.0f - p1 * p1 - p2 * p2, 0.0f)) * vh;
    return normalize((float3)(ax * nh.x, ay * nh.y, fmax(nh.z, 0.0f)));
}

/* Visible-normal sampling (Heitz 2018, "Sampling the GGX distribution of visible normals"): a microfacet normal
 * distributed as G1(wo) max(0, wo.h) D(h) / cos_o, for a local wo with z > 0; the anisotropic sampler with equal
 * alphas. */
inline float3 ggx_sample_visible_normal(float3 wo, float alpha, float u1, float u2)
{
    return ggx_sample_visible_normal_aniso(wo, alpha, alpha, u1, u2);
}

#endif
