/* Surface scattering: the metallic/roughness/specular part of Blender's Principled BSDF.
 *
 *   f = (1 - metallic) * [ base / pi * (1 - F_d(cos_o))  +  GGX(wo, wi) * F_d(wo.h) ]
 *     +      metallic  *   GGX(wo, wi) * F_schlick(base, wo.h)
 *
 * GGX(wo, wi) = D(h) G2(wo, wi) / (4 cos_o cos_i): the Trowbridge-Reitz distribution with alpha = roughness^2 (as
 * Blender), Smith's height-correlated masking-shadowing G2 = 1 / (1 + Lambda(wo) + Lambda(wi)) (Cycles' choice),
 * single scattering only (Cycles' "GGX", not "Multiscatter GGX"). F_d is the exact unpolarised dielectric Fresnel
 * for the IOR that Blender 4.x derives from IOR and Specular IOR Level: F0 = ((ior - 1) / (ior + 1))^2 * 2 * level,
 * and back to an IOR. The conductor uses Schlick's Fresnel with F0 = base colour, which is what Cycles' F82-tint
 * model reduces to with a white Specular Tint (its default). The diffuse base is scaled by 1 - F_d(cos_o), the
 * Fresnel at the view angle standing in for the specular layer's directional albedo (Cycles uses a tabulated
 * albedo of the rough layer), so no energy is created; the layer's scaling makes the diffuse part non-reciprocal.
 * Alpha is clamped to GGX_MIN_ALPHA, so a smooth surface is a very sharp GGX lobe rather than a delta.
 *
 * Sampling picks the specular lobe (visible normals, Heitz 2018) with a probability from the lobes' estimated
 * albedos at cos_o, else a cosine-weighted direction; the pdf is the mixture's. Directions are world-space unit
 * vectors; wo points away from the surface, towards where the light goes. */
#ifndef CLRT_BSDF_CL
#define CLRT_BSDF_CL

#define GGX_MIN_ALPHA 1e-3f
#define BSDF_MIN_COS 1e-4f
#define SPECULAR_MIN_PICK 0.1f /* a specular layer is sampled at least this often, so highlights converge */

/* A cosine-distributed direction about unit n (pdf = cos / pi), so the Lambert weight f cos / pdf = albedo. */
inline float3 sample_cosine_hemisphere(float3 n, float u1, float u2)
{
    float3 t, b;
    orthonormal_basis(n, &t, &b);
    float r = sqrt(u1);
    float phi = 2.0f * CLRT_PI * u2;
    float z = sqrt(fmax(0.0f, 1.0f - u1));
    return normalize(r * cos(phi) * t + r * sin(phi) * b + z * n);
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
    int refraction_only;  /* Refraction BSDF: the refraction lobe alone */
} Surface;

inline float specular_eta(float ior, float level)
{
    float r = (ior - 1.0f) / (ior + 1.0f);
    float f0 = clamp(r * r * 2.0f * level, 0.0f, 0.99f);
    float s = sqrt(f0);
    return (1.0f + s) / (1.0f - s);
}

inline float ggx_alpha_of(float roughness)
{
    float r = clamp(roughness, 0.0f, 1.0f);
    return fmax(r * r, GGX_MIN_ALPHA);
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
    s.coat_eta = c->coat.z;
    s.refraction_only = as_int(c->tint.w) == CLOSURE_REFRACTION;
    return s;
}

/* Whether the surface reflects anything at all (a black Lambert surface ends its paths). */
inline bool surface_reflects(const Surface *s)
{
    return max3(s->base) > 0.0f || (s->metallic < 1.0f && s->eta > 1.0f) || s->metallic > 0.0f;
}

/* Unpolarised Fresnel reflectance of a dielectric of relative IOR eta >= 1, seen from outside. */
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

/* GGX distribution of the microfacet normal with local z = cos_h. */
inline float ggx_d(float cos_h, float alpha)
{
    float a2 = alpha * alpha;
    float c2 = cos_h * cos_h;
    float d = c2 * (a2 - 1.0f) + 1.0f;
    return a2 / (CLRT_PI * d * d);
}

/* Smith's Lambda for GGX, of a direction with local z = cos_t. */
inline float ggx_lambda(float cos_t, float alpha)
{
    float c2 = cos_t * cos_t;
    float tan2 = fmax(1.0f - c2, 0.0f) / c2;
    return 0.5f * (sqrt(1.0f + alpha * alpha * tan2) - 1.0f);
}

/* Visible-normal sampling (Heitz 2018, "Sampling the GGX distribution of visible normals"): a microfacet normal
 * distributed as G1(wo) max(0, wo.h) D(h) / cos_o, for a local wo with z > 0. */
inline float3 ggx_sample_visible_normal(float3 wo, float alpha, float u1, float u2)
{
    float3 vh = normalize((float3)(alpha * wo.x, alpha * wo.y, wo.z));
    float len2 = vh.x * vh.x + vh.y * vh.y;
    float3 t1 = len2 > 0.0f ? (float3)(-vh.y, vh.x, 0.0f) * rsqrt(len2) : (float3)(1.0f, 0.0f, 0.0f);
    float3 t2 = cross(vh, t1);
    float r = sqrt(u1);
    float phi = 2.0f * CLRT_PI * u2;
    float p1 = r * cos(phi);
    float p2 = r * sin(phi);
    float s = 0.5f * (1.0f + vh.z);
    p2 = (1.0f - s) * sqrt(fmax(1.0f - p1 * p1, 0.0f)) + s * p2;
    float3 nh = p1 * t1 + p2 * t2 + sqrt(fmax(1.0f - p1 * p1 - p2 * p2, 0.0f)) * vh;
    return normalize((float3)(alpha * nh.x, alpha * nh.y, fmax(nh.z, 0.0f)));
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

inline float3 frame_local(const ShadingFrame *f, float3 v) { return (float3)(dot(v, f->t), dot(v, f->b), dot(v, f->n)); }
inline float3 frame_world(const ShadingFrame *f, float3 v) { return v.x * f->t + v.y * f->b + v.z * f->n; }

/* The probability that sampling picks the specular lobe, from both lobes' albedo estimates at cos_o. */
inline float specular_pick(const Surface *s, float cos_o)
{
    float fd = s->eta > 1.0f ? fresnel_dielectric(cos_o, s->eta) : 0.0f;
    float spec = (1.0f - s->metallic) * fd + s->metallic * max3(fresnel_schlick(s->base, cos_o));
    float diff = (1.0f - s->metallic) * max3(s->base) * (1.0f - fd);
    if (!(spec > 0.0f)) return 0.0f;
    if (!(diff > 0.0f)) return 1.0f;
    return fmax(spec / (spec + diff), SPECULAR_MIN_PICK);
}

/* f(wo, wi) (without the cosine) in a local frame; *pdf is the sampling density of wi (solid angle). */
inline float3 bsdf_eval_local(const Surface *s, float3 wo, float3 wi, float *pdf)
{
    *pdf = 0.0f;
    float co = wo.z;
    float ci = wi.z;
    if (!(ci > 0.0f)) return (float3)(0.0f);
    float p_spec = specular_pick(s, co);
    bool has_layer = s->eta > 1.0f;
    float fd_o = has_layer ? fresnel_dielectric(co, s->eta) : 0.0f;
    float3 f = (1.0f - s->metallic) * (1.0f - fd_o) * CLRT_INV_PI * s->base;
    float pd = (1.0f - p_spec) * ci * CLRT_INV_PI;
    if ((has_layer && s->metallic < 1.0f) || s->metallic > 0.0f) {
        float3 h = normalize(wo + wi);
        float woh = dot(wo, h);
        if (woh > 0.0f) {
            float d = ggx_d(h.z, s->alpha);
            float lo = ggx_lambda(co, s->alpha);
            float li = ggx_lambda(ci, s->alpha);
            float3 fr = (1.0f - s->metallic) * (has_layer ? fresnel_dielectric(woh, s->eta) : 0.0f)
                      + s->metallic * fresnel_schlick(s->base, woh);
            f += fr * (d / ((1.0f + lo + li) * 4.0f * co * ci));
            pd += p_spec * d / ((1.0f + lo) * 4.0f * co);
        }
    }
    *pdf = pd;
    return f;
}

inline float3 bsdf_eval(const Surface *s, float3 n, float3 wo, float3 wi, float *pdf)
{
    ShadingFrame fr = shading_frame(n, wo);
    return bsdf_eval_local(s, fr.wo, frame_local(&fr, wi), pdf);
}

/* Sample wi for wo about the shading normal n: *weight = f cos_i / pdf. False when the sample is lost (below
 * the surface). */
inline bool bsdf_sample(const Surface *s, float3 n, float3 wo, float u0, float u1, float u2, float3 *wi,
                        float3 *weight, float *pdf, int *lobe)
{
    ShadingFrame fr = shading_frame(n, wo);
    float3 l;
    if (u0 < specular_pick(s, fr.wo.z)) {
        float3 h = ggx_sample_visible_normal(fr.wo, s->alpha, u1, u2);
        l = 2.0f * dot(fr.wo, h) * h - fr.wo;
        *lobe = LOBE_GLOSSY;
    } else {
        *lobe = LOBE_DIFFUSE;
        float r = sqrt(u1);
        float phi = 2.0f * CLRT_PI * u2;
        l = (float3)(r * cos(phi), r * sin(phi), sqrt(fmax(0.0f, 1.0f - u1)));
    }
    *weight = (float3)(0.0f);
    *pdf = 0.0f;
    if (!(l.z > 0.0f)) return false;
    l = normalize(l);
    float3 f = bsdf_eval_local(s, fr.wo, l, pdf);
    if (!(*pdf > 0.0f)) return false;
    *wi = normalize(frame_world(&fr, l));
    *weight = f * (l.z / *pdf);
    return true;
}

#endif
