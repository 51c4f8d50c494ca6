"""The light passes (core/passes.py: Diffuse / Glossy / Transmission Direct, Indirect and Color, Emission,
Environment): the path's radiance split as Combined gains it, so that the per-pass sums add up to Combined, and
Cycles' compositing recipe (Direct x Color + Indirect x Color + ... + Emission + Environment) gives Combined back
from the passes as written; a diffuse plane under a constant world against its closed form. Against Cycles:
tests/blender/test_light_passes_cycles.py."""

import numpy as np
import pytest

from addon.core import Camera, Renderer, RenderSettings, SceneArrays, look_at
from addon.core import passes as P
from addon.core.procedural import quad
from scripts.determinism import materials_scene

LOBES = ("diffuse", "glossy", "transmission")
LIGHT = [f"{lobe}_{kind}" for lobe in LOBES for kind in ("direct", "indirect")] + ["emission", "environment"]


def recipe(film):
    """Cycles' compositing recipe on the passes as the film writes them (float64)."""
    total = sum(film.read(f"{lobe.title()} {kind}").astype(np.float64) * film.read(f"{lobe.title()} Color")
                for lobe in LOBES for kind in ("Direct", "Indirect"))
    return total + film.read("Emission") + film.read("Environment")


@pytest.mark.parametrize("opts", [dict(samples=4, seed=5, filter_width=1.5),
                                  dict(samples=2, seed=7, max_bounces=3, max_glossy_bounces=2, clamp_direct=2.0,
                                       clamp_indirect=0.5, transparent_film=True)])
def test_the_light_passes_add_up_to_combined(device, opts):
    """determinism.py's materials scene (diffuse, Principled, metal, glass, coat, Transparent and Mix on a textured
    floor, an emissive quad, every analytic light, a textured world; then clamped, bounce-limited, on a
    transparent film): per pixel, in float64, the eight light sums add up to Combined's rgb sum within float32
    rounding of the sums (measured worst 4.1e-7 of the pixel's largest part; 2e-6 allowed), and the recipe on the
    written passes gives Combined back (measured worst 2.1e-7 relative, 4.7e-7 absolute of 14.5; 1e-5 relative
    allowed). Every pass has light
    somewhere (the scene reaches every one)."""
    film = Renderer(materials_scene(), device).render(RenderSettings(width=32, height=24, **opts))
    combined = film.sums("combined")[..., :3].astype(np.float64)
    parts = np.array([film.sums(name)[..., :3] for name in LIGHT], np.float64)
    for name, part in zip(LIGHT, parts):  # light through the closed glass sphere is indirect only (as Cycles')
        if name != "transmission_direct" and (name != "environment" or not opts.get("transparent_film")):
            assert np.abs(part).max() > 1e-2 * np.abs(combined).max(), name
    scale = np.abs(parts).max(axis=0) + 1e-30
    error = np.abs(parts.sum(axis=0) - combined) / scale
    assert error.max() < 2e-6, error.max()
    pixels = film.read_combined()[..., :3].astype(np.float64)
    back = recipe(film)
    np.testing.assert_allclose(back, pixels, rtol=1e-5, atol=1e-6 * np.abs(pixels).max())


def plane_scene(albedo=(0.7, 0.5, 0.3), world=(0.4, 0.6, 0.9)):
    """A diffuse plane (albedo) covering the left half of an orthographic camera's view from above, under a
    constant world and nothing else."""
    tris = quad((-50, -50, 0), (50, 0, 0), (0, 100, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    return SceneArrays(triangles=tris, material_albedo=[albedo], material_emission=[[0, 0, 0]], camera=cam,
                       world_color=np.asarray(world, np.float32))


def test_a_diffuse_plane_under_a_constant_world(device):
    """The plane's light is all direct (the world reaches it by its light sample and by its bounce, and nothing
    else is there to bounce off): Diffuse Color = albedo and Diffuse Direct = the world's radiance on the plane,
    so Direct x Color = albedo x world = Combined; Diffuse Indirect, Glossy, Transmission and Emission 0
    exactly; Environment = the world where the camera sees it, 0 on the plane. Measured: Diffuse Direct within
    1.7e-7 of the world at 16 samples (a constant world's light sample and bounce estimate it exactly; 1e-5
    allowed)."""
    albedo, world = np.array([0.7, 0.5, 0.3]), np.array([0.4, 0.6, 0.9])
    res = 16
    film = Renderer(plane_scene(albedo, world), device).render(RenderSettings(width=res, height=res, samples=16,
                                                                               filter_width=1e-4, max_bounces=4))
    plane = np.zeros((res, res), bool)
    plane[:, :res // 2] = True
    out = {p.name: film.read(p) for p in P.PASSES}
    np.testing.assert_allclose(out["Diffuse Color"][plane], np.broadcast_to(albedo, (plane.sum(), 3)), rtol=1e-6)
    np.testing.assert_array_equal(out["Diffuse Color"][~plane], 0.0)
    np.testing.assert_allclose(out["Diffuse Direct"][plane], np.broadcast_to(world, (plane.sum(), 3)), rtol=1e-5)
    np.testing.assert_allclose(out["Combined"][..., :3][plane], np.broadcast_to(albedo * world, (plane.sum(), 3)),
                               rtol=1e-5)
    for name in ("Diffuse Indirect", "Glossy Direct", "Glossy Indirect", "Glossy Color", "Transmission Direct",
                 "Transmission Indirect", "Transmission Color", "Emission"):
        np.testing.assert_array_equal(out[name], 0.0, err_msg=name)
    np.testing.assert_allclose(out["Environment"][~plane], np.broadcast_to(world, ((~plane).sum(), 3)), rtol=1e-6)
    np.testing.assert_array_equal(out["Environment"][plane], 0.0)
    np.testing.assert_allclose(recipe(film), out["Combined"][..., :3], rtol=1e-6)


def test_light_passes_cost_nothing_unless_asked_for(device):
    """A render asked for no light pass holds none of their buffers and skips their work (RenderParams.light_passes
    0); asked for Diffuse Direct alone, it holds that sum and its colour, and Combined is bit-identical to a render
    holding every pass."""
    assert P.light_mask(P.held_buffers(("Normal",))) == 0
    held = {b.name for b in P.held_buffers(("Diffuse Direct",))}
    assert held == {"combined", "diffuse_direct", "diffuse_color"}
    renderer = Renderer(plane_scene(), device)
    base = dict(width=16, height=16, samples=2)
    full = renderer.render(RenderSettings(**base))
    one = renderer.render(RenderSettings(**base, passes=("Diffuse Direct",)))
    none = renderer.render(RenderSettings(**base, passes=()))
    np.testing.assert_array_equal(one.read_combined(), full.read_combined())
    np.testing.assert_array_equal(none.read_combined(), full.read_combined())
    np.testing.assert_array_equal(one.read("Diffuse Direct"), full.read("Diffuse Direct"))
