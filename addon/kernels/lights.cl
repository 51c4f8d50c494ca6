/* Next-event estimation: a point on a light, seen from a shading point. Each kind samples and hits itself
 * (kernels/lights/<kind>.cl); this file picks the kind, and holds emissive triangles and light selection. The
 * kinds' files and their cases come from light_dispatch.h, generated from core/lights/<kind>.py, so a new kind
 * adds no line here. */
#ifndef CLRT_LIGHTS_CL
#define CLRT_LIGHTS_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"
#include "lights/light_sample.cl"
#include "light_dispatch.h"

/* A point on the light, seen from p: each kind's sample function (DEVICE_SAMPLE) takes these arguments. */
inline bool sample_light(__global const Light *light, float3 p, float u1, float u2, LightSample *s)
{
    switch (LIGHT_TYPE(light)) {
    LIGHT_SAMPLE_CASES(light, p, u1, u2, s)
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
    switch (LIGHT_TYPE(light)) {
    LIGHT_HIT_CASES(light, p, d, tmax, radiance, pdf) /* each kind's DEVICE_HIT takes these arguments */
    default:
        return false;
    }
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
