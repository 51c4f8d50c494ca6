/* Next-event estimation: a point on a light, seen from a shading point. */
#ifndef CLRT_LIGHTS_CL
#define CLRT_LIGHTS_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"

typedef struct {
    float3 wi;       /* unit direction from the shading point towards the light */
    float distance;  /* to the sampled point (CLRT_FAR for the sun) */
    float3 weight;   /* incident radiance times geometry term over the sampling pdf, without the surface cosine */
    float pdf;       /* solid-angle density of drawing wi (as hit_light() reports it for a bounce, for MIS);
                        0 for a delta light (no size), which bounces never find */
} LightSample;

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

/* The sun: irradiance E at normal incidence; with an angle, a disk of radius r = tan(half angle) at unit distance
 * of radiance E / area, sampled uniformly. The host stores r (axis_u.w) and two perpendicular radii of the disk
 * (axis_u.xyz, axis_v.xyz; core/lights.py), which a tan and a basis per sample cost before. */
inline bool sample_sun(__global const Light *light, float u1, float u2, LightSample *s)
{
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

inline bool sample_light(__global const Light *light, float3 p, float u1, float u2, LightSample *s)
{
    switch (LIGHT_TYPE(light)) {
    case LIGHT_POINT:
    case LIGHT_SPOT:
        return sample_point_like(light, p, u1, u2, s);
    case LIGHT_SUN:
        return sample_sun(light, u1, u2, s);
    case LIGHT_AREA:
        return sample_area(light, p, u1, u2, s);
    default:
        return false;
    }
}

/* Where the ray p + t d (t < tmax) meets a light with a size: area lights (one-sided), point and spot lights with a
 * radius (spheres) and suns with an angle (directions inside their cone,
 * for escaping rays). *radiance is what it emits towards p, *pdf the solid-angle density with which
 * sample_light() would have drawn this direction (the pick probability not included), so that a bounce that
 * finds the light can be weighed against light sampling (MIS). Lights are not in the BVH: like Cycles' lights
 * they do not stop the ray. */
inline bool hit_light(__global const Light *light, float3 p, float3 d, float tmax, float3 *radiance, float *pdf)
{
    int type = LIGHT_TYPE(light);
    if (type == LIGHT_AREA) {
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
    if (type == LIGHT_POINT || type == LIGHT_SPOT) {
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
    if (type == LIGHT_SUN) {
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
    return false;
}

/* Multiple importance sampling: the power heuristic weight of a strategy with pdf a against one with pdf b. */
inline float power_heuristic(float a, float b)
{
    float a2 = a * a;
    float b2 = b * b;
    return a2 + b2 > 0.0f ? a2 / (a2 + b2) : 0.0f;
}

/* The emitter whose CDF interval holds u: the largest i with cdf[i] <= u (cdf has count + 1 entries). */
inline int pick_emitter(__global const float *cdf, int count, float u)
{
    int lo = 0;
    int hi = count;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (cdf[mid] <= u) lo = mid;
        else hi = mid;
    }
    return lo;
}

/* A uniform point on an emissive triangle; *pdf is the solid-angle density of picking wi (given the triangle). */
inline bool sample_emissive_triangle(__global const Emitter *e, float3 p, float u1, float u2, float3 *wi,
                                     float *dist, float *pdf)
{
    float3 e1 = e->e1.xyz;
    float3 e2 = e->e2.xyz;
    float su = sqrt(u1);
    float3 q = e->v0.xyz + e1 * (su * (1.0f - u2)) + e2 * (su * u2);
    float3 n = cross(e1, e2);
    float twice_area = length(n);
    float3 to = q - p;
    float d2 = dot(to, to);
    if (!(twice_area > 0.0f && d2 > 0.0f)) return false;
    *dist = sqrt(d2);
    *wi = to / *dist;
    float cos_light = fabs(dot(n, *wi)) / twice_area; /* emission is two-sided */
    if (!(cos_light > 0.0f)) return false;
    *pdf = d2 / (cos_light * 0.5f * twice_area);
    return true;
}

/* --- Light selection (core/light_sampling.py) --------------------------------------------------------------- */

/* A node's importance at p: an estimate of the irradiance its emitters send to p, energy x cos(theta') x
 * cos(theta_i') / distance^2, where theta' = max(0, theta - theta_o - theta_u) is the smallest angle between an
 * emitter's normal and the direction to p that the node's bounds allow (theta: from the cone axis to p as seen
 * from the box centre, theta_u: the angular radius of the box's bounding sphere seen from p; 0 when theta' is past
 * theta_e, where no emitter of the node can send p any light), and theta_i' = max(0, theta_i - theta_u) the
 * smallest angle between the receiver's normal n.xyz and a direction into the bounds (0 past pi / 2: the node is
 * below the surface; n.w = 1: the surface transmits, both sides count; n = 0: no receiver term). Inside the
 * bounding sphere every direction is possible (no angular terms) and the distance to the centre is clamped to half
 * the sphere's radius (as Cycles clamps it): clamping to the whole radius would give every node that holds p the
 * same importance per unit energy, so a shading point just below a flat group of lights could not tell its nearby
 * half from its far one. */
inline float light_tree_importance(__global const LightTreeNode *node, float3 p, float4 n)
{
    float energy = node->bounds_min.w;
    if (!(energy > 0.0f)) return 0.0f;
    float3 lo = node->bounds_min.xyz;
    float3 hi = node->bounds_max.xyz;
    float3 half_extent = 0.5f * (hi - lo);
    float r2 = dot(half_extent, half_extent);
    float3 to_p = p - 0.5f * (lo + hi);
    float d2 = dot(to_p, to_p);
    if (!(d2 > r2)) return energy / fmax(fmax(d2, 0.25f * r2), 1e-20f); /* p inside the bounding sphere */
    /* The angles are combined through their cosines and sines (no inverse trigonometry): theta_u's from the
     * sphere, theta_o's and theta_e's precomputed in node->spread. */
    float inv_d = rsqrt(d2);
    float sin_u = sqrt(r2 / d2);
    float cos_u = sqrt(1.0f - r2 / d2);
    float cos_term = 1.0f;
    if (node->cone.w < CLRT_PI) {
        float cos_t = clamp(dot(node->cone.xyz, to_p) * inv_d, -1.0f, 1.0f);
        float c = 1.0f; /* cos(max(theta - theta_u - theta_o, 0)) */
        if (cos_t < cos_u) {
            float sin_t = sqrt(fmax(1.0f - cos_t * cos_t, 0.0f));
            float c1 = cos_t * cos_u + sin_t * sin_u; /* theta - theta_u > 0 */
            float s1 = sin_t * cos_u - cos_t * sin_u;
            float cos_o = node->spread.y;
            if (c1 < cos_o) c = c1 * cos_o + s1 * node->spread.z;
        }
        if (c <= node->spread.w) return 0.0f; /* past theta_e */
        cos_term = c;
    }
    if (dot(n.xyz, n.xyz) > 0.0f) {
        float cos_i = clamp(-dot(n.xyz, to_p) * inv_d, -1.0f, 1.0f);
        if (n.w > 0.0f) cos_i = fabs(cos_i);
        if (cos_i < cos_u) {
            float c = cos_i * cos_u + sqrt(fmax(1.0f - cos_i * cos_i, 0.0f)) * sin_u; /* cos(theta_i - theta_u) */
            if (c <= 0.0f) return 0.0f; /* the node is below the surface */
            cos_term *= c;
        }
    }
    return energy * cos_term / d2;
}

inline int light_tree_child(__global const LightTreeNode *tree, int node)
{
    return as_int(tree[node].bounds_max.w);
}

/* Walk from the root to one local emitter, each step choosing a child in proportion to its importance at p and
 * reusing u; *pdf the product of the choices. -1 when no emitter can light p. */
inline int sample_light_tree(__global const LightTreeNode *tree, float3 p, float4 n, float u, float *pdf)
{
    int node = 0;
    float prob = 1.0f;
    for (int depth = 0; depth < 32; ++depth) {
        int child = light_tree_child(tree, node);
        if (child < 0) {
            *pdf = prob;
            return -child - 1;
        }
        float left = light_tree_importance(&tree[child], p, n);
        float right = light_tree_importance(&tree[child + 1], p, n);
        float total = left + right;
        if (!(total > 0.0f)) return -1;
        float p_left = left / total;
        if (u < p_left) {
            u = u / p_left;
            prob *= p_left;
            node = child;
        } else {
            u = (u - p_left) / (1.0f - p_left);
            prob *= 1.0f - p_left;
            node = child + 1;
        }
        u = fmin(u, 0x1.fffffep-1f);
    }
    return -1;
}

/* The probability that sample_light_tree at p reaches the leaf at the end of `trail` (bit d: right at depth d). */
inline float light_tree_pdf(__global const LightTreeNode *tree, uint trail, float3 p, float4 n)
{
    int node = 0;
    float prob = 1.0f;
    for (int depth = 0; depth < 32; ++depth) {
        int child = light_tree_child(tree, node);
        if (child < 0) return prob;
        float left = light_tree_importance(&tree[child], p, n);
        float right = light_tree_importance(&tree[child + 1], p, n);
        float total = left + right;
        if (!(total > 0.0f)) return 0.0f;
        float p_left = left / total;
        if ((trail >> depth) & 1u) {
            prob *= 1.0f - p_left;
            node = child + 1;
        } else {
            prob *= p_left;
            node = child;
        }
    }
    return 0.0f;
}

/* The probability of choosing the local group (the light tree) rather than the distant one (suns, world) at p:
 * the root's importance against the distant irradiance, which for suns alone (params->distant_cone) is bounded by
 * the receiver's cosine as a tree node's is (0 when every sun is below the receiver's horizon). */
inline float local_light_share(__global const RenderParams *params, __global const LightTreeNode *tree, float3 p,
                               float4 n)
{
    if (params->light_tree_nodes <= 0) return 0.0f;
    float distant = params->distant_importance;
    if (!(distant > 0.0f)) return 1.0f;
    float4 cone = params->distant_cone;
    if (dot(cone.xyz, cone.xyz) > 0.0f && dot(n.xyz, n.xyz) > 0.0f) {
        /* cos(max(theta_i - theta_c, 0)), 0 past the horizon, from the cosines (cone.w = cos theta_c) */
        float cos_i = clamp(dot(n.xyz, cone.xyz), -1.0f, 1.0f);
        if (n.w > 0.0f) cos_i = fabs(cos_i);
        float cos_c = cone.w;
        if (cos_i < cos_c)
            distant *= fmax(cos_i * cos_c + sqrt((1.0f - cos_i * cos_i) * (1.0f - cos_c * cos_c)), 0.0f);
    }
    float tree_share = light_tree_importance(&tree[0], p, n);
    float total = tree_share + distant;
    return total > 0.0f ? tree_share / total : 1.0f;
}

/* Which emitters a light sample chooses among (RenderParams.split_light_groups): every one, by the local share
 * (one light sample per vertex); or, where the scene has both groups, one sample of each group per vertex, each
 * group's emitter chosen with the probability of its own group alone. */
#define LIGHT_GROUPS_MIXED 0
#define LIGHT_GROUP_LOCAL 1
#define LIGHT_GROUP_DISTANT 2

/* The emitter next-event estimation samples at p for the receiver n (as light_tree_importance takes it; -1:
 * none can light p) from `group` (LIGHT_GROUP*) and *pick, the probability of choosing it. distant_cdf: the CDF
 * over the distant emitters (emitter_count + 1 entries; local ones have no width). */
inline int choose_emitter(__global const RenderParams *params, __global const LightTreeNode *tree,
                          __global const float *distant_cdf, float3 p, float4 n, float u, int group, float *pick)
{
    float tree_share = group == LIGHT_GROUP_LOCAL ? (params->light_tree_nodes > 0 ? 1.0f : 0.0f)
                     : group == LIGHT_GROUP_DISTANT ? 0.0f : local_light_share(params, tree, p, n);
    if (u < tree_share) {
        float tree_pdf;
        int e = sample_light_tree(tree, p, n, fmin(u / tree_share, 0x1.fffffep-1f), &tree_pdf);
        *pick = tree_share * tree_pdf;
        return e;
    }
    if (!(params->distant_importance > 0.0f) || group == LIGHT_GROUP_LOCAL) return -1;
    float u_distant = fmin((u - tree_share) / (1.0f - tree_share), 0x1.fffffep-1f);
    int e = pick_emitter(distant_cdf, params->emitter_count, u_distant);
    *pick = (1.0f - tree_share) * (distant_cdf[e + 1] - distant_cdf[e]);
    return e;
}

/* The probability that choose_emitter at (p, n) picks emitter e (for MIS when a bounce finds it). */
inline float emitter_pick_probability(__global const RenderParams *params, __global const LightTreeNode *tree,
                                      __global const float *distant_cdf, __global const Emitter *emitters, int e,
                                      float3 p, float4 n)
{
    int kind = EMITTER_KIND(emitters[e]);
    bool distant = kind == EMITTER_SUN || kind == EMITTER_WORLD;
    /* Split groups: each group's own sample found it, chosen within its group alone. */
    float tree_share = params->split_light_groups ? (distant ? 0.0f : 1.0f) : local_light_share(params, tree, p, n);
    if (distant)
        return (1.0f - tree_share) * (distant_cdf[e + 1] - distant_cdf[e]);
    return tree_share * light_tree_pdf(tree, as_uint(emitters[e].e2.w), p, n);
}

#endif
