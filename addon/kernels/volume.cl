/* Homogeneous participating media (built only where the scene has one: CLRT_FEATURE_VOLUME, kernels/types.h).
 *
 * A medium is sigma_s (scattering), sigma_a (absorption) per channel and a Henyey-Greenstein anisotropy g, constant
 * over the world (medium 0) or inside a material's closed meshes (medium m + 1). A path's medium is
 * PathState.medium; the shade stage samples a free-flight distance along each ray segment in it
 * (medium_sample_distance), and a scatter before the surface becomes a path vertex: next-event estimation with the
 * phase function, then a phase-sampled bounce. Shadow rays multiply the transmittance exp(-sigma_t d) of each
 * medium they cross (shadow_transmittance in film.cl).
 *
 * Chromatic media as Cycles' homogeneous distance sampling: a channel is chosen in proportion to throughput x
 * albedo, its exponential gives the distance, and the weight divides by the pdf averaged over the channels (the
 * one-sample MIS over channels, "spectral MIS"), so each channel stays unbiased. */
#ifndef CLRT_VOLUME_CL
#define CLRT_VOLUME_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"
#include "sampler.cl"

typedef struct {
    float3 sigma_s;
    float3 sigma_a;
    float g; /* Henyey-Greenstein anisotropy: > 0 forward scattering */
    float3 emission; /* emitted radiance per unit length (Cycles' volume emission) */
} Medium;

inline Medium medium_at(__global const float4 *volumes, int medium)
{
    Medium m;
    __global const float4 *r = volumes + VOLUME_ROWS * medium;
    m.sigma_s = r[0].xyz;
    m.g = r[0].w;
    m.sigma_a = r[1].xyz;
    m.emission = r[2].xyz;
    return m;
}

inline bool medium_present(const Medium *m)
{
    return max3(m->sigma_s + m->sigma_a) > 0.0f;
}

/* exp(-sigma_t d); a segment that escapes (d ~ CLRT_FAR) in a medium is fully attenuated, as in Cycles. */
inline float3 medium_transmittance(const Medium *m, float d)
{
    float3 sigma_t = m->sigma_s + m->sigma_a;
    return (float3)(sigma_t.x > 0.0f ? exp(-sigma_t.x * d) : 1.0f, sigma_t.y > 0.0f ? exp(-sigma_t.y * d) : 1.0f,
                    sigma_t.z > 0.0f ? exp(-sigma_t.z * d) : 1.0f);
}

/* The radiance a segment of length d emits towards its start: the integral of emission x exp(-sigma_t t) over
 * [0, d], emission (1 - T(d)) / sigma_t per channel, emission d where the channel does not attenuate (Cycles'
 * volume_emission_integrate). A segment that escapes (d ~ CLRT_FAR) through a non-attenuating channel adds
 * nothing there rather than an unbounded value. The estimator adds it whole, whatever the distance sampling
 * decides: the emission term of the segment's radiance does not depend on that decision. */
inline float3 medium_emission(const Medium *m, float d)
{
    float3 sigma_t = m->sigma_s + m->sigma_a;
    float3 T = medium_transmittance(m, d);
    bool escapes = d >= CLRT_FAR;
    return m->emission * (float3)(sigma_t.x > 0.0f ? (1.0f - T.x) / sigma_t.x : escapes ? 0.0f : d,
                                  sigma_t.y > 0.0f ? (1.0f - T.y) / sigma_t.y : escapes ? 0.0f : d,
                                  sigma_t.z > 0.0f ? (1.0f - T.z) / sigma_t.z : escapes ? 0.0f : d);
}

/* Henyey-Greenstein: the density over solid angle of scattering by the angle whose cosine is cos_theta from the
 * propagation direction (forward scattering for g > 0). */
inline float hg_phase(float cos_theta, float g)
{
    float k = 1.0f + g * g - 2.0f * g * cos_theta;
    return (1.0f - g * g) / (4.0f * CLRT_PI * k * sqrt(k));
}

/* A direction from the HG lobe about the propagation direction d (unit) and its density. */
inline float3 hg_sample(float3 d, float g, float u1, float u2, float *pdf)
{
    float cos_theta;
    if (fabs(g) < 1e-3f) {
        cos_theta = 1.0f - 2.0f * u1;
    } else {
        float s = (1.0f - g * g) / (1.0f - g + 2.0f * g * u1);
        cos_theta = clamp((1.0f + g * g - s * s) / (2.0f * g), -1.0f, 1.0f);
    }
    float sin_theta = sqrt(fmax(1.0f - cos_theta * cos_theta, 0.0f));
    float phi = 2.0f * CLRT_PI * u2;
    float3 t, b;
    orthonormal_basis(d, &t, &b);
    *pdf = hg_phase(cos_theta, g);
    return normalize(t * (sin_theta * cos(phi)) + b * (sin_theta * sin(phi)) + d * cos_theta);
}

/* The channel probabilities of distance sampling: throughput x albedo, normalized (uniform over the channels that
 * attenuate where that is zero). */
inline float3 medium_channel_probabilities(const Medium *m, float3 throughput)
{
    float3 sigma_t = m->sigma_s + m->sigma_a;
    float3 albedo = (float3)(sigma_t.x > 0.0f ? m->sigma_s.x / sigma_t.x : 0.0f,
                             sigma_t.y > 0.0f ? m->sigma_s.y / sigma_t.y : 0.0f,
                             sigma_t.z > 0.0f ? m->sigma_s.z / sigma_t.z : 0.0f);
    float3 w = fabs(throughput) * albedo;
    float sum = w.x + w.y + w.z;
    if (!(sum > 0.0f)) {
        w = (float3)(sigma_t.x > 0.0f ? 1.0f : 0.0f, sigma_t.y > 0.0f ? 1.0f : 0.0f, sigma_t.z > 0.0f ? 1.0f : 0.0f);
        sum = w.x + w.y + w.z;
    }
    return sum > 0.0f ? w / sum : (float3)(1.0f / 3.0f);
}

/* The weight of passing a distance d without scattering: T(d) over its probability sum_c p_c T_c(d) (a
 * deterministic segment, `sampled` false, passes with probability 1: T(d)). */
inline float3 medium_pass_weight(const Medium *m, float3 channel_p, bool sampled, float d)
{
    float3 T = medium_transmittance(m, d);
    if (!sampled) return T;
    float P = dot(channel_p, T);
    return P > 0.0f ? T / P : (float3)(0.0f);
}

/* Free-flight sampling on the segment of length `length`: true and *t (from the segment's start) where the path
 * scatters there, *weight then sigma_s T(t) / pdf(t); false where it passes, *weight T / P(pass). */
inline bool medium_sample_distance(const Medium *m, float length, float3 channel_p, float u_channel, float u_distance,
                                   float *t, float3 *weight)
{
    float3 sigma_t = m->sigma_s + m->sigma_a;
    float st = u_channel < channel_p.x ? sigma_t.x : u_channel < channel_p.x + channel_p.y ? sigma_t.y : sigma_t.z;
    float ts = st > 0.0f ? -log(1.0f - u_distance) / st : CLRT_FAR;
    if (ts < length) {
        float3 T = medium_transmittance(m, ts);
        float pdf = dot(channel_p, sigma_t * T);
        *t = ts;
        *weight = pdf > 0.0f ? m->sigma_s * T / pdf : (float3)(0.0f);
        return true;
    }
    *t = length;
    *weight = medium_pass_weight(m, channel_p, true, length);
    return false;
}

/* Equiangular sampling (Kulla and Fajardo 2012) of a distance on a segment [0, length) from o along the unit d,
 * towards a light at c: density proportional to 1 / |o + t d - c|^2, which cancels the inverse-square falloff of
 * the light's in-scattering that distance sampling leaves heavy-tailed near the light. The segment's setup is
 * (delta: the closest approach's t, D: its distance, theta_a, theta_b: the angles of the segment's ends seen from
 * c); false where the line passes through c (D 0: no density). */
inline bool equiangular_setup(float3 o, float3 d, float3 c, float length, float4 *eq)
{
    float delta = dot(c - o, d);
    float3 closest = o + delta * d - c;
    float D = sqrt(dot(closest, closest));
    if (!(D > 1e-7f)) return false;
    *eq = (float4)(delta, D, atan2(-delta, D), atan2(fmin(length, CLRT_FAR) - delta, D));
    return eq->w > eq->z;
}

inline float equiangular_sample(float4 eq, float u)
{
    return eq.x + eq.y * tan(mix(eq.z, eq.w, u));
}

inline float equiangular_pdf(float4 eq, float t)
{
    float x = t - eq.x;
    return eq.y / ((eq.w - eq.z) * (eq.y * eq.y + x * x));
}

/* The density of distance sampling scattering at t (per unit length; its one-sample MIS over channels). */
inline float medium_scatter_pdf(const Medium *m, float3 channel_p, float t)
{
    return dot(channel_p, (m->sigma_s + m->sigma_a) * medium_transmittance(m, t));
}

/* The volume decisions of a ray segment (channel, distance) draw from a stream of their own, seeded by the
 * pixel's key, the sample, the bounce and the segment's start (a path passes several segments in one bounce);
 * the next sampler_begin_bounce returns to the stratified sets. */
inline void sampler_begin_volume(uint4 *state, int bounce, uint segment)
{
    uint index = state->w >> SAMPLER_DIMENSION_BITS;
    uint h = sampler_hash(state->z ^ sampler_hash(index + 0x7f4a7c15u) ^ sampler_hash((uint)bounce + 0x2c1b3c6du) ^
                          sampler_hash(segment + 0x94d049bbu));
    state->x = h | 1u;
    state->y = 1u + sampler_hash(h) % (MWC64X_A - 2u);
    state->w = (state->w & ~SAMPLER_DIMENSION_MASK) | (SAMPLER_DIMENSIONS + 1u);
}

#endif
