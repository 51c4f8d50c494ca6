"""Shader AOVs against Cycles (bpy 5.0.1): the view layer's AOV list (Color and Value AOVs) and the AOV Output node
writing them by name, with constant and procedural inputs, on two objects; one AOV no material writes. Names,
channels and values as Cycles writes them."""

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender
SIZE, SAMPLES = 32, 16


def aov_output(nodes, name, **inputs):
    node = nodes.new("ShaderNodeOutputAOV")
    node.aov_name = name
    for key, value in inputs.items():
        node.inputs[key].default_value = value
    return node


def aov_scene():
    """A floor whose material writes "tint" from its Generated coordinates (a procedural Color) and "mask" 0.25; a
    sphere writing "tint" constant and "mask" from a Layer Weight's Facing (reads the shading point); "unused" is
    in the list but no material writes it."""
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    scenes.add_light('SUN', (0, 0, 5), energy=2.0)
    floor, nodes, links, out = scenes.blank_material("Floor")
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    links.new(diffuse.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    tint = aov_output(nodes, "tint")
    links.new(coords.outputs["Generated"], tint.inputs["Color"])
    aov_output(nodes, "mask", Value=0.25)
    v, f = scenes.quad(6.0)
    scenes.mesh_object("Floor", v, f, floor)
    ball, nodes, links, out = scenes.blank_material("Ball")
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    links.new(diffuse.outputs[0], out.inputs["Surface"])
    aov_output(nodes, "tint", Color=(0.9, 0.2, 0.4, 1.0))
    weight = nodes.new("ShaderNodeLayerWeight")
    mask = aov_output(nodes, "mask")
    links.new(weight.outputs["Facing"], mask.inputs["Value"])
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8, location=(0.3, 0.2, 0.8), segments=24, ring_count=12)
    sphere = bpy.context.object
    sphere.data.shade_smooth()
    sphere.data.materials.append(ball)
    scenes.add_camera((0, -4.0, 3.0), (0, 0, 0.4), lens=35.0)
    layer = scene.view_layers[0]
    for name, kind in (("tint", 'COLOR'), ("mask", 'VALUE'), ("unused", 'VALUE')):
        aov = layer.aovs.add()
        aov.name, aov.type = name, kind
    return scene


def test_shader_aovs_match_cycles(fresh):
    """Two seeds per engine at 16 samples. Asserted: each AOV under its own name with Cycles' channels (Color:
    RGBA, the alpha its coverage; Value: one channel); "unused" 0 everywhere in both; each AOV's channels within
    compare.check's bound (5 sigma of both engines' noise, only silhouettes are noisy, + 1 % + 1e-4, per region
    down to 8x8 blocks). Measured (32x32, seeds 1 and 2; PoCL, bpy 5.0.1): means CLRT / Cycles tint rgb 0.3130 /
    0.3121, tint gba 0.4151 / 0.4140, mask 0.1762 / 0.1756; worst 8x8 block 0.32 of its bound."""
    scene = aov_scene()
    clrt = [scenes.render(scene, "CLRT", SAMPLES, seed) for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", SAMPLES, seed) for seed in (1, 2)]
    for name, channels in (("tint", 4), ("mask", 1), ("unused", 1)):
        for out in clrt + cycles:
            assert name in out and out[name].shape == (SIZE, SIZE, channels), (name, sorted(out))
    for out in clrt + cycles:
        np.testing.assert_array_equal(out["unused"], 0.0)
    lines = []
    for name, parts in (("tint", (slice(0, 3), slice(1, 4))), ("mask", (slice(0, 1),))):
        for part in parts:
            images = [np.repeat(o[name][..., part], 3 // (part.stop - part.start), axis=-1)[..., :3]
                      for o in clrt + cycles]
            failures, report = compare.check(*images)
            lines.append(f"{name}[{part.start}:{part.stop}]: means CLRT {images[0].mean():.4f} Cycles "
                         f"{images[2].mean():.4f}, worst 8x8 block {report['worst_8']:.3f} of its bound")
            assert not failures, f"{name}: {failures}"
    print("\n" + "\n".join(lines))
