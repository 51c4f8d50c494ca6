"""Blender images -> core Textures: one shared list for the whole export, each image read once per interpolation,
extension and alpha treatment. Image Texture nodes hand out TextureRefs into it.

Pixels come from the image's file through OpenImageIO where there is a file that Blender has not changed (not
packed, generated or painted), else from Blender's own pixels (packed, generated, painted images, and wherever
OpenImageIO is missing, as in Blender's bundled Python, or cannot read the file). Either way the texture ends up
as Cycles would see it:
- colour space: sRGB stays sRGB-encoded and is decoded after interpolation in the kernel (Cycles stores sRGB
  images so); Non-Color and the scene-linear spaces are used as they are; any other space is converted to scene
  linear with OpenColorIO (Blender's config, through OpenImageIO), or, where that is not possible, treated as
  sRGB or linear by its name, with a warning.
- alpha: the Color output is premultiplied by alpha unless the node's Alpha output is used too (then it is the
  straight colour), except for Non-Color images and the Channel Packed and None alpha modes, which leave the
  colour alone (None also makes alpha 1). Cycles does the same.
- rows: bottom to top (Blender's order; OpenImageIO's rows are flipped).
"""

import os
from dataclasses import dataclass

import numpy as np

from ..core.device import host_available_bytes
from ..core.materials import TextureRef
from ..core.textures import Texture, finite_texels, nonfinite_message

LINEAR_SPACES = ("Linear Rec.709", "Working Space", "Linear", "Scene Linear", "scene_linear")
SUPPORTED_INTERPOLATIONS = ("Linear", "Closest")


def srgb_to_linear(c):
    c = np.asarray(c, np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0.04045) + 0.055) / 1.055) ** 2.4).astype(np.float32)


@dataclass
class ImagePixels:
    """An image's RGBA before the node's alpha treatment: rgb sRGB-encoded (srgb) or scene linear; premultiplied
    tells whether rgb already includes alpha."""
    pixels: np.ndarray  # (H, W, 4) float32, row 0 at the bottom
    srgb: bool
    premultiplied: bool
    source: str  # "file" or "blender", for messages and tests


def _rgba(px):
    """(H, W, C) with C = 1 (grey), 2 (grey, alpha), 3 (RGB) or >= 4 -> (H, W, 4)."""
    h, w, c = px.shape
    out = np.ones((h, w, 4), np.float32)
    if c <= 2:
        out[..., :3] = px[..., :1]
        if c == 2:
            out[..., 3] = px[..., 1]
    else:
        out[..., :3] = px[..., :3]
        if c >= 4:
            out[..., 3] = px[..., 3]
    return out


def read_file(path):
    """(H, W, 4) float32 RGBA of an image file as stored (no colour conversion, alpha not associated), row 0 at
    the bottom; None when OpenImageIO is missing or cannot read it."""
    try:
        import OpenImageIO as oiio
    except ImportError:
        return None
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # the file's colour as stored: the alpha mode says what it is
    inp = oiio.ImageInput.open(path, config)
    if inp is None:
        oiio.geterror()
        return None
    try:
        spec = inp.spec()
        px = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
    finally:
        inp.close()
    if px is None:
        return None
    px = np.asarray(px, np.float32).reshape(spec.height, spec.width, spec.nchannels)
    return _rgba(px[::-1])


def blender_pixels(image):
    """(H, W, 4) float32 of Blender's pixels (row 0 at the bottom), or None when the image has none."""
    w, h = image.size[:2]
    if w == 0 or h == 0:
        return None
    px = np.empty(w * h * image.channels, np.float32)
    image.pixels.foreach_get(px)
    return _rgba(px.reshape(h, w, image.channels))


def _ocio_config():
    try:
        import bpy
        path = os.path.join(bpy.utils.system_resource('DATAFILES'), "colormanagement", "config.ocio")
    except Exception:
        return None
    return path if os.path.exists(path) else None


def convert_to_linear(rgb, space):
    """rgb (H, W, 3) from colour space `space` to Blender's scene linear (Linear Rec.709) with OpenColorIO, or
    None where OpenImageIO or Blender's OCIO config is not available or does not know the space."""
    config = _ocio_config()
    try:
        import OpenImageIO as oiio
    except ImportError:
        return None
    if config is None:
        return None
    buf = oiio.ImageBuf(np.ascontiguousarray(rgb, np.float32))
    out = oiio.ImageBufAlgo.colorconvert(buf, space, "Linear Rec.709", colorconfig=config)
    if not out.initialized or out.has_error:
        out.geterror()
        return None
    return np.asarray(out.get_pixels(oiio.FLOAT), np.float32).reshape(rgb.shape)


def is_data(image):
    """Whether the image holds data, not colour (Non-Color): used as stored, alpha never associated."""
    settings = image.colorspace_settings
    return bool(getattr(settings, "is_data", False)) or settings.name in ("Non-Color", "Raw", "Generic Data")


def _file_path(image):
    """The absolute path of an image's file when its pixels should be read from it, else None."""
    if image.source != "FILE" or image.packed_file is not None or image.is_dirty or not image.filepath:
        return None
    try:
        import bpy
        path = bpy.path.abspath(image.filepath, library=image.library)
    except Exception:
        path = image.filepath
    path = os.path.normpath(path)
    return path if os.path.isfile(path) else None


# Host bytes an image costs per texel while it is exported and packed: float RGBA read (16 B), converted
# (texture_pixels' copy, 16 B) and packed with the others (core/textures.py pack_textures, 16 B). Measured: a
# 16k x 16k PNG (940 KB on disk) peaked at 12.6 GiB, 47 B per texel; the device's copy is checked later, with the
# rest of the scene (Device.check_memory).
TEXEL_HOST_BYTES = 48


def texel_count(image):
    """Width x height of an image, from its file's header where its pixels come from the file (nothing decoded),
    else from Blender's image; 0 when unknown."""
    path = _file_path(image)
    if path is not None:
        try:
            import OpenImageIO as oiio
            inp = oiio.ImageInput.open(path)
        except ImportError:
            inp = None
        if inp is not None:
            try:
                spec = inp.spec()
                return int(spec.width) * int(spec.height)
            finally:
                inp.close()
    w, h = image.size[:2]
    return int(w) * int(h)


def memory_refusal(image):
    """Why an image cannot be exported in the host memory available now (a message naming it and the sizes), or
    None when it fits or the available memory is unknown."""
    available = host_available_bytes()
    if available is None:
        return None
    texels = texel_count(image)
    need = texels * TEXEL_HOST_BYTES
    if need <= available:
        return None
    gib = 2 ** 30
    return (f"Image {image.name!r} ({texels / 1e6:.0f} M texels) needs about {need / gib:.1f} GiB of memory to "
            f"render (float RGBA, {TEXEL_HOST_BYTES} bytes a texel while exported), but {available / gib:.1f} GiB "
            f"are available; it renders as if unlinked. Scale the image down (Image > Resize) or free memory.")


def image_pixels(image, warn=None):
    """ImagePixels of a Blender image, or None when it has no pixels (a missing file Blender cannot load)."""
    warn = warn or (lambda message: None)
    space = image.colorspace_settings.name
    data = is_data(image)
    path = _file_path(image)
    px = read_file(path) if path is not None else None
    source = "file"
    premultiplied = image.alpha_mode == "PREMUL"
    if px is None:
        px = blender_pixels(image)
        source = "blender"
        if px is None:
            return None
        if image.is_float:
            # Blender keeps float images in scene linear with premultiplied alpha, whatever their colour space
            # (it converted them on load): nothing is left to convert.
            return ImagePixels(px, srgb=False, premultiplied=image.alpha_mode != "CHANNEL_PACKED" and not data,
                               source=source)
    if data or space in LINEAR_SPACES:
        return ImagePixels(px, srgb=False, premultiplied=premultiplied, source=source)
    if space == "sRGB":
        return ImagePixels(px, srgb=True, premultiplied=premultiplied, source=source)
    converted = convert_to_linear(px[..., :3], space)
    if converted is not None:
        px[..., :3] = converted
        return ImagePixels(px, srgb=False, premultiplied=premultiplied, source=source)
    srgb = "sRGB" in space or "Linear" not in space
    warn(f"Image {image.name!r}: colour space {space!r} cannot be converted here (no OpenColorIO); treated as "
         f"{'sRGB' if srgb else 'Linear Rec.709'}")
    return ImagePixels(px, srgb=srgb, premultiplied=premultiplied, source=source)


def texture_pixels(image_px, alpha_mode, data, associate):
    """(pixels, srgb) for the kernel: the Color output premultiplied when `associate`, else straight; alpha mode
    None makes alpha 1; Channel Packed and Non-Color images keep their colour channels untouched."""
    px = image_px.pixels.copy()
    if alpha_mode == "NONE":
        if image_px.premultiplied:
            px = _unpremultiply(px)
        px[..., 3] = 1.0
        return px, image_px.srgb
    if alpha_mode == "CHANNEL_PACKED" or data:
        return px, image_px.srgb
    if associate and not image_px.premultiplied:
        # Cycles (through OpenImageIO) associates the stored values, sRGB-encoded ones included.
        px[..., :3] *= px[..., 3:]
    elif not associate and image_px.premultiplied:
        px = _unpremultiply(px)
    return px, image_px.srgb


def _unpremultiply(px):
    a = px[..., 3:]
    px[..., :3] = np.where(a > 0, px[..., :3] / np.where(a > 0, a, 1), px[..., :3])
    return px


class TextureTable:
    """The export's textures; `reference` turns an Image Texture node's output into a TextureRef."""

    def __init__(self, warn):
        self.warn = warn
        self.textures = []
        self._index = {}
        self._pixels = {}
        self._warned_nonfinite = set()  # image names: one warning per image, whatever its uses
        self._refused = set()  # image names too large for the host memory (memory_refusal), warned once

    def _image_pixels(self, image):
        key = image.name_full
        if key not in self._pixels:
            self._pixels[key] = image_pixels(image, self.warn)
        return self._pixels[key]

    def add(self, image, interpolation="Linear", extension="REPEAT", associate=True, linear=False):
        """The index of the texture for this image and sampling, or None (with a warning) when it has no pixels.
        associate: the Color output premultiplied by alpha (the node's Alpha output unused). linear: store rgb
        scene-linear even for sRGB images, for readers that do not go through texture.cl's texture_sample (which
        decodes sRGB after interpolating) or that need linear values on the host (an importance table)."""
        key = (image.name_full, interpolation, extension, associate, linear)
        name = image.name_full
        if key not in self._index and name not in self._pixels and name not in self._refused:
            refusal = memory_refusal(image)  # before reading a texel: a 16k PNG would take 12 GiB
            if refusal is not None:
                self.warn(refusal)
                self._refused.add(name)
        if name in self._refused:
            self._index[key] = None  # warned once, above
        if key not in self._index:
            image_px = self._image_pixels(image)
            if image_px is None:
                self.warn(f"Image {image.name!r} has no pixels (missing file?); it renders as if unlinked")
                self._index[key] = None
            else:
                pixels, srgb = texture_pixels(image_px, image.alpha_mode, is_data(image), associate)
                if linear and srgb:
                    pixels[..., :3] = srgb_to_linear(pixels[..., :3])
                    srgb = False
                # Last, as Cycles (after the colour space and alpha): a NaN alpha spoils the associated colour.
                pixels, bad = finite_texels(pixels)
                if bad and image.name_full not in self._warned_nonfinite:
                    self._warned_nonfinite.add(image.name_full)
                    self.warn(nonfinite_message(image.name, bad))
                self._index[key] = len(self.textures)
                self.textures.append(Texture(pixels, interpolation, extension, image.name, srgb=srgb))
        return self._index[key]

    def reference(self, node, socket, vector_in_program=False):
        """A TextureRef for an Image Texture node's Color or Alpha output, or None when it cannot be used.
        `vector_in_program`: a shader program computes its Vector input (export/shader_graph.py)."""
        image = node.image
        if image is None:
            return None
        label = f"Image Texture {node.name!r} ({image.name!r})"
        interpolation = node.interpolation
        if interpolation not in SUPPORTED_INTERPOLATIONS:
            self.warn(f"{label}: {interpolation} interpolation is not supported; using Linear")
            interpolation = "Linear"
        if node.projection != "FLAT":
            self.warn(f"{label}: {node.projection.title()} projection is not supported; using the UV map")
        vector = node.inputs.get("Vector")
        if vector is not None and vector.is_linked and not vector_in_program and not _is_plain_uv(vector):
            self.warn(f"{label}: its Vector input is linked (Mapping or other coordinates are not supported); "
                      f"using the UV map")
        if image.source in ("SEQUENCE", "MOVIE", "TILED"):
            self.warn(f"{label}: {image.source.lower()} images are read as a single still image")
        alpha_out = node.outputs.get("Alpha")
        associate = not (alpha_out is not None and alpha_out.is_linked)
        index = self.add(image, interpolation, node.extension, associate)
        if index is None:
            return None
        return TextureRef(index, alpha=socket.name == "Alpha")


def _is_plain_uv(vector_socket):
    """Whether a linked Vector input just carries the active UV map (a UV Map node without a map name, or Texture
    Coordinate's UV), which is what an unlinked input means too; a UV Map node naming a map is read by the shader
    program (as the attribute of that name)."""
    link = vector_socket.links[0] if vector_socket.links else None
    if link is None:
        return True
    node = link.from_node
    while node.bl_idname == "NodeReroute" and node.inputs[0].links:
        link = node.inputs[0].links[0]
        node = link.from_node
    if node.bl_idname == "ShaderNodeUVMap":
        return not getattr(node, "uv_map", "") and not getattr(node, "from_instancer", False)
    return node.bl_idname == "ShaderNodeTexCoord" and link.from_socket.name == "UV"
