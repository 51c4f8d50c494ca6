/* The shader virtual machine's interpreter (the program format is described in kernels/svm.cl and types.h); the
 * texture opcodes go to svm_textures.cl's svm_texture. */
#ifndef CLRT_SVM_RUN_CL
#define CLRT_SVM_RUN_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "microfacet.cl"
#include "bsdf.cl"
#include "texture.cl"
#include "material.cl"
#include "svm.cl"
#include "svm_spectral.cl"
#include "svm_textures.cl"

/* The interpreter is called from three places in the shade kernel (the surface, the escaped ray's world, the world's
 * light sample). A GPU compiler that inlines every call (NVIDIA's does) then builds three copies of it with every
 * node and texture function, and schedules the whole kernel's registers around them. With CLRT_SVM_OUTLINED
 * (the host defines it when $CLRT_SVM_OUTLINED is 1; not yet the default, as it is unmeasured on a GPU) the
 * interpreter stays one real function (PoCL keeps its calls out of line anyway, see pocl_builtins.cl). */
#ifdef CLRT_SVM_OUTLINED
#define SVM_ENTRY __attribute__((noinline))
#else
#define SVM_ENTRY inline
#endif

/* Run the program at `pc` on `ctx`, leaving its results in `reg`. */
SVM_ENTRY void svm_run(__global const float4 *program, int pc, const SvmContext *ctx_in, float4 *reg,
                    __global const TextureInfo *textures, __global const float4 *texels)
{
    SvmContext ctx = *ctx_in;
    for (;;) {
        int4 h = as_int4(program[pc]);
        int op = h.x & 0xFF;
        int variant = h.x >> 8;
        int ra = SVM_REG(h.y, 0);
        float4 b = reg[SVM_REG(h.y, 1) % SVM_REGISTERS];
        float4 c = reg[SVM_REG(h.y, 2) % SVM_REGISTERS];
        float4 d = reg[SVM_REG(h.y, 3) % SVM_REGISTERS];
        int flags = h.w;
        pc += 1;
        float4 out = (float4)(0.0f);
        switch (op) {
        case SVM_END: return;
        case SVM_CONST: out = program[pc++]; break;
        case SVM_CONVERT:
            if (variant == SVM_CONVERT_LUMINANCE) out = (float4)(dot(b.xyz, CLRT_LUMINANCE));
            else if (variant == SVM_CONVERT_AVERAGE) out = (float4)((b.x + b.y + b.z) * (1.0f / 3.0f));
            else if (variant == SVM_CONVERT_ALPHA) out = (float4)(b.w);
            else out = (float4)(b.x, b.x, b.x, 0.0f);
            break;
        case SVM_GEOMETRY: out = svm_geometry(&ctx, variant); break;
        case SVM_ATTRIBUTE: out = svm_attribute(&ctx, variant); break;
        case SVM_MATH: {
            float v = svm_math(variant, b.x, c.x, d.x);
            out = (float4)(flags & SVM_FLAG_CLAMP ? clamp(v, 0.0f, 1.0f) : v);
            break;
        }
        case SVM_VECTOR_MATH: {
            float value;
            float3 v = svm_vector_math(variant, b.xyz, c.xyz, d.xyz, d.x, &value);
            out = flags & SVM_FLAG_VALUE ? (float4)(value) : (float4)(v, 0.0f);
            break;
        }
        case SVM_MIX: {
            if (variant == SVM_MIX_VECTOR_NONUNIFORM) {
                float3 t = flags & SVM_FLAG_CLAMP_FACTOR ? clamp(b.xyz, 0.0f, 1.0f) : b.xyz;
                out = (float4)(c.xyz + t * (d.xyz - c.xyz), 0.0f);
                break;
            }
            float t = flags & SVM_FLAG_CLAMP_FACTOR ? clamp(b.x, 0.0f, 1.0f) : b.x;
            if (variant == SVM_MIX_FLOAT) out = (float4)(c.x + t * (d.x - c.x));
            else if (variant == SVM_MIX_VECTOR) out = (float4)(c.xyz + t * (d.xyz - c.xyz), 0.0f);
            else {
                float3 r = svm_blend(variant - SVM_MIX_COLOR, t, c.xyz, d.xyz);
                out = (float4)(flags & SVM_FLAG_CLAMP ? clamp(r, 0.0f, 1.0f) : r, 0.0f);
            }
            break;
        }
        case SVM_MAP_RANGE: {
            float e = reg[SVM_REG(h.z, 0) % SVM_REGISTERS].x, f = reg[SVM_REG(h.z, 1) % SVM_REGISTERS].x;
            float g = reg[SVM_REG(h.z, 2) % SVM_REGISTERS].x;
            out = (float4)(svm_map_range(variant, flags & SVM_FLAG_CLAMP, b.x, c.x, d.x, e, f, g));
            break;
        }
        case SVM_CLAMP: {
            float lo = c.x, hi = d.x;
            if (variant == 1 && lo > hi) { lo = d.x; hi = c.x; }
            out = (float4)(fmin(fmax(b.x, lo), hi));
            break;
        }
        case SVM_RAMP:
            out = svm_table_lookup(&program[pc], flags, b.x, variant != 0, false);
            pc += flags;
            break;
        case SVM_CURVES: {
            float4 range = program[pc];
            __global const float4 *table = &program[pc + 1];
            int size = flags - 1;
            float3 x = (c.xyz - range.x) * range.y;
            float3 r = (float3)(svm_table_lookup(table, size, x.x, true, true).x,
                                svm_table_lookup(table, size, x.y, true, true).y,
                                svm_table_lookup(table, size, x.z, true, true).z);
            out = (float4)(c.xyz + b.x * (r - c.xyz), 0.0f);
            pc += flags;
            break;
        }
        case SVM_SEPARATE: {
            int space = variant & 3, k = variant >> 2;
            float3 v = space == SVM_COLOR_HSV ? svm_rgb_to_hsv(b.xyz) : space == SVM_COLOR_HSL ? svm_rgb_to_hsl(b.xyz)
                                                                                              : b.xyz;
            out = (float4)(k == 0 ? v.x : k == 1 ? v.y : v.z);
            break;
        }
        case SVM_COMBINE: {
            float3 v = (float3)(b.x, c.x, d.x);
            v = variant == SVM_COLOR_HSV ? svm_hsv_to_rgb(v) : variant == SVM_COLOR_HSL ? svm_hsl_to_rgb(v) : v;
            out = (float4)(v, 0.0f);
            break;
        }
        case SVM_INVERT: out = (float4)(c.xyz + b.x * ((1.0f - c.xyz) - c.xyz), 0.0f); break;
        case SVM_GAMMA: {
            float3 v = b.xyz;
            if (c.x == 0.0f) v = (float3)(1.0f);
            else v = select(v, pow(fmax(v, 1e-30f), c.x), v > 0.0f);
            out = (float4)(v, 0.0f);
            break;
        }
        case SVM_BRIGHT_CONTRAST: {
            float a = 1.0f + d.x;
            float bb = c.x - d.x * 0.5f;
            out = (float4)(fmax(a * b.xyz + bb, 0.0f), 0.0f);
            break;
        }
        case SVM_HSV: {
            float fac = reg[SVM_REG(h.z, 0) % SVM_REGISTERS].x;
            float3 in = reg[SVM_REG(h.z, 1) % SVM_REGISTERS].xyz;
            float3 v = svm_rgb_to_hsv(in);
            v.x = svm_fract(v.x + b.x + 0.5f);
            v.y = clamp(v.y * c.x, 0.0f, 1.0f);
            v.z *= d.x;
            v = svm_hsv_to_rgb(v);
            out = (float4)(fmax(fac * v + (1.0f - fac) * in, 0.0f), 0.0f);
            break;
        }
        case SVM_FRESNEL: {
            float3 n = SVM_REG(h.y, 2) == SVM_UNBOUND ? ctx.N : svm_safe_normalize(c.xyz);
            float eta = fmax(b.x, 1e-5f);
            eta = ctx.backfacing ? 1.0f / eta : eta;
            out = (float4)(svm_fresnel_dielectric_cos(dot(ctx.I, n), eta));
            break;
        }
        case SVM_LAYER_WEIGHT: {
            float3 n = SVM_REG(h.y, 2) == SVM_UNBOUND ? ctx.N : svm_safe_normalize(c.xyz);
            float blend = b.x;
            float f;
            if (variant == 0) {
                float eta = fmax(1.0f - blend, 1e-5f);
                eta = ctx.backfacing ? eta : 1.0f / eta;
                f = svm_fresnel_dielectric_cos(dot(ctx.I, n), eta);
            } else {
                f = fabs(dot(ctx.I, n));
                if (blend != 0.5f) {
                    blend = clamp(blend, 0.0f, 1.0f - 1e-5f);
                    blend = blend < 0.5f ? 2.0f * blend : 0.5f / (1.0f - blend);
                    f = pow(f, blend);
                }
                f = 1.0f - f;
            }
            out = (float4)(f);
            break;
        }
        case SVM_MAPPING: {
            float3 scale = reg[SVM_REG(h.z, 0) % SVM_REGISTERS].xyz;
            out = (float4)(svm_mapping(variant, b.xyz, c.xyz, d.xyz, scale), 0.0f);
            break;
        }
        case SVM_IMAGE: {
            int ref = flags;
            int index = ref >> 1;
            out = texture_sample(textures, texels, index, b.xy);
            break;
        }
        case SVM_BUMP: {
            float hx = reg[SVM_REG(h.z, 0) % SVM_REGISTERS].x, hy = reg[SVM_REG(h.z, 1) % SVM_REGISTERS].x;
            int rn = SVM_REG(h.z, 2);
            float3 n = rn == SVM_UNBOUND ? ctx.N : svm_safe_normalize(reg[rn % SVM_REGISTERS].xyz);
            float hh = reg[SVM_REG(h.y, 3) % SVM_REGISTERS].x;
            out = (float4)(svm_bump(&ctx, variant != 0, b.x, c.x, hh, hx, hy, n), 0.0f);
            break;
        }
        case SVM_NORMAL_MAP:
            out = (float4)(tangent_space_normal(ctx.stored_ng, ctx.tangent, ctx.bitangent_sign, b.xyz,
                                                fmax(c.x, 0.0f), ctx.N), 0.0f);
            break;
        case SVM_BLACKBODY: out = (float4)(svm_blackbody(b.x), 0.0f); break;
        case SVM_WAVELENGTH: out = (float4)(svm_wavelength(b.x), 0.0f); break;
        case SVM_BUMP_OFFSET:
            ctx.bump_offset = variant;
            if (variant) ctx.bump_scale = b.x;
            continue;
        default:
            if (op >= SVM_TEXTURE_FIRST && op <= SVM_TEXTURE_LAST) {
                out = svm_texture(h, reg, &program[pc], flags, &ctx);
                pc += flags;
            }
            break;
        }
        reg[ra % SVM_REGISTERS] = out;
    }
}

/* The chosen closure's surface with the inputs its material's program computed (clamped as the export clamps
 * constants). The Glass BSDF keeps its fixed lobes (surface_from_closure). */
inline void svm_apply_surface(__global const Closure *c, const float4 *reg, Surface *s)
{
    int r;
    bool glass = CLOSURE_KIND_OF(*c) == CLOSURE_GLASS;
    if ((r = closure_input_register(c, SVM_INPUT_BASE_COLOR)) != SVM_UNBOUND)
        s->base = fmax(reg[r % SVM_REGISTERS].xyz, (float3)(0.0f));
    if ((r = closure_input_register(c, SVM_INPUT_METALLIC)) != SVM_UNBOUND && !glass)
        s->metallic = clamp(reg[r % SVM_REGISTERS].x, 0.0f, 1.0f);
    if ((r = closure_input_register(c, SVM_INPUT_ROUGHNESS)) != SVM_UNBOUND)
        s->alpha = ggx_alpha_of(clamp(reg[r % SVM_REGISTERS].x, 0.0f, 1.0f));
    int ri = closure_input_register(c, SVM_INPUT_IOR);
    int rl = closure_input_register(c, SVM_INPUT_SPECULAR_LEVEL);
    if (ri != SVM_UNBOUND || rl != SVM_UNBOUND) {
        float ior = ri != SVM_UNBOUND ? fmax(reg[ri % SVM_REGISTERS].x, 1e-3f) : c->specular.y;
        float level = rl != SVM_UNBOUND ? fmax(reg[rl % SVM_REGISTERS].x, 0.0f) : c->specular.z;
        s->eta = specular_eta(ior, level);
        s->transmission_eta = ior;
    }
    if ((r = closure_input_register(c, SVM_INPUT_SPECULAR_TINT)) != SVM_UNBOUND)
        s->tint = fmax(reg[r % SVM_REGISTERS].xyz, (float3)(0.0f));
    if ((r = closure_input_register(c, SVM_INPUT_TRANSMISSION)) != SVM_UNBOUND && !glass)
        s->transmission = clamp(reg[r % SVM_REGISTERS].x, 0.0f, 1.0f);
    if ((r = closure_input_register(c, SVM_INPUT_COAT_WEIGHT)) != SVM_UNBOUND && !glass)
        s->coat = clamp(reg[r % SVM_REGISTERS].x, 0.0f, 1.0f);
    if ((r = closure_input_register(c, SVM_INPUT_COAT_ROUGHNESS)) != SVM_UNBOUND)
        s->coat_alpha = ggx_alpha_of(clamp(reg[r % SVM_REGISTERS].x, 0.0f, 1.0f));
    if ((r = closure_input_register(c, SVM_INPUT_COAT_IOR)) != SVM_UNBOUND)
        s->coat_eta = fmax(reg[r % SVM_REGISTERS].x, 1.0f);
    if ((r = closure_input_register(c, SVM_INPUT_COAT_TINT)) != SVM_UNBOUND && !glass)
        s->coat_tint = fmax(reg[r % SVM_REGISTERS].xyz, (float3)(0.0f));
    if ((r = closure_input_register(c, SVM_INPUT_DIFFUSE_ROUGHNESS)) != SVM_UNBOUND && !glass)
        s->diffuse_roughness = clamp(reg[r % SVM_REGISTERS].x, 0.0f, 1.0f);
    if ((r = closure_input_register(c, SVM_INPUT_THIN_FILM_THICKNESS)) != SVM_UNBOUND
        && !(s->translucent || s->refraction_only || s->glossy_bsdf))
        s->film_thickness = reg[r % SVM_REGISTERS].x;
    if ((r = closure_input_register(c, SVM_INPUT_THIN_FILM_IOR)) != SVM_UNBOUND)
        s->film_ior = fmax(reg[r % SVM_REGISTERS].x, 1e-5f);
#if CLRT_FEATURE_SUBSURFACE
    if (CLOSURE_KIND_OF(*c) == CLOSURE_BSDF) {
        if ((r = closure_input_register(c, SVM_INPUT_SUBSURFACE_WEIGHT)) != SVM_UNBOUND)
            s->subsurface = clamp(reg[r % SVM_REGISTERS].x, 0.0f, 1.0f);
        int rr = closure_input_register(c, SVM_INPUT_SUBSURFACE_RADIUS);
        int rs = closure_input_register(c, SVM_INPUT_SUBSURFACE_SCALE);
        if (rr != SVM_UNBOUND || rs != SVM_UNBOUND) {
            float3 radius = rr != SVM_UNBOUND ? reg[rr % SVM_REGISTERS].xyz : c->subsurface_radius.xyz;
            float scale = rs != SVM_UNBOUND ? reg[rs % SVM_REGISTERS].x : c->subsurface.y;
            s->subsurface_radius = fmax(radius * scale, (float3)(0.0f));
        }
        if (s->subsurface_method == SUBSURFACE_RANDOM_WALK_SKIN) {
            if ((r = closure_input_register(c, SVM_INPUT_SUBSURFACE_IOR)) != SVM_UNBOUND)
                s->subsurface_ior = reg[r % SVM_REGISTERS].x;
        } else if ((r = closure_input_register(c, SVM_INPUT_IOR)) != SVM_UNBOUND) {
            s->subsurface_ior = reg[r % SVM_REGISTERS].x;
        }
        if ((r = closure_input_register(c, SVM_INPUT_SUBSURFACE_ANISOTROPY)) != SVM_UNBOUND)
            s->subsurface_anisotropy = reg[r % SVM_REGISTERS].x;
    }
#endif
    /* Anisotropic (Principled, in [0, 1]) or Anisotropy (Glossy, in [-0.99, 0.99]) and its rotation: the lobes that
     * have a tangent (surface_from_closure); surface_orient then turns the tangent for the computed rotation */
    bool has_tangent = !(glass || s->translucent || s->refraction_only || s->sheen_bsdf);
    if ((r = closure_input_register(c, SVM_INPUT_ANISOTROPIC)) != SVM_UNBOUND && has_tangent)
        s->aniso_k = aniso_ratio(s->glossy_bsdf, reg[r % SVM_REGISTERS].x);
    if ((r = closure_input_register(c, SVM_INPUT_ANISOTROPIC_ROTATION)) != SVM_UNBOUND)
        s->aniso_rotation = reg[r % SVM_REGISTERS].x;
#if CLRT_FEATURE_SHEEN
    if ((r = closure_input_register(c, SVM_INPUT_SHEEN_WEIGHT)) != SVM_UNBOUND && !s->sheen_bsdf && !glass)
        s->sheen = fmax(reg[r % SVM_REGISTERS].x, 0.0f);
    if ((r = closure_input_register(c, SVM_INPUT_SHEEN_ROUGHNESS)) != SVM_UNBOUND)
        s->sheen_roughness = clamp(reg[r % SVM_REGISTERS].x, 0.0f, 1.0f);
    if ((r = closure_input_register(c, SVM_INPUT_SHEEN_TINT)) != SVM_UNBOUND)
        s->sheen_tint = fmax(reg[r % SVM_REGISTERS].xyz, (float3)(0.0f));
#endif
}

/* The shading normal a program computed for the chosen closure (Bump, a linked Normal), or ns; kept on the
 * incoming side of the true surface as mapped_normal does (ns and ng face the incoming ray). */
inline float3 svm_normal(__global const Closure *c, const float4 *reg, float3 ns, float3 ng)
{
    int r = closure_input_register(c, SVM_INPUT_NORMAL);
    if (r == SVM_UNBOUND) return ns;
    float3 n = reg[r % SVM_REGISTERS].xyz;
    if (!(dot(n, n) > 1e-12f)) return ns;
    n = normalize(n);
    float below = dot(n, ng);
    if (below < 0.01f) n = normalize(n + (0.01f - below) * ng);
    return n;
}

#if CLRT_FEATURE_COAT_NORMAL
/* The Coat Normal a program computed for the chosen closure (zero: none, the coat keeps the shading normal), kept on
 * the incoming side of the true surface as svm_normal keeps the shading normal. */
inline float3 svm_coat_normal(__global const Closure *c, const float4 *reg, float3 ng)
{
    int r = closure_input_register(c, SVM_INPUT_COAT_NORMAL);
    if (r == SVM_UNBOUND) return (float3)(0.0f);
    float3 n = reg[r % SVM_REGISTERS].xyz;
    if (!(dot(n, n) > 1e-12f)) return (float3)(0.0f);
    n = normalize(n);
    float below = dot(n, ng);
    if (below < 0.01f) n = normalize(n + (0.01f - below) * ng);
    return n;
}
#endif
#endif
