"""Holdout (Cycles' Holdout shader node and holdout objects / collections): where a camera ray hits, the pixel's
alpha loses the held-out coverage and Combined's rgb gets no light from it; other rays see the surface as it is.
Closed forms on a diffuse plane under a constant world (tests/core/test_light_passes.py's plane_scene, whose
light is albedo x world exactly). Against Cycles: tests/blender/test_holdout.py."""

import numpy as np
import pytest

from addon.core import Renderer, RenderSettings, SceneArrays
from addon.core import gpu_types as gt
from addon.core import passes as P
from addon.core.materials import Closure
from addon.core.procedural import quad
from addon.core.scene import instance_table
from tests.core.test_light_passes import plane_scene

RES = 16
ALBEDO, WORLD = np.array([0.7, 0.5, 0.3]), np.array([0.4, 0.6, 0.9])


def _plane_mask():
    plane = np.zeros((RES, RES), bool)
    plane[:, :RES // 2] = True
    return plane


def _render(scene, device, **opts):
    settings = RenderSettings(width=RES, height=RES, samples=4, filter_width=1e-4, max_bounces=4, **opts)
    return Renderer(scene, device).render(settings)


@pytest.mark.parametrize("held", [0.3, 1.0])
@pytest.mark.parametrize("transparent", [False, True])
def test_a_holdout_closure_takes_its_weight_from_alpha(device, held, transparent):
    """A Mix Shader of Diffuse (1 - h) and Holdout (h) on the plane: alpha 1 - h there, exactly (every sample
    holds out h; float32 rounding of 4 samples: 1e-6 allowed), whether or not the film is transparent (as Cycles,
    measured: alpha 0.5 for h 0.5 on both films); rgb (1 - h) x albedo x world (the world's light sample and bounce
    estimate a constant world exactly: 1e-5 relative, as test_a_diffuse_plane_under_a_constant_world). h = 1: rgb
    0, alpha 0, and no data passes (Depth the background's 1e10, Normal 0), as Cycles writes none. Off the plane:
    the world, alpha 1, or nothing on a transparent film."""
    scene = plane_scene(ALBEDO, WORLD)
    closures = [[Closure(weight=1.0 - held, base_color=tuple(ALBEDO)), Closure(kind="holdout", weight=held)]]
    scene = SceneArrays(**{**scene.__dict__, "closures": closures})
    film = _render(scene, device, transparent_film=transparent)
    plane = _plane_mask()
    combined = film.read_combined()
    np.testing.assert_allclose(combined[plane][:, 3], 1.0 - held, atol=1e-6)
    np.testing.assert_allclose(combined[plane][:, :3], np.broadcast_to((1 - held) * ALBEDO * WORLD,
                                                                        (plane.sum(), 3)), rtol=1e-5, atol=1e-7)
    np.testing.assert_array_equal(combined[~plane][:, 3], 0.0 if transparent else 1.0)
    np.testing.assert_allclose(combined[~plane][:, :3], 0.0 if transparent else np.broadcast_to(
        WORLD, ((~plane).sum(), 3)), rtol=1e-6)
    depth, normal = film.read(P.by_name("Depth"))[..., 0], film.read(P.by_name("Normal"))
    if held == 1.0:
        np.testing.assert_array_equal(depth[plane], P.DEPTH_BACKGROUND)
        np.testing.assert_array_equal(normal[plane], 0.0)
    else:
        np.testing.assert_allclose(depth[plane], 5.0, rtol=1e-5)


def _floor_and_quad_scene(quad_visibility):
    """A diffuse floor under the whole view and a diffuse quad 1 above it over the view's left half (the whole
    left half, so it shadows the right half's floor near the middle), under a constant world; the
    quad's instance has `quad_visibility` (None: no quad)."""
    base = plane_scene(ALBEDO, WORLD)
    floor = quad((-50, -50, 0), (100, 0, 0), (0, 100, 0))
    top = quad((-50, -50, 1), (50, 0, 0), (0, 100, 0))
    if quad_visibility is None:
        return SceneArrays(**{**base.__dict__, "triangles": floor})
    tris = np.concatenate([floor, top])
    return SceneArrays(**{**base.__dict__, "triangles": tris, "meshes": np.array([[0, 2], [2, 2]]),
                          "instances": instance_table([0, 1], [np.eye(4), np.eye(4)],
                                                      visibility=[gt.INSTANCE_VISIBLE_ALL, quad_visibility])})


@pytest.mark.parametrize("transparent", [False, True])
def test_a_holdout_object_is_cut_out_for_the_camera_only(device, transparent):
    """A holdout instance (INSTANCE_HOLDOUT: a holdout object or collection) where the camera sees it: alpha 0,
    rgb 0, no data passes, on either film (as Cycles, measured). Every other ray sees it as it is: the floor's
    pixels beside it are bit for bit those of the same scene with the quad not held out (the camera rays there
    never meet it, so their paths are the same paths), and differ from the scene without the quad (its shadow,
    more than 1 % of the pixel's light where the shadow is deepest)."""
    held = _render(_floor_and_quad_scene(gt.INSTANCE_VISIBLE_ALL | gt.INSTANCE_HOLDOUT), device,
                   transparent_film=transparent)
    plain = _render(_floor_and_quad_scene(gt.INSTANCE_VISIBLE_ALL), device, transparent_film=transparent)
    without = _render(_floor_and_quad_scene(None), device, transparent_film=transparent)
    left = _plane_mask()
    out, ref, bare = held.read_combined(), plain.read_combined(), without.read_combined()
    np.testing.assert_array_equal(out[left], 0.0)
    np.testing.assert_array_equal(held.read(P.by_name("Depth"))[..., 0][left], P.DEPTH_BACKGROUND)
    np.testing.assert_array_equal(out[~left], ref[~left])
    np.testing.assert_array_equal(out[~left][:, 3], 1.0)
    shadow = 1.0 - out[~left][:, :3].mean(-1) / bare[~left][:, :3].mean(-1)
    assert shadow.max() > 0.01, shadow.max()
    assert np.all(ref[left][:, 3] == 1.0)  # not held out, the quad covers its pixels


def test_no_holdout_keeps_alpha_binary(device):
    """Without a holdout the film's alpha is what it was: 1 where a camera ray hit, 0 where it missed on a
    transparent film, nothing between at the plane's edge sample by sample (alpha sums are whole numbers)."""
    film = _render(plane_scene(ALBEDO, WORLD), device, transparent_film=True)
    sums = film.sums("combined")[..., 3]
    np.testing.assert_array_equal(sums, np.round(sums))
