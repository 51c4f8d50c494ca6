"""Homogeneous participating media (kernels/volume.cl): transmittance, single scattering and the phase function
against float64 answers.

Scenes: a Lambertian plane seen by an orthographic camera from z = 5 (tests/core/test_physics.py), and a slab of
medium (a closed box whose material is volume-only: rays pass its surface) under it; black world."""

import numpy as np
import pytest

from addon.core import Camera, SceneArrays, light_table, look_at, point_light, render, sun_light
from addon.core.procedural import quad

from .probes import probe_kernel
from .test_physics import ALBEDO, HALF, RES, pixel_centres, plane_scene

CLIP = 0.1  # the camera rays start at the clip start: the medium before it is not seen, as in Cycles


def trapezoid(y, x):
    """The trapezoid rule along axis 0 (numpy's name for it changed between versions)."""
    y, x = np.asarray(y, np.float64), np.asarray(x, np.float64)
    dx = np.diff(x).reshape((-1,) + (1,) * (y.ndim - 1))
    return (0.5 * (y[1:] + y[:-1]) * dx).sum(axis=0)


def medium(sigma_s=(0, 0, 0), sigma_a=(0, 0, 0), g=0.0, boundary=False):
    """One SceneArrays volume record (three rows of four)."""
    return np.array([[*sigma_s, g], [*sigma_a, 0.0], [0.0, 0.0, 0.0, 1.0 if boundary else 0.0]], np.float32)


def box(lo, hi):
    """The 12 triangles of an axis-aligned box, wound counter-clockwise seen from outside (outward normals)."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    dx, dy, dz = (x1 - x0, 0, 0), (0, y1 - y0, 0), (0, 0, z1 - z0)
    faces = [quad((x0, y0, z1), dx, dy), quad((x0, y0, z0), dy, dx),  # top (+z), bottom (-z)
             quad((x0, y0, z0), dx, dz), quad((x0, y1, z0), dz, dx),  # -y, +y
             quad((x0, y0, z0), dz, dy), quad((x1, y0, z0), dy, dz)]  # -x, +x
    tris = np.concatenate(faces)
    centre = (np.asarray(lo) + np.asarray(hi)) / 2
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    assert (np.einsum("ij,ij->i", n, tris.mean(axis=1) - centre) > 0).all()  # outward, as the kernels read it
    return tris


def test_box_helper_faces_outward():
    box((-1, -1, -1), (1, 2, 3))


# --- transmittance -------------------------------------------------------------------------------------------------
def test_absorbing_world_attenuates_camera_and_shadow_rays_exactly(device):
    """A point light over the plane in an absorbing world (chromatic sigma_a): each pixel is the plane's answer
    times exp(-sigma_a r) on the shadow ray and exp(-sigma_a (5 - clip)) on the camera ray (float64). Absorption
    alone is deterministic (no distance is sampled), so one sample is exact up to float32 rounding: measured
    7.2e-5 relative at most; allowed 3e-4. Without the shadow ray's attenuation the image is up to 2x too bright (measured)."""
    pos, intensity = np.array([0.3, -0.2, 1.5]), np.array([10.0, 5.0, 2.0])
    sigma_a = np.array([0.2, 0.1, 0.05])
    scene = plane_scene([point_light(pos, intensity)])
    scene.world_volume = medium(sigma_a=sigma_a)
    img = render(scene, RES, RES, 1, max_bounces=0, filter_width=1e-4)[..., :3]
    x, y = pixel_centres()
    r = np.sqrt((x - pos[0]) ** 2 + (y - pos[1]) ** 2 + pos[2] ** 2)
    plane = ALBEDO / np.pi * (pos[2] / r ** 3)[..., None] * intensity
    expect = plane * np.exp(-sigma_a * r[..., None]) * np.exp(-sigma_a * (5.0 - CLIP))
    np.testing.assert_allclose(img, expect, rtol=3e-4)


def test_absorbing_slab_attenuates_by_its_thickness(device):
    """A volume-only box (absorption only) between the camera and a plane lit by a point light above both: the
    camera ray crosses the slab's thickness t1 (enter through its top, leave through its bottom) and so does the
    shadow ray, along its slant length; exp(-sigma_a d) per crossing against float64, one sample (deterministic):
    measured 3.8e-5, allowed 3e-4."""
    pos, intensity = np.array([0.3, -0.2, 2.5]), np.array([10.0, 5.0, 2.0])
    sigma_a = np.array([0.8, 0.4, 0.2])
    z0, z1 = 0.5, 1.5  # the slab's bottom and top
    plane = quad((-20, -20, 0), (40, 0, 0), (0, 40, 0))
    slab = box((-20, -20, z0), (20, 20, z1))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=CLIP, clip_end=100)
    scene = SceneArrays(triangles=np.concatenate([plane, slab]), material_albedo=[[ALBEDO] * 3, [0.0] * 3],
                        material_emission=[[0, 0, 0]] * 2,
                        material_ids=np.array([0] * len(plane) + [1] * len(slab), np.int32),
                        lights=light_table([point_light(pos, intensity)]), camera=cam)
    scene.material_volume = np.stack([medium(), medium(sigma_a=sigma_a, boundary=True)])
    img = render(scene, RES, RES, 1, max_bounces=0, filter_width=1e-4)[..., :3]
    x, y = pixel_centres()
    r = np.sqrt((x - pos[0]) ** 2 + (y - pos[1]) ** 2 + pos[2] ** 2)
    inside = r * (z1 - z0) / pos[2]  # the shadow ray's length within the slab
    expect = ALBEDO / np.pi * (pos[2] / r ** 3)[..., None] * intensity * np.exp(
        -sigma_a * (inside[..., None] + (z1 - z0)))
    np.testing.assert_allclose(img, expect, rtol=3e-4)


# --- single scattering ---------------------------------------------------------------------------------------------
def single_scatter_reference(sigma_s, sigma_a, g, depth, sun_dir, strength):
    """Radiance leaving the top of a slab of medium (depth `depth`, lit by a sun from `sun_dir`, black below and
    around) straight up, scattered once: the integral over the depth s of sigma_s p_HG(cos) E
    exp(-sigma_t s) exp(-sigma_t s / cos_sun), by float64 quadrature (trapezoids on 20001 points)."""
    sigma_t = np.asarray(sigma_s) + np.asarray(sigma_a)
    d = np.array([0.0, 0.0, -1.0])  # the camera ray
    wi = -np.asarray(sun_dir) / np.linalg.norm(sun_dir)
    cos = d @ wi
    phase = (1 - g * g) / (4 * np.pi * (1 + g * g - 2 * g * cos) ** 1.5)
    s = np.linspace(0.0, depth, 20001)[:, None]
    integrand = np.asarray(sigma_s) * phase * np.asarray(strength) * np.exp(-sigma_t * s * (1 + 1 / wi[2]))
    return trapezoid(integrand, s[:, 0])


def slab_scene(sigma_s, sigma_a, g, depth, sun_dir, strength):
    slab = box((-30, -30, -depth), (30, 30, 0.0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=CLIP, clip_end=100)
    scene = SceneArrays(triangles=slab, material_albedo=[[0.0] * 3], material_emission=[[0, 0, 0]],
                        lights=light_table([sun_light(sun_dir, strength)]), camera=cam)
    scene.material_volume = medium(sigma_s, sigma_a, g, boundary=True)[None]
    return scene


@pytest.mark.parametrize("sigma_s, sigma_a, g", [((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), 0.0),
                                                 ((1.2, 0.7, 0.3), (0.2, 0.6, 0.1), -0.4)])
def test_single_scattering_from_a_sun_matches_quadrature(device, sigma_s, sigma_a, g):
    """A sun over a slab of scattering medium, Light Paths > Volume 0 (single scattering: the scatter point's
    light sample, no second scatter), black world: the image mean against the float64 quadrature. The second
    medium is chromatic with absorption and back-scattering anisotropy (one channel's distance drives all three:
    the spectral MIS weights). Error of the 48x48 mean at 16 samples, measured over 4 seeds: 0.1-0.7% per channel
    (grey) and up to 0.7% (either); allowed 2%. Dropping the shadow ray's transmittance makes it 52-68% too
    bright (measured), the HG phase with +g instead of -g gives 0.12x the reference."""
    sun_dir = np.array([0.3, 0.4, -1.0])
    sun_dir /= np.linalg.norm(sun_dir)
    strength = np.array([3.0, 2.0, 1.0])
    depth = 1.0
    img = render(slab_scene(sigma_s, sigma_a, g, depth, sun_dir, strength), RES, RES, 16, max_bounces=4,
                 filter_width=1e-4, max_volume_bounces=0)[..., :3]
    expect = single_scatter_reference(sigma_s, sigma_a, g, depth, sun_dir, strength)
    np.testing.assert_allclose(img.reshape(-1, 3).mean(axis=0), expect, rtol=0.02)


def test_volume_bounce_limit_adds_multiple_scattering(device):
    """Light Paths > Volume above 0 lets a path scatter again: the slab gets brighter than the single-scattering
    answer: measured 2.44x for this albedo-1 slab of optical depth 1 (24x24, 16 samples); asserted > 1.1x."""
    sun_dir = np.array([0.3, 0.4, -1.0]) / np.linalg.norm([0.3, 0.4, -1.0])
    scene = slab_scene((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), 0.0, 1.0, sun_dir, (1.0, 1.0, 1.0))
    single = render(scene, 24, 24, 16, max_bounces=8, max_volume_bounces=0)[..., :3].mean()
    multiple = render(scene, 24, 24, 16, max_bounces=8, max_volume_bounces=8)[..., :3].mean()
    assert multiple > 1.1 * single


# --- the phase function --------------------------------------------------------------------------------------------
def hg_reference(cos, g):
    return (1 - g * g) / (4 * np.pi * (1 + g * g - 2 * g * cos) ** 1.5)


def run_hg_probe(device, d, g, u, cosines):
    kernel = probe_kernel(device, "hg_probe")
    n = len(u)
    out, ev = device.empty(n * 16), device.empty(n * 4)
    local = 64
    kernel(device.queue, ((n + local - 1) // local * local,), (local,),
           np.array([*d, 0.0], np.float32), np.float32(g), device.upload(np.ascontiguousarray(u, np.float32)),
           device.upload(np.ascontiguousarray(cosines, np.float32)), out, ev, np.int32(n))
    res, phase = np.empty((n, 4), np.float32), np.empty(n, np.float32)
    device.cl.enqueue_copy(device.queue, res, out)
    device.cl.enqueue_copy(device.queue, phase, ev)
    return res, phase


@pytest.mark.parametrize("g", [0.0, 0.6, -0.3, 0.95])
def test_hg_sampling_chi_square_against_its_pdf(device, g):
    """HG directions about an oblique d: the phase function against float64 (float32 rounding: measured up to
    3.4e-5 at g 0.95, allowed 1e-4), it integrates to 1 over the sphere, the reported pdf is the phase of the
    sampled cosine (measured 8.6e-5, allowed 1e-3), and the sampled cosines and azimuths pass a chi-square test
    against the pdf's cell probabilities (40 x 8 cells,
    2^18 samples, p > 1e-3 by the Wilson-Hilferty normal approximation; a sampler with g's sign flipped fails it: the cosines' chi2 alone is 4e5 to 6e8 for g != 0)."""
    d = np.array([0.3, -0.5, 0.8])
    d /= np.linalg.norm(d)
    rng = np.random.default_rng(7)
    n = 1 << 18
    u = rng.random((n, 2))
    cosines = np.linspace(-1, 1, n)
    res, phase = run_hg_probe(device, d, g, u, cosines)
    np.testing.assert_allclose(phase, hg_reference(cosines, g), rtol=1e-4)
    mu = np.linspace(-1, 1, 200001)
    assert trapezoid(hg_reference(mu, g), mu) * 2 * np.pi == pytest.approx(1.0, abs=1e-4)
    w = res[:, :3].astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1.0, atol=1e-5)
    c = w @ d
    np.testing.assert_allclose(res[:, 3], hg_reference(c, g), rtol=1e-3)
    # azimuth about d in a fixed frame
    t = np.cross(d, [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    b = np.cross(d, t)
    phi = np.arctan2(w @ b, w @ t) % (2 * np.pi)
    edges = np.linspace(-1, 1, 41)
    cell_mu = 2 * np.pi * np.array([trapezoid(hg_reference(np.linspace(a, z, 201), g), np.linspace(a, z, 201))
                                    for a, z in zip(edges[:-1], edges[1:])])
    expected = np.outer(cell_mu / cell_mu.sum(), np.full(8, 1 / 8)) * n
    observed, _, _ = np.histogram2d(np.clip(c, -1, 1), phi, bins=[edges, np.linspace(0, 2 * np.pi, 9)])
    keep = expected > 5
    chi2 = ((observed - expected) ** 2 / expected)[keep].sum()
    k = keep.sum() - 1
    z = ((chi2 / k) ** (1 / 3) - (1 - 2 / (9 * k))) / np.sqrt(2 / (9 * k))  # Wilson-Hilferty: chi2 -> normal
    assert z < 3.09, (chi2, k)  # p > 1e-3


def test_world_fog_in_scatter_of_a_point_light_matches_quadrature(device):
    """A point light in world fog (scattering and absorbing, HG g 0.3), seen from above by the orthographic camera
    with nothing else in the scene: each camera ray's single-scattered radiance is the integral along it of
    sigma_s p_HG I / r^2 exp(-sigma_t (t - clip + r)), from the clip start to infinity (float64 quadrature;
    the fog before the clip start is not there, as in Cycles, whose camera rays start at it). The light is
    beside the view (every ray passes it at 1 or more), so distance sampling's noise stays bounded. Error of the
    image mean at 64 samples, measured over 4 seeds: up to 0.71%; allowed 2%. The fog between the light and the
    scatter point left out of the shadow ray makes the reference 1.4-3.5x brighter; attenuating the camera ray
    from the camera instead of the clip start, 1-4% darker (the first reference written so)."""
    sigma_s, sigma_a, g = np.array([0.3, 0.2, 0.1]), np.array([0.05, 0.1, 0.0]), 0.3
    pos, intensity = np.array([3.0, 0.0, 0.0]), np.array([20.0, 20.0, 20.0])
    far = quad((-1, -1, 50), (2, 0, 0), (0, 2, 0))  # a triangle behind the camera: the scene needs one
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=CLIP, clip_end=100)
    scene = SceneArrays(triangles=far, material_albedo=[[0.0] * 3], material_emission=[[0, 0, 0]],
                        lights=light_table([point_light(pos, intensity)]), camera=cam)
    scene.world_volume = medium(sigma_s, sigma_a, g)
    img = render(scene, 24, 24, 64, max_bounces=2, filter_width=1e-4, max_volume_bounces=0)[..., :3]
    c = (np.arange(24) + 0.5) / 24 * 2 * HALF - HALF
    x, y = np.meshgrid(c, -c)
    t = np.concatenate([np.linspace(CLIP, 30, 60001), np.linspace(30.001, 400, 20001)])
    depth = 5.0 - t  # the ray's z
    r = np.sqrt((x[..., None] - pos[0]) ** 2 + (y[..., None] - pos[1]) ** 2 + depth ** 2)
    cos = (depth - pos[2]) / r  # d = -z against the direction towards the light
    sigma_t = sigma_s + sigma_a
    integrand = (sigma_s * hg_reference(cos, g)[..., None] * intensity / (r * r)[..., None] *
                 np.exp(-sigma_t * (t[:, None] - CLIP + r[..., None])))
    expect = trapezoid(np.moveaxis(integrand, 2, 0), t).mean(axis=(0, 1))
    np.testing.assert_allclose(img.reshape(-1, 3).mean(axis=0), expect, rtol=0.02)


def test_point_light_inside_the_fog_in_view_matches_quadrature(device):
    """As the test above, with the point light in the middle of the view (x 0.13, y -0.07, z 2), so that camera
    rays pass it as close as 0.05: the in-scattered light along them grows as 1 / distance to the light, which
    distance sampling alone leaves heavy-tailed, and equiangular sampling towards the light (kernels/shade.cl
    volume_direct_point, MIS with distance sampling) is what keeps each pixel near its quadrature. Measured at 64
    samples, seeds 1, 2, 3: image mean -0.77%, -0.45%, -1.13%, the worst pixel 0.389-0.399 relative off; with
    distance sampling only: mean -1.6%, +2.9%, -3.6%, worst pixel 0.54-0.87. Allowed: mean 2.5%, worst pixel 0.5."""
    sigma_s, sigma_a, g = np.array([0.3, 0.2, 0.1]), np.array([0.05, 0.1, 0.0]), 0.3
    pos, intensity = np.array([0.13, -0.07, 2.0]), np.array([5.0, 5.0, 5.0])
    far = quad((-1, -1, 50), (2, 0, 0), (0, 2, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=CLIP, clip_end=100)
    scene = SceneArrays(triangles=far, material_albedo=[[0.0] * 3], material_emission=[[0, 0, 0]],
                        lights=light_table([point_light(pos, intensity)]), camera=cam)
    scene.world_volume = medium(sigma_s, sigma_a, g)
    img = render(scene, 24, 24, 64, max_bounces=2, filter_width=1e-4, max_volume_bounces=0, seed=1)[..., :3]
    c = (np.arange(24) + 0.5) / 24 * 2 * HALF - HALF
    # trapezoids 2e-5 apart where the rays pass the light (t 2 .. 4), 1.5e-3 elsewhere: the reference moves
    # under 1e-7 relative when both steps are halved (measured 6.4e-8)
    t = np.unique(np.concatenate([np.linspace(CLIP, 30, 20001), np.linspace(2.0, 4.0, 100001),
                                  np.linspace(30.001, 400, 4001)]))
    depth = 5.0 - t
    sigma_t = sigma_s + sigma_a
    expect = np.zeros((24, 24, 3))
    for row, y in enumerate(-c):
        r = np.sqrt((c[:, None] - pos[0]) ** 2 + (y - pos[1]) ** 2 + (depth[None, :] - pos[2]) ** 2)
        scalar = hg_reference((depth[None, :] - pos[2]) / r, g) / (r * r)
        for ch in range(3):
            integrand = sigma_s[ch] * intensity[ch] * scalar * np.exp(-sigma_t[ch] * (t[None, :] - CLIP + r))
            expect[row, :, ch] = trapezoid(integrand.T, t)
    np.testing.assert_allclose(img.mean(axis=(0, 1)), expect.mean(axis=(0, 1)), rtol=0.025)
    assert np.abs(img / expect - 1).max() < 0.5


def test_volumes_are_compiled_in_only_for_scenes_that_have_one(device, tmp_path):
    """CLRT_FEATURE_VOLUME follows the scene (a surface-only scene's build has none of the volume code, so its
    images stay bit-identical: scripts/determinism.py), and the media survive .npz save and load."""
    from addon.core.integrator import SceneOnDevice
    plain = plane_scene([point_light((0, 0, 2), (1, 1, 1))])
    foggy = plane_scene([point_light((0, 0, 2), (1, 1, 1))])
    foggy.world_volume = medium(sigma_s=(0.1, 0.1, 0.1), g=0.2)
    assert not plain.normalized().has_volumes and foggy.normalized().has_volumes
    assert SceneOnDevice(device, plain).kernel_program is not SceneOnDevice(device, foggy).kernel_program
    assert not SceneOnDevice(device, plain).has_volumes and SceneOnDevice(device, foggy).has_volumes
    foggy.save(tmp_path / "fog.npz")
    loaded = SceneArrays.load(tmp_path / "fog.npz")
    np.testing.assert_array_equal(loaded.world_volume, foggy.normalized().world_volume)
    assert loaded.material_volume is None


def test_volume_light_is_in_the_volume_passes(device):
    """Cycles' Volume Direct / Indirect: light of a path whose first vertex scattered in a medium is in them and in
    no surface light pass (the slab alone, single scattering: every surface pass 0, Volume Direct holds the
    scatter points' sun light; Volume Bounces 4 add Volume Indirect), light scattered after a surface bounce is
    split by that bounce as a surface's (the fogged plane: Diffuse Indirect gets some); in both scenes every light
    pass together is Combined per pixel within float32 rounding of the sums (measured worst 2.3e-7 of the pixel's
    largest part; 2e-6 allowed, as test_the_light_passes_add_up_to_combined), and no pass reads a weight a volume
    vertex left unwritten (they once summed to NaN)."""
    from addon.core import Renderer, RenderSettings
    from .test_light_passes import LIGHT
    every = LIGHT + ["volume_direct", "volume_indirect"]

    def adds_up(film):
        parts = np.array([film.sums(name)[..., :3] for name in every], np.float64)
        assert np.isfinite(parts).all()
        scale = np.abs(parts).max(axis=0) + 1e-30
        error = np.abs(parts.sum(axis=0) - film.sums("combined")[..., :3]) / scale
        print(f"light passes vs Combined: worst {error.max():.2g} of the pixel's largest part")
        assert error.max() < 2e-6, error.max()
        return dict(zip(every, parts))

    sun_dir = np.array([0.3, 0.4, -1.0]) / np.linalg.norm([0.3, 0.4, -1.0])
    slab = slab_scene((1.0, 1.0, 1.0), (0, 0, 0), 0.0, 1.0, sun_dir, (1.0, 1.0, 1.0))
    for volume_bounces in (0, 4):
        film = Renderer(slab, device).render(RenderSettings(width=16, height=16, samples=4,
                                                            max_volume_bounces=volume_bounces))
        assert film.sums("combined")[..., :3].sum() > 10
        sums = adds_up(film)
        for name in LIGHT:
            assert np.abs(sums[name]).max() == 0.0, name
        assert sums["volume_direct"].sum() > 10
        assert (sums["volume_indirect"].sum() > 0.01 * sums["volume_direct"].sum()) == (volume_bounces > 0)
    scene = plane_scene([point_light((0.3, -0.2, 1.5), (10.0, 5.0, 2.0))])
    scene.world_volume = medium(sigma_s=(0.1, 0.1, 0.1))
    sums = adds_up(Renderer(scene, device).render(RenderSettings(width=16, height=16, samples=4)))
    assert sums["diffuse_indirect"].sum() > 0 and sums["volume_direct"].sum() > 0


# --- emission ------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sigma_a", [(0.0, 0.0, 0.0), (0.8, 0.3, 0.0), (2.0, 1.0, 0.5)])
def test_emitting_slab_radiance_is_the_emission_integral(device, sigma_a):
    """A volume-only slab (depth 1.5 along the camera rays) that emits (1.0, 0.5, 0.25) per unit length and
    absorbs sigma_a, over nothing, black world, no lights: each pixel is the integral of emission x
    exp(-sigma_a s) over the depth, emission (1 - exp(-sigma_a d)) / sigma_a (emission d where sigma_a is 0),
    float64. Absorption and emission are deterministic, so one sample is exact but for the boundary's pass-through
    offset (the ray restarts 1e-5 x its distance past the top face, about 5e-5 of the 1.5 depth): measured
    3.3e-5 relative at most; allowed 1e-4. Without the emission the image is black."""
    emission, depth = np.array([1.0, 0.5, 0.25]), 1.5
    scene = slab_scene((0, 0, 0), sigma_a, 0.0, depth, (0, 0, -1), (0, 0, 0))
    scene.lights = light_table([])
    scene.material_volume[0, 2, :3] = emission
    assert scene.normalized().has_volumes
    img = render(scene, RES, RES, 1, max_bounces=0, filter_width=1e-4)[..., :3]
    a = np.asarray(sigma_a, np.float64)
    expect = emission * np.where(a > 0, -np.expm1(-a * depth) / np.where(a > 0, a, 1), depth)
    np.testing.assert_allclose(img, np.broadcast_to(expect, img.shape), rtol=1e-4)
