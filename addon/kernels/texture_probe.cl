/* A test kernel (tests/core/test_textures.py): texture `index` sampled at an array of UVs, and one reference read
 * as a colour and as a float, so the sampler can be checked against a float64 reference without a render. */
#ifndef CLRT_TEXTURE_PROBE_CL
#define CLRT_TEXTURE_PROBE_CL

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

#endif
