/* A test kernel (tests/core/test_bsdf.py, test_glass.py): the BSDF of one material about the normal +z, evaluated
 * and sampled for arrays of directions and random numbers. */
#ifndef CLRT_BSDF_PROBE_CL
#define CLRT_BSDF_PROBE_CL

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

#endif
