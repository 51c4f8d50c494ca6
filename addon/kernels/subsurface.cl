/* Subsurface scattering as a random walk inside the mesh (built only where a closure has a Subsurface Weight:
 * CLRT_FEATURE_SUBSURFACE, kernels/types.h). The estimator is Cycles' (Chiang, Kutz and Burley 2016, "Practical
 * and Controllable Subsurface Scattering for Production Path Tracing"), written here from the papers:
 *
 * - The surface's colour A (Base Color) and mean free path d (subsurface_mean_free_path) per channel become a
 *   homogeneous medium: the single-scattering albedo alpha that makes a semi-infinite medium reflect A in total
 *   (subsurface_albedo_inversion: the fit of Wrenninge, Villemin and Hery 2017, "Path Traced Subsurface
 *   Scattering using Anisotropic Phase Functions and Non-Exponential Free Flights", over the anisotropy g), and
 *   sigma_t = 1 / (d (1 - g)). Channels of alpha under 0.2 are raised to 0.2 and their weight scaled by alpha / 0.2
 *   (as Cycles, which avoids the unbounded walks of nearly black media that way).
 * - The path enters through the surface (subsurface_entry): the Random Walk method refracts through a GGX
 *   microfacet of the closure's roughness at its IOR; Random Walk (Skin) takes a cosine-distributed direction
 *   half of the time and otherwise refracts through a microfacet of roughness 1 at Subsurface IOR. The entry's
 *   weight is 1: the specular layer above already took its Fresnel share from the diffuse base's weight.
 * - Inside, each step picks a channel by throughput x alpha, samples a free-flight distance from it and weighs
 *   by the pdf averaged over the channels (the one-sample MIS over channels of kernels/volume.cl, whose
 *   medium_sample_distance it is), traces the step against the entered instance's own mesh only (trace_mesh:
 *   "a walk is a loop of intersect steps inside one mesh"), and scatters by Henyey-Greenstein. Past 9 steps an
 *   anisotropic medium is replaced by its isotropic similar one (sigma_s (1 - g), g = 0), as Cycles does.
 * - The walk ends where a step reaches the mesh's surface: the path leaves there through a Lambertian surface
 *   (subsurface_exit_surface, Cycles' exit closure) with the walk's weight; a walk that does not come out within
 *   SUBSURFACE_MAX_STEPS steps ends the path.
 * Cycles guides its walk's directions (Dwivedi sampling) to converge faster; that changes the noise, not the
 * expected image, and is not done here. */
#ifndef CLRT_SUBSURFACE_CL
#define CLRT_SUBSURFACE_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"
#include "sampler.cl"
#include "microfacet.cl"
#include "bsdf.cl"
#include "volume.cl"
#include "instance.cl"
#include "traverse.cl"

#define SUBSURFACE_MIN_ALPHA 0.2f
#define SUBSURFACE_SIMILARITY_STEPS 9 /* steps with the medium's own anisotropy; the isotropic similar one after */
#define SUBSURFACE_MIN_RADIUS 1e-8f   /* a smaller mean free path scatters as the diffuse base (Cycles' cutoff) */
#define SUBSURFACE_THROUGHPUT_EPSILON 1e-6f

/* p(x) = c[0] + c[1] x + ... + c[7] x^7 */
inline float subsurface_poly7(float x, float c0, float c1, float c2, float c3, float c4, float c5, float c6,
                              float c7)
{
    return c0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * (c5 + x * (c6 + x * c7))))));
}

/* The single-scattering albedo of a medium of anisotropy g whose semi-infinite slab reflects the multiple-scattering
 * albedo `albedo` (Wrenninge et al. 2017's fit: a blend by albedo^(1/4) of two curves a * atan(b albedo)^c, their
 * coefficients polynomials in g). */
inline float subsurface_albedo_inversion(float albedo, float g)
{
    float a1 = subsurface_poly7(g, 1.8260523782f, -1.28451056436f, -1.79904629312f, 9.19393289202f, -22.8215585862f,
                                32.0234874259f, -23.6264803333f, 7.21067002658f);
    float b1 = 4.98511194385f + 0.127355959438f * exp(subsurface_poly7(g, 0.0f, 31.1491581433f, -201.847017512f,
                                                                       841.576016723f, -2018.09288505f,
                                                                       2731.71560286f, -1935.41424244f,
                                                                       559.009054474f));
    float c1 = subsurface_poly7(g, 1.09686102424f, -0.394704063468f, 1.05258115941f, -8.83963712726f, 28.8643230661f,
                                -46.8802913581f, 38.5402837518f, -12.7181042538f);
    float a2 = subsurface_poly7(g, 0.496310210422f, 0.360146581622f, -2.15139309747f, 17.8896899217f,
                                -55.2984010333f, 82.065982243f, -58.5106008578f, 15.8478295021f);
    float b2 = 4.23190299701f + 0.00310603949088f * exp(subsurface_poly7(g, 0.0f, 76.7316253952f, -594.356773233f,
                                                                         2448.8834203f, -5576.68528998f,
                                                                         7116.60171912f, -4763.54467887f,
                                                                         1303.5318055f));
    float c2 = subsurface_poly7(g, 2.40602999408f, -2.51814844609f, 9.18494908356f, -79.2191708682f, 259.082868209f,
                                -403.613804597f, 302.85712436f, -87.4370473567f);
    float blend = pow(albedo, 0.25f);
    float a = (1.0f - blend) * a1 * pow(atan(b1 * albedo), c1) + blend * a2 * pow(atan(b2 * albedo), c2);
    return clamp(a, 0.0f, 0.999999f);
}

/* The total diffuse reflectance of a semi-infinite medium of reduced albedo a under the dipole approximation
 * (Jensen, Marschner, Levoy and Hanrahan 2001; k = 4/3 (1 + F_dr) / (1 - F_dr)). */
inline float subsurface_dipole_reflectance(float a, float k)
{
    float s = sqrt(3.0f * (1.0f - a));
    return 0.5f * a * (1.0f + exp(-k * s)) * exp(-s);
}

/* The reduced albedo whose dipole reflectance is rd: bisection (the reflectance grows with the albedo). */
inline float subsurface_dipole_albedo(float rd, float k)
{
    if (rd < 1e-4f) return 0.0f;
    if (rd >= 0.995f) return 0.999999f;
    float lo = 0.0f, hi = 1.0f, mid = 0.5f;
    for (int i = 0; i < 12; ++i) {
        mid = 0.5f * (lo + hi);
        if (subsurface_dipole_reflectance(mid, k) < rd) lo = mid;
        else hi = mid;
    }
    return mid;
}

/* The walk's mean free path per channel, as Cycles reads Radius x Scale: Random Walk scales it by 1 / (4 pi) (the
 * scale that matched its earlier diffusion profiles); Random Walk (Skin) by the diffusion length of the dipole
 * with the base colour as its reflectance, sqrt(3 (1 - a')), at Subsurface IOR (F_dr: Egan and Hilgeman's fit of
 * the diffuse Fresnel reflectance), so that a texture's colours keep their look. */
inline float3 subsurface_mean_free_path(const Surface *s)
{
    if (s->subsurface_method != SUBSURFACE_RANDOM_WALK_SKIN) return s->subsurface_radius * (0.25f * CLRT_INV_PI);
    float ior = clamp(s->subsurface_ior, 1.01f, 3.8f);
    float inv = 1.0f / ior;
    float fdr = inv * (-1.440f * inv + 0.710f) + 0.668f + 0.0636f * ior;
    float k = (4.0f / 3.0f) * (1.0f + fdr) / (1.0f - fdr);
    float3 A = clamp(s->base, 0.0f, 1.0f);
    float3 a = (float3)(subsurface_dipole_albedo(A.x, k), subsurface_dipole_albedo(A.y, k),
                        subsurface_dipole_albedo(A.z, k));
    return s->subsurface_radius * sqrt(3.0f * ((float3)(1.0f) - a));
}

/* The walk's medium for surface s, and the weight its coefficients carry (0 where the base colour is, the
 * low-alpha scaling elsewhere). */
inline Medium subsurface_medium(const Surface *s, float3 *weight)
{
    float g = clamp(s->subsurface_anisotropy, 0.0f, 0.9f);
    float3 A = clamp(s->base, 0.0f, 1.0f);
    float3 alpha = (float3)(subsurface_albedo_inversion(A.x, g), subsurface_albedo_inversion(A.y, g),
                            subsurface_albedo_inversion(A.z, g));
    float3 sigma_t = (1.0f / (1.0f - g)) / fmax(subsurface_mean_free_path(s), (float3)(1e-16f));
    float3 w = select((float3)(1.0f), (float3)(0.0f), A <= (float3)(0.0f));
    float3 raised = fmax(alpha, (float3)(SUBSURFACE_MIN_ALPHA));
    *weight = w * alpha / raised;
    Medium m;
    m.sigma_s = sigma_t * raised;
    m.sigma_a = sigma_t - m.sigma_s;
    m.g = g;
    return m;
}

/* The direction into the surface at normal n (unit, on wo's side) for the view direction wo, from two uniform
 * numbers; false where there is none. */
inline bool subsurface_entry(const Surface *s, float3 n, float3 wo, float u1, float u2, float3 *d)
{
    float alpha = fmax(s->alpha, GGX_MIN_ALPHA);
    if (s->subsurface_method == SUBSURFACE_RANDOM_WALK_SKIN) {
        if (u1 < 0.5f) {
            *d = sample_cosine_hemisphere(-n, 2.0f * u1, u2);
            return true;
        }
        u1 = 2.0f * (u1 - 0.5f);
        alpha = 1.0f;
    }
    float cos_o = dot(n, wo);
    if (!(cos_o > 0.0f)) return false;
    float3 t, b;
    orthonormal_basis(n, &t, &b);
    float3 h_local = ggx_sample_visible_normal((float3)(dot(t, wo), dot(b, wo), cos_o), alpha, u1, u2);
    float3 h = h_local.x * t + h_local.y * b + h_local.z * n;
    float inv_eta = 1.0f / clamp(s->subsurface_ior, 1.01f, 3.8f);
    float cos_h = dot(h, wo);
    float k = 1.0f - inv_eta * inv_eta * (1.0f - cos_h * cos_h); /* > 0: entering a denser medium */
    float cos_t = fmax(sqrt(fmax(k, 0.0f)), 1e-7f);
    *d = normalize(-inv_eta * wo + (inv_eta * cos_h - cos_t) * h);
    return true;
}

/* Where a walk came out: the hit on the mesh's surface of the last step, from `origin` along `dir`, and the
 * walk's weight (the medium's included). */
typedef struct {
    Hit hit;
    float3 origin, dir;
    float3 weight;
} SubsurfaceExit;

/* The walk from the entry point p (ng: the geometric normal on the outside) along d inside the mesh of instance
 * `instance` (inst: its record at the ray's time): true where it comes out (*out). `throughput` is the path's at
 * the entry (the channels are picked by it). Draws from rng (a stream of its own). */
inline bool subsurface_walk(const SceneBuffers *scene, int instance, const Instance *inst, float3 p, float3 ng,
                            float3 d, const Surface *s, float3 throughput, uint4 *rng, SubsurfaceExit *out)
{
    float3 w;
    Medium own = subsurface_medium(s, &w);
    Medium similar = own;
    similar.sigma_s = own.sigma_s * (1.0f - own.g); /* sigma_a stays: sigma_t* = sigma_t - sigma_s + sigma_s* */
    similar.g = 0.0f;
    AlphaTest opaque = opaque_alpha_test(scene); /* the walk sees every triangle of its mesh */
    __global const Instance *stored = &scene->instances[instance];
    float3 origin = offset_ray_origin(p, -ng);
    for (int step = 0; step < SUBSURFACE_MAX_STEPS; ++step) {
        Medium m = step <= SUBSURFACE_SIMILARITY_STEPS ? own : similar;
        if (step > 0) { /* the first step goes along the entry's direction */
            float u1 = rng_uniform(rng);
            float u2 = rng_uniform(rng);
            float pdf;
            d = hg_sample(d, m.g, u1, u2, &pdf); /* sampled exactly: phase / pdf = 1 */
        }
        Hit h;
        h.t = CLRT_FAR;
        h.u = h.v = 0.0f;
        h.prim = -1;
        h.instance = -1;
        /* the direction is not normalised in object space, so t measures world-space distance */
        bool found = trace_mesh(scene->nodes, scene->tris, inst->info.x, instance_point_to_object_p(inst, origin),
                                instance_vector_to_object_p(inst, d), 0.0f, false, &opaque, stored, instance, &h);
        float length = found ? h.t : CLRT_FAR;
        float3 channel_p = medium_channel_probabilities(&m, throughput * w);
        float uc = rng_uniform(rng);
        float ud = rng_uniform(rng);
        float t;
        float3 step_weight;
        bool scatters = medium_sample_distance(&m, length, channel_p, uc, ud, &t, &step_weight);
        w *= step_weight;
        if (!scatters) {
            if (!found) return false;
            out->hit = h;
            out->origin = origin;
            out->dir = d;
            out->weight = w;
            return true;
        }
        origin += t * d;
        if (!(max3(throughput * w) >= SUBSURFACE_THROUGHPUT_EPSILON)) return false;
    }
    return false;
}

/* The surface the path leaves through at the walk's exit: white Lambertian, nothing else (Cycles' exit closure).
 * Light Paths' blur and cuts stay (they touch no diffuse lobe). */
inline void subsurface_exit_surface(Surface *s)
{
    s->base = (float3)(1.0f);
    s->metallic = 0.0f;
    s->eta = 1.0f;
    s->tint = (float3)(1.0f);
    s->transmission = 0.0f;
    s->coat = 0.0f;
    s->diffuse_roughness = 0.0f;
    s->film_thickness = 0.0f;
    s->refraction_only = s->glass_bsdf = s->glossy_bsdf = s->translucent = 0;
    s->multiscatter = 0;
    s->bump_ng = (float3)(0.0f);
    s->aniso_k = 1.0f;
    s->tangent = (float3)(0.0f);
    s->subsurface = 0.0f;
    s->diffuse_share = 1.0f;
    s->sheen = 0.0f; /* no sheen or coat normal of the entered surface either */
    s->sheen_bsdf = 0;
    s->coat_normal = (float3)(0.0f);
}

/* The walk's own random numbers: a stream seeded by the pixel's key, the sample and the bounce (as the volume
 * decisions' sampler_begin_volume), so the path's stratified sets keep their numbers. */
inline void sampler_begin_subsurface(uint4 *state, int bounce)
{
    uint index = state->w >> SAMPLER_DIMENSION_BITS;
    uint h = sampler_hash(state->z ^ sampler_hash(index + 0x51ed270bu) ^ sampler_hash((uint)bounce + 0x3c6ef372u));
    state->x = h | 1u;
    state->y = 1u + sampler_hash(h) % (MWC64X_A - 2u);
    state->w = (state->w & ~SAMPLER_DIMENSION_MASK) | (SAMPLER_DIMENSIONS + 1u);
}

#endif
