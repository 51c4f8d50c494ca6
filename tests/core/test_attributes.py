"""Named attributes (SceneArrays.corner_attributes, kernels/svm.cl svm_attribute): each channel's corner values
interpolated at the hit by its barycentrics, the Attribute node's outputs (Color / Vector, Fac, Alpha) and what a
triangle without the attribute reads, against a numpy reference of Cycles' definitions (svm_node_attr,
svm_node_vertex_color); the channels count in the memory estimate and survive the .npz round trip. Against Cycles:
tests/blender/test_attributes.py."""

from dataclasses import replace

import numpy as np
import pytest

from addon.core import SceneArrays, SceneError
from addon.core.integrator import Renderer, RenderSettings, estimate_device_bytes
from addon.core.svm import ProgramBuilder
from tests.core.test_svm_render import emitting_plane

MISSING = np.float32(-0.0)  # types.h: a triangle without the attribute has -0.0 in its first corner's w


def field(xy, k):
    """Channel k's value: linear in the plane's x, y (so the pixel filter keeps a pixel centre's value); alpha in w."""
    x, y = xy[..., 0], xy[..., 1]
    return np.stack([x + 0.1 * k, y, 0.25 + 0.5 * x * (k + 1), 1.0 - 0.5 * y], -1).astype(np.float32)


def program(channel, output, missing_alpha=1.0):
    b = ProgramBuilder()
    value = b.attribute(channel, output, missing_alpha)
    b.bind_emission(value if output == "vector" else b.convert("splat", value))
    return b.finish()


def plane(prog, missing_triangle=None):
    """The emitting unit square with two channels; channel 1 lacks the attribute on `missing_triangle`
    (0: the one below the diagonal y = x, 1: above)."""
    scene = emitting_plane(prog)
    xy = scene.triangles[:, :, :2]
    channels = np.stack([field(xy, 0), field(xy, 1)])
    if missing_triangle is not None:
        channels[1, missing_triangle] = 0.0
        channels[1, missing_triangle, 0, 3] = MISSING
    return replace(scene, corner_attributes=channels, attribute_names=["a", "b"])


def pixel_centres(w, h):
    x = (np.arange(w) + 0.5) / w
    y = 1.0 - (np.arange(h) + 0.5) / h  # row 0 at the top
    return np.stack(np.broadcast_arrays(x[None, :], y[:, None]), -1)


def reference(xy, channel, output, present, missing_alpha=1.0):
    """Cycles' outputs of a float4 attribute: Color (xyz), Fac (the average of xyz), Alpha (w); where the
    attribute is missing: zero, and alpha `missing_alpha`."""
    v = field(xy, channel).astype(np.float64)
    if output == "vector":
        out = v[..., :3]
    elif output == "fac":
        out = np.repeat(v[..., :3].mean(-1, keepdims=True), 3, -1)
    else:
        out = np.repeat(v[..., 3:4], 3, -1)
    missing = 0.0 if output != "alpha" else missing_alpha
    return np.where(present[..., None], out, missing)


def render(device, scene, w=16, h=16, samples=128):
    return Renderer(scene, device).render(
        RenderSettings(width=w, height=h, samples=samples, max_bounces=0)).read_combined()[..., :3]


@pytest.mark.parametrize("channel", [0, 1])
@pytest.mark.parametrize("output", ["vector", "fac", "alpha"])
def test_channel_outputs_match_the_reference_at_each_pixel(device, channel, output):
    """Every inner pixel is its centre's value of the channel named by the instruction. Noise: the pixel filter's
    offsets, as test_color_attribute.py measures them (0.0013 at 128 samples for a unit gradient; these are <= 1);
    the wrong channel is off by 0.1 or more, Fac as a luminance by 0.05."""
    w = h = 16
    image = render(device, plane(program(channel, output)), w, h)
    want = reference(pixel_centres(w, h), channel, output, np.ones((h, w), bool))
    inner = (slice(2, -2), slice(2, -2))
    np.testing.assert_allclose(image[inner], want[inner], atol=2e-3)


@pytest.mark.parametrize("output,missing_alpha", [("vector", 1.0), ("fac", 1.0), ("alpha", 1.0), ("alpha", 0.0)])
@pytest.mark.parametrize("missing_triangle", [0, 1])
def test_a_triangle_without_the_attribute_reads_the_missing_values(device, output, missing_alpha, missing_triangle):
    """Channel 1 is missing on one triangle: there the outputs are zero and alpha 1 (Attribute) or 0 (Color
    Attribute), the other triangle reads its values. Pixels whose filter footprint (radius 1.5 px) crosses the
    diagonal mix both and are left out; the rest agree within the filter noise above."""
    w = h = 16
    image = render(device, plane(program(1, output, missing_alpha), missing_triangle), w, h)
    xy = pixel_centres(w, h)
    above = xy[..., 1] > xy[..., 0]
    present = above if missing_triangle == 0 else ~above
    want = reference(xy, 1, output, present, missing_alpha)
    clear = np.abs(xy[..., 1] - xy[..., 0]) / np.sqrt(2.0) > 2.0 / w
    clear[:2], clear[-2:], clear[:, :2], clear[:, -2:] = False, False, False, False
    np.testing.assert_allclose(image[clear], want[clear], atol=2e-3)


@pytest.mark.parametrize("output", ["vector", "fac", "alpha"])
def test_a_2d_value_reads_fac_x_and_alpha_1(device, output):
    """A channel marked 2D (its triangles' second corner's w -0.0, as the export writes a FLOAT2 attribute or a UV
    map): Vector (x, y, 0) as stored, Fac x and Alpha 1, as Cycles reads a float2 (the average would be off by
    0.1 or more here, the stored w by 0.25)."""
    w = h = 16
    scene = plane(program(0, "vector" if output == "vector" else output))
    channels = scene.corner_attributes.copy()
    channels[0, :, :, 2] = 0.0
    channels[0, :, 1, 3] = MISSING
    image = render(device, replace(scene, corner_attributes=channels), w, h)
    v = field(pixel_centres(w, h), 0).astype(np.float64)
    want = {"vector": np.stack([v[..., 0], v[..., 1], 0 * v[..., 0]], -1),
            "fac": np.repeat(v[..., :1], 3, -1), "alpha": np.ones_like(v[..., :3])}[output]
    inner = (slice(2, -2), slice(2, -2))
    np.testing.assert_allclose(image[inner], want[inner], atol=2e-3)


def test_without_channels_every_attribute_is_missing(device):
    """A scene with no channels at all (attribute_triangles 0): Color 0, Alpha 1, as Cycles' missing attribute
    (the border pixels' filter offsets may leave the plane)."""
    scene = emitting_plane(program(0, "alpha"))
    assert np.all(render(device, scene, 8, 8, 1)[2:-2, 2:-2] == 1.0)
    scene = emitting_plane(program(0, "vector"))
    assert np.abs(render(device, scene, 8, 8, 1)).max() == 0.0


def test_channels_are_counted_validated_and_saved(device, tmp_path):
    from addon.core.integrator import SceneOnDevice
    scene = plane(program(0, "vector"), missing_triangle=1)
    settings = RenderSettings(width=8, height=8, samples=1)
    with_channels, _ = estimate_device_bytes(scene, settings)
    without, _ = estimate_device_bytes(replace(scene, corner_attributes=None, attribute_names=None), settings)
    assert with_channels - without == 2 * 48 * scene.triangles.shape[0]
    assert SceneOnDevice(device, scene).memory()["attribute_bytes"] == 2 * 48 * scene.triangles.shape[0]
    assert SceneOnDevice(device, emitting_plane(program(0, "vector"))).memory()["attribute_bytes"] == 0
    path = tmp_path / "scene.npz"
    scene.save(path)
    loaded = SceneArrays.load(path)
    np.testing.assert_array_equal(loaded.corner_attributes.view(np.int32), scene.corner_attributes.view(np.int32))
    assert loaded.attribute_names == ["a", "b"]
    flat = scene.flattened()
    np.testing.assert_array_equal(flat.corner_attributes.view(np.int32), scene.corner_attributes.view(np.int32))
    replace(scene, corner_attributes=None, attribute_names=None).save(tmp_path / "plain.npz")
    assert SceneArrays.load(tmp_path / "plain.npz").corner_attributes is None
    with pytest.raises(SceneError, match="corner_attributes"):
        replace(scene, attribute_names=["a"]).normalized()
    with pytest.raises(SceneError, match="corner_attributes"):
        replace(scene, corner_attributes=np.zeros((2, 1, 3, 4))).normalized()
    with pytest.raises(SceneError, match="corner attributes"):
        replace(scene, corner_attributes=np.full((2, 2, 3, 4), np.inf)).normalized()


INSTANCE_VALUES = np.array([[[0.7, 0.7, 0.7, 1.0], [0.2, 0.4, 0.6, 0.8]],
                            [[0.1, 0.1, 0.1, 1.0], [0.9, 0.1, 0.3, 0.5]]], np.float32)  # (instance, channel, rgba)


def two_instances(prog):
    """The emitting square as two instances of its left half (x in [0, 0.5]), the second moved right by 0.5; each
    instance has two Object-attribute channels."""
    from addon.core.procedural import quad
    from addon.core.scene import instance_table
    scene = emitting_plane(prog)
    half = quad((0, 0, 0), (0.5, 0, 0), (0, 1, 0))
    moved = np.eye(4)
    moved[0, 3] = 0.5
    return replace(scene, triangles=half, uvs=half[:, :, :2].copy(), meshes=[[0, 2]],
                   instances=instance_table([0, 0], [np.eye(4), moved]), instance_attributes=INSTANCE_VALUES,
                   instance_attribute_names=["object:tint", "object:color"])


@pytest.mark.parametrize("output", ["vector", "fac", "alpha"])
def test_instance_attributes_read_the_hit_instance_s_value(device, output):
    """An Object attribute (SVM_ATTRIBUTE_INSTANCE) is its instance's value: Color its rgb, Fac their average, Alpha
    its w (Blender's RGBA of the property), constant over each instance, whatever the Instance records' order.
    The filter mixes only the two pixel columns at the seam (left out); elsewhere the value is exact up to float
    rounding (1e-6)."""
    b = ProgramBuilder()
    value = b.attribute(1, output, instance=True)
    b.bind_emission(value if output == "vector" else b.convert("splat", value))
    w = h = 16
    image = render(device, two_instances(b.finish()), w, h, samples=4)
    v = INSTANCE_VALUES[:, 1].astype(np.float64)
    want = {"vector": v[:, :3], "fac": np.repeat(v[:, :3].mean(1, keepdims=True), 3, 1),
            "alpha": np.repeat(v[:, 3:], 3, 1)}[output]
    np.testing.assert_allclose(image[2:-2, 2:w // 2 - 2], np.broadcast_to(want[0], (h - 4, w // 2 - 4, 3)), atol=1e-6)
    np.testing.assert_allclose(image[2:-2, w // 2 + 2:-2], np.broadcast_to(want[1], (h - 4, w // 2 - 4, 3)),
                               atol=1e-6)


def test_instance_attributes_are_counted_validated_and_saved(device, tmp_path):
    from addon.core.integrator import SceneOnDevice
    b = ProgramBuilder()
    b.bind_emission(b.attribute(0, "vector", instance=True))
    scene = two_instances(b.finish())
    settings = RenderSettings(width=8, height=8, samples=1)
    with_values, _ = estimate_device_bytes(scene, settings)
    without, _ = estimate_device_bytes(replace(scene, instance_attributes=None, instance_attribute_names=None),
                                       settings)
    assert with_values - without == 2 * 2 * 16
    assert SceneOnDevice(device, scene).memory()["attribute_bytes"] == 2 * 2 * 16
    scene.save(tmp_path / "scene.npz")
    loaded = SceneArrays.load(tmp_path / "scene.npz")
    np.testing.assert_array_equal(loaded.instance_attributes, INSTANCE_VALUES)
    assert loaded.instance_attribute_names == ["object:tint", "object:color"]
    assert scene.flattened().instance_attributes is None
    with pytest.raises(SceneError, match="instance_attributes"):
        replace(scene, instance_attributes=INSTANCE_VALUES[:1]).normalized()
    with pytest.raises(SceneError, match="instance attributes"):
        replace(scene, instance_attributes=INSTANCE_VALUES * np.inf).normalized()
