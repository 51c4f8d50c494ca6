/* Image textures from the shared texel buffer (core/textures.py packs it): Closest or Linear interpolation, and
 * Repeat, Extend, Clip or Mirror extension, with Cycles' conventions. UV (0, 0) is the bottom-left corner of the
 * image and texel (i, j) covers [i, i + 1) x [j, j + 1) in texel units, so its centre is at half-integers:
 * Closest reads the texel that contains the point; Linear blends the four texels whose centres surround it.
 * Extension decides which texel an index outside the image reads: Repeat wraps, Extend clamps to the border,
 * Mirror reflects (index -1 reads texel 0), Clip reads zero (transparent black), so Linear fades to zero over
 * the outer half texel as in Cycles. */
#ifndef CLRT_TEXTURE_CL
#define CLRT_TEXTURE_CL
#include "pocl_builtins.cl"
#include "types.h"

/* Flags bit 4 (core/textures.py TEXTURE_SRGB): rgb is stored sRGB-encoded and linearised after interpolation,
 * as Cycles stores sRGB images. */
#define TEXTURE_SRGB_ENCODED 16
/* Texel coordinates beyond this are clamped before the int conversion (float has no fraction left there). */
#define TEXTURE_MAX_COORD 16777216.0f

/* Texel index along one axis of size n after extension; -1 when Clip leaves the image. */
inline int texture_wrap(int i, int n, int extension)
{
    switch (extension) {
    case TEXTURE_EXTEND:
        return clamp(i, 0, n - 1);
    case TEXTURE_CLIP:
        return (i < 0 || i >= n) ? -1 : i;
    case TEXTURE_MIRROR: {
        int period = 2 * n;
        int m = i % period;
        if (m < 0) m += period;
        return m < n ? m : period - 1 - m;
    }
    default: { /* TEXTURE_REPEAT */
        int m = i % n;
        return m < 0 ? m + n : m;
    }
    }
}

inline float4 texel_at(__global const float4 *texels, int4 layout, int extension, int x, int y)
{
    int xi = texture_wrap(x, layout.y, extension);
    int yi = texture_wrap(y, layout.z, extension);
    if (xi < 0 || yi < 0) return (float4)(0.0f);
    return texels[layout.x + yi * layout.y + xi];
}

/* The sRGB transfer function inverted (IEC 61966-2-1), per channel. */
inline float srgb_to_linear(float c)
{
    return c <= 0.04045f ? c * (1.0f / 12.92f) : pow((c + 0.055f) * (1.0f / 1.055f), 2.4f);
}

/* RGBA of texture `index` at uv with the given extension (TEXTURE_*) instead of the texture's own: rgb
 * scene-linear, alpha as stored. The environment reads its map this way, repeating in both directions. */
inline float4 texture_sample_extended(__global const TextureInfo *textures, __global const float4 *texels,
                                      int index, float2 uv, int extension)
{
    int4 layout = textures[index].layout;
    float x = uv.x * (float)layout.y;
    float y = uv.y * (float)layout.z;
    if (!(isfinite(x) && isfinite(y))) return (float4)(0.0f);
    x = clamp(x, -TEXTURE_MAX_COORD, TEXTURE_MAX_COORD);
    y = clamp(y, -TEXTURE_MAX_COORD, TEXTURE_MAX_COORD);
    float4 t;
    if (TEXTURE_INTERPOLATION(layout.w) == TEXTURE_CLOSEST) {
        t = texel_at(texels, layout, extension, (int)floor(x), (int)floor(y));
    } else {
        x -= 0.5f;
        y -= 0.5f;
        float fx = floor(x);
        float fy = floor(y);
        float tx = x - fx;
        float ty = y - fy;
        int ix = (int)fx;
        int iy = (int)fy;
        float4 a = mix(texel_at(texels, layout, extension, ix, iy), texel_at(texels, layout, extension, ix + 1, iy),
                       tx);
        float4 b = mix(texel_at(texels, layout, extension, ix, iy + 1),
                       texel_at(texels, layout, extension, ix + 1, iy + 1), tx);
        t = mix(a, b, ty);
    }
    if (layout.w & TEXTURE_SRGB_ENCODED)
        t = (float4)(srgb_to_linear(t.x), srgb_to_linear(t.y), srgb_to_linear(t.z), t.w);
    return t;
}

/* RGBA of texture `index` at uv with its own extension: rgb scene-linear, alpha as stored. */
inline float4 texture_sample(__global const TextureInfo *textures, __global const float4 *texels, int index,
                             float2 uv)
{
    return texture_sample_extended(textures, texels, index, uv, TEXTURE_EXTENSION(textures[index].layout.w));
}

inline float luminance(float3 c) { return dot(c, CLRT_LUMINANCE); }

/* A texture reference (TEXREF_*) read as a colour: rgb, or the alpha channel as grey. */
inline float3 texture_color(__global const TextureInfo *textures, __global const float4 *texels, int ref, float2 uv)
{
    float4 t = texture_sample(textures, texels, ref >> 1, uv);
    return (ref & TEXREF_ALPHA) ? (float3)(t.w) : t.xyz;
}

/* A texture reference read as a float: alpha, or the colour's luminance (Blender's colour-to-float conversion,
 * Rec.709 weights as Blender's default colour management). */
inline float texture_float(__global const TextureInfo *textures, __global const float4 *texels, int ref, float2 uv)
{
    float4 t = texture_sample(textures, texels, ref >> 1, uv);
    return (ref & TEXREF_ALPHA) ? t.w : luminance(t.xyz);
}

#endif
