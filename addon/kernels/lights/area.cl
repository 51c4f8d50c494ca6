/* Area lights (LIGHT_AREA; core/lights/area.py): rectangles and ellipses, sampling and hitting them. */
#ifndef CLRT_LIGHTS_AREA_CL
#define CLRT_LIGHTS_AREA_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"
#include "light_sample.cl"

/* Spherical rectangles (Urena, Fajardo and King 2013): the rectangle corner + [0, 1] ex + [0, 1] ey as seen from
 * o, set up once for sampling it uniformly by solid angle. */
typedef struct {
    float3 o, x, y, z; /* the local frame: x along ex, y along ey, z facing away from o */
    float x0, y0, z0, x1, y1;
    float b0, b1, k, solid_angle;
} SphericalRectangle;

inline bool spherical_rectangle(float3 o, float3 corner, float3 ex, float3 ey, SphericalRectangle *r)
{
    float ex_len = length(ex);
    float ey_len = length(ey);
    r->o = o;
    r->x = ex / ex_len;
    r->y = ey / ey_len;
    r->z = cross(r->x, r->y);
    float3 d = corner - o;
    r->x0 = dot(d, r->x);
    r->y0 = dot(d, r->y);
    r->z0 = dot(d, r->z);
    if (r->z0 > 0.0f) {
        r->z0 = -r->z0;
        r->z = -r->z;
    }
    if (!(r->z0 < 0.0f)) return false; /* o in the rectangle's plane */
    r->x1 = r->x0 + ex_len;
    r->y1 = r->y0 + ey_len;
    float3 v00 = (float3)(r->x0, r->y0, r->z0);
    float3 v01 = (float3)(r->x0, r->y1, r->z0);
    float3 v10 = (float3)(r->x1, r->y0, r->z0);
    float3 v11 = (float3)(r->x1, r->y1, r->z0);
    float3 n0 = normalize(cross(v00, v10));
    float3 n1 = normalize(cross(v10, v11));
    float3 n2 = normalize(cross(v11, v01));
    float3 n3 = normalize(cross(v01, v00));
    float g0 = acos(clamp(-dot(n0, n1), -1.0f, 1.0f));
    float g1 = acos(clamp(-dot(n1, n2), -1.0f, 1.0f));
    float g2 = acos(clamp(-dot(n2, n3), -1.0f, 1.0f));
    float g3 = acos(clamp(-dot(n3, n0), -1.0f, 1.0f));
    r->b0 = n0.z;
    r->b1 = n2.z;
    r->k = 2.0f * CLRT_PI - g2 - g3;
    r->solid_angle = g0 + g1 - r->k;
    return r->solid_angle > 0.0f;
}

/* The point of the rectangle whose direction from o has the uniform solid-angle coordinates (u1, u2). */
inline float3 spherical_rectangle_point(const SphericalRectangle *r, float u1, float u2)
{
    float au = u1 * r->solid_angle + r->k;
    float cos_au;
    float sin_au = sincos(au, &cos_au);
    float fu = (cos_au * r->b0 - r->b1) / sin_au;
    float cu = clamp(copysign(1.0f, fu) * rsqrt(fu * fu + r->b0 * r->b0), -1.0f, 1.0f);
    float xu = clamp(-(cu * r->z0) * rsqrt(fmax(1.0f - cu * cu, 1e-20f)), r->x0, r->x1);
    float dd = sqrt(xu * xu + r->z0 * r->z0);
    float h0 = r->y0 * rsqrt(dd * dd + r->y0 * r->y0);
    float h1 = r->y1 * rsqrt(dd * dd + r->y1 * r->y1);
    float hv = h0 + u2 * (h1 - h0);
    float hv2 = hv * hv;
    float yv = hv2 < 1.0f - 1e-6f ? clamp(hv * dd * rsqrt(1.0f - hv2), r->y0, r->y1) : r->y1;
    return r->o + xu * r->x + yv * r->y + r->z0 * r->z;
}

/* Rectangles that look small from p (area / distance^2 below this) are sampled by area: uniform by area is then
 * nearly uniform by solid angle, and the spherical rectangle's solid angle (a sum of four angles near pi / 2
 * minus 2 pi) would lose its digits. */
#define SPHERICAL_RECTANGLE_MIN_SIZE 1e-2f

inline bool rectangle_by_solid_angle(__global const Light *light, float3 p, float area)
{
    float3 to = light->position.xyz - p;
    return area > SPHERICAL_RECTANGLE_MIN_SIZE * dot(to, to);
}

/* One-sided rectangle or ellipse of radiance L: rectangles by solid angle (area by area when they look small),
 * ellipses uniformly by area. */
inline bool sample_area(__global const Light *light, float3 p, float u1, float u2, LightSample *s)
{
    float3 u = light->axis_u.xyz;
    float3 v = light->axis_v.xyz;
    float3 n = light->direction.xyz;
    if (!(dot(p - light->position.xyz, n) > 0.0f)) return false; /* behind the emitting side */
    float3 target;
    float area;
    bool ellipse = LIGHT_AREA_SHAPE(*light) == AREA_ELLIPSE;
    if (ellipse) {
        float2 cs = sqrt(u1) * unit_circle(u2);
        target = light->position.xyz + cs.x * u + cs.y * v;
        area = CLRT_PI * length(u) * length(v);
    } else {
        area = 4.0f * length(u) * length(v);
        if (rectangle_by_solid_angle(light, p, area)) {
            SphericalRectangle rect;
            if (!spherical_rectangle(p, light->position.xyz - u - v, 2.0f * u, 2.0f * v, &rect)) return false;
            float3 to = spherical_rectangle_point(&rect, u1, u2) - p;
            float dist = length(to);
            if (!(dist > 0.0f)) return false;
            s->wi = to / dist;
            s->distance = dist;
            s->weight = light->color.xyz * rect.solid_angle;
            s->pdf = 1.0f / rect.solid_angle;
            return true;
        }
        target = light->position.xyz + (2.0f * u1 - 1.0f) * u + (2.0f * u2 - 1.0f) * v;
    }
    float3 to = target - p;
    float d2 = dot(to, to);
    float dist = sqrt(d2);
    if (!(dist > 0.0f)) return false;
    s->wi = to / dist;
    s->distance = dist;
    float cos_light = -dot(s->wi, n);
    if (cos_light <= 0.0f) return false;
    s->weight = light->color.xyz * (cos_light * area / d2);
    s->pdf = d2 / (cos_light * area);
    return true;
}

/* The ray p + t d (t < tmax) against this kind (kernels/lights.cl hit_light says what it reports). Forced
 * inline on PoCL, as when it was a branch of hit_light: the fast-math build rounds by where PoCL's calls are. */
HOT_INLINE bool hit_area(__global const Light *light, float3 p, float3 d, float tmax, float3 *radiance,
                         float *pdf)
{
    float3 n = light->direction.xyz;
    float denom = dot(d, n);
    if (!(denom < 0.0f)) return false; /* behind the emitting side, or parallel */
    float t = dot(light->position.xyz - p, n) / denom;
    if (!(t > 0.0f && t < tmax)) return false;
    float3 q = p + t * d - light->position.xyz;
    float3 u = light->axis_u.xyz;
    float3 v = light->axis_v.xyz;
    float su = dot(q, u) / dot(u, u); /* in units of the half extents */
    float sv = dot(q, v) / dot(v, v);
    float area;
    bool ellipse_light = LIGHT_AREA_SHAPE(*light) == AREA_ELLIPSE;
    if (ellipse_light) {
        if (su * su + sv * sv > 1.0f) return false;
        area = CLRT_PI * length(u) * length(v);
    } else {
        if (fabs(su) > 1.0f || fabs(sv) > 1.0f) return false;
        area = 4.0f * length(u) * length(v);
    }
    *radiance = light->color.xyz;
    SphericalRectangle rect;
    if (!ellipse_light && rectangle_by_solid_angle(light, p, area))
        *pdf = spherical_rectangle(p, light->position.xyz - u - v, 2.0f * u, 2.0f * v, &rect) ?
               1.0f / rect.solid_angle : 0.0f;
    else
        *pdf = t * t / (-denom * area);
    return true;
}

#endif
