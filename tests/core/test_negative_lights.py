"""Lights of negative strength subtract light: a Lambertian plane under a light and a weaker negative one renders
the analytic sum of their signed irradiances, and the negative light is sampled by the magnitude of its energy
(light_sampling._importance), as Cycles' light tree takes |energy|. Before, its importance was clamped to 0 and its
samples dropped as non-positive, so it subtracted nothing."""

import numpy as np
import pytest

from addon.core import light_sampling, point_light, render, spot_light, sun_light
from addon.core.lights import light_table
from addon.core.materials import Closure
from tests.core.test_textures import HALF, RES, plane

ALBEDO = 0.5
SAMPLES = 256


def pixel_points():
    """The plane point under each pixel centre, row 0 at the top (+y), as (RES * RES, 3) float64."""
    c = (np.arange(RES) + 0.5) / RES * 2 * HALF - HALF
    x, y = np.meshgrid(c, -c)
    return np.stack([x, y, np.zeros_like(x)], axis=-1).reshape(-1, 3)


def point_irradiance(points, position, intensity):
    d = np.asarray(position, np.float64) - points
    dist2 = (d * d).sum(axis=1)
    return intensity * np.maximum(d[:, 2], 0.0) / dist2 ** 1.5


def sun_irradiance(direction, irradiance):
    cos = -direction[2] / np.linalg.norm(direction)
    return lambda p: np.full(len(p), irradiance * cos)


def point_case(position, intensity):
    return point_light(position, intensity), lambda p: point_irradiance(p, position, intensity)


CASES = {  # (light, its irradiance at the plane points (float64)): the positive light first, then the negative
    "point": [point_case((0.3, 0.0, 1.0), 5.0), point_case((-0.4, 0.2, 0.8), -1.0)],
    "sun": [(sun_light((0.3, 0.0, -1.0), 3.0), sun_irradiance((0.3, 0.0, -1.0), 3.0)),
            (sun_light((-0.2, 0.4, -1.0), -1.0), sun_irradiance((-0.2, 0.4, -1.0), -1.0))],
    # A wide spot (its cone and blend cover the plane: no edge to resolve) less a point light.
    "spot and point": [(spot_light((0.0, 0.0, 1.2), (0, 0, -1), 6.0, np.radians(170)),
                        lambda p: point_irradiance(p, (0.0, 0.0, 1.2), 6.0)),
                       point_case((0.5, -0.3, 0.9), -1.5)],
}


def blocks(img):
    return img.reshape(RES // 8, 8, RES // 8, 8).mean(axis=(1, 3))


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_negative_light_subtracts_its_irradiance(device, case):
    """Delta lights, no bounces: a pixel is albedo / pi x the signed irradiance sum, but for which light the light
    sample picked (one per vertex, by importance). That choice is the only noise: the test's bound is 5 sigma of
    each 8x8 block's mean, sigma measured from two seeds' difference, plus float32 rounding (1e-4 relative)."""
    lights = [light for light, _ in CASES[case]]
    per_light = [(ALBEDO / np.pi * e(pixel_points())).reshape(RES, RES) for _, e in CASES[case]]
    scene = plane(Closure(base_color=(ALBEDO,) * 3), [], lights)
    a, b = (render(scene, RES, RES, SAMPLES, seed=s, max_bounces=0, filter_width=1e-4)[..., :3].mean(-1)
            for s in (1, 2))
    expect = blocks(sum(per_light))
    assert (expect > 0).all() and (blocks(per_light[1]) < 0).all()
    mean, sigma = blocks((a + b) / 2), np.sqrt(blocks((a - b) ** 2) / 4 / 64)
    bound = 5 * sigma + 1e-4 * expect
    err = np.abs(mean - expect)
    print(f"{case}: worst block error {err.max():.3g} ({(err / bound).max():.2f} of its bound), "
          f"mean {mean.mean():.4g} against {expect.mean():.4g} (without the negative light "
          f"{blocks(per_light[0]).mean():.4g})")
    assert (err <= bound).all()
    # The negative light's share is far beyond the bound: a render that ignored it could not pass.
    assert (np.abs(blocks(per_light[1])) > 10 * bound).all()


def test_negative_lights_are_sampled_by_the_magnitude_of_their_energy():
    table = light_table([point_light((0, 0, 1), 4.0), point_light((0, 0, 1), -4.0), sun_light((0, 0, -1), -2.0),
                         sun_light((0, 0, -1), 2.0)])
    lum = light_sampling._importance(table["color"][:, :3])
    np.testing.assert_allclose(lum, [4.0, 4.0, 2.0, 2.0], rtol=1e-6)  # luminance weights sum to 1
