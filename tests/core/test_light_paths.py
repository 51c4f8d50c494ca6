"""Closures, stochastic transparency and the Light Paths settings against analytic answers.

Scenes reuse tests/core/test_physics.py's orthographic view straight down onto a Lambertian plane (one pixel per
plane point, black world unless stated), where a pixel's radiance is albedo / pi times the irradiance."""

import numpy as np
import pytest

from addon.core import Camera, SceneArrays, light_table, look_at, point_light, render, sun_light
from addon.core.materials import Closure, TextureRef
from addon.core.procedural import quad, uv_sphere
from addon.core.textures import Texture

from .test_physics import ALBEDO, HALF, RES, pixel_centres, plane_scene, render_plane


def point_light_radiance(pos, intensity, albedo):
    x, y = pixel_centres()
    r2 = (x - pos[0]) ** 2 + (y - pos[1]) ** 2 + pos[2] ** 2
    return albedo / np.pi * (pos[2] / np.sqrt(r2) / r2)[..., None] * np.asarray(intensity)


def test_mix_of_two_diffuse_closures_is_their_weighted_sum(device):
    """Mix Shader semantics: weights 0.25 and 0.75 of albedos 0.2 and 0.8 reflect like albedo 0.65. Each sample
    picks one closure, so the noise is the pick's: per pixel at 256 samples 2.5% of the value (measured from two
    seeds; the image mean 0.06%): allow 0.5% on the mean and 12% (5 sigma) per pixel."""
    pos, intensity = (0.2, 0.1, 1.5), (6.0, 6.0, 6.0)
    scene = plane_scene([point_light(pos, intensity)])
    scene.closures = [[Closure(base_color=(0.2,) * 3, weight=0.25), Closure(base_color=(0.8,) * 3, weight=0.75)]]
    img = render(scene, RES, RES, 256, seed=1, max_bounces=0, filter_width=1e-4)[..., :3]
    expect = point_light_radiance(pos, intensity, 0.65)
    assert img.mean() == pytest.approx(expect.mean(), rel=5e-3)
    np.testing.assert_allclose(img, expect, rtol=0.12)


def test_add_of_two_closures_sums_them(device):
    """Add Shader semantics: weights 1 and 1 of albedos 0.3 and 0.2 reflect like albedo 0.5 (no normalisation).
    Same noise as the mix test; same bounds."""
    pos, intensity = (0.0, 0.0, 1.2), (3.0, 3.0, 3.0)
    scene = plane_scene([point_light(pos, intensity)])
    scene.closures = [[Closure(base_color=(0.3,) * 3), Closure(base_color=(0.2,) * 3)]]
    img = render(scene, RES, RES, 256, seed=2, max_bounces=0, filter_width=1e-4)[..., :3]
    expect = point_light_radiance(pos, intensity, 0.5)
    assert img.mean() == pytest.approx(expect.mean(), rel=5e-3)
    np.testing.assert_allclose(img, expect, rtol=0.12)


def alpha_card_scene(transparent_weight, emission, texture=None):
    """A card filling the view with a world of radiance 1 behind it: closures black diffuse (weight 1 - t) and
    Transparent (weight t), or both weighted by a texture's alpha."""
    tris = quad((-5, -5, 1), (10, 0, 0), (0, 10, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=0.1, clip_end=100)
    uvs = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], np.float32)
    if texture is None:
        closures = [Closure(base_color=(0, 0, 0), weight=1 - transparent_weight),
                    Closure(kind="transparent", weight=transparent_weight)]
    else:  # alpha from the texture: opaque where it is 1
        closures = [Closure(base_color=(0, 0, 0), weight_texture=texture),
                    Closure(kind="transparent", weight_texture=texture, weight_invert=True)]
    return SceneArrays(triangles=tris, uvs=uvs, material_albedo=[[0, 0, 0]], material_emission=[[emission] * 3],
                       camera=cam, world_color=np.ones(3, np.float32), closures=[closures],
                       textures=[] if texture is None else [alpha_texture()])


def alpha_texture():
    """Left half alpha 0, right half alpha 1 (Closest, so the edge is sharp at u = 0.5)."""
    px = np.ones((1, 2, 4), np.float32)
    px[0, 0, 3] = 0.0
    return Texture(px, interpolation="Closest", extension="EXTEND")


def test_stochastic_alpha_blends_the_card_with_what_is_behind(device):
    """Principled Alpha 0.7 (transparent weight 0.3) over a world of radiance 1: the camera sees 0.3 x world +
    the card's emission (the exporter's weighted emission, 0.7 x 2 here) and nothing else. Each sample either
    passes (radiance 1) or stops (radiance 1.4/0.7 = 2): per pixel at 64 samples sigma is 3.3% (measured from two
    seeds; the image mean well under 0.1%): allow 0.5% on the mean and 20% (6 sigma) per pixel."""
    scene = alpha_card_scene(0.3, emission=1.4)
    img = render(scene, RES, RES, 64, seed=3, max_bounces=2, filter_width=1e-4)[..., :3]
    assert img.mean() == pytest.approx(0.3 + 1.4, rel=5e-3)
    np.testing.assert_allclose(img, 1.7, rtol=0.2)


def test_alpha_texture_cuts_the_card_out(device):
    """Alpha from a texture's alpha channel: where it is 0 the world shows through untouched (exactly 1), where
    it is 1 the card's emission alone (exactly its emission); no noise either side."""
    ref = TextureRef(0, alpha=True)
    scene = alpha_card_scene(None, emission=0.25, texture=ref)
    img = render(scene, RES, RES, 8, seed=4, max_bounces=2, filter_width=1e-4)[..., :3]
    x, _ = pixel_centres()
    u = (x + 5) / 10  # the card's u across the view
    left, right = u < 0.495, u > 0.505
    np.testing.assert_allclose(img[left], 1.0, rtol=1e-5)
    np.testing.assert_allclose(img[right], 0.25, rtol=1e-5)


def test_shadow_of_a_transparent_occluder_lets_its_transparency_through(device):
    """A sun over the plane with a card between them whose transparent weight is 0.4: shadow rays pass with
    probability 0.4 (stochastic, per ray and triangle), so the plane gets 0.4 x the sun's irradiance. The camera
    (z = 5) would see the card (z = 2) first, so its clip start (3.5) hides it. Noise per pixel at 256 samples
    (Bernoulli 0.4): sigma = sqrt(0.24 / 256) / 0.4 = 7.7%; image mean 0.16%: allow 1% on the mean, 40% (5 sigma)
    per pixel."""
    card = quad((-5, -5, 2), (10, 0, 0), (0, 10, 0))
    floor = quad((-20, -20, 0), (40, 0, 0), (0, 40, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=3.5, clip_end=100)
    irradiance = 3.0
    scene = SceneArrays(triangles=np.concatenate([floor, card]), material_ids=np.array([0, 0, 1, 1], np.int32),
                        material_albedo=[[ALBEDO] * 3, [0, 0, 0]], material_emission=[[0] * 3, [0] * 3],
                        lights=light_table([sun_light((0, 0, -1), (irradiance,) * 3)]), camera=cam,
                        closures=[[Closure(base_color=(ALBEDO,) * 3)],
                                  [Closure(base_color=(0, 0, 0), weight=0.6), Closure(kind="transparent", weight=0.4)]])
    img = render(scene, RES, RES, 256, seed=5, max_bounces=0, filter_width=1e-4)[..., :3]
    expect = ALBEDO / np.pi * irradiance * 0.4
    assert img.mean() == pytest.approx(expect, rel=0.01)
    np.testing.assert_allclose(img, expect, rtol=0.4)


def emitting_sphere(a, le):
    tris, _ = uv_sphere((0, 0, 0), 1.0, 24, 48)  # flat facets, see test_physics.test_inside_an_emitting_sphere
    cam = Camera(matrix_world=look_at((0, 0, 0), (0, 1, 0)), lens=20, clip_start=1e-3)
    return SceneArrays(triangles=tris, material_albedo=[[a] * 3], material_emission=[[le] * 3], camera=cam)


@pytest.mark.parametrize("diffuse_limit", [0, 1, 3])
def test_diffuse_bounce_limit_counts_like_the_total(device, diffuse_limit):
    """Inside a closed diffuse sphere of albedo a emitting Le (see test_physics.test_inside_an_emitting_sphere),
    a Diffuse limit D under a larger Total gathers Le (1 + a + ... + a^(D+1)), the same as Total = D: direct light
    at the last diffuse bounce still counts, as in Cycles. Noise of the mean at 64 samples: 0.06%; allow 0.5%."""
    a, le = 0.6, 0.5
    img = render(emitting_sphere(a, le), 24, 24, 64, seed=3, max_bounces=8, max_diffuse_bounces=diffuse_limit)
    expect = le * (1 - a ** (diffuse_limit + 2)) / (1 - a)
    assert img[..., :3].mean() == pytest.approx(expect, rel=5e-3)


def test_glossy_limit_does_not_limit_diffuse_paths(device):
    """Diffuse paths ignore the Glossy and Transmission limits: with both at 0 the diffuse sphere gathers what
    Total = 2 gives. Same noise and bound as above."""
    a, le = 0.6, 0.5
    img = render(emitting_sphere(a, le), 24, 24, 64, seed=3, max_bounces=2, max_glossy_bounces=0,
                 max_transmission_bounces=0)
    assert img[..., :3].mean() == pytest.approx(le * (1 - a ** 4) / (1 - a), rel=5e-3)


def test_direct_clamp_scales_each_sample_down_to_the_limit(device):
    """Clamp Direct c: a sample whose light at the first hit sums (over r, g, b) to more than 3c (Blender's value is
    per channel; Cycles compares the sum with three times it) is scaled to sum 3c. Under one point light every
    sample of a pixel is the same, so the clamped image is exact: the analytic radiance where its component sum is
    below 3c, else scaled to 3c."""
    pos, intensity = (0.0, 0.0, 1.0), (8.0, 4.0, 2.0)
    limit = 0.17
    img = render_plane([point_light(pos, intensity)], clamp_direct=limit)
    expect = point_light_radiance(pos, intensity, ALBEDO)
    total = expect.sum(axis=2, keepdims=True)
    expect = np.where(total > 3 * limit, expect * 3 * limit / total, expect)
    assert (total > 3 * limit).mean() > 0.2 and (total < 3 * limit).mean() > 0.2  # both cases are on screen
    np.testing.assert_allclose(img, expect, rtol=2e-4)


def test_indirect_clamp_leaves_direct_light_alone(device):
    """Clamp Indirect applies only after a bounce: with max bounces 0 nothing is indirect, so even a tiny
    indirect limit changes nothing (the point-light plane is deterministic: exact to float rounding)."""
    pos, intensity = (0.0, 0.0, 1.0), (8.0, 4.0, 2.0)
    img = render_plane([point_light(pos, intensity)], clamp_indirect=1e-3)
    np.testing.assert_allclose(img, point_light_radiance(pos, intensity, ALBEDO), rtol=2e-4)


def test_indirect_clamp_bounds_light_after_the_first_hit(device):
    """Inside the emitting sphere, light found beyond the first hit's own light sample and first bounce is
    indirect. With a Clamp Indirect far below it, the mean must drop clearly, but never below the direct part:
    the first hit's emission Le."""
    a, le = 0.6, 0.5
    clamped = render(emitting_sphere(a, le), 24, 24, 64, seed=3, max_bounces=2, clamp_indirect=0.05)[..., :3]
    full = render(emitting_sphere(a, le), 24, 24, 64, seed=3, max_bounces=2)[..., :3]
    assert full.mean() == pytest.approx(le * (1 - a ** 4) / (1 - a), rel=5e-3)
    assert clamped.mean() < full.mean() - 0.1
    assert clamped.mean() > le  # the direct light is untouched


def glossy_plane_under(light_or_quad):
    """A near-mirror metal plane (F0 = 1, roughness 0.15) seen straight down by an orthographic camera, with a
    light 1 unit over the middle of the view. The camera's clip start hides the light's height, so an emissive
    quad is not seen directly (analytic lights never are) and only the blurred reflection shows."""
    from addon.core.procedural import quad as make_quad
    plane = make_quad((-20, -20, 0), (40, 0, 0), (0, 40, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=4.5, clip_end=100)
    tris, ids, albedo, emission, lights = [plane], [0, 0], [[1, 1, 1]], [[0, 0, 0]], []
    if light_or_quad == "area":
        from addon.core import area_light
        lights = [area_light((0, 0, 1.0), (0, 0, -1), (1, 0, 0), 0.5, 0.5, (20.0, 20.0, 20.0))]
    else:  # the same square as an emissive mesh (its downward face is the one the plane sees)
        tris.append(make_quad((-0.25, -0.25, 1.0), (0.5, 0, 0), (0, 0.5, 0)))
        ids += [1, 1]
        albedo.append([0, 0, 0])
        emission.append([20.0, 20.0, 20.0])
    closures = [[Closure(base_color=(1, 1, 1), metallic=1.0, roughness=0.15)]] + \
        [[Closure(base_color=(0, 0, 0))]] * (len(albedo) - 1)
    return SceneArrays(triangles=np.concatenate(tris), material_ids=np.array(ids, np.int32), material_albedo=albedo,
                       material_emission=emission, lights=light_table(lights), camera=cam, closures=closures)


def glossy_plane_mean_radiance(radiance=20.0, roughness=0.15, half_light=0.25, height=1.0, n_theta=20000,
                               n_phi=720):
    """float64 truth for glossy_plane_under: the image's mean radiance. With the view straight down (wo = +z) the
    image mean is (L_e / A_view) times the integral over incoming directions of f cos(theta_i) times the area
    of view points whose ray in that direction meets the light (the light square shifted by height tan(theta_i),
    clipped to the view). In half-vector terms (wi = reflect(wo, h), d wi = 4 (wo.h) d h) that is the integral of
    D(h) G2 cos(theta_h) times that area: GGX D with alpha = roughness^2, Smith's height-correlated G2 (Lambda(wo)
    = 0), Fresnel 1 (white metal), single scattering; midpoint quadrature over theta_h < 45 deg and phi (its D
    integrates to 1 within 1e-8 at this resolution)."""
    a2 = roughness ** 4
    theta = (np.arange(n_theta) + 0.5) / n_theta * (np.pi / 4)
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    c = np.cos(t)
    d = a2 / (np.pi * (c * c * (a2 - 1) + 1) ** 2)
    g2 = 1 / (1 + (-1 + np.sqrt(1 + a2 * np.tan(2 * t) ** 2)) / 2)
    shift = height * np.tan(2 * t)

    def overlap(s):  # the length of [-half_light, half_light] - s inside the view [-HALF, HALF]
        return np.maximum(np.minimum(half_light - s, HALF) - np.maximum(-half_light - s, -HALF), 0.0)

    area = overlap(shift * np.cos(p)) * overlap(shift * np.sin(p))
    cell = (np.pi / 4 / n_theta) * (2 * np.pi / n_phi)
    return radiance / (2 * HALF) ** 2 * float(np.sum(d * g2 * c * np.sin(t) * area)) * cell


def test_glossy_highlight_of_an_area_light_and_of_the_same_emissive_quad_match_the_integral(device):
    """An area light and an emissive quad of the same shape and radiance over a near-mirror plane: both are found
    by light sampling and by bounces and weighed by MIS (the quad as a mesh emitter, the light through its own
    solid-angle pdf). Each image's mean (two seeds, 256 samples) against the float64 integral
    (glossy_plane_mean_radiance: 0.3121), within 4 sigma of its measured noise (per-pixel variance of the two
    seeds, red channel: the image is grey) plus 0.5% for the pixel filter at the view's edge; and the area
    light's pixel noise no worse than 1.5x the quad's. Measured (PoCL): area -0.06%, quad +0.57%, sigma of the
    two renders' mean 0.4%."""
    truth = glossy_plane_mean_radiance()
    noise = {}
    for kind in ("area", "quad"):
        imgs = [render(glossy_plane_under(kind), 48, 48, 256, seed=s, max_bounces=0)[..., 0].astype(np.float64)
                for s in (1, 2)]
        mean = (imgs[0].mean() + imgs[1].mean()) / 2
        pixel_var = (imgs[0] - imgs[1]) ** 2 / 2
        sigma = np.sqrt(pixel_var.sum() / 2) / imgs[0].size  # of the mean of the two renders
        noise[kind] = np.sqrt(pixel_var.mean())
        print(f"{kind}: mean {mean:.5f}, truth {truth:.5f} ({100 * (mean / truth - 1):+.2f}%), sigma "
              f"{100 * sigma / truth:.2f}%")
        assert abs(mean - truth) < 4 * sigma + 0.005 * truth, (kind, mean, truth, sigma)
    assert noise["area"] < 1.5 * noise["quad"], noise


@pytest.mark.parametrize("height, gap", [(2.0, 0.5), (2.0, 0.1), (60.0, 0.2)])
def test_a_nearby_emissive_quad_lights_the_surface_next_to_it(device, height, gap):
    """A ceiling at z = height lit by an emissive square (side 0.3, radiance 60) hanging `gap` below it. Light
    sampling's shadow ray starts at the ceiling point moved off the surface by a few hundred ulps (more, the
    farther from the origin), so it must stop short of the emitter as seen from that moved origin: measured from
    the unmoved point, every shadow ray of a close emitter hit the emitter itself and the ceiling stayed dark
    (5x too dark at gap 0.2). Reference: the irradiance integral over the square in float64 (600^2 cells) at the
    centre of a 0.05-wide view. Noise of the mean at 1024 samples: 0.3%; allow 2%."""
    size, radiance, albedo = 0.3, 60.0, 0.7
    ceiling = quad((-20, -20, height), (0, 40, 0), (40, 0, 0))  # facing down
    emitter = quad((-size / 2, -size / 2, height - gap), (0, size, 0), (size, 0, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, height - gap / 4), (0, 0, height + 1), up=(0, 1, 0)),
                 ortho_scale=0.05, clip_start=1e-3, clip_end=10)
    scene = SceneArrays(triangles=np.concatenate([ceiling, emitter]), material_ids=np.array([0, 0, 1, 1], np.int32),
                        material_albedo=[[albedo] * 3, [0, 0, 0]], material_emission=[[0] * 3, [radiance] * 3],
                        camera=cam)
    img = render(scene, 4, 4, 1024, seed=1, max_bounces=0, filter_width=1e-4)[..., 0]
    n = 600
    g = (np.arange(n) + 0.5) / n * size - size / 2
    ex, ey = np.meshgrid(g, g)
    d2 = ex ** 2 + ey ** 2 + gap ** 2
    expect = albedo / np.pi * radiance * np.sum(gap * gap / (d2 * d2)) * (size / n) ** 2
    assert img.mean() == pytest.approx(expect, rel=0.02)
