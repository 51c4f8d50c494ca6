/* Surface scattering, the Principled composition: Blender 4.x's Principled BSDF without sheen (its subsurface share
 * of the diffuse base walks inside the mesh instead: kernels/subsurface.cl, Surface.diffuse_share), and the
 * Refraction BSDF. Directions are world-space unit vectors; wo points away from the surface, towards where the
 * light goes (the camera side), and the caller faces the shading normal towards wo.
 *
 * Layers, top to bottom, as Cycles stacks them (svm_closure.h):
 *
 *   f = f_coat + k_coat * [ m f_metal + (1 - m) ( t f_glass + (1 - t) ( f_layer + k_layer * base / pi ) ) ]
 *
 *   m = Metallic, t = Transmission Weight, c = Coat Weight
 *   f_coat  = c * GGX_r(coat alpha) * F(wo.h, coat IOR)                      exact dielectric Fresnel, untinted
 *   k_coat  = (1 - c * A_coat(cos_o)) * mix(1, Coat Tint ^ (1 / cos_t), c)   the coat lobe's directional
 *             albedo at the view angle, and the coat's absorption as Cycles' path-length rule: cos_t the view
 *             direction's cosine refracted into the coat (Beer's law over a coat of unit thickness, Coat Tint
 *             its transmittance at normal incidence; the way out assumed as long as the way in). The tint also
 *             applies where Caustics cut the coat's lobe, as Cycles
 *   f_metal = GGX_r(alpha) * F_schlick(base, wo.h)  Cycles' F82 tint with a white Specular Tint; for the Glossy
 *             BSDF (CLOSURE_GLOSSY) GGX_r(alpha) * base, no Fresnel, as Cycles' Glossy
 *
 * The Translucent BSDF (CLOSURE_TRANSLUCENT) is none of these layers: f = base / pi for wi on the other side of
 * the surface than wo, 0 on wo's side, sampled by the cosine below (Cycles' bsdf_translucent).
 *   f_glass = GGX_r(alpha) * R(wo.h)  for wi above the surface,
 *             GGX_t(alpha) * (1 - R(wo.h)) * sqrt(base)  below it (refraction)
 *   f_layer = GGX_r(alpha) * R_layer(wo.h),   k_layer = 1 - max(A_layer(cos_o))
 *   base / pi is Oren-Nayar's base * f_on (kernels/oren_nayar.cl) where Diffuse Roughness > 0
 *
 * A_layer and A_coat are what the layer reflects of light from the view direction, as Cycles' layering weights
 * (closure_layering_weight with bsdf_microfacet_estimate_albedo): the lobe's Fresnel averaged over its directions,
 * mix(F0 * tint, 1, S / E) (kernels/multiscatter.cl ggx_layer_fresnel_share), times the Multiscatter GGX lobe's
 * energy e (1 + F_ms (1 - e) / e), so that a white base under the layer reflects everything (a white furnace).
 * Under plain GGX the factor is 1, as Cycles' (whose estimate then exceeds the single-scattering lobe's albedo).
 * The Fresnel at the view angle, used before 12-25, is the smooth surface's albedo only: at roughness 0.9 seen
 * 17 degrees above the plane it took twice what the lobe reflects (a plane 9% darker than Cycles').
 *
 * Fresnel of the Principled dielectrics (Cycles' generalized Schlick with the real Fresnel curve): with F0 from the
 * lobe's IOR, R(cos) = mix(F0 * Specular Tint, 1, s), s = (F_exact(cos, eta) - F0) / (1 - F0), which is exactly
 * F_exact for a white tint and 1 under total internal reflection (then nothing refracts: TIR). The glass lobe uses
 * the IOR input itself: Specular IOR Level does not change refraction (Cycles 4.x applies the level only to the
 * layer over the diffuse base). The layer uses the IOR that Blender 4.x derives from IOR and Specular IOR Level:
 * F0 = ((ior - 1) / (ior + 1))^2 * 2 * level, and back to an IOR. The refracted colour is sqrt(base) at each of the
 * two crossings of a closed object, so base colour after both, as Cycles. The Refraction BSDF (refraction_only) is
 * GGX_t * base alone: no Fresnel factor (as Cycles), nothing where the ray would be totally reflected. The Glass
 * BSDF (a closure of kind CLOSURE_GLASS) is f_glass alone with
 * Cycles' Glass tints: R = F_exact(wo.h) * base above, (1 - F_exact) * base below; a Principled closure with
 * transmission 1 cannot stand in for it with a coloured base (its reflection goes to white at grazing angles and
 * its refraction is tinted by sqrt(base)).
 * Thin Film (Surface.film_thickness > THIN_FILM_CUTOFF, as Cycles): the film's reflectance (kernels/fresnel.cl)
 * takes the place of the metal's F_schlick (fresnel_film_f82), of R_layer (the film over the layer's IOR, then
 * Specular Tint by Cycles' rule, film_tinted; with a film the layer exists even at IOR 1) and of the glass lobe's
 * Fresnel (Principled: R = film_tinted(film), T = (1 - R) sqrt(base); Glass BSDF: film x base, (1 - film) x base;
 * leaving the glass the film's IOR is film / IOR). A_layer is then the film's reflectance at the view angle (Cycles
 * has no table for it), times the same energy factor; the Multiscatter compensation keeps the film-free mean
 * Fresnel colours. The coat has no film.
 * The k factors scale lower layers by what the upper one reflects at the view angle, so no energy is created; they
 * make the lower layers non-reciprocal. Alpha is clamped to GGX_MIN_ALPHA, so a smooth surface is a very sharp
 * GGX lobe rather than a delta; an IOR within ETA_MIN_OFFSET of 1 is moved that far away (refraction through
 * IOR 1 is a delta even for a rough surface).
 *
 * Sampling picks one of four strategies with probabilities from the layers' estimated albedos at cos_o: the coat's
 * visible normals (Heitz 2018) reflected, the base's visible normals reflected (metal and layer), the base's
 * visible normals for the glass, which then reflects with probability avg(R) / avg(R + T) of that microfacet
 * (1 under TIR) and else refracts, and a cosine-weighted direction (diffuse). The pdf is the mixture's, so eval
 * and sample agree for every direction.
 *
 * Light Paths > Caustics act on a Surface before it is evaluated or sampled (kernels/shade.cl): Filter Glossy
 * raises the microfacet lobes' alpha (surface_blur: their shapes, for light samples and bounces alike; not their
 * weights), and Reflective / Refractive Caustics off drop lobes after a diffuse bounce (surface_cut).
 *
 * Anisotropy (Surface.aniso_k != 1, as Cycles): the metal lobe (the Glossy BSDF's too) and the specular layer are
 * anisotropic GGX (kernels/microfacet.cl's _aniso functions) with alpha_x = alpha k along Surface.tangent and
 * alpha_y = alpha / k (aniso_ratio: Principled k = 1 / sqrt(1 - 0.9 Anisotropic), Glossy k = 1 - Anisotropy, or
 * 1 / (1 + Anisotropy) below 0), each clamped to [GGX_MIN_ALPHA, 1]; the coat and the glass lobe stay isotropic
 * (Cycles' Principled gives them no tangent). The vertex's frame is then the tangent's (tangent_frame: x the
 * tangent, which surface_orient made orthogonal to the shading normal and turned by 2 pi Rotation; y = n x t);
 * the energy compensation and layering tables, which are isotropic, are read at sqrt(alpha_x alpha_y) as Cycles
 * (table_alpha: alpha itself unless a clamp cut one). Filter Glossy raises both alphas. An isotropic closure
 * keeps the arbitrary frame and its arithmetic.
 *
 * The lobe families it composes live in their own files: kernels/fresnel.cl, kernels/microfacet.cl (GGX) and
 * kernels/multiscatter.cl (the energy compensation). */
#ifndef CLRT_BSDF_CL
#define CLRT_BSDF_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"
#include "fresnel.cl"
#include "microfacet.cl"
#include "multiscatter.cl"
#include "oren_nayar.cl"
#if CLRT_FEATURE_SHEEN
#include "sheen.cl"
#endif

#define BSDF_MIN_COS 1e-4f

#define SPECULAR_MIN_PICK 0.1f /* glossy lobes are sampled at least this often, so highlights converge */

#define ETA_MIN_OFFSET 1e-3f

/* A cosine-distributed direction about unit n (pdf = cos / pi), so the Lambert weight f cos / pdf = albedo. */
inline float3 sample_cosine_hemisphere(float3 n, float u1, float u2)
{
    float3 t, b;
    orthonormal_basis(n, &t, &b);
    float2 cs = sqrt(u1) * unit_circle(u2);
    float z = sqrt(fmax(0.0f, 1.0f - u1));
    return normalize(cs.x * t + cs.y * b + z * n);
}

typedef struct {
    float3 base;          /* base colour */
    float metallic;
    float alpha;          /* GGX alpha */
    float eta;            /* IOR of the dielectric specular layer; 1: there is none */
    float3 tint;          /* colour of the dielectric reflection (Specular Tint) */
    float transmission;   /* Transmission Weight: the dielectric part that refracts instead of being diffuse */
    float transmission_eta; /* relative IOR across the surface the way the ray goes (IOR entering, 1 / IOR
                               leaving); set by the caller, which knows the side */
    float coat;           /* Coat Weight */
    float coat_alpha;     /* coat GGX alpha */
    float coat_eta;       /* coat IOR */
    float3 coat_tint;     /* Coat Tint: what the coat leaves of light crossing it at normal incidence */
    float diffuse_roughness; /* Diffuse Roughness: the diffuse base's Oren-Nayar sigma (kernels/oren_nayar.cl) */
    float film_thickness; /* Thin Film Thickness (nm) over the metal, the glass and the specular layer; at most
                             THIN_FILM_CUTOFF: no film (surface_has_film) */
    float film_ior;       /* Thin Film IOR */
    int refraction_only;  /* Refraction BSDF: the refraction lobe alone */
    int glass_bsdf;       /* Glass BSDF: exact Fresnel, reflection and refraction both tinted by base */
    int glossy_bsdf;      /* Glossy BSDF: the metal lobe reflects base at every angle (Cycles' Glossy has no
                             Fresnel: its Color is the closure's weight) */
    int translucent;      /* Translucent BSDF: base / pi to the other side of the surface, nothing reflected */
    int multiscatter;     /* Multiscatter GGX: the microfacet lobes carry the energy compensation (header) */
    float blur;           /* Filter Glossy (surface_blur): the microfacet lobes' shapes use max(alpha, blur); 0: none */
    int cut;              /* Light Paths > Caustics (surface_cut): the CAUSTICS_* lobes this vertex leaves out */
    float3 bump_ng;       /* a shader program bent the normal (Bump): the smooth shading normal it bent, for the
                             bump shadowing (bump_shadowing); zero: not bent */
    float aniso_k;        /* anisotropic GGX of the metal and the specular layer: alpha_x = alpha k along `tangent`,
                             alpha_y = alpha / k (aniso_ratio); exactly 1: isotropic (surface_anisotropic) */
    float aniso_rotation; /* Anisotropic Rotation: the tangent turned about the normal by 2 pi of it (surface_orient) */
    float3 tangent;       /* the anisotropic lobes' world-space unit tangent, set by surface_orient; zero: none (an
                             arbitrary frame) */
#if CLRT_FEATURE_SUBSURFACE
    /* Subsurface scattering (kernels/subsurface.cl): the share `subsurface` of the diffuse base scatters inside the
     * mesh instead (a random walk that shade.cl chooses in place of this BSDF, subsurface_choose); diffuse_share
     * is what of the diffuse base the BSDF itself keeps (1, or 1 - subsurface where the walk was not chosen). */
    float subsurface;
    float3 subsurface_radius; /* the mean free path per channel: Radius x Scale */
    float subsurface_ior;     /* the entry's IOR: the closure's IOR (Random Walk) or Subsurface IOR (Skin) */
    float subsurface_anisotropy;
    int subsurface_method;    /* SUBSURFACE_* */
    float diffuse_share;
#endif
    float sheen;          /* Sheen Weight: the sheen lobe, the top layer over the coat (kernels/sheen.cl); 0: none
                             (always 0 in a build without CLRT_FEATURE_SHEEN) */
    float sheen_roughness;
    float3 sheen_tint;    /* Sheen Tint */
    int sheen_bsdf;       /* Sheen BSDF: the sheen lobe alone, of colour base */
    float3 coat_normal;   /* Coat Normal: the coat lobe's own world-space normal (a shader program's, facing the ray);
                             zero: the shading normal (always zero without CLRT_FEATURE_COAT_NORMAL) */
} Surface;

/* alpha_x / alpha of an anisotropic closure, as Cycles: the Principled BSDF's Anisotropic a in [0, 1] gives
 * alpha_x = r^2 / sqrt(1 - 0.9 a), alpha_y = r^2 sqrt(1 - 0.9 a) (only where a > 0); the Glossy BSDF's Anisotropy a
 * in [-0.99, 0.99] gives alpha_x = r^2 (1 - a), alpha_y = r^2 / (1 - a) for a > 0 and alpha_x = r^2 / (1 + a),
 * alpha_y = r^2 (1 + a) below (isotropic where |a| <= 1e-4). alpha_x alpha_y = r^4 either way. */
inline float aniso_ratio(int glossy, float a)
{
    if (glossy) {
        a = clamp(a, -0.99f, 0.99f);
        if (fabs(a) <= 1e-4f) return 1.0f;
        return a < 0.0f ? 1.0f / (1.0f + a) : 1.0f - a;
    }
    if (!(a > 0.0f)) return 1.0f;
    return 1.0f / sqrt(1.0f - fmin(a, 1.0f) * 0.9f);
}

inline bool surface_anisotropic(const Surface *s) { return s->aniso_k != 1.0f; }

inline float specular_eta(float ior, float level)
{
    float r = (ior - 1.0f) / (ior + 1.0f);
    float f0 = clamp(r * r * 2.0f * level, 0.0f, 0.99f);
    float s = sqrt(f0);
    return (1.0f + s) / (1.0f - s);
}

/* The untextured surface of a closure (kernels/material.cl applies textures on top). */
inline Surface surface_from_closure(__global const Closure *c)
{
    Surface s;
    s.base = fmax(c->base.xyz, (float3)(0.0f));
    s.metallic = clamp(c->base.w, 0.0f, 1.0f);
    s.alpha = ggx_alpha_of(c->specular.x);
    s.eta = specular_eta(c->specular.y, c->specular.z);
    s.tint = fmax(c->tint.xyz, (float3)(0.0f));
    s.transmission = clamp(c->specular.w, 0.0f, 1.0f);
    s.transmission_eta = c->specular.y;
    s.coat = clamp(c->coat.x, 0.0f, 1.0f);
    s.coat_alpha = ggx_alpha_of(c->coat.y);
    s.coat_eta = fmax(c->coat.z, 1.0f); /* as Cycles: a coat is never less dense than the outside */
    s.coat_tint = fmax(c->coat_tint.xyz, (float3)(0.0f));
    s.diffuse_roughness = clamp(c->diffuse.x, 0.0f, 1.0f);
    s.film_thickness = c->thin_film.x;
    s.film_ior = fmax(c->thin_film.y, 1e-5f);
    s.refraction_only = CLOSURE_KIND_OF(*c) == CLOSURE_REFRACTION;
    s.glass_bsdf = 0;
    s.glossy_bsdf = CLOSURE_KIND_OF(*c) == CLOSURE_GLOSSY;
    if (s.glossy_bsdf) s.metallic = 1.0f;
    s.translucent = CLOSURE_KIND_OF(*c) == CLOSURE_TRANSLUCENT;
    if (s.translucent) { /* no layer, coat, metal or refraction above the transmission */
        s.metallic = s.transmission = s.coat = 0.0f;
        s.eta = 1.0f;
    }
    if (s.translucent || s.refraction_only || s.glossy_bsdf) s.film_thickness = 0.0f; /* no Fresnel to film */
    s.multiscatter = c->weight.w != 0.0f;
    s.blur = 0.0f;
    s.cut = 0;
    s.bump_ng = (float3)(0.0f);
    s.aniso_k = (s.translucent || s.refraction_only) ? 1.0f : aniso_ratio(s.glossy_bsdf, c->aniso.x);
    s.aniso_rotation = c->aniso.y;
    s.tangent = (float3)(0.0f);
#if CLRT_FEATURE_SUBSURFACE
    s.subsurface = CLOSURE_KIND_OF(*c) == CLOSURE_BSDF ? clamp(c->subsurface.x, 0.0f, 1.0f) : 0.0f;
    s.subsurface_radius = fmax(c->subsurface_radius.xyz * c->subsurface.y, (float3)(0.0f));
    s.subsurface_method = (int)c->subsurface_radius.w;
    s.subsurface_ior = s.subsurface_method == SUBSURFACE_RANDOM_WALK_SKIN ? c->subsurface.z : c->specular.y;
    s.subsurface_anisotropy = c->subsurface.w;
    s.diffuse_share = 1.0f;
#endif
    s.sheen = 0.0f;
    s.sheen_roughness = 0.0f;
    s.sheen_tint = (float3)(0.0f);
    s.sheen_bsdf = 0;
    s.coat_normal = (float3)(0.0f);
#if CLRT_FEATURE_SHEEN
    s.sheen = fmax(c->sheen.x, 0.0f);
    s.sheen_roughness = clamp(c->sheen.y, 0.0f, 1.0f);
    s.sheen_tint = fmax(c->sheen_tint.xyz, (float3)(0.0f));
    if (CLOSURE_KIND_OF(*c) == CLOSURE_SHEEN) { /* nothing but the sheen: no diffuse, layer, metal or coat */
        s.sheen_bsdf = 1;
        s.sheen = 1.0f;
        s.metallic = s.transmission = s.coat = 0.0f;
        s.eta = 1.0f;
        s.film_thickness = 0.0f;
        s.aniso_k = 1.0f;
    }
#endif
    if (CLOSURE_KIND_OF(*c) == CLOSURE_GLASS) { /* the Glass BSDF is all glass lobe */
        s.glass_bsdf = 1;
        s.metallic = 0.0f;
        s.transmission = 1.0f;
        s.coat = 0.0f;
    }
    return s;
}

/* Filter Glossy, as Cycles (surface_shader_prepare_closures, bsdf_microfacet_blur): with k = 1 / Filter Glossy
 * and min_pdf the smallest pdf of the path's bounces so far, a vertex where k min_pdf < 1 raises the alpha of
 * every microfacet lobe to at least sqrt(1 - k min_pdf) / 2 (alpha itself, not roughness: at most 0.5). The
 * lobes' weights, layering and energy compensation stay those of the unblurred closure, as Cycles blurs closures
 * after setting them up. k = 0: off. Returns the blur alpha, 0 for none. */
inline float filter_glossy_blur(float k, float min_pdf)
{
    if (!(k > 0.0f)) return 0.0f;
    float blur_pdf = k * min_pdf;
    return blur_pdf < 1.0f ? sqrt(1.0f - blur_pdf) * 0.5f : 0.0f;
}

inline void surface_blur(Surface *s, float blur) { s->blur = fmax(s->blur, blur); }

/* Light Paths > Caustics off, as Cycles' closure setup after a diffuse bounce (svm_closure.h): CAUSTICS_REFLECTIVE
 * drops the coat, the metal, the specular layer (without the layer, the diffuse base below is not attenuated
 * by it) and the glass lobe's reflection; CAUSTICS_REFRACTIVE drops the glass lobe's refraction and the
 * Refraction BSDF. The weights of the other layers are those of the full closure (the metal still takes its
 * Metallic share). */
inline void surface_cut(Surface *s, int cut) { s->cut |= cut; }

/* The alphas that shape the microfacet lobes: the closure's, raised by Filter Glossy's blur. */
inline float lobe_alpha(const Surface *s) { return fmax(s->alpha, s->blur); }

inline float coat_lobe_alpha(const Surface *s) { return fmax(s->coat_alpha, s->blur); }

/* The anisotropic metal and specular layer's (alpha_x, alpha_y), each clamped to [GGX_MIN_ALPHA, 1] as Cycles
 * saturates them; the lobe shapes raise both to the blur (Cycles' bsdf_microfacet_blur). The glass and the coat stay
 * isotropic, as in Cycles' Principled BSDF. */
inline float2 aniso_alpha(const Surface *s)
{
    return (float2)(clamp(s->alpha * s->aniso_k, GGX_MIN_ALPHA, 1.0f), clamp(s->alpha / s->aniso_k, GGX_MIN_ALPHA, 1.0f));
}

inline float2 aniso_lobe_alpha(const Surface *s) { return fmax(aniso_alpha(s), (float2)(s->blur)); }

/* The alpha of the metal's and the specular layer's albedo tables (energy compensation, layering): Cycles reads its
 * isotropic tables at sqrt(alpha_x alpha_y), which is alpha unless the clamps cut an alpha. */
inline float table_alpha(const Surface *s)
{
    if (!surface_anisotropic(s)) return s->alpha;
    float2 a = aniso_alpha(s);
    return sqrt(a.x * a.y);
}

/* Orient an anisotropic surface at a shading point: t (the closure's tangent source, kernels/shade.cl) made
 * orthogonal to the shading normal n and turned about n by 2 pi Anisotropic Rotation (Rodrigues' rotation, as
 * Cycles' rotate_around_axis). A tangent along n (a radial tangent on its axis) leaves none: an arbitrary frame. */
inline void surface_orient(Surface *s, float3 n, float3 t)
{
    if (!surface_anisotropic(s)) return;
    t -= dot(t, n) * n;
    float len2 = dot(t, t);
    if (!(len2 > 1e-20f)) {
        s->tangent = (float3)(0.0f);
        return;
    }
    t *= rsqrt(len2);
    if (s->aniso_rotation != 0.0f) {
        float2 cs = unit_circle(s->aniso_rotation);
        t = t * cs.x + cross(n, t) * cs.y;
    }
    s->tangent = t;
}

/* Whether a Thin Film covers the metal, the glass and the specular layer (Cycles: thickness > its cutoff). */
inline bool surface_has_film(const Surface *s)
{
    return CLRT_FEATURE_THIN_FILM && s->film_thickness > THIN_FILM_CUTOFF; /* no film in a build without one */
}

/* The metal lobe's reflectance at a microfacet (wo.h = cos_h): Schlick's with F0 = base (Cycles' F82 tint with a
 * white Specular Tint), or base itself for the Glossy BSDF; under a Thin Film the film over that F82 metal. */
inline float3 metal_fresnel(const Surface *s, float cos_h)
{
    if (s->glossy_bsdf) return s->base;
    if (surface_has_film(s))
        return fresnel_film_f82(cos_h, clamp(s->base, 0.0f, 1.0f), s->film_thickness, s->film_ior);
    return fresnel_schlick(s->base, cos_h);
}

/* The specular layer's reflectance at a microfacet: R_layer, or under a Thin Film the film over the layer's IOR,
 * coloured by Specular Tint as Cycles colours it (film_tinted). */
inline float3 layer_fresnel(const Surface *s, float cos_h)
{
    if (surface_has_film(s))
        return film_tinted(fresnel_film_dielectric(cos_h, s->eta, s->film_thickness, s->film_ior),
                           f0_of_eta(s->eta), s->tint);
    return fresnel_tinted(cos_h, s->eta, s->tint);
}

/* Whether the coat and the dielectric layer over the diffuse base are there (not cut by Caustics). */
inline bool surface_has_coat(const Surface *s)
{
    return s->coat > 0.0f && s->coat_eta > 1.0f && !(s->cut & CAUSTICS_REFLECTIVE);
}

inline bool surface_has_layer(const Surface *s)
{
    /* as Cycles: a film makes the layer even at IOR 1 (then it is the film alone) */
    return (s->eta > 1.0f || surface_has_film(s)) && !(s->cut & CAUSTICS_REFLECTIVE);
}

/* Whether the surface scatters anything at all (a black Lambert surface ends its paths). */
inline bool surface_reflects(const Surface *s)
{
    if (s->refraction_only || s->translucent) return max3(s->base) > 0.0f;
#if CLRT_FEATURE_SHEEN
    if (s->sheen_bsdf) return max3(s->base) > 0.0f;
    if (s->sheen > 0.0f && max3(s->sheen_tint) > 0.0f) return true;
#endif
    return max3(s->base) > 0.0f || (s->metallic < 1.0f && (s->eta > 1.0f || s->transmission > 0.0f))
        || s->metallic > 0.0f || (s->coat > 0.0f && s->coat_eta > 1.0f) || surface_has_film(s);
}

/* Whether light reaches the surface from both sides (light selection's receiver term, kernels/shade.cl). */
inline bool surface_transmits(const Surface *s)
{
    return s->refraction_only || s->glass_bsdf || s->translucent || (s->transmission > 0.0f && s->metallic < 1.0f);
}

/* The relative IOR of the refraction, kept ETA_MIN_OFFSET away from 1. */
inline float refraction_eta(const Surface *s)
{
    float e = s->transmission_eta;
    if (e >= 1.0f) return fmax(e, 1.0f + ETA_MIN_OFFSET);
    return fmin(e, 1.0f / (1.0f + ETA_MIN_OFFSET));
}

/* The local frame about the shading normal; wo is bent above the surface when a shading normal tilts it below. */
typedef struct {
    float3 t, b, n;
    float3 wo; /* local */
} ShadingFrame;

inline ShadingFrame shading_frame(float3 n, float3 wo)
{
    ShadingFrame f;
    f.n = n;
    orthonormal_basis(n, &f.t, &f.b);
    float3 l = (float3)(dot(wo, f.t), dot(wo, f.b), dot(wo, n));
    if (l.z < BSDF_MIN_COS) l.z = BSDF_MIN_COS;
    f.wo = normalize(l);
    return f;
}

/* The frame of an anisotropic surface: x along its unit tangent t (orthogonal to n), y = n x t, as Cycles'
 * make_orthonormals_tangent. */
inline ShadingFrame tangent_frame(float3 n, float3 t, float3 wo)
{
    ShadingFrame f;
    f.n = n;
    f.t = t;
    f.b = cross(n, t);
    float3 l = (float3)(dot(wo, f.t), dot(wo, f.b), dot(wo, n));
    if (l.z < BSDF_MIN_COS) l.z = BSDF_MIN_COS;
    f.wo = normalize(l);
    return f;
}

inline float3 frame_local(const ShadingFrame *f, float3 v) { return (float3)(dot(v, f->t), dot(v, f->b), dot(v, f->n)); }

inline float3 frame_world(const ShadingFrame *f, float3 v) { return v.x * f->t + v.y * f->b + v.z * f->n; }

/* The glass lobe's reflectance and transmittance at a microfacet (wo.h = cos_h), and the chance that sampling
 * reflects there. */
inline float glass_fresnel(const Surface *s, float cos_h, float eta, float3 *reflect, float3 *transmit)
{
    if (s->refraction_only) {
        *reflect = (float3)(0.0f);
        bool refracts = fresnel_dielectric(cos_h, eta) < 1.0f && !(s->cut & CAUSTICS_REFRACTIVE);
        *transmit = refracts ? s->base : (float3)(0.0f);
        return 0.0f;
    }
    if (surface_has_film(s)) {
        /* Cycles: leaving the glass, the film's IOR is taken relative to the glass's (film / IOR) */
        float film_ior = eta < 1.0f ? s->film_ior * eta : s->film_ior;
        float3 f = fresnel_film_dielectric(cos_h, eta, s->film_thickness, film_ior);
        if (s->glass_bsdf) {
            *reflect = f * s->base;
            *transmit = ((float3)(1.0f) - f) * s->base;
        } else {
            *reflect = film_tinted(f, f0_of_eta(eta), s->tint);
            *transmit = ((float3)(1.0f) - *reflect) * sqrt(s->base);
        }
    } else if (s->glass_bsdf) {
        float f = fresnel_dielectric(cos_h, eta);
        *reflect = f * s->base;
        *transmit = (1.0f - f) * s->base;
    } else {
        *reflect = fresnel_tinted(cos_h, eta, s->tint);
        *transmit = ((float3)(1.0f) - *reflect) * sqrt(s->base);
    }
    if (s->cut & CAUSTICS_REFLECTIVE) *reflect = (float3)(0.0f);
    if (s->cut & CAUSTICS_REFRACTIVE) *transmit = (float3)(0.0f);
    float sum = avg3(*reflect + *transmit);
    return sum > 0.0f ? avg3(*reflect) / sum : 1.0f;
}

/* What each layer contributes, at the view angle: the mixing weights of the lobes and the sampling strategies'
 * probabilities. */
typedef struct {
    float coat_below;   /* k_coat: what the coat lets through to the layers below */
    float metal, glass, dielectric; /* weights of the metal, glass and layer-over-diffuse parts (k_coat included) */
    float layer_below;  /* k_layer: what the specular layer lets through to the diffuse base */
    float p_coat, p_reflect, p_glass, p_diffuse; /* strategy probabilities, summing to 1 (or all 0) */
    float p_translucent; /* the Translucent BSDF's one strategy: 1 (0 for every other surface) */
    int tinted;         /* a Coat Tint colours the layers below the coat (their f times below_tint) */
    float3 below_tint;  /* mix(1, Coat Tint ^ (1 / cos_t), coat): the coat's absorption at this view angle */
    float ms_coat;      /* Multiscatter GGX compensation factors of the lobes at this view angle (1: none) */
    float3 ms_metal, ms_layer, ms_glass;
    float3 sheen;       /* the sheen lobe's albedo at wo (its colour x R; 0: none); with it, ms_coat, metal, glass
                           and dielectric hold what the sheen over them leaves (surface_lobes) */
    float p_sheen;      /* the sheen's strategy probability (a share of the diffuse side's) */
    float sheen_a, sheen_b; /* its LTC (kernels/sheen.cl) at wo */
    int coat_frame;     /* the coat has its own normal (Surface.coat_normal): its frame's axes below */
    float3 coat_t, coat_b, coat_n; /* the coat's frame in the shading frame's coordinates (bsdf_vertex) */
    float3 sheen_n;     /* the sheen's normal in the shading frame's coordinates: +z, or with a Coat Normal
                           normalize(mix(+z, coat_n, Coat Weight)), as Cycles */
} Lobes;

#if CLRT_FEATURE_COAT_NORMAL
/* A direction of the shading frame in the coat's frame, and back. */
inline float3 coat_local(const Lobes *l, float3 v)
{
    return (float3)(dot(v, l->coat_t), dot(v, l->coat_b), dot(v, l->coat_n));
}

inline float3 coat_to_shading(const Lobes *l, float3 v) { return v.x * l->coat_t + v.y * l->coat_b + v.z * l->coat_n; }
#endif

#if CLRT_FEATURE_SHEEN
/* The sheen's colour before its albedo: Sheen Weight x Sheen Tint, or the Sheen BSDF's Color. */
inline float3 sheen_color(const Surface *s) { return s->sheen_bsdf ? s->base : s->sheen * s->sheen_tint; }

/* The sheen's LTC frame of lobes l for the local view direction wo (kernels/sheen.cl). */
inline SheenFrame lobes_sheen_frame(const Lobes *l, float3 wo) { return sheen_frame(l->sheen_n, wo); }

/* The sheen's LTC of lobes l at the view cosine (kernels/sheen.cl). */
inline SheenLtc lobes_sheen_ltc(const Lobes *l)
{
    SheenLtc ltc;
    ltc.a = l->sheen_a;
    ltc.b = l->sheen_b;
    ltc.albedo = 1.0f;
    return ltc;
}
#endif

/* cos_o: the view's cosine about the shading normal; cos_c and cos_s: about the coat's and the sheen's normals (both
 * cos_o without a Coat Normal). */
inline Lobes surface_lobes(const Surface *s, float cos_o, float cos_c, float cos_s)
{
    Lobes l;
    l.coat_frame = 0;
    l.sheen_n = (float3)(0.0f, 0.0f, 1.0f);
    l.ms_coat = 1.0f;
    l.ms_metal = l.ms_layer = l.ms_glass = (float3)(1.0f);
    l.p_translucent = 0.0f;
    l.tinted = 0;
    l.below_tint = (float3)(1.0f);
    l.sheen = (float3)(0.0f);
    l.p_sheen = l.sheen_a = l.sheen_b = 0.0f;
    if (s->translucent) { /* one lobe below the surface, sampled by its cosine; no energy compensation to apply */
        l.coat_below = 1.0f;
        l.metal = l.glass = l.dielectric = l.layer_below = 0.0f;
        l.p_coat = l.p_reflect = l.p_glass = l.p_diffuse = 0.0f;
        l.p_translucent = max3(s->base) > 0.0f ? 1.0f : 0.0f;
        return l;
    }
    if (s->refraction_only) { /* Cycles' Refraction BSDF has no energy compensation either */
        l.coat_below = 1.0f;
        l.metal = l.dielectric = 0.0f;
        l.glass = 1.0f;
        l.layer_below = 0.0f;
        l.p_coat = l.p_reflect = l.p_diffuse = 0.0f;
        l.p_glass = max3(s->base) > 0.0f && !(s->cut & CAUSTICS_REFRACTIVE) ? 1.0f : 0.0f;
        return l;
    }
    bool has_coat = surface_has_coat(s);
    bool has_layer = surface_has_layer(s);
    /* The energy of a compensated lobe over its single-scattering Fresnel average: e (1 + F_ms (1 - e) / e), what
     * Cycles' layering reads from the compensated closure's weight (1 without the compensation). */
    float coat_share = 1.0f, layer_share = 1.0f;
    if (s->multiscatter) {
        float3 base = clamp(s->base, 0.0f, 1.0f);
        if (s->metallic > 0.0f) {
            /* Schlick's cosine-weighted mean: F0 + (1 - F0) 2 int (1 - mu)^5 mu dmu = F0 + (1 - F0) / 21; the
             * Glossy BSDF's Fresnel is its colour (Cycles' bsdf_microfacet_setup_fresnel_constant) */
            float3 fss = s->glossy_bsdf ? base : base + ((float3)(1.0f) - base) * (1.0f / 21.0f);
            float ta = table_alpha(s);
            l.ms_metal = multiscatter_factor(ggx_table_e(ta, cos_o), ggx_table_eavg(ta), fss);
        }
        if (has_layer && s->metallic < 1.0f && s->transmission < 1.0f) {
            float f0 = f0_of_eta(s->eta);
            float t = clamp((fresnel_dielectric_average(s->eta) - f0) / (1.0f - f0), 0.0f, 1.0f);
            float3 t0 = f0 * s->tint;
            float3 fss = t0 + ((float3)(1.0f) - t0) * t;
            float ta = table_alpha(s);
            float e = ggx_table_e(ta, cos_o);
            l.ms_layer = multiscatter_factor(e, ggx_table_eavg(ta), fss);
            layer_share = e;
        }
        if (s->transmission > 0.0f && s->metallic < 1.0f) {
            float e_avg;
            float e = ggx_glass_table_e(s->alpha, cos_o, refraction_eta(s), &e_avg);
            /* as Cycles: the refracted tint stands for the colour of the whole glass lobe; with the refraction
             * cut (Caustics), the reflection's mean Fresnel colour does */
            float3 fss = s->glass_bsdf ? base : sqrt(base);
            if (s->cut & CAUSTICS_REFRACTIVE) {
                float eta = refraction_eta(s);
                float f0 = f0_of_eta(eta);
                float t = clamp((fresnel_dielectric_average(eta) - f0) / (1.0f - f0), 0.0f, 1.0f);
                float3 t0 = s->glass_bsdf ? (float3)(f0) : f0 * s->tint;
                fss = (s->glass_bsdf ? base : (float3)(1.0f)) * (t0 + ((float3)(1.0f) - t0) * t);
            }
            l.ms_glass = multiscatter_factor(e, e_avg, fss);
        }
        if (has_coat) {
            float e = ggx_table_e(s->coat_alpha, cos_c);
            l.ms_coat = multiscatter_factor(e, ggx_table_eavg(s->coat_alpha),
                                            (float3)(fresnel_dielectric_average(s->coat_eta))).x;
            coat_share = e * l.ms_coat;
        }
    }
    /* The coat's and the layer's Fresnel averaged over their lobes at cos_o (the closures' roughness: Filter
     * Glossy blurs the lobes' shapes, not the layering, as Cycles). */
    float coat_f = 0.0f;
    if (has_coat) {
        float f0 = f0_of_eta(s->coat_eta);
        coat_f = s->coat * mix(f0, 1.0f, ggx_layer_fresnel_share(s->coat_alpha, cos_c, s->coat_eta));
    }
    l.coat_below = 1.0f - coat_f * coat_share;
    l.metal = (s->cut & CAUSTICS_REFLECTIVE) ? 0.0f : l.coat_below * s->metallic;
    l.glass = l.coat_below * (1.0f - s->metallic) * s->transmission;
    l.dielectric = l.coat_below * (1.0f - s->metallic) * (1.0f - s->transmission);
    float layer_f = 0.0f;
    if (has_layer && surface_has_film(s)) {
        /* Cycles estimates a filmed layer's albedo by the film's reflectance at the view angle (no table) */
        layer_f = max3(layer_fresnel(s, cos_o) * l.ms_layer);
    } else if (has_layer) {
        float3 t0 = f0_of_eta(s->eta) * s->tint;
        float share = ggx_layer_fresnel_share(table_alpha(s), cos_o, s->eta);
        layer_f = max3((t0 + ((float3)(1.0f) - t0) * share) * l.ms_layer);
    }
    l.layer_below = 1.0f - layer_f * layer_share;
#if CLRT_FEATURE_SUBSURFACE
    l.layer_below *= s->diffuse_share; /* the rest of the diffuse base scatters inside (subsurface_choose) */
#endif
    if (s->coat > 0.0f && any(s->coat_tint != (float3)(1.0f))) { /* Cycles' Principled: coat_weight > cutoff */
        float inv_eta = 1.0f / s->coat_eta;
        float cos_t = sqrt(fmax(1.0f - inv_eta * inv_eta * (1.0f - cos_c * cos_c), 0.0f));
        float3 through = pow(s->coat_tint, (float3)(1.0f / fmax(cos_t, 1e-6f)));
        l.below_tint = mix((float3)(1.0f), through, s->coat);
        l.tinted = 1;
    }
#if CLRT_FEATURE_SHEEN
    /* The sheen is the Principled BSDF's top layer, over the coat, as Cycles' svm_node_closure_principled stacks
     * them ("First layer: Sheen"): every layer below it, the coat included, takes 1 - max(its albedo at wo) of its
     * weight (closure_layering_weight). The Sheen BSDF is the lobe alone. */
    if (s->sheen_bsdf) l.dielectric = 0.0f; /* its Color is the sheen's, not a diffuse base's */
    float3 sheen_c = (float3)(0.0f);
    if (s->sheen > 0.0f) sheen_c = sheen_color(s);
    if (max3(sheen_c) > 0.0f) {
        SheenLtc ltc = sheen_ltc(cos_s, s->sheen_roughness);
        if (ltc.albedo > 0.0f) {
            float3 albedo = sheen_c * ltc.albedo;
            float below = s->sheen_bsdf ? 0.0f : clamp(1.0f - max3(albedo), 0.0f, 1.0f);
            l.sheen = albedo;
            l.sheen_a = ltc.a;
            l.sheen_b = ltc.b;
            l.ms_coat *= below; /* the coat lobe's weight factor (eval, e_coat and its pass colour below) */
            l.metal *= below;
            l.glass *= below;
            l.dielectric *= below;
        }
    }
#endif
    /* The albedo estimates that set the strategies' probabilities. */
    float e_coat = coat_f * l.ms_coat;
    float e_reflect = l.metal * max3(metal_fresnel(s, cos_o) * l.ms_metal) + l.dielectric * layer_f;
    float e_glass = 0.0f;
    if (l.glass > 0.0f) {
        float3 r, t;
        glass_fresnel(s, cos_o, refraction_eta(s), &r, &t);
        e_glass = l.glass * (max3(r) + max3(t)) * max3(l.ms_glass);
    }
    float e_diffuse = l.dielectric * l.layer_below * max3(s->base);
    if (l.tinted) { /* the layers below the coat reflect what its tint leaves */
        float t = max3(l.below_tint);
        e_reflect *= t;
        e_glass *= t;
        e_diffuse *= t;
    }
#if CLRT_FEATURE_SHEEN
    float e_sheen = max3(l.sheen); /* sampled on the diffuse side's share, split below */
    e_diffuse += e_sheen;
#endif
    float glossy = e_coat + e_reflect + e_glass;
    float total = glossy + e_diffuse;
    if (!(total > 0.0f)) {
        l.p_coat = l.p_reflect = l.p_glass = l.p_diffuse = 0.0f;
        return l;
    }
    float g = glossy / total;
    if (glossy > 0.0f && e_diffuse > 0.0f) g = fmax(g, SPECULAR_MIN_PICK);
    float norm = glossy > 0.0f ? g / glossy : 0.0f;
    l.p_coat = e_coat * norm;
    l.p_reflect = e_reflect * norm;
    l.p_glass = e_glass * norm;
    l.p_diffuse = 1.0f - g;
#if CLRT_FEATURE_SHEEN
    if (e_sheen > 0.0f) {
        l.p_sheen = l.p_diffuse * (e_sheen / e_diffuse); /* exactly p_diffuse when nothing else is diffuse */
        l.p_diffuse -= l.p_sheen;
    }
#endif
    return l;
}

/* Bump shadowing, as Cycles does for a normal a Bump bent away from the smooth shading normal (s->bump_ng holds
 * the smooth one): light from the other side of the smooth surface than the bent normal says gets nothing, and
 * the diffuse lobe is shadowed like a GGX microsurface whose slopes are as steep as the bend (Conty Estevez,
 * Lecocq and Stein, "A Microfacet-Based Shadowing Function to Solve the Bump Terminator Problem", Ray Tracing
 * Gems 2019): alpha^2 = tan^2(bend) / 8, G1 = 2 / (1 + sqrt(1 + alpha^2 tan^2(theta_i))). Returns the diffuse
 * factor; *side is 0 where nothing reaches wi. An unbent surface gets 1 and 1. */
inline float bump_shadowing(const Surface *s, float3 n, float3 wi, float *side)
{
    *side = 1.0f;
    float3 smooth = s->bump_ng;
    if (!(dot(smooth, smooth) > 0.0f)) return 1.0f;
    float cos_si = dot(smooth, wi), cos_sn = dot(smooth, n);
    if (cos_si * cos_sn * dot(n, wi) < 0.0f) {
        *side = 0.0f;
        return 0.0f;
    }
    float ci = fabs(cos_si), cd = fabs(cos_sn);
    if (cd >= 1.0f || ci >= 1.0f) return 1.0f;
    if (ci < 1e-6f) return 0.0f;
    float alpha2 = clamp(0.125f * (1.0f / (cd * cd) - 1.0f), 0.0f, 1.0f);
    return 2.0f / (1.0f + sqrt(1.0f + alpha2 * (1.0f / (ci * ci) - 1.0f)));
}

/* f(wo, wi) (without the cosine) in a local frame, wo.z > 0, with the lobe weights at wo; *pdf is the sampling
 * density of wi (solid angle).
 * `shadow` scales the diffuse lobe (bump_shadowing; 1 for an unbent normal). */
inline float3 bsdf_eval_lobes(const Surface *s, const Lobes *lobes, float3 wo, float3 wi, float shadow,
                              float *pdf)
{
    *pdf = 0.0f;
    float co = wo.z;
    float ci = wi.z;
    const Lobes l = *lobes;
    float3 f = (float3)(0.0f);
    float pd = 0.0f;
    if (ci > 0.0f) {
        float3 h = normalize(wo + wi);
        float woh = dot(wo, h);
        if (s->diffuse_roughness > 0.0f) { /* Oren-Nayar; the Lambertian branch's arithmetic stays as it was */
            float3 diffuse = (l.dielectric * l.layer_below * shadow)
                             * oren_nayar(s->base, s->diffuse_roughness, co, ci, dot(wo, wi));
            f += l.tinted ? diffuse * l.below_tint : diffuse;
        } else {
            float3 diffuse = (l.dielectric * l.layer_below * CLRT_INV_PI * shadow) * s->base;
            f += l.tinted ? diffuse * l.below_tint : diffuse;
        }
        pd += l.p_diffuse * ci * CLRT_INV_PI;
#if CLRT_FEATURE_SHEEN
        if (l.sheen_a != 0.0f) { /* the sheen (kernels/sheen.cl), shadowed like the diffuse base */
            SheenFrame sf = lobes_sheen_frame(&l, wo);
            float3 w = sheen_local(&sf, wi);
            if (w.z > 0.0f) {
                SheenLtc ltc = lobes_sheen_ltc(&l);
                float shape = sheen_shape(&ltc, w);
                /* over ci, as the coat's: its own cosine w.z is the lobe's, the caller's is ci */
                f += l.sheen * (shape * shadow * (w.z / ci));
                pd += l.p_sheen * shape * w.z;
            }
        }
#endif
        if (woh > 0.0f) {
            if (surface_has_coat(s)) {
                float3 ch = h;    /* the half vector, and the cosines, about the coat's normal */
                float cco = co, cci = ci;
#if CLRT_FEATURE_COAT_NORMAL
                if (l.coat_frame) {
                    ch = coat_local(&l, h);
                    cco = dot(wo, l.coat_n);
                    cci = dot(wi, l.coat_n);
                }
                if (cco > 0.0f && cci > 0.0f)
#endif
                {
                    float ca = coat_lobe_alpha(s);
                    float d = ggx_d(ch, ca);
                    float lo = ggx_lambda(cco, ca);
                    float li = ggx_lambda(cci, ca);
                    /* over ci, not cci: the caller weighs f by the cosine about the shading normal, where the coat's
                     * own cosine belongs (Cycles' closures carry their own normal's cosine) */
                    f += s->coat * l.ms_coat * fresnel_dielectric(woh, s->coat_eta)
                         * (d / ((1.0f + lo + li) * 4.0f * cco * ci));
                    pd += l.p_coat * d / ((1.0f + lo) * 4.0f * cco);
                }
            }
            if (surface_anisotropic(s)) {
                /* the anisotropic metal and layer (aniso_lobe_alpha), and the isotropic glass reflection */
                if (l.metal > 0.0f || (l.dielectric > 0.0f && surface_has_layer(s))) {
                    float2 a = aniso_lobe_alpha(s);
                    float d = ggx_d_aniso(h, a.x, a.y);
                    float lo = ggx_lambda_aniso(wo, a.x, a.y);
                    float li = ggx_lambda_aniso(wi, a.x, a.y);
                    float3 fr = l.metal * l.ms_metal * metal_fresnel(s, woh);
                    if (surface_has_layer(s)) fr += l.dielectric * l.ms_layer * layer_fresnel(s, woh);
                    if (l.tinted) fr *= l.below_tint;
                    f += fr * (d / ((1.0f + lo + li) * 4.0f * co * ci));
                    pd += l.p_reflect * d / ((1.0f + lo) * 4.0f * co);
                }
                if (l.glass > 0.0f) {
                    float a = lobe_alpha(s);
                    float d = ggx_d(h, a);
                    float lo = ggx_lambda(co, a);
                    float li = ggx_lambda(ci, a);
                    float3 gr, gt;
                    float pick_reflect = glass_fresnel(s, woh, refraction_eta(s), &gr, &gt);
                    float3 fr = l.glass * l.ms_glass * gr;
                    if (l.tinted) fr *= l.below_tint;
                    f += fr * (d / ((1.0f + lo + li) * 4.0f * co * ci));
                    pd += l.p_glass * pick_reflect * d / ((1.0f + lo) * 4.0f * co);
                }
            } else if (l.metal > 0.0f || l.glass > 0.0f || (l.dielectric > 0.0f && surface_has_layer(s))) {
                float a = lobe_alpha(s);
                float d = ggx_d(h, a);
                float lo = ggx_lambda(co, a);
                float li = ggx_lambda(ci, a);
                float3 fr = l.metal * l.ms_metal * metal_fresnel(s, woh);
                if (surface_has_layer(s)) fr += l.dielectric * l.ms_layer * layer_fresnel(s, woh);
                float pick_reflect = 0.0f;
                if (l.glass > 0.0f) {
                    float3 gr, gt;
                    pick_reflect = glass_fresnel(s, woh, refraction_eta(s), &gr, &gt);
                    fr += l.glass * l.ms_glass * gr;
                }
                if (l.tinted) fr *= l.below_tint;
                f += fr * (d / ((1.0f + lo + li) * 4.0f * co * ci));
                pd += (l.p_reflect + l.p_glass * pick_reflect) * d / ((1.0f + lo) * 4.0f * co);
            }
        }
    } else if (ci < 0.0f && s->translucent) {
        f = (CLRT_INV_PI * shadow) * s->base;
        pd = l.p_translucent * -ci * CLRT_INV_PI;
    } else if (ci < 0.0f && l.glass > 0.0f) {
        float eta = refraction_eta(s);
        float3 h = wo + eta * wi;
        h = normalize(h.z < 0.0f ? -h : h);
        float woh = dot(wo, h);
        float wih = dot(wi, h);
        float denom = woh + eta * wih;
        if (woh > 0.0f && wih < 0.0f && denom != 0.0f) {
            float3 gr, gt;
            float pick_reflect = glass_fresnel(s, woh, eta, &gr, &gt);
            float a = lobe_alpha(s);
            float d = ggx_d(h, a);
            float lo = ggx_lambda(co, a);
            float li = ggx_lambda(ci, a);
            float jacobian = eta * eta * -wih / (denom * denom); /* d omega_h / d omega_i */
            f = l.glass * l.ms_glass * gt * (d * woh * jacobian / ((1.0f + lo + li) * co * -ci));
            if (l.tinted) f *= l.below_tint;
            pd = l.p_glass * (1.0f - pick_reflect) * d * woh * jacobian / ((1.0f + lo) * co);
        }
    }
    *pdf = pd;
    return f;
}

/* What every BSDF call at one shading point shares: the frame about the shading normal facing wo, and the lobe
 * weights at wo. The shade kernel makes it once per vertex for its light samples and its bounce (the weights were
 * computed anew by each call: 5% of an outdoor render's time, docs/benchmarks.md 2026-12-25). */
typedef struct {
    ShadingFrame fr;
    Lobes lobes;
} BsdfVertex;

inline BsdfVertex bsdf_vertex(const Surface *s, float3 n, float3 wo)
{
    BsdfVertex v;
    if (surface_anisotropic(s) && dot(s->tangent, s->tangent) > 0.0f)
        v.fr = tangent_frame(n, s->tangent, wo);
    else
        v.fr = shading_frame(n, wo);
    float cos_c = v.fr.wo.z;
#if CLRT_FEATURE_COAT_NORMAL
    float3 ct = (float3)(0.0f), cb = (float3)(0.0f), cn = (float3)(0.0f);
    bool coat_frame = surface_has_coat(s) && dot(s->coat_normal, s->coat_normal) > 0.0f;
    if (coat_frame) { /* Coat Normal: the coat lobe and its layering at the view's cosine about it */
        cn = normalize(frame_local(&v.fr, s->coat_normal));
        orthonormal_basis(cn, &ct, &cb);
        cos_c = clamp(dot(v.fr.wo, cn), BSDF_MIN_COS, 1.0f);
    }
#endif
    float cos_s = v.fr.wo.z;
    float3 sn = (float3)(0.0f, 0.0f, 1.0f);
#if CLRT_FEATURE_COAT_NORMAL
    if (coat_frame && s->sheen > 0.0f) { /* Cycles tilts the sheen's normal towards the coat's by Coat Weight */
        sn = normalize(mix(sn, cn, clamp(s->coat, 0.0f, 1.0f)));
        cos_s = clamp(dot(v.fr.wo, sn), BSDF_MIN_COS, 1.0f);
    }
#endif
    v.lobes = surface_lobes(s, v.fr.wo.z, cos_c, cos_s);
    v.lobes.sheen_n = sn;
#if CLRT_FEATURE_COAT_NORMAL
    v.lobes.coat_frame = coat_frame;
    v.lobes.coat_t = ct;
    v.lobes.coat_b = cb;
    v.lobes.coat_n = cn;
#endif
    return v;
}

/* f(wo, wi) (without the cosine) about the shading normal n of vertex v (made for n and wo); *pdf as
 * bsdf_eval_lobes'. */
inline float3 bsdf_eval_at(const Surface *s, const BsdfVertex *v, float3 n, float3 wi, float *pdf)
{
    float side;
    float shadow = bump_shadowing(s, n, wi, &side);
    return bsdf_eval_lobes(s, &v->lobes, v->fr.wo, frame_local(&v->fr, wi), shadow, pdf) * side;
}

/* --- The light passes (core/passes.py): what of a surface's scattering is diffuse, glossy or transmission, as
 * Cycles sorts its closures: the diffuse base and the Translucent BSDF diffuse, every microfacet reflection
 * (metal, specular layer, coat, glass reflecting) glossy, refraction transmission. --- */

/* The diffuse part of bsdf_eval_at(s, v, n, wi) (the same terms as bsdf_eval_lobes' diffuse base and
 * Translucent lobe; the rest of f is glossy above the surface and transmission below it). */
inline float3 bsdf_diffuse_part(const Surface *s, const BsdfVertex *v, float3 n, float3 wi)
{
    float side;
    float shadow = bump_shadowing(s, n, wi, &side);
    float3 wo = v->fr.wo, l = frame_local(&v->fr, wi);
    const Lobes lb = v->lobes;
    float3 f = (float3)(0.0f);
    if (l.z > 0.0f) {
        f = s->diffuse_roughness > 0.0f
                ? (lb.dielectric * lb.layer_below * shadow) * oren_nayar(s->base, s->diffuse_roughness, wo.z, l.z,
                                                                          dot(wo, l))
                : (lb.dielectric * lb.layer_below * CLRT_INV_PI * shadow) * s->base;
        if (lb.tinted) f *= lb.below_tint;
#if CLRT_FEATURE_SHEEN
        if (lb.sheen_a != 0.0f) { /* Cycles counts its sheen as diffuse */
            SheenLtc ltc = lobes_sheen_ltc(&lb);
            SheenFrame sf = lobes_sheen_frame(&lb, wo);
            float3 w = sheen_local(&sf, l);
            if (w.z > 0.0f) f += lb.sheen * (sheen_shape(&ltc, w) * shadow * (w.z / l.z));
        }
#endif
    } else if (l.z < 0.0f && s->translucent) {
        f = (CLRT_INV_PI * shadow) * s->base;
    }
    return f * side;
}

/* The shares of f (= bsdf_eval_at towards wi) that are diffuse and glossy (rgb, 0 where f is; transmission
 * takes the rest): how the light passes split light arriving from wi. */
inline void bsdf_pass_shares(const Surface *s, const BsdfVertex *v, float3 n, float3 wi, float3 f,
                             float3 *diffuse, float3 *glossy)
{
    float3 d = bsdf_diffuse_part(s, v, n, wi);
    int3 some = isnotequal(f, (float3)(0.0f));
    float3 share = select((float3)(0.0f), d / select((float3)(1.0f), f, some), some);
    *diffuse = share;
    bool above = dot(wi, v->fr.n) > 0.0f;
    *glossy = above ? select((float3)(0.0f), (float3)(1.0f) - share, some) : (float3)(0.0f);
}

/* The light passes' colours of a surface seen from v's wo (Cycles' Diffuse / Glossy / Transmission Color: each
 * closure's weight times its Fresnel at the view angle): the diffuse base's share (under the layers above it)
 * and the Translucent BSDF's colour; the metal's, the specular layer's, the coat's and the glass's reflectance;
 * the glass's transmittance. */
inline void surface_pass_colors(const Surface *s, const BsdfVertex *v, float3 *diffuse, float3 *glossy,
                                float3 *transmission)
{
    const Lobes lb = v->lobes;
    float co = v->fr.wo.z;
    float3 below = lb.tinted ? lb.below_tint : (float3)(1.0f);
    *diffuse = s->translucent ? s->base : (lb.dielectric * lb.layer_below) * s->base * below;

    float3 g = (float3)(0.0f), t = (float3)(0.0f);
    if (lb.metal > 0.0f) g += lb.metal * metal_fresnel(s, co);
    if (lb.dielectric > 0.0f && surface_has_layer(s)) g += lb.dielectric * layer_fresnel(s, co);
    if (lb.glass > 0.0f) {
        float3 gr, gt;
        glass_fresnel(s, co, refraction_eta(s), &gr, &gt);
        g += lb.glass * gr;
        t = lb.glass * gt;
    }
    float cco = co;
#if CLRT_FEATURE_COAT_NORMAL
    if (lb.coat_frame) cco = clamp(dot(v->fr.wo, lb.coat_n), BSDF_MIN_COS, 1.0f);
#endif
    *glossy = g * below + (surface_has_coat(s) ? (float3)(s->coat * fresnel_dielectric(cco, s->coat_eta)) : 0.0f);
    *transmission = t * below;
#if CLRT_FEATURE_SHEEN
    if (lb.sheen_a != 0.0f) { /* the coat under the sheen keeps what it leaves; the sheen counts as diffuse */
        float coat_g = surface_has_coat(s) ? s->coat * fresnel_dielectric(cco, s->coat_eta) : 0.0f;
        *glossy = g * below + coat_g * (s->sheen_bsdf ? 0.0f : clamp(1.0f - max3(lb.sheen), 0.0f, 1.0f));
        *diffuse += lb.sheen;
    }
#endif
}

inline float3 bsdf_eval(const Surface *s, float3 n, float3 wo, float3 wi, float *pdf)
{
    BsdfVertex v = bsdf_vertex(s, n, wo);
    return bsdf_eval_at(s, &v, n, wi, pdf);
}

/* Sample wi for wo about the shading normal n (vertex v, made for n and wo): *weight = f |cos_i| / pdf, *lobe the
 * kind of scattering (LOBE_*), *sharp whether the lobe sampled is at GGX_MIN_ALPHA (a smooth closure, not blurred),
 * which Cycles samples as a delta (singular, pdf 1e6): Filter Glossy does not count such a bounce's pdf. False when
 * the sample is lost (a reflection below or a refraction above the surface, or nothing scatters). */
inline bool bsdf_sample_at(const Surface *s, const BsdfVertex *v, float3 n, float u0, float u1, float u2,
                           float3 *wi, float3 *weight, float *pdf, int *lobe, bool *sharp)
{
    const ShadingFrame fr = v->fr;
    const Lobes lb = v->lobes;
    float3 l = (float3)(0.0f);
    bool refracted = false;
    *weight = (float3)(0.0f);
    *pdf = 0.0f;
    *lobe = LOBE_GLOSSY;
    *sharp = false;
    float c_reflect = lb.p_coat + lb.p_reflect;
    float c_glass = c_reflect + lb.p_glass;
    if (u0 < lb.p_coat) {
        float3 cwo = fr.wo;
#if CLRT_FEATURE_COAT_NORMAL
        if (lb.coat_frame) {
            cwo = coat_local(&lb, fr.wo);
            if (!(cwo.z > 0.0f)) return false; /* the view is below the coat's own horizon */
        }
#endif
        float3 h = ggx_sample_visible_normal(cwo, coat_lobe_alpha(s), u1, u2);
        l = 2.0f * dot(cwo, h) * h - cwo;
#if CLRT_FEATURE_COAT_NORMAL
        if (lb.coat_frame) l = coat_to_shading(&lb, l);
#endif
        *sharp = coat_lobe_alpha(s) <= GGX_MIN_ALPHA;
    } else if (u0 < c_reflect && surface_anisotropic(s)) {
        float2 a = aniso_lobe_alpha(s);
        float3 h = ggx_sample_visible_normal_aniso(fr.wo, a.x, a.y, u1, u2);
        l = 2.0f * dot(fr.wo, h) * h - fr.wo;
        *sharp = fmax(a.x, a.y) <= GGX_MIN_ALPHA;
    } else if (u0 < c_reflect) {
        float3 h = ggx_sample_visible_normal(fr.wo, lobe_alpha(s), u1, u2);
        l = 2.0f * dot(fr.wo, h) * h - fr.wo;
        *sharp = lobe_alpha(s) <= GGX_MIN_ALPHA;
    } else if (u0 < c_glass) {
        float3 h = ggx_sample_visible_normal(fr.wo, lobe_alpha(s), u1, u2);
        *sharp = lobe_alpha(s) <= GGX_MIN_ALPHA;
        float eta = refraction_eta(s);
        float woh = dot(fr.wo, h);
        float3 gr, gt;
        float pick_reflect = glass_fresnel(s, woh, eta, &gr, &gt);
        /* u0's place within the glass strategy's interval decides reflection or refraction. */
        float u = (u0 - c_reflect) / lb.p_glass;
        float sin2_t = (1.0f - woh * woh) / (eta * eta);
        if (u < pick_reflect || sin2_t >= 1.0f) {
            if (s->refraction_only) return false; /* total internal reflection: the Refraction BSDF has none */
            l = 2.0f * woh * h - fr.wo;
        } else {
            float cos_t = sqrt(1.0f - sin2_t);
            l = (woh / eta - cos_t) * h - fr.wo / eta;
            refracted = true;
            *lobe = LOBE_TRANSMISSION;
        }
#if CLRT_FEATURE_SHEEN
    } else if (lb.p_sheen > 0.0f && (u0 < c_glass + lb.p_sheen || !(lb.p_diffuse > 0.0f))) {
        *lobe = LOBE_DIFFUSE; /* as Cycles labels its sheen */
        SheenLtc ltc = lobes_sheen_ltc(&lb);
        SheenFrame sf = lobes_sheen_frame(&lb, fr.wo);
        l = sheen_to_shading(&sf, sheen_sample(&ltc, u1, u2));
#endif
    } else if (lb.p_translucent > 0.0f) {
        /* Cycles counts it as a transmission bounce (path_state_next: a transmitted ray, whatever its lobe) */
        *lobe = LOBE_TRANSMISSION;
        float2 cs = sqrt(u1) * unit_circle(u2);
        l = (float3)(cs.x, cs.y, -sqrt(fmax(0.0f, 1.0f - u1)));
        refracted = true;
    } else if (lb.p_diffuse > 0.0f) {
        *lobe = LOBE_DIFFUSE;
        float2 cs = sqrt(u1) * unit_circle(u2);
        l = (float3)(cs.x, cs.y, sqrt(fmax(0.0f, 1.0f - u1)));
    } else {
        return false;
    }
    if (refracted ? !(l.z < 0.0f) : !(l.z > 0.0f)) return false;
    l = normalize(l);
    float3 world = normalize(frame_world(&fr, l));
    float side;
    float shadow = bump_shadowing(s, n, world, &side);
    float3 f = bsdf_eval_lobes(s, &lb, fr.wo, l, shadow, pdf) * side;
    if (!(*pdf > 0.0f)) return false;
    *wi = world;
    *weight = f * (fabs(l.z) / *pdf);
    return true;
}

/* bsdf_sample_at for wo about n. */
inline bool bsdf_sample_lobe(const Surface *s, float3 n, float3 wo, float u0, float u1, float u2, float3 *wi,
                             float3 *weight, float *pdf, int *lobe, bool *sharp)
{
    BsdfVertex v = bsdf_vertex(s, n, wo);
    return bsdf_sample_at(s, &v, n, u0, u1, u2, wi, weight, pdf, lobe, sharp);
}

/* bsdf_sample_lobe without *sharp. */
inline bool bsdf_sample(const Surface *s, float3 n, float3 wo, float u0, float u1, float u2, float3 *wi,
                        float3 *weight, float *pdf, int *lobe)
{
    bool sharp;
    return bsdf_sample_lobe(s, n, wo, u0, u1, u2, wi, weight, pdf, lobe, &sharp);
}

#endif
