/* Test kernels: compiled only by the tests (tests/core/probes.py appends this file to CLRT's program), never into
 * a user's program. Each runs one device function over arrays so a test can hold it to a float64 reference. */

/* A test kernel (tests/core/test_bsdf.py, test_glass.py): the BSDF of one material about the normal +z, evaluated
 * and sampled for arrays of directions and random numbers. */

/* eval_out[i]: rgb f(wo[i], wi[i]), w its pdf. sample_out[i]: xyz the sampled wi for wo[i] and u[i].xyz, w its
 * pdf (0: no sample). weight_out[i]: rgb f cos / pdf of that sample, w its lobe (LOBE_*; -1: no sample).
 * backface != 0 sets the surface up as shade.cl does for a ray leaving the object (transmission_eta = 1 / IOR).
 * blur and cut are Light Paths > Caustics' changes to the surface (surface_blur, surface_cut). */
__kernel void bsdf_probe(__global const Closure *closure, __global const float4 *wo, __global const float4 *wi,
                         __global const float4 *u, __global float4 *eval_out, __global float4 *sample_out,
                         __global float4 *weight_out, int count, int backface, float blur, int cut)
{
    int i = get_global_id(0);
    if (i >= count) return;
    Surface s = surface_from_closure(&closure[0]);
    if (backface) s.transmission_eta = 1.0f / s.transmission_eta;
    surface_blur(&s, blur);
    surface_cut(&s, cut);
    float3 n = (float3)(0.0f, 0.0f, 1.0f);
    surface_orient(&s, n, (float3)(1.0f, 0.0f, 0.0f)); /* an anisotropic closure's tangent: +x, then its rotation */
    float pdf;
    float3 f = bsdf_eval(&s, n, wo[i].xyz, wi[i].xyz, &pdf);
    eval_out[i] = (float4)(f, pdf);
    float3 d = (float3)(0.0f);
    float3 weight;
    float spdf;
    int lobe;
    bool ok = bsdf_sample(&s, n, wo[i].xyz, u[i].x, u[i].y, u[i].z, &d, &weight, &spdf, &lobe);
    sample_out[i] = (float4)(d, ok ? spdf : 0.0f);
    weight_out[i] = (float4)(weight, ok ? (float)lobe : -1.0f);
}

/* out[i] = filter_glossy_blur(k, min_pdf[i]): the blur alpha Filter Glossy's kernel constant k gives a vertex. */
__kernel void filter_glossy_probe(__global const float *min_pdf, __global float *out, float k, int count)
{
    int i = get_global_id(0);
    if (i < count) out[i] = filter_glossy_blur(k, min_pdf[i]);
}

/* A test kernel (tests/core/test_textures.py): texture `index` sampled at an array of UVs, and one reference read
 * as a colour and as a float, so the sampler can be checked against a float64 reference without a render. */

/* rgba_out[i]: texture_sample at uv[i]. read_out[i]: xyz texture_color of ref at uv[i], w texture_float. */
__kernel void texture_probe(__global const TextureInfo *textures, __global const float4 *texels, int index, int ref,
                            __global const float2 *uv, __global float4 *rgba_out, __global float4 *read_out,
                            int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    rgba_out[i] = texture_sample(textures, texels, index, uv[i]);
    read_out[i] = (float4)(texture_color(textures, texels, ref, uv[i]), texture_float(textures, texels, ref, uv[i]));
}

/* A test kernel (tests/core/test_environment.py): per row, the radiance and sampling pdf along dirs[i] (shading
 * normal +z), and the direction sample_world draws from u[i].xy. radiance_out: rgb, w: pdf of dirs[i].
 * sample_out: xyz the drawn direction, w its pdf (0: none drawn). */
__kernel void world_probe(__global const RenderParams *params, __global const TextureInfo *textures,
                          __global const float4 *texels, __global const float *world_cdf,
                          __global const float4 *dirs, __global const float4 *u, __global float4 *radiance_out,
                          __global float4 *sample_out, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float3 ns = (float3)(0.0f, 0.0f, 1.0f);
    float3 d = dirs[i].xyz;
    radiance_out[i] = (float4)(world_radiance(params, textures, texels, d),
                               world_direction_pdf(params, world_cdf, ns, d));
    float3 wi = (float3)(0.0f);
    float pdf = 0.0f;
    bool ok = sample_world(params, world_cdf, ns, u[i].x, u[i].y, &wi, &pdf);
    sample_out[i] = (float4)(wi, ok ? pdf : 0.0f);
}

/* Raw generator output, for the tests that compare it with a big-integer reference. */
__kernel void rng_sequence(__global uint2 *states, __global uint *out, int steps, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    uint2 s = states[i];
    for (int k = 0; k < steps; ++k) out[i * steps + k] = mwc64x_next(&s);
    states[i] = s;
}

/* A test kernel (tests/core/test_light_sampling.py): for points[i] with receiver normals[i], the light
 * `light_index` sampled with u[i] (sample_out: xyz wi, w pdf (0: no sample); weight_out: rgb weight, w distance),
 * hit_light's radiance and pdf along dirs[i] (hit_out: rgb, w pdf; 0 on a miss), and the emitter choose_emitter
 * picks with u[i].z from group (int)u[i].w (LIGHT_GROUP*: 0 both, as one sample; 1 local, 2 distant, as split
 * groups choose) (pick_out: x emitter as float (-1: none), y its pick probability, z emitter_pick_probability
 * of that emitter, w that of emitter `light_index`). */
__kernel void light_probe(__global const RenderParams *params, __global const Light *lights,
                          __global const Emitter *emitters, __global const LightTreeNode *tree,
                          __global const float *distant_cdf, int light_index, __global const float4 *points,
                          __global const float4 *normals, __global const float4 *u, __global const float4 *dirs,
                          __global float4 *sample_out,
                          __global float4 *weight_out, __global float4 *hit_out, __global float4 *pick_out, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float3 p = points[i].xyz;
    float4 n = normals[i];
    LightSample ls;
    bool ok = light_index < params->analytic_light_count &&
              sample_light(&lights[light_index], p, u[i].x, u[i].y, &ls);
    sample_out[i] = ok ? (float4)(ls.wi, ls.pdf) : (float4)(0.0f);
    weight_out[i] = ok ? (float4)(ls.weight, ls.distance) : (float4)(0.0f);
    float3 L = (float3)(0.0f);
    float pdf = 0.0f;
    bool hit = light_index < params->analytic_light_count &&
               hit_light(&lights[light_index], p, dirs[i].xyz, CLRT_FAR, &L, &pdf);
    hit_out[i] = hit ? (float4)(L, pdf) : (float4)(0.0f);
    float pick = 0.0f;
    int e = params->emitter_count > 0 ? choose_emitter(params, tree, distant_cdf, p, n, u[i].z, (int)u[i].w, &pick)
                                     : -1;
    float again = e >= 0 ? emitter_pick_probability(params, tree, distant_cdf, emitters, e, p, n) : 0.0f;
    float of_index = light_index < params->emitter_count ?
                     emitter_pick_probability(params, tree, distant_cdf, emitters, light_index, p, n) : 0.0f;
    pick_out[i] = (float4)((float)e, e >= 0 ? pick : 0.0f, again, of_index);
}

/* A test kernel (tests/core/test_sampler.py): out[s * dims + d] = dimension d of sample s of the pixel with key
 * `key`, drawn in order with rng_uniform from sampler_begin_sample. */
__kernel void sampler_probe(__global float *out, uint key, int samples, int dims)
{
    int s = get_global_id(0);
    if (s >= samples) return;
    uint4 state = (uint4)(0u);
    sampler_begin_sample(&state, (uint)s, key);
    for (int d = 0; d < dims; ++d) out[s * dims + d] = rng_uniform(&state);
}

/* A test kernel (tests/core/test_sampler.py): for sample s, the draws shade makes at bounce `bounce`: 4 from the
 * first set (sampler_begin_bounce offset 0), 4 from the second light's set, 4 from the BSDF's set (offset 4), into
 * out[s * 12 ..]. */
__kernel void sampler_bounce_probe(__global float *out, uint key, int samples, int bounce)
{
    int s = get_global_id(0);
    if (s >= samples) return;
    uint4 state = (uint4)(0u);
    sampler_begin_sample(&state, (uint)s, key);
    sampler_begin_bounce(&state, bounce, 0);
    for (int d = 0; d < 4; ++d) out[s * 12 + d] = rng_uniform(&state);
    sampler_begin_second_light(&state, bounce);
    for (int d = 4; d < 8; ++d) out[s * 12 + d] = rng_uniform(&state);
    sampler_begin_bounce(&state, bounce, 4);
    for (int d = 8; d < 12; ++d) out[s * 12 + d] = rng_uniform(&state);
}

/* A test kernel (tests/core/test_work_list.py): out[work item] = the list position it serves (work_list.cl). */
__kernel void work_list_position_probe(__global int *out)
{
    out[get_global_id(0)] = work_list_position();
}

/* unit_circle (kernels/geometry.cl) over the given fractions of a turn: out[i] = (cos, sin). */
__kernel void unit_circle_probe(__global const float *u, __global float2 *out, int count)
{
    int i = get_global_id(0);
    if (i < count) out[i] = unit_circle(u[i]);
}

/* A test kernel (tests/core/test_thin_film.py): out[i] = rgb of the thin-film Fresnel (kernels/fresnel.cl) at
 * cos_i[i], for a film of `thickness` nm and IOR film_ior: mode 0 over a dielectric of relative IOR eta
 * (fresnel_film_dielectric), 1 over the F82 metal of colour f0 (fresnel_film_f82), 2 the dielectric's reflectance
 * as the Principled layer colours it with Specular Tint f0 (film_tinted); w: the plain fresnel_dielectric. */
__kernel void thin_film_probe(__global const float *cos_i, __global float4 *out, int mode, float eta, float4 f0,
                              float thickness, float film_ior, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float c = cos_i[i];
    float3 r;
    if (mode == 1) r = fresnel_film_f82(c, f0.xyz, thickness, film_ior);
    else r = fresnel_film_dielectric(c, eta, thickness, film_ior);
    if (mode == 2) r = film_tinted(r, f0_of_eta(eta), f0.xyz);
    out[i] = (float4)(r, fresnel_dielectric(c, eta));
}

/* Motion blur (tests/core/test_motion.py): the shutter time sampler_time gives sample s of pixel p (out[p * samples
 * + s]), and the transform motion_transform makes of a motion record at times[i] (out: three rows per time). */
__kernel void sampler_time_probe(__global float *out, uint seed, int pixels, int samples)
{
    int i = get_global_id(0);
    if (i >= pixels * samples) return;
    int p = i / samples;
    out[i] = sampler_time(sampler_key(seed, (uint)p), (uint)(i - p * samples));
}

__kernel void motion_probe(__global const float4 *record, __global const float *times, __global float4 *out,
                           int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float4 x, y, z;
    motion_transform(record, times[i], &x, &y, &z);
    out[3 * i] = x;
    out[3 * i + 1] = y;
    out[3 * i + 2] = z;
}

/* A test kernel (tests/core/test_volume.py): Henyey-Greenstein sampling of kernels/volume.cl about the propagation
 * direction d for random numbers u[i].xy: out[i] xyz the direction, w its pdf; eval_out[i] hg_phase of cos[i]. */
__kernel void hg_probe(float4 d, float g, __global const float2 *u, __global const float *cosines,
                       __global float4 *out, __global float *eval_out, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float pdf;
    float3 w = hg_sample(d.xyz, g, u[i].x, u[i].y, &pdf);
    out[i] = (float4)(w, pdf);
    eval_out[i] = hg_phase(cosines[i], g);
}
