"""Diffuse Roughness against Cycles (issue #24): the Diffuse BSDF's Roughness and the Principled BSDF's Diffuse
Roughness, over a grid of roughness, colour and light direction.

A smooth sphere under an orthographic camera, lit by a sun from behind the camera (Oren-Nayar's back-scattering:
a rough sphere is flat-lit where a Lambertian one darkens towards its rim), from 60 degrees to the side, or by a
white world (the directional albedo with its multiple scattering). The image is cut into rings of the view cosine
mu, each ring's mean compared with Cycles' in the same run.

Tolerance: each ring may differ by SIGMAS standard deviations of both engines' noise (two seeds each) plus
SYSTEMATIC, 1% as compare.py's. Measured (PoCL, bpy 5.0.1): the largest ring difference 0.30% (grey Diffuse BSDF),
0.92% (Principled), 1.26% (orange, in the dark blue channel of the rim ring under the world at every roughness
alike, where the pixel filter mixes in the white background). With Cycles' multiple scattering coloured rho^2
instead of its rho^3 (kernels/oren_nayar.cl) the grey sphere was 2-4% too bright; Lambertian, the roughness
ignored as before, gives 0.17 where Cycles gives 0.63 in the rim ring at roughness 1 under the back light.
"""

import math

import numpy as np
import pytest

from . import scenes
from .test_principled_furnace import rings, view_cosines

pytestmark = pytest.mark.blender

SIZE = 48
SAMPLES = 32
SIGMAS = 5.0
SYSTEMATIC = 0.01
ROUGHNESS = (0.3, 0.7, 1.0)
LIGHTS = ("back", "side 60", "world")


def diffuse_material(node_kind, colour, roughness):
    mat, nodes, links, out = scenes.blank_material("Rough")
    if node_kind == "diffuse":
        node = nodes.new("ShaderNodeBsdfDiffuse")
        node.inputs["Color"].default_value = (*colour, 1)
        node.inputs["Roughness"].default_value = roughness
    else:
        node = nodes.new("ShaderNodeBsdfPrincipled")
        node.inputs["Base Color"].default_value = (*colour, 1)
        node.inputs["Diffuse Roughness"].default_value = roughness
        node.inputs["Roughness"].default_value = 0.5
    links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def lit_sphere(node_kind, colour, roughness, light):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=128, ring_count=64, radius=1.0)
    obj = bpy.context.object
    obj.data.shade_smooth()
    obj.data.materials.append(diffuse_material(node_kind, colour, roughness))
    scenes.add_camera((0, -10, 0), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    if light == "world":
        background = scene.world.node_tree.nodes["Background"]
        background.inputs["Color"].default_value = (1, 1, 1, 1)
        background.inputs["Strength"].default_value = 1.0
    else:
        # a sun shines along its -Z; rotated by 90 degrees about X it shines along +Y, into the camera's view
        side = 0.0 if light == "back" else math.radians(float(light.split()[1]))
        scenes.add_light('SUN', (0, -5, 0), rotation=(math.pi / 2, 0, side), energy=3.0, angle=0.0)
    return scene


def render_pair(scene, engine):
    return [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=2)["Combined"][..., :3] for seed in (1, 2)]


CASES = [("diffuse", (0.8, 0.8, 0.8)), ("diffuse", (0.9, 0.4, 0.1)), ("principled", (0.8, 0.8, 0.8))]


@pytest.mark.parametrize("node_kind, colour", CASES, ids=["diffuse grey", "diffuse orange", "principled grey"])
def test_diffuse_roughness_matches_cycles_over_roughness_light_and_view_angle(fresh, node_kind, colour):
    mu = view_cosines()
    failures, worst = [], 0.0
    for roughness in ROUGHNESS:
        for light in LIGHTS:
            scene = lit_sphere(node_kind, colour, roughness, light)
            clrt = rings(*render_pair(scene, 'CLRT'), mu)
            cycles = rings(*render_pair(scene, 'CYCLES'), mu)
            for (ring, c, cs), (_, y, ys) in zip(clrt, cycles):
                bound = SIGMAS * np.hypot(cs, ys) + SYSTEMATIC * np.maximum(c, y) + 1e-4
                worst = max(worst, float(np.max(np.abs(c - y) / np.maximum(y, 1e-6))))
                print(f"{node_kind} {colour} r{roughness} {light} mu {ring}: CLRT {c.round(4)} Cycles {y.round(4)} "
                      f"ratio {(c / np.maximum(y, 1e-6)).round(4)}")
                if np.any(np.abs(c - y) > bound):
                    failures.append((roughness, light, ring, c.round(4), y.round(4)))
    print(f"{node_kind} {colour}: largest relative ring difference {worst:.4f}")
    assert not failures, failures
