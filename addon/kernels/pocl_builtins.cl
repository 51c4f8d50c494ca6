/* Inline builtins for PoCL, the CPU driver (the host defines CLRT_POCL for its devices only, core/device.py).
 *
 * PoCL 3 links its builtin library into a kernel after inlining, so every fmax, dot or normalize stays a function
 * call, and so do CLRT's own functions (PoCL defines `inline` as nothing) unless forced: profiling the shade and
 * traversal kernels showed calls to visit_node, rng_uniform, fmin/fmax and dot among the hottest symbols. Forcing
 * the hot functions inline (HOT_INLINE) and routing the simplest builtins to the inline definitions below made the
 * equal-error scenes about 15-20% faster per sample (docs/benchmarks.md).
 *
 * Each definition computes the very bits PoCL's builtin does (so the image does not change): PoCL's library
 * evaluates dot and cross without contraction to fused multiply-adds (a float4 dot in pairs), fmax/fmin return the other operand when one
 * is NaN and the second operand when both compare equal (+0 and -0), clamp is fmin(fmax(x, lo), hi), sqrt is correctly rounded, and normalize
 * is v * (1 / sqrt(dot(v, v))) for ordinary lengths. tests/core/test_pocl_builtins.py compares them with the builtins bit for bit, on
 * ordinary, huge, tiny, signed-zero and NaN inputs, in a strict-math build. Other devices compile the builtins as
 * they are. PoCL's programs are built with -cl-unsafe-math-optimizations by default (core/device.py), which lets the
 * compiler approximate 1/sqrt and reassociate sums in these inline definitions too: images then differ in the last
 * bits from a strict build, never in what they converge to. */
#ifndef CLRT_POCL_BUILTINS_CL
#define CLRT_POCL_BUILTINS_CL

/* The small functions called per BVH node, triangle or random dimension (geometry, rng, sampler, instance,
 * traverse, camera, film): forced inline on PoCL. Forcing every function inline gained no more and made the
 * program's PoCL build 4x longer (17 s against 3-4 s). */
#ifdef CLRT_POCL
#define HOT_INLINE __attribute__((always_inline)) inline
#else
#define HOT_INLINE inline
#endif

#ifdef CLRT_POCL

#define CLRT_BUILTIN static inline __attribute__((overloadable, always_inline))

CLRT_BUILTIN float clrt_fmax(float a, float b) { return (a > b || b != b) ? a : b; }
CLRT_BUILTIN float2 clrt_fmax(float2 a, float2 b) { return (a > b || b != b) ? a : b; }
CLRT_BUILTIN float3 clrt_fmax(float3 a, float3 b) { return (a > b || b != b) ? a : b; }
CLRT_BUILTIN float4 clrt_fmax(float4 a, float4 b) { return (a > b || b != b) ? a : b; }
CLRT_BUILTIN float2 clrt_fmax(float2 a, float b) { return clrt_fmax(a, (float2)(b)); }
CLRT_BUILTIN float3 clrt_fmax(float3 a, float b) { return clrt_fmax(a, (float3)(b)); }
CLRT_BUILTIN float4 clrt_fmax(float4 a, float b) { return clrt_fmax(a, (float4)(b)); }

CLRT_BUILTIN float clrt_fmin(float a, float b) { return (a < b || b != b) ? a : b; }
CLRT_BUILTIN float2 clrt_fmin(float2 a, float2 b) { return (a < b || b != b) ? a : b; }
CLRT_BUILTIN float3 clrt_fmin(float3 a, float3 b) { return (a < b || b != b) ? a : b; }
CLRT_BUILTIN float4 clrt_fmin(float4 a, float4 b) { return (a < b || b != b) ? a : b; }
CLRT_BUILTIN float2 clrt_fmin(float2 a, float b) { return clrt_fmin(a, (float2)(b)); }
CLRT_BUILTIN float3 clrt_fmin(float3 a, float b) { return clrt_fmin(a, (float3)(b)); }
CLRT_BUILTIN float4 clrt_fmin(float4 a, float b) { return clrt_fmin(a, (float4)(b)); }

CLRT_BUILTIN float clrt_clamp(float x, float lo, float hi) { return clrt_fmin(clrt_fmax(x, lo), hi); }
CLRT_BUILTIN float2 clrt_clamp(float2 x, float2 lo, float2 hi) { return clrt_fmin(clrt_fmax(x, lo), hi); }
CLRT_BUILTIN float3 clrt_clamp(float3 x, float3 lo, float3 hi) { return clrt_fmin(clrt_fmax(x, lo), hi); }
CLRT_BUILTIN float4 clrt_clamp(float4 x, float4 lo, float4 hi) { return clrt_fmin(clrt_fmax(x, lo), hi); }
CLRT_BUILTIN float2 clrt_clamp(float2 x, float lo, float hi) { return clrt_fmin(clrt_fmax(x, lo), hi); }
CLRT_BUILTIN float3 clrt_clamp(float3 x, float lo, float hi) { return clrt_fmin(clrt_fmax(x, lo), hi); }
CLRT_BUILTIN float4 clrt_clamp(float4 x, float lo, float hi) { return clrt_fmin(clrt_fmax(x, lo), hi); }
CLRT_BUILTIN int clrt_clamp(int x, int lo, int hi) { return x < lo ? lo : (x > hi ? hi : x); }

CLRT_BUILTIN float clrt_dot(float2 a, float2 b)
{
#pragma OPENCL FP_CONTRACT OFF
    return a.x * b.x + a.y * b.y;
}
CLRT_BUILTIN float clrt_dot(float3 a, float3 b)
{
#pragma OPENCL FP_CONTRACT OFF
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
CLRT_BUILTIN float clrt_dot(float4 a, float4 b)
{
#pragma OPENCL FP_CONTRACT OFF
    return (a.x * b.x + a.y * b.y) + (a.z * b.z + a.w * b.w);
}

CLRT_BUILTIN float3 clrt_cross(float3 a, float3 b)
{
#pragma OPENCL FP_CONTRACT OFF
    return (float3)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

/* sqrt: a call to PoCL's library (about 3% of the sun + sky scene's profile, normalize's included); the
 * compiler's own is the same correctly rounded square root, in one instruction. */
CLRT_BUILTIN float clrt_sqrt(float x) { return __builtin_sqrtf(x); }
CLRT_BUILTIN float2 clrt_sqrt(float2 v) { return (float2)(__builtin_sqrtf(v.x), __builtin_sqrtf(v.y)); }
CLRT_BUILTIN float3 clrt_sqrt(float3 v)
{
    return (float3)(__builtin_sqrtf(v.x), __builtin_sqrtf(v.y), __builtin_sqrtf(v.z));
}
CLRT_BUILTIN float4 clrt_sqrt(float4 v)
{
    return (float4)(__builtin_sqrtf(v.x), __builtin_sqrtf(v.y), __builtin_sqrtf(v.z), __builtin_sqrtf(v.w));
}

/* rint (round half to even) and rsqrt: calls to PoCL's library too; rint is one instruction, and PoCL's rsqrt
 * computes 1 / sqrt, the same bits as this (the builtin test). */
CLRT_BUILTIN float clrt_rint(float x) { return __builtin_rintf(x); }
CLRT_BUILTIN float3 clrt_rint(float3 v)
{
    return (float3)(__builtin_rintf(v.x), __builtin_rintf(v.y), __builtin_rintf(v.z));
}
CLRT_BUILTIN float clrt_rsqrt(float x) { return 1.0f / __builtin_sqrtf(x); }

/* PoCL's normalize rescales vectors whose squared length overflows or is subnormal; those go to it (by its own
 * name, _cl_normalize), the ordinary ones are computed here. */
CLRT_BUILTIN bool clrt_ordinary_length2(float d) { return d >= FLT_MIN && d <= FLT_MAX; }
CLRT_BUILTIN float2 clrt_normalize(float2 v)
{
    float d = clrt_dot(v, v);
    return clrt_ordinary_length2(d) ? (1.0f / clrt_sqrt(d)) * v : _cl_normalize(v);
}
CLRT_BUILTIN float3 clrt_normalize(float3 v)
{
    float d = clrt_dot(v, v);
    return clrt_ordinary_length2(d) ? (1.0f / clrt_sqrt(d)) * v : _cl_normalize(v);
}
CLRT_BUILTIN float4 clrt_normalize(float4 v)
{
    float d = clrt_dot(v, v);
    return clrt_ordinary_length2(d) ? (1.0f / clrt_sqrt(d)) * v : _cl_normalize(v);
}

#undef fmax
#define fmax(a, b) clrt_fmax(a, b)
#undef fmin
#define fmin(a, b) clrt_fmin(a, b)
#undef clamp
#define clamp(x, lo, hi) clrt_clamp(x, lo, hi)
#undef dot
#define dot(a, b) clrt_dot(a, b)
#undef cross
#define cross(a, b) clrt_cross(a, b)
#undef normalize
#define normalize(v) clrt_normalize(v)
#undef sqrt
#define sqrt(x) clrt_sqrt(x)
#undef rint
#define rint(x) clrt_rint(x)
#undef rsqrt
#define rsqrt(x) clrt_rsqrt(x)

#endif

#endif
