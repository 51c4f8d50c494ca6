/* Test kernels for the procedural texture nodes (kernels/svm_textures.cl), compiled only by the tests
 * (tests/core/probes.py appends this file): each evaluates one node over arrays of points, with the node's
 * parameters per row, so tests/core/test_svm_textures.py can hold every output to a float64 reference.
 *
 * Rows: point[i] = (vector.xyz, w); params[i] = up to eight float parameters (meaning per kernel); out[i] =
 * two float4s per row (meaning per kernel). Modes (dims, type, ...) are kernel arguments, fixed per launch. */

/* params: scale, detail, roughness, lacunarity, offset, gain, distortion. out[2i] = (Fac, Color.rgb). */
__kernel void noise_texture_probe(__global const float4 *point, __global const float8 *params, __global float4 *out,
                                  int dims, int type, int normalize, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float8 q = params[i];
    float3 color = (float3)(-1.0f);
    float fac = noise_texture(dims, type, normalize, point[i].xyz, point[i].w, q.s0, q.s1, q.s2, q.s3, q.s4, q.s5,
                              q.s6, 1, &color);
    out[2 * i] = (float4)(fac, color);
    out[2 * i + 1] = (float4)(0.0f);
}

/* out[2i] = (Value, Color.rgb). */
__kernel void white_noise_probe(__global const float4 *point, __global float4 *out, int dims, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float3 color;
    float value = white_noise_texture(dims, point[i].xyz, point[i].w, &color);
    out[2 * i] = (float4)(value, color);
    out[2 * i + 1] = (float4)(0.0f);
}

/* params: scale, detail, roughness, lacunarity, smoothness, exponent, randomness.
 * out[2i] = (Distance, Color.rgb), out[2i + 1] = (Position.xyz, W); Radius replaces Distance for N-Sphere Radius. */
__kernel void voronoi_texture_probe(__global const float4 *point, __global const float8 *params, __global float4 *out,
                                    int dims, int feature, int metric, int normalize, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float8 q = params[i];
    float distance, w_out, radius;
    float3 color, position;
    voronoi_texture(dims, feature, metric, normalize, point[i].xyz, point[i].w, q.s0, q.s1, q.s2, q.s3, q.s4, q.s5,
                    q.s6, &distance, &color, &position, &w_out, &radius);
    out[2 * i] = (float4)(feature == VORONOI_N_SPHERE_RADIUS ? radius : distance, color);
    out[2 * i + 1] = (float4)(position, w_out);
}

/* params: scale, distortion, detail, detail scale, detail roughness, phase. out[2i].x = Fac. */
__kernel void wave_texture_probe(__global const float4 *point, __global const float8 *params, __global float4 *out,
                                 int type, int direction, int profile, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float8 q = params[i];
    float fac = wave_texture(type, direction, profile, point[i].xyz, q.s0, q.s1, q.s2, q.s3, q.s4, q.s5);
    out[2 * i] = (float4)(fac, 0.0f, 0.0f, 0.0f);
    out[2 * i + 1] = (float4)(0.0f);
}

/* out[2i].x = Fac of gradient `type`. */
__kernel void gradient_texture_probe(__global const float4 *point, __global float4 *out, int type, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    out[2 * i] = (float4)(gradient_texture(type, point[i].xyz), 0.0f, 0.0f, 0.0f);
    out[2 * i + 1] = (float4)(0.0f);
}

/* params: scale. Colours fixed: color1 (0.9, 0.8, 0.7), color2 (0.1, 0.2, 0.3). out[2i] = (Fac, Color.rgb). */
__kernel void checker_texture_probe(__global const float4 *point, __global const float8 *params, __global float4 *out,
                                    int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float3 color;
    float fac = checker_texture(point[i].xyz, (float3)(0.9f, 0.8f, 0.7f), (float3)(0.1f, 0.2f, 0.3f), params[i].s0,
                                &color);
    out[2 * i] = (float4)(fac, color);
    out[2 * i + 1] = (float4)(0.0f);
}

/* params: scale, mortar size, mortar smooth, bias, brick width, row height, offset amount, squash amount.
 * Colours fixed: color1 (0.8, 0.1, 0.1), color2 (0.2, 0.6, 0.3), mortar (0.05, 0.05, 0.5).
 * out[2i] = (Fac, Color.rgb). */
__kernel void brick_texture_probe(__global const float4 *point, __global const float8 *params, __global float4 *out,
                                  int offset_frequency, int squash_frequency, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float8 q = params[i];
    float3 color;
    float fac = brick_texture(point[i].xyz, (float3)(0.8f, 0.1f, 0.1f), (float3)(0.2f, 0.6f, 0.3f),
                              (float3)(0.05f, 0.05f, 0.5f), q.s0, q.s1, q.s2, q.s3, q.s4, q.s5, q.s6,
                              offset_frequency, q.s7, squash_frequency, &color);
    out[2 * i] = (float4)(fac, color);
    out[2 * i + 1] = (float4)(0.0f);
}

/* params: scale, distortion. out[2i] = (Fac, Color.rgb). */
__kernel void magic_texture_probe(__global const float4 *point, __global const float8 *params, __global float4 *out,
                                  int depth, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float3 color;
    float fac = magic_texture(depth, point[i].xyz, params[i].s0, params[i].s1, &color);
    out[2 * i] = (float4)(fac, color);
    out[2 * i + 1] = (float4)(0.0f);
}
