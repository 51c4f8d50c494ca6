/* A second, small kernel program: the shader-program interpreter (svm_run.cl, with what it includes) and one
 * kernel that runs a program once on a fixed context, for node graphs that read nothing of the shading point (a
 * light's node tree, evaluated once per export by core/constant_programs.py and folded into the light's colour).
 * Built from its own top-level file so the render program (clrt.cl) and its kernels stay as they are. */
#include "svm_run.cl"

/* out[k] = register out_regs[k] after the program at record 0 ran with every register and the whole context zero
 * (the host only runs programs that read no context: no SVM_GEOMETRY, SVM_IMAGE, Fresnel, Layer Weight, Bump or
 * Normal Map). One work item. */
__kernel void svm_constant(__global const float4 *program, __global const int *out_regs, int n_out,
                           __global float4 *out)
{
    if (get_global_id(0) != 0) return;
    float4 reg[SVM_REGISTERS];
    for (int k = 0; k < SVM_REGISTERS; ++k) reg[k] = (float4)(0.0f);
    SvmContext ctx;
    __private char *bytes = (__private char *)&ctx;
    for (int k = 0; k < (int)sizeof(SvmContext); ++k) bytes[k] = 0;
    ctx.bump_scale = 1.0f;
    ctx.last_bounce = -1;
    svm_run(program, 0, &ctx, reg, 0, 0);
    for (int k = 0; k < n_out; ++k) out[k] = reg[out_regs[k] % SVM_REGISTERS];
}
