"""The showcase's studio HDRI (scripts/make_demo_blend.py): the Radiance file write_hdr makes reads back, in
OpenImageIO and in Blender's own image loader (what the packed image in demo/demo.blend is), as the array it
was written from, with the zenith at the top, within RGBE's precision."""

import importlib.util
from pathlib import Path

import bpy
import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def make_demo_blend():
    spec = importlib.util.spec_from_file_location("make_demo_blend", ROOT / "scripts" / "make_demo_blend.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_studio_hdri_reads_back_in_oiio_and_blender(tmp_path):
    import OpenImageIO as oiio
    demo = make_demo_blend()
    rgb = demo.studio_hdri(64, 32)
    assert rgb[0].mean() > rgb[-1].mean()  # row 0 is the sky above, the last row the floor below
    path = tmp_path / "studio.hdr"
    demo.write_hdr(str(path), rgb)
    # RGBE keeps 8 bits of mantissa under the pixel's largest channel: every channel within 2^-7 of that peak
    tolerance = rgb.max(axis=-1, keepdims=True) * 2.0 ** -7 + 1e-30
    read = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)[..., :3]
    assert read.shape == rgb.shape
    assert (np.abs(read - rgb) <= tolerance).all(), np.abs(read - rgb).max()
    image = bpy.data.images.load(str(path))
    pixels = np.empty(len(image.pixels), np.float32)
    image.pixels.foreach_get(pixels)
    blender = pixels.reshape(image.size[1], image.size[0], 4)[::-1, :, :3]  # Blender's rows count from the bottom
    assert (np.abs(blender - rgb) <= tolerance).all(), np.abs(blender - rgb).max()
    bpy.data.images.remove(image)
