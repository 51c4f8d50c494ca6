/* Next-event estimation: a point on a light, seen from a shading point. */
#ifndef CLRT_LIGHTS_CL
#define CLRT_LIGHTS_CL

typedef struct {
    float3 wi;       /* unit direction from the shading point towards the light */
    float distance;  /* to the sampled point (CLRT_FAR for the sun) */
    float3 weight;   /* incident radiance times geometry term over the sampling pdf, without the surface cosine */
    float pdf;       /* solid-angle density of drawing wi (as hit_light() reports it for a bounce, for MIS);
                        0 for a delta light (no size), which bounces never find */
} LightSample;

/* A uniform point on a disk of radius r perpendicular to unit axis w, centred on c. */
inline float3 disk_point(float3 c, float3 w, float r, float u1, float u2)
{
    float3 t, b;
    orthonormal_basis(w, &t, &b);
    float rr = r * sqrt(u1);
    float phi = 2.0f * CLRT_PI * u2;
    return c + rr * (cos(phi) * t + sin(phi) * b);
}

/* Point and spot lights: radiant intensity I; with a radius, a disk facing the shading point of radiance
 * I / (pi r^2), so the far field is the same as the point's. */
inline bool sample_point_like(__global const Light *light, float3 p, float u1, float u2, LightSample *s)
{
    float3 centre = light->position.xyz;
    float radius = light->direction.w;
    float3 to_centre = centre - p;
    float centre_dist = length(to_centre);
    if (!(centre_dist > 0.0f)) return false;
    float3 axis = to_centre / centre_dist;
    float3 target = radius > 0.0f ? disk_point(centre, axis, radius, u1, u2) : centre;
    float3 to = target - p;
    float d2 = dot(to, to);
    float dist = sqrt(d2);
    s->wi = to / dist;
    s->distance = dist;
    float cos_light = radius > 0.0f ? fabs(dot(s->wi, axis)) : 1.0f;
    float3 weight = light->color.xyz * (cos_light / d2);
    s->pdf = radius > 0.0f ? d2 / (cos_light * CLRT_PI * radius * radius) : 0.0f;
    if (LIGHT_TYPE(light) == LIGHT_SPOT) {
        /* The cone is tested along the direction to the sampled point of the disk, as Cycles does, so a spot with
         * a radius has an edge softened by the disk's angular size. */
        float cos_angle = dot(-s->wi, light->direction.xyz);
        float cos_half = light->color.w;
        float smooth_width = light->axis_u.w;
        if (cos_angle <= cos_half) return false;
        if (smooth_width > 0.0f) weight *= smoothstep(0.0f, 1.0f, (cos_angle - cos_half) / smooth_width);
    }
    s->weight = weight;
    return true;
}

/* The sun: irradiance E at normal incidence; with an angle, a disk of radius tan(half angle) at unit distance
 * of radiance E / area, sampled uniformly. */
inline bool sample_sun(__global const Light *light, float u1, float u2, LightSample *s)
{
    float3 towards = -light->direction.xyz;
    float half_angle = light->direction.w;
    float3 wi = towards;
    float falloff = 1.0f;
    s->pdf = 0.0f;
    if (half_angle > 0.0f) {
        float r = tan(half_angle);
        float3 q = disk_point(towards, towards, r, u1, u2);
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

/* One-sided rectangle or ellipse of radiance L, sampled uniformly by area. */
inline bool sample_area(__global const Light *light, float3 p, float u1, float u2, LightSample *s)
{
    float3 u = light->axis_u.xyz;
    float3 v = light->axis_v.xyz;
    float3 target;
    float area;
    if (as_int(light->axis_v.w) == AREA_ELLIPSE) {
        float r = sqrt(u1);
        float phi = 2.0f * CLRT_PI * u2;
        target = light->position.xyz + r * cos(phi) * u + r * sin(phi) * v;
        area = CLRT_PI * length(u) * length(v);
    } else {
        target = light->position.xyz + (2.0f * u1 - 1.0f) * u + (2.0f * u2 - 1.0f) * v;
        area = 4.0f * length(u) * length(v);
    }
    float3 to = target - p;
    float d2 = dot(to, to);
    float dist = sqrt(d2);
    if (!(dist > 0.0f)) return false;
    s->wi = to / dist;
    s->distance = dist;
    float cos_light = -dot(s->wi, light->direction.xyz);
    if (cos_light <= 0.0f) return false; /* behind the emitting side */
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
 * radius (the disk they present to p, as sampled above) and suns with an angle (directions inside their cone,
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
        if (as_int(light->axis_v.w) == AREA_ELLIPSE) {
            if (su * su + sv * sv > 1.0f) return false;
            area = CLRT_PI * length(u) * length(v);
        } else {
            if (fabs(su) > 1.0f || fabs(sv) > 1.0f) return false;
            area = 4.0f * length(u) * length(v);
        }
        *radiance = light->color.xyz;
        *pdf = t * t / (-denom * area);
        return true;
    }
    if (type == LIGHT_POINT || type == LIGHT_SPOT) {
        float radius = light->direction.w;
        if (!(radius > 0.0f)) return false;
        float3 to_centre = light->position.xyz - p;
        float centre_dist = length(to_centre);
        if (!(centre_dist > 0.0f)) return false;
        float3 axis = to_centre / centre_dist;
        float cos_axis = dot(d, axis);
        if (!(cos_axis > 0.0f)) return false;
        float t = centre_dist / cos_axis; /* to the disk through the centre, facing p */
        if (!(t < tmax)) return false;
        float3 q = p + t * d - light->position.xyz;
        if (dot(q, q) > radius * radius) return false;
        float3 L = light->color.xyz * (1.0f / (CLRT_PI * radius * radius));
        if (type == LIGHT_SPOT) {
            float cos_angle = dot(-d, light->direction.xyz);
            float cos_half = light->color.w;
            float smooth_width = light->axis_u.w;
            if (cos_angle <= cos_half) return false;
            if (smooth_width > 0.0f) L *= smoothstep(0.0f, 1.0f, (cos_angle - cos_half) / smooth_width);
        }
        *radiance = L;
        *pdf = t * t / (cos_axis * CLRT_PI * radius * radius);
        return true;
    }
    if (type == LIGHT_SUN) {
        float half_angle = light->direction.w;
        if (!(half_angle > 0.0f) || tmax < CLRT_FAR) return false; /* only rays that escape see the sun */
        float3 towards = -light->direction.xyz;
        float c = dot(d, towards);
        if (!(c > 0.0f)) return false;
        float3 q = d / c; /* on the unit-distance disk that sample_sun draws from */
        float r = tan(half_angle);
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

#endif
