"""Rendered radiance against analytic answers: lights over a Lambertian plane, furnaces, determinism.

The plane tests use an orthographic camera looking straight down and a near-zero pixel-filter width, so each
pixel shows the plane point under its centre; the world is black and max bounces 0 (the plane sees nothing
else), so a pixel's radiance is albedo / pi times the irradiance there.
"""

import numpy as np
import pytest

from addon.core import Camera, SceneArrays, area_light, light_table, look_at, point_light, render, spot_light, sun_light
from addon.core.procedural import quad, uv_sphere

RES = 48
HALF = 2.0  # the camera sees [-HALF, HALF]^2 of the plane
ALBEDO = 0.5


def plane_scene(lights):
    tris = quad((-20, -20, 0), (40, 0, 0), (0, 40, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=0.1, clip_end=100)
    return SceneArrays(triangles=tris, material_albedo=[[ALBEDO] * 3], material_emission=[[0, 0, 0]],
                       lights=light_table(lights), camera=cam)


def pixel_centres():
    """World (x, y) of each pixel centre on the plane, row 0 at the top (+y)."""
    c = (np.arange(RES) + 0.5) / RES * 2 * HALF - HALF
    return np.meshgrid(c, -c)


def render_plane(lights, samples=4, seed=0, **kw):
    img = render(plane_scene(lights), RES, RES, samples, seed=seed, max_bounces=0, filter_width=1e-4, **kw)
    return img[..., :3]


def test_point_light_matches_inverse_square_cosine_law(device):
    pos, intensity = np.array([0.3, -0.2, 1.5]), np.array([10.0, 5.0, 2.0])
    img = render_plane([point_light(pos, intensity)])
    x, y = pixel_centres()
    r2 = (x - pos[0]) ** 2 + (y - pos[1]) ** 2 + pos[2] ** 2
    irradiance = pos[2] / np.sqrt(r2) / r2  # cos(theta) / r^2
    expect = ALBEDO / np.pi * irradiance[..., None] * intensity
    # Deterministic per pixel (a delta light, one light): only float32 rounding remains.
    np.testing.assert_allclose(img, expect, rtol=2e-4)


def test_sphere_light_far_field_equals_point_light(device):
    """A small spherical light (radius 0.05 at distance >= 1.5) irradiates like a point light: the disk it
    presents changes cos/r^2 by < 0.1%. Noise at 64 samples, measured from two seeds: 0.14% per pixel (max
    0.5% over the image); allow 1% (7 sigma)."""
    pos, intensity = np.array([0.0, 0.0, 1.5]), np.array([4.0, 4.0, 4.0])
    img = render_plane([point_light(pos, intensity, radius=0.05)], samples=64)
    x, y = pixel_centres()
    r2 = (x - pos[0]) ** 2 + (y - pos[1]) ** 2 + pos[2] ** 2
    expect = ALBEDO / np.pi * (pos[2] / np.sqrt(r2) / r2)[..., None] * intensity
    np.testing.assert_allclose(img, expect, rtol=1e-2)


def test_sun_gives_uniform_cosine_irradiance(device):
    direction = np.array([0.3, 0.4, -1.0])
    direction /= np.linalg.norm(direction)
    img = render_plane([sun_light(direction, (3.0, 2.0, 1.0))])
    cos_theta = -direction[2]
    expect = ALBEDO / np.pi * cos_theta * np.array([3.0, 2.0, 1.0])
    np.testing.assert_allclose(img.reshape(-1, 3), np.broadcast_to(expect, (RES * RES, 3)), rtol=2e-4)


def test_sun_and_point_light_both_light_every_sample(device):
    """A sun and a point light over the plane: the scene has a distant and a local emitter, so every vertex takes
    one light sample from each group (kernels/lights.cl, split_light_groups), and with delta lights and nothing
    to occlude them each pixel is exact at 1 sample: the sum of the two analytic answers, up to float32 rounding
    (one sample from either group, CLRT_LIGHT_GROUPS=mixed, fails this: each pixel gets one light or the other)."""
    pos, intensity = np.array([0.3, -0.2, 1.5]), np.array([10.0, 5.0, 2.0])
    direction = np.array([0.3, 0.4, -1.0])
    direction /= np.linalg.norm(direction)
    lights = [point_light(pos, intensity), sun_light(direction, (3.0, 2.0, 1.0))]
    x, y = pixel_centres()
    r2 = (x - pos[0]) ** 2 + (y - pos[1]) ** 2 + pos[2] ** 2
    expect = ALBEDO / np.pi * ((pos[2] / np.sqrt(r2) / r2)[..., None] * intensity
                               - direction[2] * np.array([3.0, 2.0, 1.0]))
    np.testing.assert_allclose(render_plane(lights, samples=1), expect, rtol=2e-4)


def test_spot_light_cone_and_blend(device):
    """Inside the cone and its blend zone, a spot light is a point light times Cycles' smoothstep; outside,
    nothing."""
    pos, intensity = np.array([0.0, 0.0, 1.0]), np.array([2.0, 2.0, 2.0])
    size, blend = np.radians(60.0), 0.3
    img = render_plane([spot_light(pos, (0, 0, -1), intensity, size, blend)])[..., 0]
    x, y = pixel_centres()
    r2 = x ** 2 + y ** 2 + 1.0
    cos_a = 1.0 / np.sqrt(r2)
    cos_half = np.cos(size / 2)
    width = (1 - cos_half) * blend
    s = np.clip((cos_a - cos_half) / width, 0, 1)
    expect = ALBEDO / np.pi * intensity[0] * cos_a / r2 * (s * s * (3 - 2 * s)) * (cos_a > cos_half)
    np.testing.assert_allclose(img, expect, rtol=2e-4, atol=1e-6)
    assert (img[expect == 0] == 0).all() and (expect == 0).any() and (expect > 0).any()


def area_irradiance_reference(centre, normal, u_half, v_half, radiance, points, n=200):
    """Irradiance at plane points (normal +z) from a one-sided rectangular emitter, by midpoint quadrature."""
    a = (np.arange(n) + 0.5) / n * 2 - 1
    su, sv = np.meshgrid(a, a)
    emit = centre + su.reshape(-1, 1) * u_half + sv.reshape(-1, 1) * v_half  # (K, 3)
    d_area = 4 * np.linalg.norm(u_half) * np.linalg.norm(v_half) / emit.shape[0]
    out = np.empty(points.shape[0])
    for i in range(0, points.shape[0], 64):
        p = points[i:i + 64, None, :]
        to = emit[None] - p
        d2 = np.sum(to * to, axis=-1)
        cos_s = np.clip(to[..., 2] / np.sqrt(d2), 0, None)
        cos_l = np.clip(-(to @ normal) / np.sqrt(d2), 0, None)
        out[i:i + 64] = radiance * np.sum(cos_s * cos_l / d2, axis=1) * d_area
    return out


def test_area_light_matches_quadrature(device):
    """A tilted 1 x 0.5 rectangle 1 unit up. Noise of uniform area sampling, measured from two seeds: 2.4% per
    pixel and 0.6% per 4x4 block at 256 samples, so 0.3% per block at 1024; compare blocks within 1.5%
    (5 sigma)."""
    centre, normal = np.array([0.2, 0.1, 1.0]), np.array([0.3, 0.0, -1.0])
    normal /= np.linalg.norm(normal)
    light = area_light(centre, normal, (1, 0, 0), 1.0, 0.5, (2.0, 2.0, 2.0))
    img = render_plane([light], samples=1024)[..., 0]
    x, y = pixel_centres()
    pts = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    rec = light
    expect = ALBEDO / np.pi * area_irradiance_reference(centre, normal, rec["axis_u"][:3].astype(np.float64),
                                                          rec["axis_v"][:3].astype(np.float64), 2.0, pts)
    expect = expect.reshape(RES, RES)
    block = lambda a: a.reshape(RES // 4, 4, RES // 4, 4).mean(axis=(1, 3))
    np.testing.assert_allclose(block(img), block(expect), rtol=0.015, atol=1e-4)


def furnace_scene(albedo, world):
    # Flat facets: with smooth shading normals a direction sampled about the shading normal falls below its facet
    # about once in 7000 samples and is lost, which would make the furnace inexact.
    tris, _ = uv_sphere((0, 0, 0), 1.0, 48, 96)
    cam = Camera(matrix_world=look_at((0, -4, 0), (0, 0, 0)), lens=50)
    return SceneArrays(triangles=tris, material_albedo=[[albedo] * 3],
                       material_emission=[[0, 0, 0]], camera=cam, world_color=np.full(3, world, np.float32))


@pytest.mark.parametrize("albedo", [0.5, 0.8])
def test_convex_furnace_is_albedo_times_world(device, albedo):
    """A convex diffuse object in a uniform world of radiance L shows albedo * L: every bounce escapes, so a
    path's weight is exactly the albedo and there is no noise, only float32 rounding."""
    img = render(furnace_scene(albedo, 2.0), 48, 48, 4, seed=1, max_bounces=4, filter_width=1.5)[..., :3]
    centre = img[16:32, 16:32]  # well inside the sphere's silhouette
    np.testing.assert_allclose(centre, albedo * 2.0, rtol=1e-4)
    corner = img[:4, :4]  # background
    np.testing.assert_allclose(corner, 2.0, rtol=1e-6)


def test_white_furnace_with_concave_geometry_is_the_world(device):
    """Albedo 1 everywhere: whatever the geometry, nothing is absorbed and every pixel converges to L. An open
    box sees itself for several bounces; the world is reached both by light sampling and by escaping bounces
    (MIS), and occluded light samples make the noise. Measured from two seeds at 64 samples: 0.05 per pixel,
    0.0016 for the image mean. Allow 1% on the mean (6 sigma). Per pixel the noise is heavy-tailed (a corner
    pixel whose light samples are mostly occluded): over seeds 2-5 the largest deviation of 3072 values was
    0.23-0.32 (4.7-6.4 sigma) while 0.2-0.4% of them passed 0.2 (4 sigma). Allow 1% of the values past 4 sigma
    and none past 0.5 (10 sigma): these catch a broken region; a bias over the image shows in the mean."""
    parts = [quad((-1, -1, 0), (2, 0, 0), (0, 2, 0)), quad((-1, 1, 0), (2, 0, 0), (0, 0, 2)),
             quad((-1, -1, 0), (0, 2, 0), (0, 0, 2)), quad((1, -1, 0), (0, 0, 2), (0, 2, 0))]
    cam = Camera(matrix_world=look_at((0, -3, 1.5), (0, 0, 0.5)), lens=30)
    scene = SceneArrays(triangles=np.concatenate(parts), material_albedo=[[1, 1, 1]], material_emission=[[0, 0, 0]],
                        camera=cam, world_color=np.ones(3, np.float32))
    img = render(scene, 32, 32, 64, seed=2, max_bounces=64)[..., :3]
    assert img.mean() == pytest.approx(1.0, rel=0.01)
    deviation = np.abs(img - 1.0)
    assert (deviation > 0.2).mean() < 0.01, (deviation > 0.2).mean()
    assert deviation.max() < 0.5


@pytest.mark.parametrize("max_bounces, samples, rtol", [(2, 64, 0.005), (200, 256, 0.01)])
def test_inside_an_emitting_sphere(device, max_bounces, samples, rtol):
    """Camera inside a closed sphere of albedo a emitting Le: every hit adds Le and reflects a fraction a. With
    Max Bounces B a path gets light at its first B + 1 hits (Cycles' convention: direct light at the last
    bounce still counts), so it gathers Le * (1 + a + ... + a^(B+1)), and Le / (1 - a) in the limit.

    Emission arrives by light sampling of the sphere's triangles and by bounces that hit them, weighted by MIS,
    and Russian roulette ends long paths. Noise of the image mean, measured from two seeds: 0.06% for B = 2 at
    64 samples, 0.15% for B = 200 at 256; allow 0.5% and 1%."""
    a, le = 0.6, 0.5
    # Flat shading: with smooth normals a few bounce directions fall below the faceted surface and end the
    # path (the shading-normal terminator), which is right for rendering but not for this identity.
    tris, _ = uv_sphere((0, 0, 0), 1.0, 24, 48)
    cam = Camera(matrix_world=look_at((0, 0, 0), (0, 1, 0)), lens=20, clip_start=1e-3)
    scene = SceneArrays(triangles=tris, material_albedo=[[a] * 3], material_emission=[[le] * 3], camera=cam)
    img = render(scene, 24, 24, samples, seed=3, max_bounces=max_bounces)[..., :3]
    expect = le * (1 - a ** (max_bounces + 2)) / (1 - a)
    assert img.mean() == pytest.approx(expect, rel=rtol)


def test_emissive_quad_lights_a_plane_like_the_quadrature(device):
    """An emitting quad (mesh emission, two-sided) 1 unit over the plane is found both by light sampling and by
    bounces (MIS). The plane's irradiance from it is the same integral as for the area light. Noise per 4x4
    block at 256 samples, measured from two seeds: 0.7% (max 2%); allow 3.5% (5 sigma)."""
    from addon.core import SceneArrays
    centre = np.array([0.2, 0.1, 1.0])
    emitter = quad(centre - np.array([0.5, 0.25, 0.0]), (1.0, 0, 0), (0, 0.5, 0))
    plane = quad((-20, -20, 0), (40, 0, 0), (0, 40, 0))
    cam = plane_scene([]).camera
    scene = SceneArrays(triangles=np.concatenate([plane, emitter]), material_ids=[0, 0, 1, 1],
                        material_albedo=[[ALBEDO] * 3, [0, 0, 0]], material_emission=[[0, 0, 0], [2, 2, 2]],
                        camera=cam)
    img = render(scene, RES, RES, 256, seed=4, max_bounces=0, filter_width=1e-4)[..., 0]
    x, y = pixel_centres()
    pts = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    expect = ALBEDO / np.pi * area_irradiance_reference(centre, np.array([0.0, 0.0, -1.0]),
                                                          np.array([0.5, 0, 0]), np.array([0, 0.25, 0]), 2.0, pts)
    expect = expect.reshape(RES, RES)
    # The emitter itself covers some pixels (seen from above, it shows its own radiance): leave those out.
    covered = (np.abs(x - centre[0]) <= 0.5 + 2 * HALF / RES) & (np.abs(y - centre[1]) <= 0.25 + 2 * HALF / RES)
    block = lambda a: a.reshape(RES // 4, 4, RES // 4, 4).mean(axis=(1, 3))
    keep = block(covered.astype(float)) == 0
    np.testing.assert_allclose(block(img)[keep], block(expect)[keep], rtol=0.035, atol=1e-4)


def test_same_seed_same_image_other_seed_other_image(device):
    from addon.core.procedural import cornell_box
    scene = cornell_box()
    a = render(scene, 40, 30, 8, seed=5)
    b = render(scene, 40, 30, 8, seed=5)
    c = render(scene, 40, 30, 8, seed=6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    # Different seeds are different noise around the same picture: the image mean's noise at 8 spp is 2.2%
    # (measured over 8 seeds), so the ratio of two means has 3.1%: allow 15% (5 sigma).
    assert abs(a[..., :3].mean() / c[..., :3].mean() - 1) < 0.15
