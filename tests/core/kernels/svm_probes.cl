/* Test kernel (tests/core/test_svm_nodes.py): one shader program run over arrays of shading points. Compiled only
 * by the tests, appended to CLRT's program with probes.cl. */

/* Item i: registers 0 .. n_inputs - 1 hold inputs[i * n_inputs + k]; the context's P, N (= Ng), I and uv come
 * from geom[4 i + 0 .. 3] (geom[4 i + 3]: xy uv, z backfacing, w the object random); out[i] is register out_reg
 * after the program at record 0 ran. The instance is the identity with a unit box texture space, so Object and
 * Generated coordinates are P and P / 2 + 1/2. */
__kernel void svm_probe(__global const float4 *program, __global const float4 *inputs, int n_inputs,
                        __global const float4 *geom, __global const TextureInfo *textures,
                        __global const float4 *texels, __global float4 *out, int out_reg, int count)
{
    int i = get_global_id(0);
    if (i >= count) return;
    float4 reg[SVM_REGISTERS];
    for (int k = 0; k < SVM_REGISTERS; ++k) reg[k] = (float4)(0.0f);
    for (int k = 0; k < n_inputs; ++k) reg[k] = inputs[i * n_inputs + k];
    SvmContext ctx;
    ctx.P = geom[4 * i].xyz;
    ctx.N = geom[4 * i + 1].xyz;
    ctx.Ng = ctx.N;
    ctx.I = geom[4 * i + 2].xyz;
    ctx.uv = geom[4 * i + 3].xy;
    ctx.backfacing = geom[4 * i + 3].z != 0.0f;
    ctx.object_random = geom[4 * i + 3].w;
    ctx.to_object_x = (float3)(1.0f, 0.0f, 0.0f);
    ctx.to_object_y = (float3)(0.0f, 1.0f, 0.0f);
    ctx.to_object_z = (float3)(0.0f, 0.0f, 1.0f);
    ctx.to_object_w = (float3)(0.0f);
    ctx.object = ctx.P;
    ctx.object_normal = ctx.N;
    ctx.texspace_center = (float3)(0.0f);
    ctx.texspace_inv_size = (float3)(1.0f);
    ctx.generated = ctx.P * 0.5f + 0.5f;
    ctx.camera = ctx.window = ctx.object_location = (float3)(0.0f);
    ctx.object_color = (float3)(1.0f);
    float3 tx, ty;
    orthonormal_basis(ctx.N, &tx, &ty);
    ctx.dPdx = tx * 1e-3f;
    ctx.dPdy = ty * 1e-3f;
    ctx.duvdx = ctx.duvdy = (float2)(0.0f);
    ctx.bump_offset = 0;
    ctx.bump_scale = 1.0f;
    ctx.ray_length = 1.0f;
    ctx.ray_depth = ctx.diffuse_depth = ctx.glossy_depth = ctx.transmission_depth = 0;
    ctx.camera_ray = 1;
    ctx.diffuse_ray = 0;
    ctx.last_bounce = -1;
    ctx.tangent = ctx.stored_ng = (float3)(0.0f);
    ctx.bitangent_sign = 1.0f;
    ctx.color_attribute = (float4)(0.0f);
    ctx.attributes = 0;
    ctx.attribute_triangles = 0;
    ctx.attribute_prim = -1;
    ctx.attribute_uv = (float2)(0.0f);
    ctx.instance_attributes = 0;
    ctx.instance_attribute_channels = 0;
    ctx.attribute_instance = -1;
    svm_run(program, 0, &ctx, reg, textures, texels);
    out[i] = reg[out_reg % SVM_REGISTERS];
}

/* out[k] = svm_operand of the instruction at program[0] (its data records after it), k = 0 .. 22, with register j
 * holding j + 1 (so that register 0 and an unbound input read differently). */
__kernel void svm_operand_probe(__global const float4 *program, __global float4 *out)
{
    float4 reg[SVM_REGISTERS];
    for (int j = 0; j < SVM_REGISTERS; ++j) reg[j] = (float4)((float)(j + 1));
    int4 header = as_int4(program[0]);
    for (int k = 0; k < 23; ++k) out[k] = svm_operand(header, &program[1], reg, k);
}
