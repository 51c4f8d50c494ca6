"""Image textures: scene-linear RGBA pixel arrays with the Image Texture node's interpolation and extension, and the
one shared device buffer they pack into (kernels/texture.cl reads it)."""

from dataclasses import dataclass

import numpy as np

from . import gpu_types as gt

INTERPOLATIONS = {"Linear": gt.TEXTURE_LINEAR, "Closest": gt.TEXTURE_CLOSEST}
EXTENSIONS = {"REPEAT": gt.TEXTURE_REPEAT, "EXTEND": gt.TEXTURE_EXTEND, "CLIP": gt.TEXTURE_CLIP,
              "MIRROR": gt.TEXTURE_MIRROR}


@dataclass
class Texture:
    """pixels: (H, W, 4) float32 scene-linear RGBA, row 0 at the bottom (Blender's order: v = 0 is row 0)."""
    pixels: np.ndarray
    interpolation: str = "Linear"
    extension: str = "REPEAT"
    name: str = ""

    def validated(self):
        px = np.asarray(self.pixels, np.float32)
        if px.ndim != 3 or px.shape[2] != 4 or px.shape[0] < 1 or px.shape[1] < 1:
            raise ValueError(f"texture {self.name!r}: pixels must have shape (H, W, 4), not {px.shape}")
        if not np.isfinite(px).all():
            raise ValueError(f"texture {self.name!r} has NaN or infinite pixels")
        if self.interpolation not in INTERPOLATIONS or self.extension not in EXTENSIONS:
            raise ValueError(f"texture {self.name!r}: unknown interpolation {self.interpolation!r} or extension "
                             f"{self.extension!r}")
        return Texture(np.ascontiguousarray(px), self.interpolation, self.extension, self.name)

    @property
    def flags(self):
        return INTERPOLATIONS[self.interpolation] | (EXTENSIONS[self.extension] << 2)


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
