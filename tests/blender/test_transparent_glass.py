"""Film > Transparent > Transparent Glass against Cycles (bpy 5.0.1): on a transparent film, a smooth glass sphere
and a rough one (roughness 0.2) over a floor under a bright world, with the Roughness Threshold
below and above the rough sphere's; Combined's rgb and alpha against Cycles'."""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender
SIZE, SAMPLES = 32, 64


def glass(name, roughness):
    mat, nodes, links, out = scenes.blank_material(name)
    node = nodes.new("ShaderNodeBsdfGlass")
    node.inputs["Color"].default_value = (0.9, 1.0, 0.9, 1.0)
    node.inputs["Roughness"].default_value = roughness
    node.inputs["IOR"].default_value = 1.45
    links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def glass_scene(threshold):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.6, 0.7, 0.9, 1.0)
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
    v, f = scenes.quad(3.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.7, 0.6, 0.5)), location=(0, 1.2, 0))
    for name, x, roughness in (("Smooth", -0.8, 0.0), ("Rough", 0.8, 0.2)):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.7, location=(x, 0, 0.7), segments=32, ring_count=16)
        sphere = bpy.context.object
        sphere.data.shade_smooth()
        sphere.data.materials.append(glass(name, roughness))
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(30), 0, math.radians(20)), energy=2.0)
    scenes.add_camera((0, -4.2, 1.6), (0, 0.3, 0.6), lens=40.0)
    scene.render.film_transparent = True
    scene.cycles.film_transparent_glass = scene.clrt.film_transparent_glass = True
    scene.cycles.film_transparent_roughness = scene.clrt.film_transparent_roughness = threshold
    return scene


@pytest.mark.parametrize("threshold", [0.15, 0.3])
def test_transparent_glass_matches_cycles(fresh, threshold):
    """Two seeds per engine at 64 samples. Asserted: compare.check's bound (5 sigma of both engines' noise + 1 %
    + 1e-4, per channel, every region down to 8x8 blocks) on Combined's rgb and on its alpha. Measured (32x32,
    seeds 1 and 2; PoCL, bpy 5.0.1): threshold 0.15 (the rough sphere stays opaque) alpha means CLRT / Cycles
    0.2039 / 0.2043, rgb within 0.6 %; threshold 0.3 (it turns transparent too) 0.1538 / 0.1551, rgb within 0.7 %;
    worst 8x8 block 0.63 of its bound. (A roughness 0.4 sphere at threshold 0.5 measured 3-4 % darker rgb than
    Cycles, CLRT's rough glass's known difference.)"""
    scene = glass_scene(threshold)
    clrt = [scenes.render(scene, "CLRT", SAMPLES, seed, bounces=8)["Combined"] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", SAMPLES, seed, bounces=8)["Combined"] for seed in (1, 2)]
    failures, report = compare.check(*(c[..., :3] for c in clrt + cycles))
    alpha = [np.repeat(c[..., 3:4], 3, axis=-1) for c in clrt + cycles]
    alpha_failures, alpha_report = compare.check(*alpha)
    print(f"\nthreshold {threshold}: alpha means CLRT {clrt[0][..., 3].mean():.4f} Cycles {cycles[0][..., 3].mean():.4f}"
          f"; rgb rel mean diff {np.round(report['rel_mean_diff'], 4).tolist()}, worst 8x8 {report['worst_8']:.2f}, "
          f"alpha worst 8x8 {alpha_report['worst_8']:.2f}")
    assert not failures, f"rgb: {failures}"
    assert not alpha_failures, f"alpha: {alpha_failures}"
