"""The Translucent BSDF node against Cycles (issue #24): a plane seen from above, lit only from below, over a grid of
colours and lights: a sun straight below and tilted 50 and 75 degrees (the transmitted radiance Color / pi x
strength x cos), an area light below (its light samples and the bounces that find it, weighed by MIS, through the
surface), a white world (all the lower hemisphere), and a Mix of Diffuse and Translucent in the white world (the
closure pick, lit from both sides).

Tolerance: the mean of the plane's pixels per channel may differ by SIGMAS standard deviations of both engines'
noise (two seeds each; a pixel's variance (a - b)^2 / 2) plus SYSTEMATIC (1%, the bound compare.py holds every
comparison to). Measured (PoCL, bpy 5.0.1): the largest difference 0.23% (the Mix in the world, orange, R; noise
4e-4 there); the suns and the area light agree within 0.12%. Before the Translucent BSDF existed, CLRT rendered the node as a Lambertian reflector, black here.
"""

import math

import numpy as np
import pytest

from . import scenes

pytestmark = pytest.mark.blender

SIZE = 24
SAMPLES = 32
SIGMAS = 5.0
SYSTEMATIC = 0.01
COLOURS = ((1.0, 1.0, 1.0), (0.9, 0.4, 0.1))
LIGHTS = ("sun 0", "sun 50", "sun 75", "area", "world", "mix in world")


def translucent_scene(colour, light):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    mat, nodes, links, out = scenes.blank_material("Translucent")
    node = nodes.new("ShaderNodeBsdfTranslucent")
    node.inputs["Color"].default_value = (*colour, 1)
    if light == "mix in world":
        diffuse = nodes.new("ShaderNodeBsdfDiffuse")
        diffuse.inputs["Color"].default_value = (0.2, 0.5, 0.8, 1)
        mix = nodes.new("ShaderNodeMixShader")
        mix.inputs["Fac"].default_value = 0.3  # 70% diffuse (reflecting the world above), 30% translucent
        links.new(diffuse.outputs[0], mix.inputs[1])
        links.new(node.outputs[0], mix.inputs[2])
        links.new(mix.outputs[0], out.inputs["Surface"])
    else:
        links.new(node.outputs[0], out.inputs["Surface"])
    scenes.mesh_object("Plane", *scenes.quad(4.0), mat=mat)
    scenes.add_camera((0, 0, 5), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    if light.startswith("sun"):
        tilt = math.radians(float(light.split()[1]))
        # a sun shines along its -Z: rotated by pi about X it shines up through the plane, tilted by `tilt`
        scenes.add_light('SUN', (0, 0, -3), rotation=(math.pi - tilt, 0, 0), energy=3.0, angle=0.0)
    elif light == "area":
        scenes.add_light('AREA', (0, 0, -1), rotation=(math.pi, 0, 0), energy=40.0, size=1.0)
    else:
        background = scene.world.node_tree.nodes["Background"]
        background.inputs["Color"].default_value = (1, 1, 1, 1)
        background.inputs["Strength"].default_value = 1.0
    return scene


def plane_mean(engine, scene):
    """(mean of both seeds per channel, its standard deviation per channel) over the whole image (all plane)."""
    a, b = (scenes.render(scene, engine, SAMPLES, seed=seed, bounces=2)["Combined"][..., :3].astype(np.float64)
            for seed in (1, 2))
    n = a.shape[0] * a.shape[1]
    var = np.sum((a - b) ** 2 / 2, axis=(0, 1)) / (2 * n * n)
    return (a.mean(axis=(0, 1)) + b.mean(axis=(0, 1))) / 2, np.sqrt(var)


@pytest.mark.parametrize("colour", COLOURS, ids=["white", "orange"])
def test_translucent_bsdf_matches_cycles_over_lights_and_colours(fresh, colour):
    failures = []
    for light in LIGHTS:
        scene = translucent_scene(colour, light)
        c, cs = plane_mean('CLRT', scene)
        y, ys = plane_mean('CYCLES', scene)
        print(f"{colour} {light}: CLRT {c.round(5)} Cycles {y.round(5)} ratio {(c / np.maximum(y, 1e-9)).round(4)} "
              f"noise {np.hypot(cs, ys).max():.2g}")
        assert y.max() > 0.01, f"{light}: Cycles' plane is dark, the scene does not light it"
        bound = SIGMAS * np.hypot(cs, ys) + SYSTEMATIC * np.maximum(c, y) + 1e-5
        if np.any(np.abs(c - y) > bound):
            failures.append((light, c.round(5), y.round(5)))
    assert not failures, failures
