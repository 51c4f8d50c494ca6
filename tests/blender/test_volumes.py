"""Homogeneous volumes against Cycles (issue 25): world fog (a World Output's Volume) lit by a sun and a point
light, and volume-only cubes (Material Output Volume, Surface unlinked) of Volume
Scatter, Volume Absorption and Principled Volume, lit by an area light over a floor, each rendered by both engines
with two seeds and compared by compare.py (image, quadrants, 32/16/8-pixel blocks within 5 sigma of both engines'
noise plus the systematic allowance; CLRT's noise against its measured ratio to Cycles'). Light Paths > Volume 0
(both engines' default: single scattering) except where a case says otherwise.

Measured (PoCL, bpy 5.0.1, 32x32, 64 samples, seeds 1 and 2; image mean CLRT / Cycles - 1 per channel, its
1-sigma noise, CLRT's noise over Cycles'): absorption cube +0.02% (noise 0.03%, 0.82x), Principled cube +0.06%
(0.1%, 1.38x), scatter cube +0.10% (0.09%, 1.70x), the same with Light Paths > Volume 4 -0.32% (0.2%, 1.29x), fog
with a sun and a point light -2.6% (1.7%, 1.06x); the light shaft of a spot in fog at 512 samples +0.8% (1.2%,
4.67x). The direct light of fog is sampled at distance-sampled and equiangular points (MIS, as Cycles); with
distance sampling alone CLRT's noise was 2.42x Cycles' (sun and point) and 7.33x (spot), which the noise check
catches. The spot's sphere is small (radius 0.02): the fog inside a light's sphere is lit by Cycles (from every
direction, the cone left out) and left dark by CLRT; with the 0.1 radius this test had first, that made CLRT 4.8%
darker than Cycles at 4096 / 2048 samples (the fog seen inside the sphere 39% darker, the floor it lights 4%),
and with radius 0.01 they agreed within 0.1% (README, Volumes). tests/core/test_volume.py holds world fog lit by
a point light, beside and inside the view, to float64 quadrature."""

import math

import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SIZE = 32
SAMPLES = 64
SPOT_SAMPLES = 512  # the spot's shaft: its noise at 64 samples (7%) would bound nothing that matters


def volume_node(nodes, kind, color=(0.8, 0.8, 0.8), density=1.0, anisotropy=0.0, absorption=(0.0, 0.0, 0.0)):
    node = nodes.new({"scatter": "ShaderNodeVolumeScatter", "absorption": "ShaderNodeVolumeAbsorption",
                      "principled": "ShaderNodeVolumePrincipled"}[kind])
    node.inputs["Color"].default_value = (*color, 1)
    node.inputs["Density"].default_value = density
    if kind != "absorption":
        node.inputs["Anisotropy"].default_value = anisotropy
    if kind == "principled":
        node.inputs["Absorption Color"].default_value = (*absorption, 1)
    return node


def floor(scene, size=8.0):
    v, f = scenes.quad(size)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.8, 0.8, 0.8)))


def world_fog(scene, density, anisotropy):
    nodes, links = scene.world.node_tree.nodes, scene.world.node_tree.links
    out = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputWorld")
    links.new(volume_node(nodes, "scatter", (1.0, 1.0, 1.0), density, anisotropy).outputs[0], out.inputs["Volume"])


def fog_spot():
    """A light shaft: a spot light (a 0.02-radius sphere, Soft Falloff off) shining down through world fog onto the
    floor, the light itself just above the view."""
    scene = scenes.empty_scene(SIZE, SIZE)
    floor(scene)
    world_fog(scene, 0.15, 0.3)
    scenes.add_light('SPOT', (0.5, 0.0, 3.0), rotation=(0, math.radians(15), 0), energy=600.0,
                     spot_size=math.radians(35), spot_blend=0.2, shadow_soft_size=0.02)
    scenes.add_camera((0, -6, 2.0), (0, 0, 0.3), lens=40.0)
    return scene


def fog_sun():
    scene = scenes.empty_scene(SIZE, SIZE)
    floor(scene)
    world_fog(scene, 0.1, 0.0)
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(30), 0, 0), energy=3.0, angle=0.0)
    scenes.add_light('POINT', (0.0, 0.0, 1.5), energy=100.0, shadow_soft_size=0.1)
    scenes.add_camera((0, -6, 2.0), (0, 0, 0.5), lens=30.0)
    return scene


def cube(scene, node_kind, **params):
    mat, nodes, links, out = scenes.blank_material(f"Volume {node_kind}")
    links.new(volume_node(nodes, node_kind, **params).outputs[0], out.inputs["Volume"])
    h = 0.8
    verts = [(x, y, z) for z in (0.05, 0.05 + 2 * h) for y in (-h, h) for x in (-h, h)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    scenes.mesh_object("Cube", verts, faces, mat)


def cube_scene(node_kind, **params):
    scene = scenes.empty_scene(SIZE, SIZE)
    floor(scene)
    cube(scene, node_kind, **params)
    scenes.add_light('AREA', (1.0, -1.0, 3.5), rotation=(math.radians(20), math.radians(15), 0), energy=500.0,
                     size=1.5)
    scenes.add_camera((0, -5.5, 2.5), (0, 0, 0.8), lens=35.0)
    return scene


CASES = {
    "fog sun and point": (fog_sun, 0),
    "fog spot": (fog_spot, 0, SPOT_SAMPLES),
    "scatter cube": (lambda: cube_scene("scatter", color=(0.9, 0.9, 0.9), density=1.5, anisotropy=0.4), 0),
    "scatter cube volume bounces 4": (lambda: cube_scene("scatter", color=(0.9, 0.9, 0.9), density=1.5,
                                                         anisotropy=0.4), 4),
    "absorption cube": (lambda: cube_scene("absorption", color=(0.2, 0.5, 0.9), density=1.0), 0),
    "principled cube": (lambda: cube_scene("principled", color=(0.9, 0.6, 0.3), density=2.0, anisotropy=-0.3,
                                           absorption=(0.5, 0.5, 0.9)), 0),
}


def render_volume(scene, engine, seed, volume_bounces, samples=None):
    scenes.configure(scene, engine, SAMPLES if samples is None else samples, seed, bounces=4)
    if engine == "CYCLES":
        scene.cycles.volume_bounces = volume_bounces
    else:
        scene.clrt.volume_bounces = volume_bounces
    return scenes.render_configured(scene)


@pytest.mark.parametrize("case", sorted(CASES))
def test_homogeneous_volume_matches_cycles(fresh, case):
    build, volume_bounces, *samples = CASES[case]
    scene = build()
    renders = [render_volume(scene, e, seed, volume_bounces, *samples) for e in ("CLRT", "CYCLES") for seed in (1, 2)]
    compare.compare(*renders, f"volume {case}")


@pytest.mark.parametrize("volume_bounces", [0, 4])
def test_volume_passes_match_cycles(fresh, volume_bounces):
    """Volume Direct and Volume Indirect (Cycles' passes; CLRT's toggles view_layer.clrt.use_pass_volume_direct /
    indirect, Cycles' view_layer.cycles.*) of the scatter cube, single scattering and Light Paths > Volume 4, two
    seeds per engine at 64 samples. Measured (32x32, seeds 1 and 2; PoCL, bpy 5.0.1), means CLRT / Cycles: Volume
    Direct 0.02615 / 0.02594 (0.8 % apart) at Volume 0, where Volume Indirect is 0 in both (the path past the
    limit only looks for emission), and 0.02615 / 0.02603, Indirect 0.07838 / 0.07946 (1.4 %) at Volume 4. Asserted: each pass's image mean within 3 % of
    Cycles' + both engines' seed-to-seed difference, and compare.check's bound per region (5 sigma + 1 % + 1e-4)."""
    import numpy as np
    scene = cube_scene("scatter", color=(0.9, 0.9, 0.9), density=1.5, anisotropy=0.4)
    layer = scene.view_layers[0]
    for kind in ("direct", "indirect"):
        setattr(layer.cycles, f"use_pass_volume_{kind}", True)
        setattr(layer.clrt, f"use_pass_volume_{kind}", True)
    renders = [render_volume(scene, e, seed, volume_bounces) for e in ("CLRT", "CYCLES") for seed in (1, 2)]
    lines = []
    for name in ("Volume Direct", "Volume Indirect"):
        images = [r[name][..., :3].astype(np.float64) for r in renders]
        m = [im.mean() for im in images]
        noise = abs(m[0] - m[1]) + abs(m[2] - m[3])
        lines.append(f"{name}: means CLRT {m[0]:.5f} {m[1]:.5f}, Cycles {m[2]:.5f} {m[3]:.5f}")
        assert abs(m[0] - m[2]) <= 0.03 * abs(m[2]) + noise + 1e-6, lines[-1]
        failures, _ = compare.check(*images)
        assert not failures, f"{name}: {failures}"
    print("\n" + "\n".join(lines))
