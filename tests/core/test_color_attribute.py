"""Color Attribute (SceneArrays.corner_colors, kernels/shade.cl): per-corner colours interpolated at the hit by its
barycentrics reach the shader program (SVM_GEOM_COLOR_ATTRIBUTE), count in the memory estimate and survive the
.npz round trip. Against Cycles: tests/blender/test_shader_nodes.py."""

from dataclasses import replace

import numpy as np
import pytest

from addon.core import SceneArrays, SceneError
from addon.core import svm
from addon.core.integrator import Renderer, RenderSettings, estimate_device_bytes
from addon.core.svm import ProgramBuilder
from tests.core.test_svm_render import emitting_plane


def colour(xy):
    """A colour field linear in the plane's x, y (so the pixel filter keeps a pixel centre's value): rgb and a."""
    x, y = xy[..., 0], xy[..., 1]
    return np.stack([x, y, 0.25 + 0.5 * x, 1.0 - 0.5 * y], -1).astype(np.float32)


def attribute_program(alpha=False):
    b = ProgramBuilder()
    c = b.geometry("color_attribute")
    b.bind_emission(b.convert("splat", b.convert("alpha", c)) if alpha else c)
    return b.finish()


def coloured_plane(alpha=False):
    scene = emitting_plane(attribute_program(alpha))
    return replace(scene, corner_colors=colour(scene.triangles[:, :, :2]))


def inner_expected(w, h):
    x = (np.arange(w) + 0.5) / w
    y = 1.0 - (np.arange(h) + 0.5) / h  # row 0 at the top
    return colour(np.stack(np.broadcast_arrays(x[None, :], y[:, None]), -1))


@pytest.mark.parametrize("alpha", [False, True])
def test_corner_colours_are_interpolated_at_each_pixel(device, alpha):
    """The quad's corners carry a colour linear in x and y; the emission is the Color Attribute (or its alpha):
    every inner pixel is its centre's colour. Noise: the pixel filter's offsets, as the UV test in
    test_svm_render.py measures it (0.0013 at 128 samples for a unit gradient; these gradients are <= 1); a
    corner order mixed up between export and kernel is off by up to 0.5."""
    w = h = 16
    image = Renderer(coloured_plane(alpha), device).render(
        RenderSettings(width=w, height=h, samples=128, max_bounces=0)).read_combined()[..., :3]
    want = inner_expected(w, h)
    want = np.repeat(want[..., 3:4], 3, -1) if alpha else want[..., :3]
    inner = (slice(2, -2), slice(2, -2))
    np.testing.assert_allclose(image[inner], want[inner], atol=2e-3)


def test_without_corner_colours_the_attribute_reads_zero(device):
    """As Cycles: a mesh without a colour attribute gives black."""
    image = Renderer(emitting_plane(attribute_program()), device).render(
        RenderSettings(width=8, height=8, samples=1, max_bounces=0)).read_combined()
    assert np.abs(image[..., :3]).max() == 0.0


def test_corner_colours_are_counted_validated_and_saved(tmp_path):
    scene = coloured_plane()
    settings = RenderSettings(width=8, height=8, samples=1)
    with_colours, _ = estimate_device_bytes(scene, settings)
    without, _ = estimate_device_bytes(replace(scene, corner_colors=None), settings)
    assert with_colours - without == 48 * scene.triangles.shape[0]
    path = tmp_path / "scene.npz"
    scene.save(path)
    loaded = SceneArrays.load(path)
    np.testing.assert_array_equal(loaded.corner_colors, scene.corner_colors)
    replace(scene, corner_colors=None).save(tmp_path / "plain.npz")
    assert SceneArrays.load(tmp_path / "plain.npz").corner_colors is None
    with pytest.raises(SceneError, match="corner_colors"):
        replace(scene, corner_colors=np.zeros((1, 3, 4))).normalized()
    with pytest.raises(SceneError, match="corner colors"):
        replace(scene, corner_colors=np.full((2, 3, 4), np.nan)).normalized()
