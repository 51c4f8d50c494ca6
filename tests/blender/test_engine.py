"""CLRT against Cycles on scenes built here, rendered in the same process (bpy, CPU)."""

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender
SAMPLES_CLRT = 128
SAMPLES_CYCLES = 128


def _four(scene, bounces):
    """Two CLRT and two Cycles renders that differ only in seed."""
    return [scenes.render(scene, engine, samples, seed, bounces)
            for engine, samples in (("CLRT", SAMPLES_CLRT), ("CYCLES", SAMPLES_CYCLES)) for seed in (1, 2)]


def _depth_normal_agree(clrt, cycles, label):
    missed = (clrt["Depth"][..., 0] >= 1e9) & (cycles["Depth"][..., 0] >= 1e9)
    np.testing.assert_array_equal(clrt["Depth"][..., 0][missed], cycles["Depth"][..., 0][missed])  # both 1e10
    mask = compare.both_hit(clrt, cycles)
    assert mask.mean() > 0.3, f"{label}: too few pixels hit in both renders ({mask.mean():.2f})"
    dc, dy = clrt["Depth"][..., 0][mask], cycles["Depth"][..., 0][mask]
    rel = np.abs(dc - dy) / dy
    nc, ny = clrt["Normal"][mask], cycles["Normal"][mask]
    dots = np.sum(nc * ny, axis=1) / np.maximum(np.linalg.norm(nc, axis=1) * np.linalg.norm(ny, axis=1), 1e-9)
    print(f"{label}: depth rel diff median {np.median(rel):.2e} p99 {np.quantile(rel, 0.99):.2e}; "
          f"normal dot p1 {np.quantile(dots, 0.01):.5f}")
    assert np.median(rel) < 1e-3 and np.quantile(rel, 0.99) < 2e-2
    assert np.quantile(dots, 0.01) > 0.99


def test_box_with_area_light(fresh):
    scene = scenes.box_with_area_light()
    a, b, ya, yb = _four(scene, bounces=4)
    compare.compare(a, b, ya, yb, "box with area light")
    _depth_normal_agree(a, ya, "box")


def test_smooth_object_under_sun_and_point(fresh):
    scene = scenes.smooth_object_on_plane()
    a, b, ya, yb = _four(scene, bounces=3)
    compare.compare(a, b, ya, yb, "smooth object, sun + point")
    _depth_normal_agree(a, ya, "smooth object")


def test_instances(fresh):
    scene = scenes.instances()
    a, b, ya, yb = _four(scene, bounces=2)
    compare.compare(a, b, ya, yb, "instances")
    _depth_normal_agree(a, ya, "instances")
