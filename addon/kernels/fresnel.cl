/* Fresnel reflectance: the exact unpolarised dielectric curve, Schlick's approximation for conductors, the
 * Principled dielectrics' tinted remapping of the exact curve, the hemispherical average of the exact curve that
 * the Multiscatter GGX compensation needs, and the reflectance of a thin film over a dielectric or a metal (Thin
 * Film Thickness / IOR, the end of this file). How the Principled layers use them: kernels/bsdf.cl. */
#ifndef CLRT_FRESNEL_CL
#define CLRT_FRESNEL_CL
#include "pocl_builtins.cl"
#if CLRT_FEATURE_THIN_FILM /* its 12 KiB of __constant table only where a film is (core/constant_tables.py) */
#include "thin_film_table.cl"
#endif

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

/* --- Thin-film interference (Belcour and Barla 2017, "A Practical Extension to Microfacet Theory for the Modeling
 * of Varying Iridescence"), as Cycles 4.2+ applies it (Thin Film Thickness in nm, Thin Film IOR).
 *
 * A dielectric film of IOR n2 and thickness d lies between the outside (IOR 1) and the substrate. Per
 * polarisation, with R12 / R23 the reflectances of the film's top and bottom interfaces (R23 per channel for a
 * metal), T121 = 1 - R12, the film's reflectance is the Airy sum over the orders m of light bouncing in the film
 * (the paper's eq. 10):
 *   R = C0 + 2 sum_{m>=1} C_m cos(m (Delta + phi)),   C0 = R12 + Rs,   Rs = T121^2 R23 / (1 - R12 R23),
 *   C_m = (Rs - T121) sqrt(R12 R23)^m
 * with Delta = 2 pi OPD / lambda, OPD = 2 n2 d cos_2 (cos_2 in the film) and exp(i phi) the phase the two
 * reflections add per round trip: -sign(r12) times r23 / |r23| (r12, r23 the amplitude coefficients; a dielectric's
 * are real). In RGB each cosine becomes its integral against a channel's colour matching function, the table
 * (kernels/thin_film_table.cl: Re(T(m OPD) exp(i m phi))). The sum stops at m = 3 (as Cycles; the next term is
 * of order (R12 R23)^2), the average of the two polarisations is clamped to [0, 1]. Below 1 nm the film's IOR
 * blends towards the outside's, smoothstep(0, 1, d), so the result is continuous down to no film. Total internal
 * reflection at either interface reflects everything. A metal substrate is Cycles' F82 metal with a white tint:
 * n and k from F0 and F82 by Gulbrandsen's "Artist Friendly Metallic Fresnel" (r = F0, g = F82, the Schlick value
 * at cos = 1 / 7), the bottom interface's reflectance the F82 curve of the metal seen from the film (F0 of n / n2,
 * k / n2) and its phase that of the conductor n + ik. */

#define THIN_FILM_CUTOFF 0.1f /* nm: a thinner film is none (Cycles' THINFILM_THICKNESS_CUTOFF) */

/* T(opd) of the table, interpolated linearly; clamped to its ends. */
inline void thin_film_sensitivity(float opd, float3 *re, float3 *im)
{
#if !CLRT_FEATURE_THIN_FILM
    *re = *im = (float3)(0.0f); /* never called: surface_has_film is false in such a build */
#else
    float x = clamp(opd * (1.0f / THIN_FILM_OPD_STEP), 0.0f, (float)(THIN_FILM_TABLE_SIZE - 1));
    int i = min((int)x, THIN_FILM_TABLE_SIZE - 2);
    float t = x - (float)i;
    __constant const float *a = THIN_FILM_TABLE + 6 * i;
    __constant const float *b = a + 6;
    *re = mix((float3)(a[0], a[1], a[2]), (float3)(b[0], b[1], b[2]), t);
    *im = mix((float3)(a[3], a[4], a[5]), (float3)(b[3], b[4], b[5]), t);
#endif
}

/* One polarisation's Airy sum: R12 of the top interface, R23 of the bottom one, the round trip's phase
 * exp(i phi) = (ph_re, ph_im), the optical path difference opd (nm). */
inline float3 thin_film_airy(float r12, float3 r23, float3 ph_re, float3 ph_im, float opd)
{
    float t121 = 1.0f - r12;
    float3 r123 = r12 * r23;
    float3 rs = t121 * t121 * r23 / ((float3)(1.0f) - r123);
    float3 sum = r12 + rs;
    float3 cm = rs - t121;
    float3 amplitude = sqrt(r123);
    float3 pr = ph_re, pi = ph_im; /* exp(i m phi) */
    for (int m = 1; m <= 3; ++m) {
        cm *= amplitude;
        float3 tre, tim;
        thin_film_sensitivity((float)m * opd, &tre, &tim);
        sum += 2.0f * cm * (tre * pr - tim * pi);
        float3 next = pr * ph_re - pi * ph_im;
        pi = pr * ph_im + pi * ph_re;
        pr = next;
    }
    return sum;
}

/* The amplitude reflection coefficients (s, p) of a dielectric boundary of relative IOR eta for cos_i > 0, and
 * *cos_t the refracted cosine; false under total internal reflection. p as (eta cos_i - cos_t) / (eta cos_i +
 * cos_t). */
inline bool fresnel_amplitudes(float cos_i, float eta, float *rs, float *rp, float *cos_t)
{
    float c2 = 1.0f - (1.0f - cos_i * cos_i) / (eta * eta);
    if (!(c2 > 0.0f)) return false;
    float ct = sqrt(c2);
    *cos_t = ct;
    *rs = (cos_i - eta * ct) / (cos_i + eta * ct);
    *rp = (eta * cos_i - ct) / (eta * cos_i + ct);
    return true;
}

/* The film's IOR with Cycles' blend below 1 nm, and the top interface (outside -> film): its reflectances (s, p),
 * the signs of its amplitudes and the cosine in the film. False under total internal reflection there. */
inline bool thin_film_top(float cos_i, float thickness, float *film_ior, float2 *r12, float2 *sign12, float *cos_2)
{
    if (thickness < 1.0f) {
        float t = clamp(thickness, 0.0f, 1.0f);
        *film_ior = mix(1.0f, *film_ior, t * t * (3.0f - 2.0f * t));
    }
    float rs, rp;
    if (!fresnel_amplitudes(fabs(cos_i), *film_ior, &rs, &rp, cos_2)) return false;
    *r12 = (float2)(rs * rs, rp * rp);
    *sign12 = (float2)(rs < 0.0f ? -1.0f : 1.0f, rp < 0.0f ? -1.0f : 1.0f);
    return true;
}

/* The reflectance of a film (thickness nm, film_ior) over a dielectric substrate of relative IOR eta (the substrate
 * over the outside), at cos_i of the incident light. */
inline float3 fresnel_film_dielectric(float cos_i, float eta, float thickness, float film_ior)
{
    float2 r12, sign12;
    float cos_2;
    if (!thin_film_top(cos_i, thickness, &film_ior, &r12, &sign12, &cos_2)) return (float3)(1.0f);
    float rs, rp, cos_3;
    if (!fresnel_amplitudes(cos_2, eta / film_ior, &rs, &rp, &cos_3)) return (float3)(1.0f);
    float opd = 2.0f * film_ior * thickness * cos_2;
    float ps = rs < 0.0f ? sign12.x : -sign12.x; /* exp(i phi) = -sign(r12) sign(r23) */
    float pp = rp < 0.0f ? sign12.y : -sign12.y;
    float3 zero = (float3)(0.0f);
    float3 r = thin_film_airy(r12.x, (float3)(rs * rs), (float3)(ps), zero, opd)
               + thin_film_airy(r12.y, (float3)(rp * rp), (float3)(pp), zero, opd);
    return clamp(0.5f * r, 0.0f, 1.0f);
}

/* The F82 curve with F82 value f82: Schlick's F0 + (1 - F0)(1 - cos)^5 less b cos (1 - cos)^6, b fitted so that the
 * curve is f82 at cos = 1 / 7 (Kutz et al., "Novel aspects of the Adobe Standard Material"). */
inline float fresnel_f82_curve(float cos_i, float f0, float f82)
{
    const float f = 6.0f / 7.0f;
    const float f5 = f * f * f * f * f;
    float b = (mix(f0, 1.0f, f5) - f82) * (7.0f / (f5 * f));
    float m = clamp(1.0f - cos_i, 0.0f, 1.0f);
    float m5 = m * m * m * m * m;
    return clamp(mix(f0, 1.0f, m5) - b * cos_i * m5 * m, 0.0f, 1.0f);
}

/* One channel of the bottom interface film -> metal: the metal's n + ik from F0 = r (Gulbrandsen), the reflectance
 * from the F82 curve of the metal relative to the film, the phase of the conductor's amplitude coefficients. */
inline void thin_film_metal_channel(float r, float cos_2, float film_ior, float *rr, float2 *phase_s,
                                    float2 *phase_p)
{
    const float f = 6.0f / 7.0f;
    r = clamp(r, 0.0f, 0.999f);
    float g = mix(r, 1.0f, f * f * f * f * f); /* the white-tint F82 value: Schlick's at cos 1 / 7 */
    float sr = sqrt(r);
    float n = mix((1.0f + sr) / (1.0f - sr), (1.0f - r) / (1.0f + r), g);
    float k = sqrt(fmax((r * (n + 1.0f) * (n + 1.0f) - (n - 1.0f) * (n - 1.0f)) / (1.0f - r), 0.0f));
    float nr = n / film_ior, kr = k / film_ior;
    float f0 = ((nr - 1.0f) * (nr - 1.0f) + kr * kr) / ((nr + 1.0f) * (nr + 1.0f) + kr * kr);
    *rr = fresnel_f82_curve(cos_2, f0, g);
    /* w = N cos_t = sqrt(N^2 - n2^2 sin^2) = u + iv (u, v >= 0), N = n + ik */
    float a = n * n - k * k - film_ior * film_ior * (1.0f - cos_2 * cos_2);
    float q = sqrt(a * a + 4.0f * n * n * k * k);
    float u = sqrt(fmax(0.5f * (q + a), 0.0f));
    float v = sqrt(fmax(0.5f * (q - a), 0.0f));
    /* r_s = (n2 cos - w) / (n2 cos + w); its phase is that of (n2 cos - w) conj(n2 cos + w) */
    float c = film_ior * cos_2;
    float2 s = (float2)(c * c - u * u - v * v, -2.0f * c * v);
    /* r_p = (N^2 cos - n2 w) / (N^2 cos + n2 w) */
    float n2r = n * n - k * k, n2i = 2.0f * n * k;
    float2 p = (float2)((n2r * n2r + n2i * n2i) * cos_2 * cos_2 - film_ior * film_ior * (u * u + v * v),
                        2.0f * c * (n2i * u - n2r * v));
    float ls = length(s), lp = length(p);
    *phase_s = ls > 0.0f ? s / ls : (float2)(1.0f, 0.0f);
    *phase_p = lp > 0.0f ? p / lp : (float2)(1.0f, 0.0f);
}

/* The reflectance of a film (thickness nm, film_ior) over Cycles' F82 metal of colour f0 (white tint). */
inline float3 fresnel_film_f82(float cos_i, float3 f0, float thickness, float film_ior)
{
    float2 r12, sign12;
    float cos_2;
    if (!thin_film_top(cos_i, thickness, &film_ior, &r12, &sign12, &cos_2)) return (float3)(1.0f);
    float3 r23, ps_re, ps_im, pp_re, pp_im;
    float2 s, p;
    float rr;
    thin_film_metal_channel(f0.x, cos_2, film_ior, &rr, &s, &p);
    r23.x = rr; ps_re.x = s.x; ps_im.x = s.y; pp_re.x = p.x; pp_im.x = p.y;
    thin_film_metal_channel(f0.y, cos_2, film_ior, &rr, &s, &p);
    r23.y = rr; ps_re.y = s.x; ps_im.y = s.y; pp_re.y = p.x; pp_im.y = p.y;
    thin_film_metal_channel(f0.z, cos_2, film_ior, &rr, &s, &p);
    r23.z = rr; ps_re.z = s.x; ps_im.z = s.y; pp_re.z = p.x; pp_im.z = p.y;
    float opd = 2.0f * film_ior * thickness * cos_2;
    float3 r = thin_film_airy(r12.x, r23, -sign12.x * ps_re, -sign12.x * ps_im, opd)
               + thin_film_airy(r12.y, r23, -sign12.y * pp_re, -sign12.y * pp_im, opd);
    return clamp(0.5f * r, 0.0f, 1.0f);
}

/* The Principled dielectrics' colour on a film's reflectance F (Cycles' rule for its generalized Schlick with a
 * film): each channel scaled by mix(1, min(F0 tint, 1) / F0, s), s = clamp((F - 1) / (F0 - 1), 0, 1), F0 the
 * substrate's own normal reflectance; untouched where F is 1 in every channel (total internal reflection) or F0
 * is about 0. */
inline float3 film_tinted(float3 f, float f0, float3 tint)
{
    if (!(f0 > 1e-5f) || all(f == (float3)(1.0f))) return f;
    float3 s = clamp((f - 1.0f) / (f0 - 1.0f), 0.0f, 1.0f);
    return f * mix((float3)(1.0f), fmin(f0 * tint, (float3)(1.0f)) / f0, s);
}

#endif
