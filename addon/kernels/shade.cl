/* The shade stage of the wavefront: for every live path, add what its hit emits, write one shadow ray towards
 * a light (next-event estimation), and either write the path's next ray or end it. */
#ifndef CLRT_SHADE_CL
#define CLRT_SHADE_CL

__kernel void shade(__global const RenderParams *params, __global const Camera *camera, __global Ray *rays,
                    __global const Hit *hits, __global const TriangleShading *shading,
                    __global const Material *materials, __global const Light *lights, __global PathState *paths,
                    __global int *active, __global uint2 *rng_states, __global Ray *shadow_rays,
                    __global int *shadow_active, __global ShadowSample *shadow_samples,
                    __global float4 *film_albedo, __global float4 *film_normal, __global float2 *film_depth)
{
    int i = get_global_id(0);
    if (i >= params->slot_count) return;
    shadow_active[i] = 0;
    if (!active[i]) return;

    PathState path = paths[i];
    Ray ray = rays[i];
    Hit hit = hits[i];
    float3 dir = ray.direction.xyz;
    float3 throughput = path.throughput.xyz;
    bool primary = path.bounce == 0;

    if (hit.prim < 0) { /* escaped to the world */
        if (!(primary && params->transparent_film)) path.radiance.xyz += throughput * params->world.xyz;
        path.flags &= ~PATH_ALIVE;
        active[i] = 0;
        paths[i] = path;
        return;
    }

    TriangleShading sh = shading[hit.prim];
    Material mat = materials[as_int(sh.n0.w)];
    float3 albedo = mat.albedo.xyz;
    float w = 1.0f - hit.u - hit.v;
    float3 ns = w * sh.n0.xyz + hit.u * sh.n1.xyz + hit.v * sh.n2.xyz;
    float3 ng = sh.ng.xyz;
    ns = dot(ns, ns) > 0.0f ? normalize(ns) : ng;
    /* Surfaces are two-sided: face both normals towards the incoming ray. */
    if (dot(ng, dir) > 0.0f) ng = -ng;
    if (dot(ns, ng) < 0.0f) ns = -ns;
    float3 p = ray.origin.xyz + hit.t * dir;

    path.radiance.xyz += throughput * mat.emission.xyz;
    if (primary) {
        path.flags |= PATH_PRIMARY_HIT;
        film_albedo[path.pixel] += (float4)(albedo, 1.0f);
        film_normal[path.pixel] += (float4)(ns, 1.0f);
        film_depth[path.pixel] += (float2)(hit.t * dot(dir, camera->forward.xyz), 1.0f);
    }

    uint2 rng = rng_states[i];
    float3 origin = offset_ray_origin(p, ng);
    bool reflects = max3(albedo) > 0.0f;
    int light_count = params->light_count;
    if (light_count > 0 && reflects) {
        int which = min((int)(rng_uniform(&rng) * (float)light_count), light_count - 1);
        float u1 = rng_uniform(&rng);
        float u2 = rng_uniform(&rng);
        LightSample ls;
        if (sample_light(&lights[which], p, u1, u2, &ls)) {
            float cos_surface = dot(ns, ls.wi);
            if (cos_surface > 0.0f && dot(ng, ls.wi) > 0.0f) {
                /* Lambert f = albedo / pi; one light of light_count picked uniformly. */
                float3 c = throughput * albedo * (CLRT_INV_PI * cos_surface * (float)light_count) * ls.weight;
                if (max3(c) > 0.0f) {
                    Ray sr;
                    sr.origin = (float4)(origin, 0.0f);
                    sr.direction = (float4)(ls.wi, ls.distance * (1.0f - 1e-4f));
                    shadow_rays[i] = sr;
                    shadow_samples[i].contribution = (float4)(c, 0.0f);
                    shadow_active[i] = 1;
                }
            }
        }
    }

    bool alive = reflects && path.bounce < params->max_bounces;
    if (alive) {
        float u1 = rng_uniform(&rng);
        float u2 = rng_uniform(&rng);
        float3 wi = sample_cosine_hemisphere(ns, u1, u2);
        alive = dot(wi, ng) > 0.0f; /* a shading normal can point below the true surface */
        throughput *= albedo;
        if (alive && path.bounce + 1 >= params->rr_start_bounce) {
            float survive = fmin(max3(throughput), 1.0f);
            alive = rng_uniform(&rng) < survive;
            throughput /= survive;
        }
        if (alive) {
            Ray next;
            next.origin = (float4)(origin, 0.0f);
            next.direction = (float4)(wi, CLRT_FAR);
            rays[i] = next;
            path.throughput.xyz = throughput;
            path.bounce += 1;
        }
    }
    if (!alive) {
        path.flags &= ~PATH_ALIVE;
        active[i] = 0;
    }
    rng_states[i] = rng;
    paths[i] = path;
}

#endif
