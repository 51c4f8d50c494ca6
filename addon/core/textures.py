"""Image textures: RGBA pixel arrays with the Image Texture node's interpolation and extension, the one shared
device buffer they pack into (kernels/texture.cl reads it), and the per-triangle tangents that tangent-space
normal maps need."""

import warnings
from dataclasses import dataclass

import numpy as np

from . import gpu_types as gt

INTERPOLATIONS = {"Linear": gt.TEXTURE_LINEAR, "Closest": gt.TEXTURE_CLOSEST}
EXTENSIONS = {"REPEAT": gt.TEXTURE_REPEAT, "EXTEND": gt.TEXTURE_EXTEND, "CLIP": gt.TEXTURE_CLIP,
              "MIRROR": gt.TEXTURE_MIRROR}
# Flags bit 4 (kernels/texture.cl): rgb is stored sRGB-encoded and decoded after interpolation. Cycles keeps
# sRGB images that way, so a Linear lookup between two texels blends the encoded values, not the linear ones.
TEXTURE_SRGB = 16


@dataclass
class Texture:
    """pixels: (H, W, 4) float32 RGBA, row 0 at the bottom (Blender's order: v = 0 is row 0). The rgb channels
    are scene-linear, or sRGB-encoded when srgb is set (the kernel linearises them after interpolating)."""
    pixels: np.ndarray
    interpolation: str = "Linear"
    extension: str = "REPEAT"
    name: str = ""
    srgb: bool = False

    def validated(self):
        px = np.asarray(self.pixels, np.float32)
        if px.ndim != 3 or px.shape[2] != 4 or px.shape[0] < 1 or px.shape[1] < 1:
            raise ValueError(f"texture {self.name!r}: pixels must have shape (H, W, 4), not {px.shape}")
        px, bad = finite_texels(px)
        if bad:  # the export zeroes and reports them itself; a core caller hears of it here
            warnings.warn(nonfinite_message(self.name or "(unnamed)", bad), RuntimeWarning, stacklevel=2)
        if self.interpolation not in INTERPOLATIONS or self.extension not in EXTENSIONS:
            raise ValueError(f"texture {self.name!r}: unknown interpolation {self.interpolation!r} or extension "
                             f"{self.extension!r}")
        return Texture(np.ascontiguousarray(px), self.interpolation, self.extension, self.name, bool(self.srgb))

    @property
    def flags(self):
        return (INTERPOLATIONS[self.interpolation] | (EXTENSIONS[self.extension] << 2)
                | (TEXTURE_SRGB if self.srgb else 0))


def finite_texels(pixels):
    """(pixels, count): (H, W, 4) float pixels with every texel that has a NaN or infinite channel set to
    (0, 0, 0, 0), and how many there were. Cycles' image loading does this to float images once they are scene
    linear and associated, all four channels at once, so that one bad channel cannot leave a texel of a wholly
    different hue; the film would otherwise discard every sample that reads it. The input is not modified."""
    bad = ~np.isfinite(pixels).all(axis=-1)
    count = int(bad.sum())
    if count:
        pixels = pixels.copy()
        pixels[bad] = 0.0
    return pixels, count


def nonfinite_message(image_name, count):
    return (f"Image {image_name!r}: {count} texel(s) with NaN or infinite values read as black with zero alpha, "
            f"as Cycles reads them")


def pack_textures(textures):
    """(TextureInfo records (T,), texels (K, 4) float32): every texture in one buffer; never empty, so the
    kernels always get a valid buffer."""
    info = np.zeros(max(len(textures), 1), gt.TEXTURE_INFO)
    chunks, first = [], 0
    for i, tex in enumerate(textures):
        h, w = tex.pixels.shape[:2]
        info["layout"][i] = (first, w, h, tex.flags)
        chunks.append(tex.pixels.reshape(-1, 4))
        first += w * h
    texels = np.concatenate(chunks) if chunks else np.zeros((1, 4), np.float32)
    return info, np.ascontiguousarray(texels, np.float32)


def triangle_tangents(triangles, uvs):
    """(N, 3) float32 unit dp/du of each triangle (the direction in which the UV map's u grows), zero where the
    UVs are degenerate. kernels/material.cl's mapped_normal() builds the normal map's tangent frame from it.

    This is one tangent per triangle, not Blender's per-vertex MikkTSpace tangents: the same on flat UV-mapped
    faces, an approximation where smooth shading curves the frame across a face. The bitangent's sign (mirrored
    UVs) is not stored: the kernel gets it from the sign of the UV determinant, which it can compute itself."""
    t = np.asarray(triangles, np.float64)
    uv = np.asarray(uvs, np.float64)
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    # dp/du = (e1 dv2 - e2 dv1) / det
    tangent = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * np.sign(det)[:, None]
    length = np.linalg.norm(tangent, axis=1, keepdims=True)
    ok = (length[:, 0] > 0) & (np.abs(det) > 1e-20) & np.isfinite(length[:, 0])
    out = np.zeros_like(tangent)
    out[ok] = tangent[ok] / length[ok]
    return out.astype(np.float32)
