"""Film > Transparent Glass (RenderSettings.transparent_glass, transparent_roughness; kernels/shade.cl
PATH_THROUGH_GLASS): on a transparent film the world seen only through smooth enough refractions is transparent,
the pixel's alpha dropping by the path's weight, as Cycles. A smooth glass sheet facing an orthographic camera under
a constant world, against its Fresnel closed form; Cycles: tests/blender/test_transparent_glass.py."""

import numpy as np
import pytest

from addon.core import Camera, Renderer, RenderSettings, SceneArrays, look_at
from addon.core.materials import Closure
from addon.core.procedural import quad

RES = 16
WORLD = np.array([0.4, 0.6, 0.9])
F0 = ((1.5 - 1.0) / (1.5 + 1.0)) ** 2  # the sheet's reflectance at normal incidence: 0.04


def sheet_scene(roughness=0.0):
    """A Glass BSDF sheet (white, IOR 1.5) filling an orthographic camera's view, under a constant world."""
    tris = quad((-50, -50, 0), (100, 0, 0), (0, 100, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    glass = Closure(kind="glass", base_color=(1.0, 1.0, 1.0), roughness=roughness, ior=1.5)
    return SceneArrays(triangles=tris, material_albedo=[(1, 1, 1)], material_emission=[[0, 0, 0]], camera=cam,
                       world_color=np.asarray(WORLD, np.float32), closures=[[glass]])


def render(scene, device, **opts):
    settings = RenderSettings(width=RES, height=RES, samples=16, filter_width=1e-4, max_bounces=8,
                              transparent_film=True, **opts)
    return Renderer(scene, device).render(settings).read_combined().astype(np.float64)


@pytest.mark.parametrize("threshold, transparent", [(0.1, True), (0.0, True), (None, False)])
def test_a_glass_sheet_on_a_transparent_film(device, threshold, transparent):
    """The camera ray refracts through the sheet with weight 1 - F and reflects with F (F = 0.04 at normal
    incidence, IOR 1.5): with Transparent Glass the refracted world is transparent, so alpha = F and rgb = F x
    world (the reflection, which sees the world); a threshold of 0 still counts the smooth sheet (CLRT's smoothest
    lobe, GGX alpha 1e-3), as Cycles' perfectly smooth glass. Without it the sheet is an opaque hit: alpha 1, rgb
    the world (F x world + (1 - F) x world). Per sample the lobe is reflection (alpha 1) or refraction (alpha 0):
    binomial, sigma sqrt(F (1 - F) / 4096) = 0.003 over the image; measured 0.0417 (alpha and rgb / world) at
    both thresholds, exactly 1 and the world without. Asserted: means within
    0.012 (4 sigma) of F, rgb within 0.012 x world, and exact values where nothing is random."""
    opts = {} if threshold is None else dict(transparent_glass=True, transparent_roughness=threshold)
    out = render(sheet_scene(), device, **opts)
    alpha, rgb = out[..., 3], out[..., :3]
    print(f"\nthreshold {threshold}: alpha mean {alpha.mean():.4f}, rgb / world {np.round(rgb.mean(axis=(0, 1)) / WORLD, 4)}")
    if transparent:
        assert abs(alpha.mean() - F0) < 0.012, alpha.mean()
        np.testing.assert_allclose(rgb.mean(axis=(0, 1)), F0 * WORLD, atol=0.012 * WORLD.max())
    else:
        np.testing.assert_array_equal(alpha, 1.0)
        np.testing.assert_allclose(rgb.mean(axis=(0, 1)), WORLD, rtol=0.02)


def test_a_rough_sheet_above_the_threshold_stays_opaque(device):
    """Roughness 0.5 (GGX alpha 0.25) against a threshold of 0.3 (alpha 0.09): the refraction is too rough, the
    world behind it shows, alpha 1 everywhere; at a threshold of 0.6 it is transparent again (alpha near F)."""
    opaque = render(sheet_scene(0.5), device, transparent_glass=True, transparent_roughness=0.3)
    np.testing.assert_array_equal(opaque[..., 3], 1.0)
    clear = render(sheet_scene(0.5), device, transparent_glass=True, transparent_roughness=0.6)
    assert clear[..., 3].mean() < 0.2, clear[..., 3].mean()
