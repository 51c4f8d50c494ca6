/* The shader virtual machine: a material's node graph, compiled on the host (export/shader_graph.py into
 * core/svm.py's records), run once per shading point. Node values and links are data in the program buffer, so
 * editing them never rebuilds a kernel.
 *
 * Program format (stable; the opcodes and their operands are listed in types.h, "Shader programs"):
 *   - one float4 program buffer for the scene; a material's program starts at Material.closures.w and runs to
 *     SVM_END;
 *   - an instruction is a header record (as int4: x opcode | variant << 8, y registers a-d, z registers e-h, one
 *     byte each, w flags or a record count) and the data records its opcode names;
 *   - SVM_REGISTERS float4 registers; a is the destination; every instruction reads its inputs first;
 *   - the results are read by the shading through Closure.inputs (one register byte per SVM_INPUT_*) and
 *     Material.emission.w.
 * Texture opcodes SVM_TEXTURE_FIRST .. SVM_TEXTURE_LAST go to svm_texture() (kernels/svm_textures.cl when it is
 * there), with their operands encoded as types.h says. The node definitions follow Cycles' (intern/cycles/kernel/
 * svm), so that a material renders as it does there; each is tested against a numpy reference
 * (tests/core/test_svm_nodes.py). */
#ifndef CLRT_SVM_CL
#define CLRT_SVM_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "geometry.cl"

/* What a program may ask of the shading point (private, built by shade.cl's svm_context). */
typedef struct {
    float3 P;          /* world position */
    float3 N;          /* shading normal, facing the incoming ray */
    float3 Ng;         /* true normal, facing the incoming ray */
    float3 I;          /* unit vector towards the ray's origin */
    float3 generated;  /* Generated texture coordinates */
    float3 object;     /* object-space position */
    float3 object_normal;
    float3 camera;     /* camera space: x right, y up, z forward (Cycles' camera space) */
    float3 window;     /* normalised frame coordinates, z = 0 */
    float3 object_location;
    float3 object_color;
    float3 dPdx, dPdy; /* the footprint Bump offsets its height samples by */
    float2 uv;
    float2 duvdx, duvdy;
    float object_random;
    float ray_length;
    int backfacing;
    int ray_depth, diffuse_depth, glossy_depth, transmission_depth;
    int camera_ray, diffuse_ray;
    int last_bounce;   /* PathState.last_bounce: -1 camera ray (or light sample), else LOBE_* | singular flag */
    int bump_offset;   /* 0: at P; 1, 2: at P + dPdx, P + dPdy (SVM_BUMP_OFFSET), each times bump_scale */
    float bump_scale;  /* Bump's Filter Width: the fraction of the footprint its height samples step by */
    float3 to_object_x, to_object_y, to_object_z, to_object_w; /* the instance's world-to-object matrix */
    float3 texspace_center, texspace_inv_size;
    float3 tangent;        /* the UV frame's dp/du (world), zero without UVs */
    float3 stored_ng;      /* the true normal as stored (not faced), for the Normal Map's side */
    float bitangent_sign;  /* the UV frame's handedness (mirrored UVs, mirrored instances) */
    float4 color_attribute; /* the mesh's corner colours interpolated at the hit; zero without them */
    /* A round primitive's info (kernels/shade.cl shading_point): x a point's radius or a curve's intercept,
     * y 1 on a curve (Is Strand); zero elsewhere */
    float2 round_info;
    /* Named attributes (SVM_ATTRIBUTE): the scene's channels, attribute_triangles float4 triples each; the hit's
     * triangle and barycentrics. attribute_triangles 0 (the world, or no channels): every attribute is missing. */
    __global const float4 *attributes;
    int attribute_triangles;
    int attribute_prim;
    float2 attribute_uv;
    /* Object and Instancer attributes (SVM_ATTRIBUTE_INSTANCE): instance_attribute_channels float4 per instance;
     * the hit's instance (-1: none, every such attribute reads zero) */
    __global const float4 *instance_attributes;
    int instance_attribute_channels;
    int attribute_instance;
} SvmContext;

#define SVM_REG(packed, k) (((packed) >> (8 * (k))) & 0xFF)

/* Input k of an instruction as types.h encodes its registers: k = 0..2 the header's b, c, d; 3..6 its e..h; 7..22
 * the bytes of data[0] (the texture opcodes' extra inputs). Unbound inputs read zero. The procedural textures
 * (svm_textures.cl) read their operands with it. */
inline float4 svm_operand(int4 header, __global const float4 *data, const float4 *reg, int k)
{
    int r;
    if (k < 3) r = SVM_REG(header.y, k + 1);
    else if (k < 7) r = SVM_REG(header.z, k - 3);
    else {
        int4 extra = as_int4(data[0]);
        int j = k - 7;
        int word = j < 4 ? extra.x : j < 8 ? extra.y : j < 12 ? extra.z : extra.w;
        r = SVM_REG(word, j & 3);
    }
    return r == SVM_UNBOUND ? (float4)(0.0f) : reg[r % SVM_REGISTERS];
}

inline float svm_safe_divide(float a, float b) { return b != 0.0f ? a / b : 0.0f; }
inline float svm_fract(float a) { return a - floor(a); }

inline float svm_safe_pow(float a, float b)
{
    if (b == 0.0f) return 1.0f;
    if (a == 0.0f) return 0.0f;
    if (a < 0.0f) {
        if (b != (float)(int)b) return 0.0f;
        float r = pow(-a, b);
        return ((int)b & 1) ? -r : r;
    }
    return pow(a, b);
}

inline float svm_wrap(float value, float max_v, float min_v)
{
    float range = max_v - min_v;
    return range != 0.0f ? value - range * floor((value - min_v) / range) : min_v;
}

inline float svm_smoothmin(float a, float b, float c)
{
    if (c != 0.0f) {
        float h = fmax(c - fabs(a - b), 0.0f) / c;
        return fmin(a, b) - h * h * h * c * (1.0f / 6.0f);
    }
    return fmin(a, b);
}

/* Blender's Math node, as Cycles' svm_math. */
inline float svm_math(int op, float a, float b, float c)
{
    switch (op) {
    case SVM_MATH_ADD: return a + b;
    case SVM_MATH_SUBTRACT: return a - b;
    case SVM_MATH_MULTIPLY: return a * b;
    case SVM_MATH_DIVIDE: return svm_safe_divide(a, b);
    case SVM_MATH_MULTIPLY_ADD: return a * b + c;
    case SVM_MATH_POWER: return svm_safe_pow(a, b);
    case SVM_MATH_LOGARITHM: return (a > 0.0f && b > 0.0f) ? svm_safe_divide(log(a), log(b)) : 0.0f;
    case SVM_MATH_SQRT: return a > 0.0f ? sqrt(a) : 0.0f;
    case SVM_MATH_INVERSE_SQRT: return a > 0.0f ? 1.0f / sqrt(a) : 0.0f;
    case SVM_MATH_ABSOLUTE: return fabs(a);
    case SVM_MATH_EXPONENT: return exp(a);
    case SVM_MATH_MINIMUM: return fmin(a, b);
    case SVM_MATH_MAXIMUM: return fmax(a, b);
    case SVM_MATH_LESS_THAN: return a < b ? 1.0f : 0.0f;
    case SVM_MATH_GREATER_THAN: return a > b ? 1.0f : 0.0f;
    case SVM_MATH_SIGN: return a > 0.0f ? 1.0f : (a < 0.0f ? -1.0f : 0.0f);
    case SVM_MATH_COMPARE: return fabs(a - b) <= fmax(c, 1e-5f) ? 1.0f : 0.0f;
    case SVM_MATH_SMOOTH_MIN: return svm_smoothmin(a, b, c);
    case SVM_MATH_SMOOTH_MAX: return -svm_smoothmin(-a, -b, c);
    case SVM_MATH_ROUND: return floor(a + 0.5f);
    case SVM_MATH_FLOOR: return floor(a);
    case SVM_MATH_CEIL: return ceil(a);
    case SVM_MATH_TRUNC: return a >= 0.0f ? floor(a) : ceil(a);
    case SVM_MATH_FRACT: return svm_fract(a);
    case SVM_MATH_MODULO: return b != 0.0f ? fmod(a, b) : 0.0f;
    case SVM_MATH_FLOORED_MODULO: return b != 0.0f ? a - floor(a / b) * b : 0.0f;
    case SVM_MATH_WRAP: return svm_wrap(a, b, c);
    case SVM_MATH_SNAP: return floor(svm_safe_divide(a, b)) * b;
    case SVM_MATH_PINGPONG: return b != 0.0f ? fabs(svm_fract((a - b) / (b * 2.0f)) * b * 2.0f - b) : 0.0f;
    case SVM_MATH_SINE: return sin(a);
    case SVM_MATH_COSINE: return cos(a);
    case SVM_MATH_TANGENT: return tan(a);
    case SVM_MATH_ARCSINE: return asin(clamp(a, -1.0f, 1.0f));
    case SVM_MATH_ARCCOSINE: return acos(clamp(a, -1.0f, 1.0f));
    case SVM_MATH_ARCTANGENT: return atan(a);
    case SVM_MATH_ARCTAN2: return atan2(a, b);
    case SVM_MATH_SINH: return sinh(a);
    case SVM_MATH_COSH: return cosh(a);
    case SVM_MATH_TANH: return tanh(a);
    case SVM_MATH_RADIANS: return a * (CLRT_PI / 180.0f);
    case SVM_MATH_DEGREES: return a * (180.0f / CLRT_PI);
    }
    return 0.0f;
}

inline float3 svm_safe_normalize(float3 a)
{
    float len = length(a);
    return len != 0.0f ? a / len : (float3)(0.0f);
}

inline float3 svm_divide3(float3 a, float3 b)
{
    return (float3)(svm_safe_divide(a.x, b.x), svm_safe_divide(a.y, b.y), svm_safe_divide(a.z, b.z));
}

/* Blender's Vector Math node, as Cycles' svm_vector_math: the vector result, and *value for the scalar ones. */
inline float3 svm_vector_math(int op, float3 a, float3 b, float3 c, float scale, float *value)
{
    *value = 0.0f;
    switch (op) {
    case SVM_VECTOR_MATH_ADD: return a + b;
    case SVM_VECTOR_MATH_SUBTRACT: return a - b;
    case SVM_VECTOR_MATH_MULTIPLY: return a * b;
    case SVM_VECTOR_MATH_DIVIDE: return svm_divide3(a, b);
    case SVM_VECTOR_MATH_MULTIPLY_ADD: return a * b + c;
    case SVM_VECTOR_MATH_CROSS_PRODUCT: return cross(a, b);
    case SVM_VECTOR_MATH_PROJECT: {
        float len2 = dot(b, b);
        return len2 != 0.0f ? (dot(a, b) / len2) * b : (float3)(0.0f);
    }
    case SVM_VECTOR_MATH_REFLECT: {
        float3 n = svm_safe_normalize(b);
        return a - 2.0f * dot(n, a) * n;
    }
    case SVM_VECTOR_MATH_REFRACT: {
        float3 n = svm_safe_normalize(b);
        float d = dot(n, a);
        float k = 1.0f - scale * scale * (1.0f - d * d);
        return k < 0.0f ? (float3)(0.0f) : scale * a - (scale * d + sqrt(k)) * n;
    }
    case SVM_VECTOR_MATH_FACEFORWARD: return dot(c, b) < 0.0f ? a : -a;
    case SVM_VECTOR_MATH_DOT_PRODUCT: *value = dot(a, b); return (float3)(0.0f);
    case SVM_VECTOR_MATH_DISTANCE: *value = distance(a, b); return (float3)(0.0f);
    case SVM_VECTOR_MATH_LENGTH: *value = length(a); return (float3)(0.0f);
    case SVM_VECTOR_MATH_SCALE: return a * scale;
    case SVM_VECTOR_MATH_NORMALIZE: return svm_safe_normalize(a);
    case SVM_VECTOR_MATH_ABSOLUTE: return fabs(a);
    case SVM_VECTOR_MATH_POWER:
        return (float3)(svm_safe_pow(a.x, b.x), svm_safe_pow(a.y, b.y), svm_safe_pow(a.z, b.z));
    case SVM_VECTOR_MATH_SIGN:
        return (float3)(svm_math(SVM_MATH_SIGN, a.x, 0.0f, 0.0f), svm_math(SVM_MATH_SIGN, a.y, 0.0f, 0.0f),
                        svm_math(SVM_MATH_SIGN, a.z, 0.0f, 0.0f));
    case SVM_VECTOR_MATH_MINIMUM: return fmin(a, b);
    case SVM_VECTOR_MATH_MAXIMUM: return fmax(a, b);
    case SVM_VECTOR_MATH_FLOOR: return floor(a);
    case SVM_VECTOR_MATH_CEIL: return ceil(a);
    case SVM_VECTOR_MATH_FRACTION: return a - floor(a);
    case SVM_VECTOR_MATH_MODULO:
        return (float3)(svm_math(SVM_MATH_MODULO, a.x, b.x, 0.0f), svm_math(SVM_MATH_MODULO, a.y, b.y, 0.0f),
                        svm_math(SVM_MATH_MODULO, a.z, b.z, 0.0f));
    case SVM_VECTOR_MATH_WRAP:
        return (float3)(svm_wrap(a.x, b.x, c.x), svm_wrap(a.y, b.y, c.y), svm_wrap(a.z, b.z, c.z));
    case SVM_VECTOR_MATH_SNAP: return floor(svm_divide3(a, b)) * b;
    case SVM_VECTOR_MATH_SINE: return sin(a);
    case SVM_VECTOR_MATH_COSINE: return cos(a);
    case SVM_VECTOR_MATH_TANGENT: return tan(a);
    }
    return (float3)(0.0f);
}

/* --- colour spaces, as Cycles' util/color.h --- */
inline float3 svm_rgb_to_hsv(float3 rgb)
{
    float cmax = fmax(rgb.x, fmax(rgb.y, rgb.z));
    float cmin = fmin(rgb.x, fmin(rgb.y, rgb.z));
    float delta = cmax - cmin;
    float h = 0.0f, s = 0.0f, v = cmax;
    if (cmax != 0.0f) s = delta / cmax;
    if (s != 0.0f) {
        float3 c = (cmax - rgb) / delta;
        if (rgb.x == cmax) h = c.z - c.y;
        else if (rgb.y == cmax) h = 2.0f + c.x - c.z;
        else h = 4.0f + c.y - c.x;
        h /= 6.0f;
        if (h < 0.0f) h += 1.0f;
    }
    return (float3)(h, s, v);
}

inline float3 svm_hsv_to_rgb(float3 hsv)
{
    float h = hsv.x, s = hsv.y, v = hsv.z;
    if (s == 0.0f) return (float3)(v);
    if (h == 1.0f) h = 0.0f;
    h *= 6.0f;
    float i = floor(h);
    float f = h - i;
    float p = v * (1.0f - s), q = v * (1.0f - s * f), t = v * (1.0f - s * (1.0f - f));
    int k = (int)i;
    if (k == 0) return (float3)(v, t, p);
    if (k == 1) return (float3)(q, v, p);
    if (k == 2) return (float3)(p, v, t);
    if (k == 3) return (float3)(p, q, v);
    if (k == 4) return (float3)(t, p, v);
    return (float3)(v, p, q);
}

inline float3 svm_rgb_to_hsl(float3 rgb)
{
    float cmax = fmax(rgb.x, fmax(rgb.y, rgb.z));
    float cmin = fmin(rgb.x, fmin(rgb.y, rgb.z));
    float l = fmin(1.0f, (cmax + cmin) * 0.5f);
    if (cmax == cmin) return (float3)(0.0f, 0.0f, l);
    float d = cmax - cmin;
    float s = l > 0.5f ? d / (2.0f - cmax - cmin) : d / (cmax + cmin);
    float h;
    if (cmax == rgb.x) h = (rgb.y - rgb.z) / d + (rgb.y < rgb.z ? 6.0f : 0.0f);
    else if (cmax == rgb.y) h = (rgb.z - rgb.x) / d + 2.0f;
    else h = (rgb.x - rgb.y) / d + 4.0f;
    return (float3)(h / 6.0f, s, l);
}

inline float3 svm_hsl_to_rgb(float3 hsl)
{
    float h6 = hsl.x * 6.0f;
    float3 n = clamp((float3)(fabs(h6 - 3.0f) - 1.0f, 2.0f - fabs(h6 - 2.0f), 2.0f - fabs(h6 - 4.0f)), 0.0f, 1.0f);
    float chroma = (1.0f - fabs(2.0f * hsl.z - 1.0f)) * hsl.y;
    return (n - 0.5f) * chroma + hsl.z;
}

/* Mix Color's blend modes, as Cycles' svm_mix (t the factor, c1 = A, c2 = B). */
inline float3 svm_blend(int mode, float t, float3 c1, float3 c2)
{
    float tm = 1.0f - t;
    float3 one = (float3)(1.0f);
    switch (mode) {
    case SVM_BLEND_MIX: return tm * c1 + t * c2;
    case SVM_BLEND_ADD: return tm * c1 + t * (c1 + c2);
    case SVM_BLEND_MULTIPLY: return tm * c1 + t * (c1 * c2);
    case SVM_BLEND_SUBTRACT: return tm * c1 + t * (c1 - c2);
    case SVM_BLEND_SCREEN: return one - (tm + t * (one - c2)) * (one - c1);
    case SVM_BLEND_DIVIDE:
        return (float3)(c2.x != 0.0f ? tm * c1.x + t * c1.x / c2.x : c1.x,
                        c2.y != 0.0f ? tm * c1.y + t * c1.y / c2.y : c1.y,
                        c2.z != 0.0f ? tm * c1.z + t * c1.z / c2.z : c1.z);
    case SVM_BLEND_DIFFERENCE: return tm * c1 + t * fabs(c1 - c2);
    case SVM_BLEND_EXCLUSION: return tm * c1 + t * (c1 + c2 - 2.0f * c1 * c2);
    case SVM_BLEND_DARKEN: return tm * c1 + t * fmin(c1, c2);
    case SVM_BLEND_LIGHTEN: return tm * c1 + t * fmax(c1, c2);
    case SVM_BLEND_OVERLAY: {
        float3 lo = c1 * (tm + 2.0f * t * c2);
        float3 hi = one - (tm + 2.0f * t * (one - c2)) * (one - c1);
        return select(hi, lo, c1 < 0.5f);
    }
    case SVM_BLEND_DODGE: {
        float3 r = c1;
        float3 tmp = one - t * c2;
        r = select(r, select(fmin(c1 / tmp, 1.0f), one, tmp <= 0.0f), c1 != 0.0f);
        return r;
    }
    case SVM_BLEND_BURN: {
        float3 tmp = tm + t * c2;
        float3 r = clamp(one - (one - c1) / tmp, 0.0f, 1.0f);
        return select(r, (float3)(0.0f), tmp <= 0.0f);
    }
    case SVM_BLEND_HUE: {
        float3 hsv2 = svm_rgb_to_hsv(c2);
        if (hsv2.y == 0.0f) return c1;
        float3 hsv = svm_rgb_to_hsv(c1);
        hsv.x = hsv2.x;
        return tm * c1 + t * svm_hsv_to_rgb(hsv);
    }
    case SVM_BLEND_SATURATION: {
        float3 hsv = svm_rgb_to_hsv(c1);
        if (hsv.y == 0.0f) return c1;
        float3 hsv2 = svm_rgb_to_hsv(c2);
        hsv.y = tm * hsv.y + t * hsv2.y;
        return svm_hsv_to_rgb(hsv);
    }
    case SVM_BLEND_VALUE: {
        float3 hsv = svm_rgb_to_hsv(c1);
        float3 hsv2 = svm_rgb_to_hsv(c2);
        hsv.z = tm * hsv.z + t * hsv2.z;
        return svm_hsv_to_rgb(hsv);
    }
    case SVM_BLEND_COLOR: {
        float3 hsv2 = svm_rgb_to_hsv(c2);
        if (hsv2.y == 0.0f) return c1;
        float3 hsv = svm_rgb_to_hsv(c1);
        hsv.x = hsv2.x;
        hsv.y = hsv2.y;
        return tm * c1 + t * svm_hsv_to_rgb(hsv);
    }
    case SVM_BLEND_SOFT_LIGHT: {
        float3 scr = one - (one - c2) * (one - c1);
        return tm * c1 + t * ((one - c1) * c2 * c1 + c1 * scr);
    }
    case SVM_BLEND_LINEAR_LIGHT: return c1 + t * (2.0f * c2 - one);
    }
    return c1;
}

inline float svm_smoothstep(float e0, float e1, float x)
{
    if (x < e0) return 0.0f;
    if (x >= e1) return 1.0f;
    float t = (x - e0) / (e1 - e0);
    return (3.0f - 2.0f * t) * (t * t);
}

inline float svm_smootherstep(float e0, float e1, float x)
{
    x = clamp(svm_safe_divide(x - e0, e1 - e0), 0.0f, 1.0f);
    return x * x * x * (x * (x * 6.0f - 15.0f) + 10.0f);
}

/* Map Range (float), as Cycles' svm_node_map_range. */
inline float svm_map_range(int type, bool clamp_result, float value, float from_min, float from_max, float to_min,
                           float to_max, float steps)
{
    float factor;
    if (type == SVM_MAP_RANGE_LINEAR) {
        factor = svm_safe_divide(value - from_min, from_max - from_min);
    } else if (type == SVM_MAP_RANGE_STEPPED) {
        factor = svm_safe_divide(value - from_min, from_max - from_min);
        factor = steps > 0.0f ? floor(factor * (steps + 1.0f)) / steps : 0.0f;
    } else if (type == SVM_MAP_RANGE_SMOOTHSTEP) {
        factor = from_min > from_max ? 1.0f - svm_smoothstep(from_max, from_min, value)
                                     : svm_smoothstep(from_min, from_max, value);
    } else {
        factor = from_min > from_max ? 1.0f - svm_smootherstep(from_max, from_min, value)
                                     : svm_smootherstep(from_min, from_max, value);
    }
    float result = to_min + factor * (to_max - to_min);
    if (clamp_result && type <= SVM_MAP_RANGE_STEPPED)
        result = to_min > to_max ? clamp(result, to_max, to_min) : clamp(result, to_min, to_max);
    return result;
}

/* A baked table over [0, 1] (Color Ramp, RGB Curves), as Cycles' rgb_ramp_lookup. */
inline float4 svm_table_lookup(__global const float4 *table, int size, float f, bool interpolate, bool extrapolate)
{
    if (extrapolate && (f < 0.0f || f > 1.0f)) {
        float4 t0, dy;
        if (f < 0.0f) {
            t0 = table[0];
            dy = t0 - table[1];
            f = -f;
        } else {
            t0 = table[size - 1];
            dy = t0 - table[size - 2];
            f = f - 1.0f;
        }
        return t0 + dy * f * (float)(size - 1);
    }
    f = clamp(f, 0.0f, 1.0f) * (float)(size - 1);
    int i = clamp((int)f, 0, size - 1);
    float t = f - (float)i;
    float4 r = table[i];
    if (interpolate && t > 0.0f) r = (1.0f - t) * r + t * table[i + 1];
    return r;
}

inline float svm_fresnel_dielectric_cos(float cosi, float eta)
{
    float c = fabs(cosi);
    float g = eta * eta - 1.0f + c * c;
    if (g > 0.0f) {
        g = sqrt(g);
        float A = (g - c) / (g + c);
        float B = (c * (g + c) - 1.0f) / (c * (g - c) + 1.0f);
        return 0.5f * A * A * (1.0f + B * B);
    }
    return 1.0f;
}

/* Mapping's rotation: Blender's XYZ Euler angles as a matrix (rows), Rz Ry Rx. */
inline void svm_euler_rows(float3 r, float3 *m0, float3 *m1, float3 *m2)
{
    float c1 = cos(r.x), c2 = cos(r.y), c3 = cos(r.z);
    float s1 = sin(r.x), s2 = sin(r.y), s3 = sin(r.z);
    *m0 = (float3)(c2 * c3, s1 * s2 * c3 - c1 * s3, c1 * s2 * c3 + s1 * s3);
    *m1 = (float3)(c2 * s3, s1 * s2 * s3 + c1 * c3, c1 * s2 * s3 - s1 * c3);
    *m2 = (float3)(-s2, c2 * s1, c2 * c1);
}

inline float3 svm_mapping(int type, float3 v, float3 loc, float3 rot, float3 scale)
{
    float3 m0, m1, m2;
    svm_euler_rows(rot, &m0, &m1, &m2);
    if (type == SVM_MAPPING_POINT) {
        float3 s = v * scale;
        return (float3)(dot(m0, s), dot(m1, s), dot(m2, s)) + loc;
    }
    if (type == SVM_MAPPING_TEXTURE) {
        float3 d = v - loc;
        return svm_divide3(m0 * d.x + m1 * d.y + m2 * d.z, scale); /* the transpose: R^-1 */
    }
    if (type == SVM_MAPPING_VECTOR) {
        float3 s = v * scale;
        return (float3)(dot(m0, s), dot(m1, s), dot(m2, s));
    }
    float3 s = svm_divide3(v, scale);
    return svm_safe_normalize((float3)(dot(m0, s), dot(m1, s), dot(m2, s)));
}

/* The shading point's quantities, moved by the Bump offset when one is active. */
inline float3 svm_point(const SvmContext *ctx)
{
    return ctx->P + ctx->bump_scale * (ctx->bump_offset == 1 ? ctx->dPdx : ctx->bump_offset == 2 ? ctx->dPdy
                                                                                            : (float3)(0.0f));
}

inline float3 svm_to_object(const SvmContext *ctx, float3 p)
{
    return (float3)(dot(ctx->to_object_x, p), dot(ctx->to_object_y, p), dot(ctx->to_object_z, p)) +
           ctx->to_object_w;
}

inline float4 svm_geometry(const SvmContext *ctx, int which)
{
    float3 p = svm_point(ctx);
    switch (which) {
    case SVM_GEOM_POSITION: return (float4)(p, 0.0f);
    case SVM_GEOM_NORMAL: return (float4)(ctx->N, 0.0f);
    case SVM_GEOM_TRUE_NORMAL: return (float4)(ctx->Ng, 0.0f);
    case SVM_GEOM_INCOMING: return (float4)(ctx->I, 0.0f);
    case SVM_GEOM_BACKFACING: return (float4)(ctx->backfacing ? 1.0f : 0.0f);
    case SVM_GEOM_UV: {
        float2 uv = ctx->uv + ctx->bump_scale * (ctx->bump_offset == 1 ? ctx->duvdx : ctx->bump_offset == 2
                                                                                          ? ctx->duvdy : (float2)(0.0f));
        return (float4)(uv, 0.0f, 0.0f);
    }
    case SVM_GEOM_GENERATED: {
        if (!ctx->bump_offset) return (float4)(ctx->generated, 0.0f); /* the world's: the direction itself */
        float3 o = svm_to_object(ctx, p);
        return (float4)((o - ctx->texspace_center) * ctx->texspace_inv_size * 0.5f + 0.5f, 0.0f);
    }
    case SVM_GEOM_OBJECT: return (float4)(ctx->bump_offset ? svm_to_object(ctx, p) : ctx->object, 0.0f);
    case SVM_GEOM_OBJECT_NORMAL: return (float4)(ctx->object_normal, 0.0f);
    case SVM_GEOM_CAMERA: return (float4)(ctx->camera, 0.0f);
    case SVM_GEOM_WINDOW: return (float4)(ctx->window, 0.0f);
    case SVM_GEOM_REFLECTION: return (float4)(2.0f * dot(ctx->N, ctx->I) * ctx->N - ctx->I, 0.0f);
    case SVM_GEOM_OBJECT_LOCATION: return (float4)(ctx->object_location, 0.0f);
    case SVM_GEOM_OBJECT_RANDOM: return (float4)(ctx->object_random);
    case SVM_GEOM_OBJECT_COLOR: return (float4)(ctx->object_color, 0.0f);
    case SVM_GEOM_COLOR_ATTRIBUTE: return ctx->color_attribute;
    case SVM_GEOM_POINT_RADIUS: return (float4)(ctx->round_info.y > 0.0f ? 0.0f : ctx->round_info.x);
    case SVM_GEOM_POINT_POSITION: /* the centre: one radius behind the surface point along the true normal */
        return (float4)(ctx->round_info.y > 0.0f || ctx->round_info.x <= 0.0f
                            ? (float3)(0.0f) : ctx->P - ctx->Ng * ctx->round_info.x, 0.0f);
    case SVM_GEOM_HAIR_INTERCEPT: return (float4)(ctx->round_info.y > 0.0f ? ctx->round_info.x : 0.0f);
    case SVM_GEOM_HAIR_IS_STRAND: return (float4)(ctx->round_info.y);
    case SVM_GEOM_IS_CAMERA_RAY: return (float4)(ctx->camera_ray ? 1.0f : 0.0f);
    case SVM_GEOM_IS_DIFFUSE_RAY: return (float4)(ctx->diffuse_ray ? 1.0f : 0.0f);
    case SVM_GEOM_IS_GLOSSY_RAY:
        return (float4)(ctx->last_bounce >= 0 && (ctx->last_bounce & 3) == LOBE_GLOSSY ? 1.0f : 0.0f);
    case SVM_GEOM_IS_TRANSMISSION_RAY:
        return (float4)(ctx->last_bounce >= 0 && (ctx->last_bounce & 3) == LOBE_TRANSMISSION ? 1.0f : 0.0f);
    case SVM_GEOM_IS_REFLECTION_RAY:
        return (float4)(ctx->last_bounce >= 0 && (ctx->last_bounce & 3) != LOBE_TRANSMISSION ? 1.0f : 0.0f);
    case SVM_GEOM_IS_SINGULAR_RAY:
        return (float4)(ctx->last_bounce >= 0 && (ctx->last_bounce & LAST_BOUNCE_SINGULAR) ? 1.0f : 0.0f);
    case SVM_GEOM_RAY_LENGTH: return (float4)(ctx->ray_length);
    case SVM_GEOM_RAY_DEPTH: return (float4)((float)ctx->ray_depth);
    case SVM_GEOM_DIFFUSE_DEPTH: return (float4)((float)ctx->diffuse_depth);
    case SVM_GEOM_GLOSSY_DEPTH: return (float4)((float)ctx->glossy_depth);
    case SVM_GEOM_TRANSMISSION_DEPTH: return (float4)((float)ctx->transmission_depth);
    }
    return (float4)(0.0f);
}

/* Attribute and named Color Attribute nodes (SVM_ATTRIBUTE), as Cycles' svm_node_attr and svm_node_vertex_color
 * read a surface attribute: the channel's three corners blended by the hit's barycentrics (a point or face
 * attribute was spread onto the corners at export); Fac is the average of the value's components (a float's
 * (f, f, f) gives f back; a 2D value's x), Alpha its w (1 for a 2D value). A missing attribute reads zero, and alpha 1 (Attribute) or 0 (Color
 * Attribute). An Object or Instancer attribute is the instance's one value (Fac the average, Alpha its w).
 * Bump's offset points read the value at the hit itself. */
inline float4 svm_attribute(const SvmContext *ctx, int variant)
{
    int channel = variant >> SVM_ATTRIBUTE_CHANNEL_SHIFT;
    int prim = ctx->attribute_prim;
    bool found = false, planar = false;
    float4 a = (float4)(0.0f);
    if (variant & SVM_ATTRIBUTE_INSTANCE) {
        found = true; /* a property the object lacks is Blender's zero RGBA */
        if (ctx->attribute_instance >= 0 && channel < ctx->instance_attribute_channels)
            a = ctx->instance_attributes[(long)ctx->attribute_instance * ctx->instance_attribute_channels + channel];
    } else if (prim >= 0 && prim < ctx->attribute_triangles) {
        __global const float4 *c = &ctx->attributes[3 * ((long)channel * ctx->attribute_triangles + prim)];
        found = as_int(c[0].w) != (int)0x80000000;
        planar = as_int(c[1].w) == (int)0x80000000;
        if (found) a = (1.0f - ctx->attribute_uv.x - ctx->attribute_uv.y) * c[0] + ctx->attribute_uv.x * c[1] +
                       ctx->attribute_uv.y * c[2];
    }
    switch (variant & 3) {
    case SVM_ATTRIBUTE_OUT_FAC: return (float4)(planar ? a.x : (a.x + a.y + a.z) * (1.0f / 3.0f));
    case SVM_ATTRIBUTE_OUT_ALPHA:
        return (float4)(found ? (planar ? 1.0f : a.w) : (variant & SVM_ATTRIBUTE_MISSING_ALPHA_ZERO) ? 0.0f : 1.0f);
    }
    return (float4)(a.xyz, 0.0f);
}

/* Bump, as Cycles' svm_node_bump (height sampled at P, P + dPdx, P + dPdy): the perturbed normal. */
inline float3 svm_bump(const SvmContext *ctx, bool invert, float strength, float dist, float h, float hx, float hy,
                       float3 normal)
{
    float3 dPdx = ctx->dPdx * ctx->bump_scale, dPdy = ctx->dPdy * ctx->bump_scale;
    float3 Rx = cross(dPdy, normal);
    float3 Ry = cross(normal, dPdx);
    float det = dot(dPdx, Rx);
    float3 surfgrad = (hx - h) * Rx + (hy - h) * Ry;
    float absdet = fabs(det);
    strength = fmax(strength, 0.0f);
    if (invert) dist = -dist;
    dist *= ctx->backfacing ? -1.0f : 1.0f; /* Cycles: the height is measured along the outward normal */
    float3 n = normalize(absdet * normal - dist * sign(det) * surfgrad);
    n = normalize(strength * n + (1.0f - strength) * normal);
    return dot(n, n) > 0.0f ? n : normal;
}

#endif
