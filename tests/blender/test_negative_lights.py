"""Lights of negative strength subtract light, as in Cycles: a floor lit by a light and a weaker negative one of the
same type (or an emissive wall of negative Strength under a sun), against Cycles. CLRT rendered the negative light as nothing (its importance clamped to 0, so it was
never sampled, and its samples dropped as non-positive), which puts the floor 20-50% too bright where the negative
light reaches (far beyond compare.py's bounds); the image mean is also checked on its own, within 5 sigma of the
measured noise of the two engines' means."""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender
SAMPLES = 128


def floor_scene():
    scene = scenes.empty_scene(40, 40)
    v, f = scenes.quad(6.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.8, 0.8, 0.8)))
    scenes.add_camera((0, 0, 6), (0, 0, 0), lens=30.0)
    return scene


# Each negative light is weaker than its positive one where both reach, so the floor stays lit (compare.py's
# relative bounds need positive means), and it reaches a part of the floor the positive light lights strongly.
CASES = {
    "point": lambda: (scenes.add_light('POINT', (0.0, 0.0, 2.0), energy=400.0, shadow_soft_size=0.2),
                      scenes.add_light('POINT', (1.0, 0.5, 1.5), energy=-60.0, shadow_soft_size=0.3)),
    "spot": lambda: (scenes.add_light('SPOT', (0.0, 0.0, 2.5), energy=800.0, spot_size=math.radians(90),
                                      spot_blend=0.2, shadow_soft_size=0.1),
                     scenes.add_light('SPOT', (0.8, 0.0, 2.0), energy=-200.0, spot_size=math.radians(40),
                                      spot_blend=0.3, shadow_soft_size=0.1)),
    "area": lambda: (scenes.add_light('AREA', (0.0, 0.0, 2.0), energy=300.0, shape='RECTANGLE', size=1.5,
                                      size_y=1.0),
                     scenes.add_light('AREA', (-0.8, 0.6, 1.2), energy=-25.0, shape='DISK', size=0.6)),
    "sun": lambda: (scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(20), 0, 0), energy=3.0,
                                     angle=math.radians(5)),
                    scenes.add_light('SUN', (0, 0, 5), rotation=(0, math.radians(40), 0), energy=-1.2,
                                     angle=math.radians(10))),
    # A sun straight down and an emissive wall of Strength -6 standing on the floor (both sides emit, so it
    # darkens the floor on either side; bounces 0: only its light sample and no bounce finds it).
    "emission": lambda: (scenes.add_light('SUN', (0, 0, 5), energy=3.0),
                         negative_emitter(-6.0)),
}


def negative_emitter(strength):
    wall = [(0.4, -0.5, 0.05), (0.4, 0.5, 0.05), (0.4, 0.5, 1.05), (0.4, -0.5, 1.05)]
    obj = scenes.mesh_object("Negative wall", wall, [(0, 1, 2, 3)],
                             scenes.material("Negative", (1.0, 1.0, 1.0), kind="EMISSION", emission=strength))
    obj.visible_camera = False
    return obj


@pytest.mark.parametrize("kind", sorted(CASES))
def test_a_negative_light_subtracts_as_in_cycles(fresh, kind):
    scene = floor_scene()
    CASES[kind]()
    renders = [scenes.render(scene, e, SAMPLES, seed, bounces=0) for e in ("CLRT", "CYCLES") for seed in (1, 2)]
    compare.compare(*renders, f"negative {kind} light")
    means = [compare.luminance(r["Combined"][..., :3]).mean() for r in renders]
    # Each engine's noise of its mean, from its two seeds' difference (the mean of two has half its variance).
    sigma = math.sqrt(((means[0] - means[1]) ** 2 + (means[2] - means[3]) ** 2) / 4 + 1e-12)
    gap = abs((means[0] + means[1]) - (means[2] + means[3])) / 2
    print(f"negative {kind}: CLRT {means[:2]}, Cycles {means[2:]}, gap {gap:.3g}, sigma {sigma:.3g}")
    assert gap < 5 * sigma + 0.005 * abs(means[2]), (means, sigma)
