/* Point and spot lights (LIGHT_POINT, LIGHT_SPOT; core/lights/point.py): sampling and hitting them. */
#ifndef CLRT_LIGHTS_POINT_CL
#define CLRT_LIGHTS_POINT_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "light_kinds.h"
#include "geometry.cl"
#include "light_sample.cl"

/* Point and spot lights: radiant intensity I; with a radius r, a sphere of radiance I / (pi r^2) (its projected
 * area is pi r^2 from every side, so the far field is the point's), sampled uniformly within the cone it
 * subtends at p (solid angle 2 pi (1 - cos theta_max), sin theta_max = r / distance). A point inside the sphere
 * gets no light from it. With LIGHT_SOFT_FALLOFF (Blender's Soft Falloff, Cycles' default) the radius is instead
 * a disk of the same radiance facing p, sampled uniformly by area: the far field is the same, near the light it
 * gives less (I / (d^2 + r^2) on its axis), and a surface through the light is lit smoothly. */
inline float sphere_cone_one_minus_cos(float sin2_max)
{
    return sin2_max / (1.0f + sqrt(fmax(1.0f - sin2_max, 0.0f))); /* 1 - cos theta_max without cancellation */
}

/* The spot's cone and smooth edge, along the unit direction `towards_p` from the light to the shading point. */
inline float spot_attenuation(__global const Light *light, float3 towards_p)
{
    if (LIGHT_TYPE(light) != LIGHT_SPOT) return 1.0f;
    float cos_angle = dot(towards_p, light->direction.xyz);
    float cos_half = light->color.w;
    float smooth_width = light->axis_u.w;
    if (cos_angle <= cos_half) return 0.0f;
    return smooth_width > 0.0f ? smoothstep(0.0f, 1.0f, (cos_angle - cos_half) / smooth_width) : 1.0f;
}

inline bool sample_point_like(__global const Light *light, float3 p, float u1, float u2, LightSample *s)
{
    float3 centre = light->position.xyz;
    float radius = light->direction.w;
    float3 to_centre = centre - p;
    float d2 = dot(to_centre, to_centre);
    if (!(d2 > 0.0f)) return false;
    float centre_dist = sqrt(d2);
    float3 axis = to_centre / centre_dist;
    float3 weight;
    if (radius > 0.0f && (LIGHT_FLAGS(*light) & LIGHT_SOFT_FALLOFF)) {
        float3 t, b;
        orthonormal_basis(axis, &t, &b);
        float2 cs = (radius * sqrt(u1)) * unit_circle(u2);
        float3 to_q = to_centre + cs.x * t + cs.y * b; /* a uniform point of the disk facing p */
        float dist2 = dot(to_q, to_q);
        s->distance = sqrt(dist2);
        s->wi = to_q / s->distance;
        float cos_light = dot(s->wi, axis); /* the disk's normal is -axis */
        if (!(cos_light > 0.0f)) return false;
        s->pdf = dist2 / (cos_light * CLRT_PI * radius * radius);
        weight = light->color.xyz * (cos_light / dist2); /* (I / (pi r^2)) / pdf */
    } else if (radius > 0.0f) {
        float r2 = radius * radius;
        if (!(d2 > r2)) return false;
        float omc = sphere_cone_one_minus_cos(r2 / d2);
        float x = u1 * omc; /* 1 - cos theta of the sample */
        float cos_theta = 1.0f - x;
        float sin_theta = sqrt(fmax(x * (2.0f - x), 0.0f));
        float2 cs = unit_circle(u2);
        float3 t, b;
        orthonormal_basis(axis, &t, &b);
        s->wi = normalize(cos_theta * axis + sin_theta * (cs.x * t + cs.y * b));
        /* The nearer intersection with the sphere: its distance along wi from p. */
        float along = centre_dist * cos_theta;
        float3 perp = to_centre - along * s->wi;
        s->distance = along - sqrt(fmax(r2 - dot(perp, perp), 0.0f));
        float solid_angle = 2.0f * CLRT_PI * omc;
        s->pdf = 1.0f / solid_angle;
        weight = light->color.xyz * (solid_angle / (CLRT_PI * r2));
    } else {
        s->wi = axis;
        s->distance = centre_dist;
        s->pdf = 0.0f;
        weight = light->color.xyz * (1.0f / d2);
    }
    /* The cone is tested along the direction to the sampled point, as Cycles does, so a spot with a radius has an
     * edge softened by the sphere's angular size. */
    float spot = spot_attenuation(light, -s->wi);
    if (!(spot > 0.0f)) return false;
    s->weight = weight * spot;
    return true;
}

/* The ray p + t d (t < tmax) against this kind (kernels/lights.cl hit_light says what it reports). Forced
 * inline on PoCL, as when it was a branch of hit_light: the fast-math build rounds by where PoCL's calls are. */
HOT_INLINE bool hit_point_like(__global const Light *light, float3 p, float3 d, float tmax, float3 *radiance,
                               float *pdf)
{
    float radius = light->direction.w;
    if (!(radius > 0.0f)) return false;
    float3 to_centre = light->position.xyz - p;
    float d2 = dot(to_centre, to_centre);
    float r2 = radius * radius;
    if (LIGHT_FLAGS(*light) & LIGHT_SOFT_FALLOFF) { /* the disk facing p (sample_point_like) */
        if (!(d2 > 0.0f)) return false;
        float3 axis = to_centre * rsqrt(d2);
        float cos_light = dot(d, axis);
        if (!(cos_light > 0.0f)) return false;
        float t = sqrt(d2) / cos_light; /* to the disk's plane through the centre */
        if (!(t < tmax)) return false;
        float3 off = p + t * d - light->position.xyz;
        if (!(dot(off, off) <= r2)) return false;
        float spot = spot_attenuation(light, -d);
        if (!(spot > 0.0f)) return false;
        *radiance = light->color.xyz * (spot / (CLRT_PI * r2));
        *pdf = t * t / (cos_light * CLRT_PI * r2);
        return true;
    }
    if (!(d2 > r2)) return false; /* inside the sphere: no light (as sample_point_like) */
    float along = dot(d, to_centre);
    if (!(along > 0.0f)) return false;
    float3 perp = to_centre - along * d;
    float h2 = r2 - dot(perp, perp);
    if (!(h2 >= 0.0f)) return false;
    float t = along - sqrt(h2);
    if (!(t > 0.0f && t < tmax)) return false;
    float spot = spot_attenuation(light, -d);
    if (!(spot > 0.0f)) return false;
    *radiance = light->color.xyz * (spot / (CLRT_PI * r2));
    *pdf = 1.0f / (2.0f * CLRT_PI * sphere_cone_one_minus_cos(r2 / d2));
    return true;
}

#endif
