/* Diffuse Roughness: the Oren-Nayar diffuse lobe in the form Cycles uses (Blender 4.3+), Fujii's "improved
 * Oren-Nayar" with its multiple scattering added, so that a white surface reflects all light at every roughness.
 *
 * With sigma the roughness in [0, 1], A = 1 / (pi + (pi / 2 - 2 / 3) sigma), B = sigma A, and for the view and
 * light cosines mu_o, mu_i and s = wo.wi - mu_o mu_i (divided by max(mu_o, mu_i) where positive):
 *
 *   f_single = rho (A + B s)
 *   E(mu)    = A pi + B G(mu),  G(mu) = sin(t) (t - 2/3 - sin(t) cos(t)) + 2/3 tan(t) (1 - sin^3(t)),  t = acos(mu)
 *              (f_single's directional albedo for rho = 1: Fujii's closed form)
 *   E_avg    = A pi + (2 pi - 5.6) / 3 B  (its cosine-weighted mean, Fujii's fit)
 *   f_multi  = rho c^2 E_avg / pi (1 - E(mu_o)) (1 - E(mu_i)) / ((1 - E_avg) (1 - c (1 - E_avg))),  c = clamp(rho)
 *
 * f_multi is the energy a white f_single loses, spread as Kelemen and Szirmay-Kalos' term and coloured by the
 * series of bounces between the facets (c (1 - E_avg))^k. Cycles (bsdf_oren_nayar_setup) colours it with c^2 as
 * OpenPBR's EON does and then, as every closure, with its weight, the colour rho again: rho^3 for a colour
 * below 1 where EON has rho^2 (measured against Cycles: the orange sphere's multiple scattering 0.8x what rho^2
 * gives for rho 0.8). CLRT follows Cycles; a white surface is a furnace either way. Both are sampled by the diffuse lobe's cosine
 * strategy (kernels/bsdf.cl); no table. tests/core/test_oren_nayar.py holds it to a float64 evaluation of these
 * formulas and a white furnace; tests/blender/test_oren_nayar.py to Cycles. */
#ifndef CLRT_OREN_NAYAR_CL
#define CLRT_OREN_NAYAR_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl" /* CLRT_PI, CLRT_INV_PI */

/* E(mu) of the single-scattering lobe for rho = 1 (A, B as above). */
inline float oren_nayar_albedo(float a, float b, float mu)
{
    float g = CLRT_PI * 0.5f - 2.0f / 3.0f; /* G(1) is 0; G(0) is pi / 2 - 2 / 3 */
    if (mu < 1e-6f) return a * CLRT_PI + b * g;
    float sin_t = sqrt(fmax(1.0f - mu * mu, 0.0f));
    float t = acos(clamp(mu, -1.0f, 1.0f));
    g = sin_t * (t - 2.0f / 3.0f - sin_t * mu) + (2.0f / 3.0f) * (sin_t / mu) * (1.0f - sin_t * sin_t * sin_t);
    return a * CLRT_PI + b * g;
}

/* f (without the cosine) of the rough diffuse lobe of colour rho and roughness sigma at view / light cosines
 * co, ci (both > 0) and cos_oi = wo.wi. */
inline float3 oren_nayar(float3 rho, float sigma, float co, float ci, float cos_oi)
{
    float a = 1.0f / (CLRT_PI + (CLRT_PI * 0.5f - 2.0f / 3.0f) * sigma);
    float b = sigma * a;
    float s = cos_oi - co * ci;
    if (s > 0.0f) s /= fmax(fmax(co, ci), 1e-6f);
    float single = fmax(a + b * s, 0.0f);
    float e_avg = a * CLRT_PI + (2.0f * CLRT_PI - 5.6f) / 3.0f * b;
    float lost = (1.0f - oren_nayar_albedo(a, b, co)) * (1.0f - oren_nayar_albedo(a, b, ci))
                 / fmax(1.0f - e_avg, 1e-6f);
    float3 c = clamp(rho, 0.0f, 1.0f);
    float3 multi = c * c * (e_avg * CLRT_INV_PI * fmax(lost, 0.0f))
                   / fmax((float3)(1.0f) - c * (1.0f - e_avg), (float3)(1e-6f));
    return rho * (single + multi);
}

#endif
