"""Sheen against Cycles (issue #24): the Principled BSDF's Sheen Weight / Roughness / Tint and the Sheen BSDF
(Microfiber), kernels/sheen.cl.

A smooth sphere under an orthographic camera, in a white world (a furnace: each pixel shows the directional albedo
at its view cosine mu, the sheen's fit albedo plus what the layers under it keep, 1 - max(sheen albedo)), or lit by
a sun from 80 degrees to the side (grazing light, where a sheen is brightest, seen at every view angle). The image
is cut into rings of mu (tests/blender/test_principled_furnace.py), each ring's mean compared with Cycles' render of
the same scene in the same run.

Tolerance: each ring may differ by SIGMAS standard deviations of both engines' noise (two seeds each) plus
SYSTEMATIC, the issue's 1%, on which see the measurements in each test. Ignored (as before this lobe), the sheen is
missing entirely: a white Sheen BSDF at roughness 1 renders 0.35-0.67 in Cycles' furnace (rings mu 0.9-1 to 0.15-0.3).
"""

import math

import numpy as np
import pytest

from . import scenes
from .test_principled_furnace import rings, view_cosines

pytestmark = pytest.mark.blender

SIZE = 48
SAMPLES = 16
SIGMAS = 5.0
SYSTEMATIC = 0.01


def principled(inputs):
    def make():
        import bpy
        mat = bpy.data.materials.new("Sheen")
        mat.use_nodes = True
        node = mat.node_tree.nodes["Principled BSDF"]
        node.inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1)
        for name, value in inputs.items():
            node.inputs[name].default_value = value
        return mat
    return make


def sheen_bsdf(colour, roughness):
    def make():
        mat, nodes, links, out = scenes.blank_material("Sheen BSDF")
        node = nodes.new("ShaderNodeBsdfSheen")
        node.distribution = 'MICROFIBER'
        node.inputs["Color"].default_value = (*colour, 1)
        node.inputs["Roughness"].default_value = roughness
        links.new(node.outputs[0], out.inputs["Surface"])
        return mat
    return make


def sphere(make_material, light):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    scene.cycles.blur_glossy = 0.0
    bpy.ops.mesh.primitive_uv_sphere_add(segments=128, ring_count=64, radius=1.0)
    obj = bpy.context.object
    obj.data.shade_smooth()
    obj.data.materials.append(make_material())
    scenes.add_camera((0, -10, 0), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    if light == "world":
        background = scene.world.node_tree.nodes["Background"]
        background.inputs["Color"].default_value = (1, 1, 1, 1)
        background.inputs["Strength"].default_value = 1.0
    else:  # a sun along +Y (into the view) turned about Z by the angle: 80 degrees is grazing light from the side
        scenes.add_light('SUN', (0, -5, 0), rotation=(math.pi / 2, 0, math.radians(float(light.split()[1]))),
                         energy=3.0, angle=0.0)
    return scene


def render_pair(scene, engine):
    return [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=2)["Combined"][..., :3] for seed in (1, 2)]


def check_grid(cases):
    """cases: [(label, make_material, light)]; every ring of every case within its bound."""
    mu = view_cosines()
    failures, worst = [], 0.0
    for label, make, light in cases:
        scene = sphere(make, light)
        clrt = rings(*render_pair(scene, 'CLRT'), mu)
        cycles = rings(*render_pair(scene, 'CYCLES'), mu)
        for (ring, c, cs), (_, y, ys) in zip(clrt, cycles):
            bound = SIGMAS * np.hypot(cs, ys) + SYSTEMATIC * np.maximum(c, y) + 1e-4
            worst = max(worst, float(np.max(np.abs(c - y) / np.maximum(y, 1e-3))))
            print(f"{label} {light} mu {ring}: CLRT {c.round(4)} Cycles {y.round(4)} "
                  f"ratio {(c / np.maximum(y, 1e-6)).round(4)} noise {np.hypot(cs, ys).max():.2g}")
            if np.any(np.abs(c - y) > bound):
                failures.append((label, light, ring, c.round(4), y.round(4)))
    print(f"largest relative ring difference {worst:.4f}")
    assert not failures, failures


PRINCIPLED = [(weight, roughness) for weight in (0.5, 1.0) for roughness in (0.1, 0.5, 1.0)]


@pytest.mark.parametrize("weight, roughness", PRINCIPLED, ids=[f"w{w} r{r}" for w, r in PRINCIPLED])
def test_principled_sheen_matches_cycles_in_the_furnace(fresh, weight, roughness):
    """The default grey Principled BSDF (its specular layer over the diffuse base) under a sheen: Sheen Weight x
    Sheen Roughness, white Sheen Tint, every view angle of the sphere. Measured: rings mu 0.3-1 within 0.32%; the
    rim ring (mu 0.15-0.3, where the pixel filter mixes in the white background and the sphere's facets show) up to
    1.7% (weight 1, roughness 0.1), inside its 5-sigma noise bound."""
    check_grid([(f"principled sheen {weight} r{roughness}",
                 principled({"Sheen Weight": weight, "Sheen Roughness": roughness}), "world")])


LAYERED = [("orange tint over metal", {"Sheen Weight": 1.0, "Sheen Roughness": 0.4,
                                       "Sheen Tint": (1.0, 0.5, 0.1, 1), "Metallic": 1.0,
                                       "Base Color": (0.3, 0.5, 0.9, 1), "Roughness": 0.3}),
           ("over a coat", {"Sheen Weight": 1.0, "Sheen Roughness": 0.7, "Coat Weight": 1.0,
                             "Coat Roughness": 0.2, "Coat Tint": (0.9, 0.7, 0.5, 1)})]


@pytest.mark.parametrize("label, inputs", LAYERED, ids=[c[0] for c in LAYERED])
def test_principled_sheen_layers_match_cycles(fresh, label, inputs):
    """A tinted sheen over a metal, and a sheen over a tinted coat, in the furnace and under the grazing sun. Cycles
    makes the sheen the Principled BSDF's top layer, over the coat: with CLRT's first version's order (the sheen
    under the coat, weighted by what the coat and its tint leave) the coated case was 5-25% darker in G and B
    (mu 0.15-0.9) and up to 61% in B under the grazing sun. Measured now: within 0.2% but the rim ring, 1.1% (a
    7-sigma noise bound there), and the metal within 0.6% but its rim, 1.6% in R (inside its bound)."""
    check_grid([(label, principled(inputs), light) for light in ("world", "side 80")])


@pytest.mark.parametrize("roughness", (0.1, 0.5, 1.0))
def test_sheen_bsdf_matches_cycles(fresh, roughness):
    """The Sheen BSDF (an orange Color), in the furnace and under the grazing sun. Measured: rings mu 0.3-1 within
    0.13% where they are brighter than 0.001; the rim ring up to 1.5% (roughness 0.5), 3% at roughness 0.1 (0.105,
    the lobe's albedo changing fastest there: inside the noise bound)."""
    check_grid([(f"sheen bsdf r{roughness}", sheen_bsdf((0.9, 0.5, 0.2), roughness), light)
                for light in ("world", "side 80")])


def procedural_sheen():
    """The default grey Principled BSDF with Sheen Weight = the Generated X (0 to 1 across the sphere), Sheen
    Roughness = 0.3 + 0.2 (Math) and Sheen Tint from an RGB node: every sheen input from the shader program."""
    import bpy
    mat = principled({})()
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    node = nodes["Principled BSDF"]
    coords, split = nodes.new("ShaderNodeTexCoord"), nodes.new("ShaderNodeSeparateXYZ")
    links.new(coords.outputs["Generated"], split.inputs[0])
    links.new(split.outputs["X"], node.inputs["Sheen Weight"])
    add = nodes.new("ShaderNodeMath")
    add.operation = 'ADD'
    add.inputs[0].default_value, add.inputs[1].default_value = 0.3, 0.2
    links.new(add.outputs[0], node.inputs["Sheen Roughness"])
    rgb = nodes.new("ShaderNodeRGB")
    rgb.outputs[0].default_value = (1.0, 0.6, 0.2, 1)
    links.new(rgb.outputs[0], node.inputs["Sheen Tint"])
    return mat


def test_procedural_sheen_inputs_match_cycles(fresh):
    """Sheen Weight, Roughness and Tint computed per shading point (SVM_INPUT_SHEEN_*; the scene builds with the
    sheen because a program binds Sheen Weight, its constant being 0), in the furnace and under the grazing sun.
    Measured: rings mu 0.3-1 within 0.5%, the rim ring 1.25% (inside its noise bound)."""
    check_grid([("procedural sheen", procedural_sheen, light) for light in ("world", "side 80")])
