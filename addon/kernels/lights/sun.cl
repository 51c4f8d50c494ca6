/* Sun lights (LIGHT_SUN; core/lights/sun.py): sampling and hitting them. */
#ifndef CLRT_LIGHTS_SUN_CL
#define CLRT_LIGHTS_SUN_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"
#include "light_sample.cl"

/* The sun: irradiance E at normal incidence; with an angle, a disk of radius r = tan(half angle) at unit distance
 * of radiance E / area, sampled uniformly. The host stores r (axis_u.w) and two perpendicular radii of the disk
 * (axis_u.xyz, axis_v.xyz; core/lights/sun.py), which a tan and a basis per sample cost before. */
inline bool sample_sun(__global const Light *light, float3 p, float u1, float u2, LightSample *s)
{
    (void)p; /* the same from every point; taken for the signature every kind's sample function has */
    float3 towards = -light->direction.xyz;
    float half_angle = light->direction.w;
    float3 wi = towards;
    float falloff = 1.0f;
    s->pdf = 0.0f;
    if (half_angle > 0.0f) {
        float r = light->axis_u.w;
        float2 cs = sqrt(u1) * unit_circle(u2);
        float3 q = towards + cs.x * light->axis_u.xyz + cs.y * light->axis_v.xyz;
        float d2 = dot(q, q);
        wi = q * rsqrt(d2);
        falloff = rsqrt(d2) / d2; /* cos_light / distance^2 on the unit-distance disk */
        s->pdf = d2 * sqrt(d2) / (CLRT_PI * r * r);
    }
    s->wi = wi;
    s->distance = CLRT_FAR;
    s->weight = light->color.xyz * falloff;
    return true;
}

/* The ray p + t d (t < tmax) against this kind (kernels/lights.cl hit_light says what it reports). Forced
 * inline on PoCL, as when it was a branch of hit_light: the fast-math build rounds by where PoCL's calls are. */
HOT_INLINE bool hit_sun(__global const Light *light, float3 p, float3 d, float tmax, float3 *radiance,
                        float *pdf)
{
    float half_angle = light->direction.w;
    if (!(half_angle > 0.0f) || tmax < CLRT_FAR) return false; /* only rays that escape see the sun */
    float3 towards = -light->direction.xyz;
    float c = dot(d, towards);
    if (!(c > 0.0f)) return false;
    float3 q = d / c; /* on the unit-distance disk that sample_sun draws from */
    float r = light->axis_u.w; /* tan(half_angle) */
    float3 off = q - towards;
    if (dot(off, off) > r * r) return false;
    float disk = CLRT_PI * r * r;
    float d2 = dot(q, q);
    *radiance = light->color.xyz * (1.0f / disk);
    *pdf = d2 * sqrt(d2) / disk; /* distance^2 / cos_light with cos_light = 1 / |q| */
    return true;
}

#endif
