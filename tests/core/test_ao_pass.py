"""The Ambient Occlusion pass (View Layer > Passes > Light > Ambient Occlusion; World > Ambient Occlusion >
Distance): at each first hit a cosine-weighted ray about the shading normal, the distance long, is 1 where it meets
no shadow caster, averaged over every sample (a miss counts 0, as Cycles). Against the closed form of a floor
under a parallel occluder, and Cycles' own pass in tests/blender/test_ao_pass_cycles.py."""

import numpy as np
import pytest

from addon.core import Camera, Renderer, RenderSettings, SceneArrays, look_at
from addon.core import passes as P
from addon.core.procedural import quad

RES = 16


def floor_scene(occluder_height=None, distance=10.0, floor_half=50.0):
    """A floor at z = 0 seen from above by an orthographic camera at z = 1 (its view 2 wide), under an occluding
    plane at z = occluder_height (None: none) that faces down, above the camera (camera rays never meet it)."""
    tris = [quad((-floor_half, -floor_half, 0), (2 * floor_half, 0, 0), (0, 2 * floor_half, 0))]
    if occluder_height is not None:
        tris.append(quad((-50, -50, occluder_height), (0, 100, 0), (100, 0, 0)))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 1), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.01, clip_end=100)
    return SceneArrays(triangles=np.concatenate(tris), material_albedo=[(0.5, 0.5, 0.5)],
                       material_emission=[[0, 0, 0]], camera=cam, world_color=np.ones(3, np.float32),
                       ao_distance=distance)


def ao(scene, device, samples=16, **opts):
    settings = RenderSettings(width=RES, height=RES, samples=samples, filter_width=1e-4, max_bounces=2,
                              passes=("Ambient Occlusion",), **opts)
    return Renderer(scene, device).render(settings).read(P.by_name("Ambient Occlusion"))


@pytest.mark.parametrize("height, distance", [(2.0, 4.0), (2.0, 2.5), (2.0, 1.5), (None, 10.0)])
def test_ao_of_a_floor_under_a_parallel_occluder(device, height, distance):
    """A ray at angle theta from the floor's normal meets the occluder at h / cos(theta), so it gets out within
    distance D where cos(theta) < h / D; under cosine weighting cos^2(theta) is uniform, so AO = min(1, (h / D)^2):
    0.25 at h 2, D 4; 0.64 at D 2.5; 1 where D < h or without the occluder (exactly, every ray gets out). Measured
    (16x16, 16 samples): image means 0.2500 and 0.6416 (the sampler's stratified 2D points); per-pixel spread of
    a pixel's 16 samples is binomial at most. Asserted: the image mean within 0.01 (4 x the binomial sigma of
    4096 rays at 0.25, 0.0068, halved by the stratification), every channel the same, and 1 exactly where it
    must be."""
    out = ao(floor_scene(height, distance), device)
    assert out.shape == (RES, RES, 3)
    np.testing.assert_array_equal(out[..., 0], out[..., 1])
    np.testing.assert_array_equal(out[..., 0], out[..., 2])
    truth = 1.0 if height is None else min(1.0, (height / distance) ** 2)
    if truth == 1.0:
        np.testing.assert_array_equal(out, 1.0)
    else:
        print(f"\nAO h {height} D {distance}: mean {out.mean():.4f}, closed form {truth:.4f}")
        assert abs(out.mean() - truth) < 0.01, (out.mean(), truth)
        assert 0.0 <= out.min() and out.max() <= 1.0


def test_ao_is_zero_where_the_camera_misses(device):
    """A floor covering the left half of the view only: the right half's camera rays miss and the pass holds 0
    there, as Cycles' (measured: 0 on the background); the floor's half 1 (nothing occludes it)."""
    scene = floor_scene(None, 10.0)
    scene.triangles = quad((-50, -50, 0), (50, 0, 0), (0, 100, 0))
    out = ao(scene, device, samples=4)
    np.testing.assert_array_equal(out[:, :RES // 2], 1.0)
    np.testing.assert_array_equal(out[:, RES // 2:], 0.0)


def test_the_ao_pass_leaves_combined_alone(device):
    """Asking for the AO pass changes no other pass: Combined bit for bit as without it (its rays draw from a
    sampler set of their own and an alpha-test group of their own)."""
    scene = floor_scene(2.0, 4.0)
    base = RenderSettings(width=RES, height=RES, samples=4, filter_width=1.5, max_bounces=2)
    plain = Renderer(scene, device).render(base).read_combined()
    from dataclasses import replace
    with_ao = Renderer(scene, device).render(replace(base, passes=("Ambient Occlusion",))).read_combined()
    np.testing.assert_array_equal(plain, with_ao)
