"""Coat Normal (issue #24): a bumped coat over a smooth base against Cycles.

A plane seen from above with a dark blue Principled base (smooth: its own Normal unlinked) under a coat whose
normal comes from Bump (strength 1, distance 0.15) of the height sin(4 x) cos(3 y) (Object coordinates) into the
Coat Normal, lit by a sun 50 degrees above the horizon and a dim grey world: only the coat shows the bumps (its
highlights on their flanks, and the layering under it at each point's view cosine about the coat normal). Before
this input CLRT warned and used the surface normal: a flat image.

Checked with compare.check: the whole image, quadrants and 8x8 to 32x32 blocks within SIGMAS standard deviations
of both engines' noise plus SYSTEMATIC (image) / LOCAL_SYSTEMATIC (quadrants and blocks): Bump's height
differences are finite differences in both engines, ray differentials in Cycles and one pixel's step on the image
plane in CLRT, which move the bent normals themselves (tests/blender/test_shader_nodes.py measured up to 5.5% in the
darkest blocks of a bumped diffuse plane). Measured here (PoCL, bpy 5.0.1, 64 samples): image mean within 0.12%,
worst 8x8 block 1.8% (0.22 of a 6% bound); LOCAL_SYSTEMATIC 3%. The first version weighed the coat lobe by its own
normal's cosine twice (the integrator's cosine is about the shading normal): 6.0% darker in R over the image.
"""

import math

import numpy as np
import pytest

from . import compare, scenes
from .test_shader_nodes import math_node

pytestmark = pytest.mark.blender

SIZE = 48
SAMPLES = 64
SYSTEMATIC = 0.01
LOCAL_SYSTEMATIC = 0.03


def bumped_coat_plane(sheen=0.0):
    scene = scenes.empty_scene(SIZE, SIZE)
    world = scene.world.node_tree.nodes["Background"]
    world.inputs["Color"].default_value = (0.2, 0.2, 0.2, 1)
    world.inputs["Strength"].default_value = 1.0
    mat, nodes, links, out = scenes.blank_material("Bumped coat")
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (0.05, 0.1, 0.4, 1)
    bsdf.inputs["Roughness"].default_value = 0.5
    bsdf.inputs["Coat Weight"].default_value = 1.0
    bsdf.inputs["Coat Roughness"].default_value = 0.25
    bsdf.inputs["Sheen Weight"].default_value = sheen
    bsdf.inputs["Sheen Roughness"].default_value = 0.5
    bsdf.inputs["Coat Weight"].default_value = 0.8 if sheen else 1.0
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    sep = nodes.new("ShaderNodeSeparateXYZ")
    links.new(coords.outputs["Object"], sep.inputs[0])
    sx = math_node(nodes, links, "SINE", math_node(nodes, links, "MULTIPLY", sep.outputs["X"], 4.0).outputs[0])
    cy = math_node(nodes, links, "COSINE", math_node(nodes, links, "MULTIPLY", sep.outputs["Y"], 3.0).outputs[0])
    height = math_node(nodes, links, "MULTIPLY", sx.outputs[0], cy.outputs[0])
    bump = nodes.new("ShaderNodeBump")
    bump.inputs["Strength"].default_value = 1.0
    bump.inputs["Distance"].default_value = 0.15
    links.new(height.outputs[0], bump.inputs["Height"])
    links.new(bump.outputs[0], bsdf.inputs["Coat Normal"])
    v, f = scenes.quad(4.0)
    scenes.mesh_object("Plane", v, f, mat)
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(40), 0, math.radians(30)), energy=4.0, angle=0.05)
    scenes.add_camera((0, 0, 5), (0, 0, 0), lens=50.0)
    return scene


@pytest.mark.parametrize("sheen", (0.0, 1.0), ids=("coat", "coat and sheen"))
def test_bumped_coat_over_a_smooth_base_matches_cycles(fresh, sheen):
    """The coat alone, and under a sheen (Coat Weight 0.8), whose normal Cycles tilts towards the coat's by the
    Coat Weight: normalize(mix(N, Coat Normal, Coat Weight)). Measured: image within 0.07%, worst 8x8 block 1.5%;
    with the sheen on the shading normal (a mutation of bsdf_vertex) the image was 2.4% darker in R and an 8x8
    block 12.8% off (3.7x its bound)."""
    from addon.export import materials
    scene = bumped_coat_plane(sheen)
    warnings = []
    import bpy
    surface = materials.MaterialTable(warnings.append)
    surface.index(bpy.data.materials["Bumped coat"])
    assert warnings == [], warnings  # no "Coat Normal is not supported"
    clrt = [scenes.render(scene, 'CLRT', SAMPLES, seed=seed, bounces=2)["Combined"] for seed in (1, 2)]
    cycles = [scenes.render(scene, 'CYCLES', SAMPLES, seed=seed, bounces=2)["Combined"] for seed in (1, 2)]
    lum = compare.luminance(cycles[0])
    assert np.std(lum) > 0.2 * np.mean(lum), "the bumps do not show: the comparison would not see the coat normal"
    failures, report = compare.check(*clrt, *cycles, systematic=SYSTEMATIC, local_systematic=LOCAL_SYSTEMATIC)
    print(f"\ncoat normal, sheen {sheen}: image rel diff {np.round(report['rel_mean_diff'], 4).tolist()} (noise "
          f"{np.round(report['rel_noise'], 4).tolist()}), worst image/quadrant/8x8 excess "
          f"{report['worst_image']:.2f}/{report['worst_quadrants']:.2f}/{report['worst_8']:.2f}, worst 8x8 block "
          f"relative difference {report['worst_block_rel_diff']:.4f}; luminance std/mean {np.std(lum) / np.mean(lum):.3f}")
    assert not failures, failures
