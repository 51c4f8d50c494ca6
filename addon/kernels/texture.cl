/* Image textures from the shared texel buffer (core/textures.py packs it): Closest or Linear interpolation, and
 * Repeat, Extend, Clip or Mirror extension, as Blender's Image Texture node. UV (0, 0) is the bottom-left corner of
 * the image, texel centres sit at half-integer positions. */
#ifndef CLRT_TEXTURE_CL
#define CLRT_TEXTURE_CL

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

inline float4 texel_at(__global const float4 *texels, int4 layout, int x, int y)
{
    int extension = TEXTURE_EXTENSION(layout.w);
    int xi = texture_wrap(x, layout.y, extension);
    int yi = texture_wrap(y, layout.z, extension);
    if (xi < 0 || yi < 0) return (float4)(0.0f);
    return texels[layout.x + yi * layout.y + xi];
}

/* RGBA of texture `index` at uv. */
inline float4 texture_sample(__global const TextureInfo *textures, __global const float4 *texels, int index,
                             float2 uv)
{
    int4 layout = textures[index].layout;
    float x = uv.x * (float)layout.y;
    float y = uv.y * (float)layout.z;
    if (!(isfinite(x) && isfinite(y))) return (float4)(0.0f);
    if (TEXTURE_INTERPOLATION(layout.w) == TEXTURE_CLOSEST)
        return texel_at(texels, layout, (int)floor(x), (int)floor(y));
    x -= 0.5f;
    y -= 0.5f;
    float fx = floor(x);
    float fy = floor(y);
    float tx = x - fx;
    float ty = y - fy;
    int ix = (int)fx;
    int iy = (int)fy;
    float4 a = mix(texel_at(texels, layout, ix, iy), texel_at(texels, layout, ix + 1, iy), tx);
    float4 b = mix(texel_at(texels, layout, ix, iy + 1), texel_at(texels, layout, ix + 1, iy + 1), tx);
    return mix(a, b, ty);
}

inline float luminance(float3 c) { return dot(c, (float3)(0.2126f, 0.7152f, 0.0722f)); }

/* A texture reference (TEXREF_*) read as a colour: rgb, or the alpha channel as grey. */
inline float3 texture_color(__global const TextureInfo *textures, __global const float4 *texels, int ref, float2 uv)
{
    float4 t = texture_sample(textures, texels, ref >> 1, uv);
    return (ref & TEXREF_ALPHA) ? (float3)(t.w) : t.xyz;
}

/* A texture reference read as a float: alpha, or the colour's luminance (Blender's colour-to-float conversion). */
inline float texture_float(__global const TextureInfo *textures, __global const float4 *texels, int ref, float2 uv)
{
    float4 t = texture_sample(textures, texels, ref >> 1, uv);
    return (ref & TEXREF_ALPHA) ? t.w : luminance(t.xyz);
}

#endif
