"""The light passes against Cycles' (Blender 5.0 through bpy, both engines with the same view-layer toggles, read
from the multilayer EXR): names and channels as Cycles writes them, each pass's mean within noise + 3 %, and
regions of it within their measured noise, on a small scene with diffuse, glossy, glass, emission and a world."""

import math

import bpy
import numpy as np
import pytest

from . import scenes

LOBES = ("Diffuse", "Glossy", "Transmission")
PASS_NAMES = [f"{lobe} {kind}" for lobe in LOBES for kind in ("Direct", "Indirect", "Color")] + \
    ["Emission", "Environment"]
TOGGLES = [f"{lobe.lower()}_{kind}" for lobe in LOBES for kind in ("direct", "indirect", "color")] + \
    ["emit", "environment"]


def node_material(name, kind, color, **inputs):
    mat, nodes, links, out = scenes.blank_material(name)
    node = nodes.new(kind)
    node.inputs["Color"].default_value = (*color, 1)
    for key, value in inputs.items():
        node.inputs[key].default_value = value
    links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def light_pass_scene(size=40):
    """A diffuse floor, a Glossy BSDF sphere (its Color is its colour in both engines), a Glass BSDF sphere, an
    emissive quad seen by the camera and a constant world; every light-pass toggle on."""
    scene = scenes.empty_scene(size, size)
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.6
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.5, 0.7, 1.0, 1.0)
    v, f = scenes.quad(8.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.7, 0.6, 0.5)))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(-0.7, 0, 0.6), segments=32, ring_count=16)
    metal = bpy.context.object
    metal.data.shade_smooth()
    metal.data.materials.append(node_material("Metal", "ShaderNodeBsdfAnisotropic", (0.9, 0.6, 0.3),
                                              Roughness=0.3))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(0.7, 0, 0.6), segments=32, ring_count=16)
    glass = bpy.context.object
    glass.data.shade_smooth()
    glass.data.materials.append(node_material("Glass", "ShaderNodeBsdfGlass", (0.9, 1.0, 0.9), Roughness=0.0,
                                              IOR=1.45))
    lamp = scenes.mesh_object("Lamp", [(-0.5, 0, 0), (0.5, 0, 0), (0.5, 0, 0.6), (-0.5, 0, 0.6)], [(0, 1, 2, 3)],
                              scenes.material("Lamp", (1.0, 0.9, 0.8), emission=6.0, kind="EMISSION"),
                              location=(0, 1.6, 0.3))
    lamp.rotation_euler = (0, 0, 0)
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(30), 0, math.radians(20)), energy=2.0)
    scenes.add_camera((0, -4.2, 2.4), (0, 0.2, 0.5), lens=40.0)
    layer = scene.view_layers[0]
    for name in TOGGLES:
        setattr(layer, f"use_pass_{name}", True)
    return scene


def _blocks(a, size=8):
    h, w, c = a.shape
    return a.reshape(h // size, size, w // size, size, c).mean(axis=(1, 3))


def test_the_light_passes_match_cycles(fresh):
    """Two seeds per engine at 256 samples (the seed-to-seed difference is each engine's noise). Measured (CLRT,
    Cycles, means over the pixels where both engines' colour is over half its maximum, away from the edges where a
    light pass divided by a tiny colour is all noise): Diffuse Direct 0.9308 / 0.9310, Diffuse Indirect 0.0366 /
    0.0381 (3.9 % low, noise 1 %), Glossy Direct 0.4347 / 0.4382, Glossy Indirect 0.2213 / 0.2237, Transmission
    Indirect 0.5924 / 0.5932 (Transmission Direct 0 in both: light through a closed glass sphere is indirect);
    whole-image means of the colours within 0.5 %, Emission 0.0863 / 0.0864, Environment equal. Asserted: those
    means within 3 % + both engines' noise; each 8 x 8 block of Direct x Color, Indirect x Color (what Combined
    holds of each) and of the other passes within 3 x the engines' summed block noise + 1 % of the pass's largest
    block (measured worst 0.0127 for Glossy Direct x Color against noise 0.0043 + 0.0110)."""
    scene = light_pass_scene()
    clrt = [scenes.render(scene, "CLRT", 256, seed) for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 256, seed) for seed in (1, 2)]
    for name in PASS_NAMES:
        assert name in cycles[0] and name in clrt[0], name
        assert clrt[0][name].shape == cycles[0][name].shape == (40, 40, 3), name
    get = lambda out, name: out[name][..., :3].astype(np.float64)
    lines = []

    def close_means(name, ours, theirs, noise):
        lines.append(f"{name:28s} CLRT {ours:.4f} Cycles {theirs:.4f} noise {noise:.4f}")
        assert abs(ours - theirs) <= 0.03 * abs(theirs) + noise + 1e-6, lines[-1]

    def close_blocks(name, of):
        ours, theirs = [[_blocks(of(o)) for o in engine] for engine in (clrt, cycles)]
        noise = np.abs(ours[0] - ours[1]).max() + np.abs(theirs[0] - theirs[1]).max()
        diff = np.abs(ours[0] - theirs[0]).max()
        lines.append(f"{name:28s} blocks: worst {diff:.4f} noise {noise:.4f}")
        assert diff <= 3 * noise + 0.01 * np.abs(theirs[0]).max() + 1e-6, lines[-1]

    for lobe in LOBES:
        colour = f"{lobe} Color"
        both = np.minimum(get(clrt[0], colour).mean(-1), get(cycles[0], colour).mean(-1))
        inside = both > 0.5 * both.max()
        assert inside.sum() > 100, (lobe, inside.sum())
        for kind in ("Direct", "Indirect"):
            name = f"{lobe} {kind}"
            m = [[get(o, name)[inside].mean() for o in engine] for engine in (clrt, cycles)]
            close_means(name, m[0][0], m[1][0], abs(m[0][0] - m[0][1]) + abs(m[1][0] - m[1][1]))
            close_blocks(f"{name} x Color", lambda o, n=name, c=colour: get(o, n) * get(o, c))
    for name in ("Diffuse Color", "Glossy Color", "Transmission Color", "Emission", "Environment"):
        m = [[get(o, name).mean() for o in engine] for engine in (clrt, cycles)]
        close_means(name, m[0][0], m[1][0], abs(m[0][0] - m[0][1]) + abs(m[1][0] - m[1][1]))
        close_blocks(name, lambda o, n=name: get(o, n))
    print("\n" + "\n".join(lines))
