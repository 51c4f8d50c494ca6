"""Blender images -> core Textures: one shared list for the whole export, each image read once per interpolation
and extension. Image Texture nodes hand out TextureRefs into it."""

import numpy as np

from ..core.materials import TextureRef
from ..core.textures import Texture


def srgb_to_linear(c):
    c = np.asarray(c, np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def image_pixels(image):
    """(H, W, 4) float32 scene-linear RGBA of a Blender image (row 0 at the bottom), or None when it has none."""
    w, h = image.size[:2]
    if w == 0 or h == 0:
        return None
    px = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(h, w, 4)
    if not image.is_float and image.colorspace_settings.name == "sRGB":
        px[..., :3] = srgb_to_linear(px[..., :3])
    return px


class TextureTable:
    """The export's textures; `reference` turns an Image Texture node's output into a TextureRef."""

    def __init__(self, warn):
        self.warn = warn
        self.textures = []
        self._index = {}

    def add(self, image, interpolation="Linear", extension="REPEAT"):
        """The index of the texture for this image and sampling, or None (with a warning) when it has no pixels."""
        key = (image.name_full, interpolation, extension)
        if key not in self._index:
            pixels = image_pixels(image)
            if pixels is None:
                self.warn(f"Image {image.name!r} has no pixels (missing file?); it renders as if unlinked")
                self._index[key] = None
            else:
                self._index[key] = len(self.textures)
                self.textures.append(Texture(pixels, interpolation, extension, image.name))
        return self._index[key]

    def reference(self, node, socket):
        """A TextureRef for an Image Texture node's Color or Alpha output, or None when it cannot be used."""
        if node.image is None:
            return None
        interpolation = node.interpolation if node.interpolation in ("Linear", "Closest") else "Linear"
        index = self.add(node.image, interpolation, node.extension)
        if index is None:
            return None
        return TextureRef(index, alpha=socket.name == "Alpha")
