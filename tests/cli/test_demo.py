"""The bundled showcase (demo/demo.blend, built by scripts/make_demo_blend.py) in Debian's Blender 4.3: it opens,
keeps its CLRT settings, and renders with CLRT with no warning in the render report (every material, light and
the world are ones CLRT renders), denoised, at a tenth of its size."""

import glob
import os
import re
from pathlib import Path

import numpy as np
import pytest

from tests.cli.test_cli import read_image

pytestmark = pytest.mark.cli
ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "demo" / "demo.blend"

CHECK_SETTINGS = """
import bpy
s = bpy.context.scene
c = s.clrt
assert s.render.engine == 'CLRT', s.render.engine
assert (s.render.resolution_x, s.render.resolution_y) == (1280, 720)
assert c.use_denoising and c.use_adaptive_sampling, (c.use_denoising, c.use_adaptive_sampling)
assert bpy.data.images['Studio HDRI'].packed_file is not None  # nothing outside the .blend is needed
print('DEMO SAMPLES', c.samples)
s.render.resolution_percentage = 10
s.clrt.samples = 4
s.render.image_settings.file_format = 'OPEN_EXR'
s.render.image_settings.color_depth = '32'
"""


def bundled_oidn():
    """Debian's Blender has no OpenImageDenoise; scripts/render_demo_blend.sh gives CLRT the bpy wheel's."""
    found = sorted(glob.glob(str(ROOT / ".venv" / "lib" / "python3*" / "site-packages" / "bpy" / "lib" /
                                 "libOpenImageDenoise.so.2")))
    return {"CLRT_OIDN_LIBRARY": os.path.realpath(found[0])} if found else {}


def test_showcase_opens_in_blender_43_and_renders_without_warnings(installed, tmp_path):
    env = bundled_oidn()
    if not env:
        pytest.skip("no OpenImageDenoise library in .venv's bpy to denoise with")
    _, log = installed.run("-b", DEMO, "--python-exit-code", "1", "--python-expr", CHECK_SETTINGS,
                           "-o", tmp_path / "demo_####", "-f", "1", env=env)
    assert "DEMO SAMPLES" in log, log[-3000:]
    assert "CLRT: 4 samples of 128x72 on " in log, log[-3000:]
    assert "denoised by OpenImageDenoise" in log, log[-3000:]
    # Blender prints each report of the render as "Warning: ..." (an unsupported node, a missing image, ...)
    warnings = [line for line in log.splitlines() if re.match(r"\s*(WARNING|Warning)\b", line)]
    assert not warnings, "\n".join(warnings)
    rgb = read_image(tmp_path / "demo_0001.exr")["Combined"][..., :3]
    assert np.isfinite(rgb).all()
    # lit, and not one flat colour: the counter below is brighter than black, the frame has structure
    assert 0.02 < rgb.mean() < 2.0, rgb.mean()
    assert rgb.std(axis=(0, 1)).min() > 0.01, rgb.std(axis=(0, 1))
