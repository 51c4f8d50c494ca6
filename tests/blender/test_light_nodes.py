"""Lights with node trees (export/light_nodes.py): CLRT folds the tree's emission into the light's colour, once
per export, and Cycles evaluates the same tree at every light sample; the renders must agree (compare.py's
noise-based bounds). Trees that read the shading point are warned about once, naming the node and the light."""

import math

import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender


def _tree(light):
    """(node tree, its Emission node) of a light, with nodes switched on."""
    light.use_nodes = True
    tree = light.node_tree
    return tree, next(n for n in tree.nodes if n.bl_idname == "ShaderNodeEmission")


def _floor(size=6.0):
    v, f = scenes.quad(size)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.8, 0.8, 0.8)))


def _blackbody_point():
    lamp = scenes.add_light('POINT', (0.3, 0.2, 1.5), energy=80.0, shadow_soft_size=0.2, color=(1.0, 0.8, 0.6))
    tree, emission = _tree(lamp.data)
    blackbody = tree.nodes.new("ShaderNodeBlackbody")
    blackbody.inputs["Temperature"].default_value = 3200.0
    tree.links.new(blackbody.outputs["Color"], emission.inputs["Color"])


def _math_area():
    panel = scenes.add_light('AREA', (0.0, 0.0, 1.2), rotation=(math.radians(15), 0, 0), energy=12.0,
                             shape='RECTANGLE', size=0.8, size_y=0.4, color=(0.5, 0.9, 1.0))
    tree, emission = _tree(panel.data)
    scale = tree.nodes.new("ShaderNodeMath")
    scale.operation = 'MULTIPLY_ADD'
    for k, x in enumerate((1.5, 2.0, 0.5)):  # 1.5 x 2 + 0.5 = 3.5
        scale.inputs[k].default_value = x
    tree.links.new(scale.outputs[0], emission.inputs["Strength"])


def _rgb_spot():
    """RGB into Color, and Light Falloff's Quadratic output into Strength: Cycles' Quadratic is its Strength
    input unchanged (2.0 here), the inverse-square law being the light's own."""
    spot = scenes.add_light('SPOT', (-0.4, 0.0, 2.0), energy=300.0, spot_size=math.radians(60), spot_blend=0.2,
                            shadow_soft_size=0.0)
    tree, emission = _tree(spot.data)
    rgb = tree.nodes.new("ShaderNodeRGB")
    rgb.outputs[0].default_value = (0.9, 0.35, 0.1, 1.0)
    tree.links.new(rgb.outputs[0], emission.inputs["Color"])
    falloff = tree.nodes.new("ShaderNodeLightFalloff")
    falloff.inputs["Strength"].default_value = 2.0
    tree.links.new(falloff.outputs["Quadratic"], emission.inputs["Strength"])


def _strong_sun():
    """The Emission's own Strength (unlinked, 2.5) times the sun's 1.5 W/m^2, the colour a Mix node's."""
    sun = scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(30), 0, math.radians(20)), energy=1.5,
                           angle=math.radians(3))
    tree, emission = _tree(sun.data)
    emission.inputs["Strength"].default_value = 2.5
    mix = tree.nodes.new("ShaderNodeMix")
    mix.data_type = 'RGBA'
    mix.blend_type = 'MULTIPLY'
    mix.inputs["Factor"].default_value = 0.7
    mix.inputs["A"].default_value = (1.0, 0.6, 0.3, 1.0)
    mix.inputs["B"].default_value = (0.4, 0.9, 1.0, 1.0)
    tree.links.new(mix.outputs["Result"], emission.inputs["Color"])


def _mixed_shaders_point():
    """Mix Shader (Fac 0.3 from a Value node) of an Emission coloured by a Color Ramp and an Add Shader of an
    Emission (Strength 2) and a Diffuse BSDF, which emits nothing on a light (Cycles reads only emission)."""
    lamp = scenes.add_light('POINT', (-0.2, 0.3, 1.4), energy=60.0, shadow_soft_size=0.1)
    tree, first = _tree(lamp.data)
    output = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputLight")
    ramp = tree.nodes.new("ShaderNodeValToRGB")
    ramp.inputs["Fac"].default_value = 0.4
    ramp.color_ramp.elements[0].color = (1.0, 0.2, 0.05, 1.0)
    ramp.color_ramp.elements[1].color = (0.1, 0.4, 1.0, 1.0)
    tree.links.new(ramp.outputs["Color"], first.inputs["Color"])
    second = tree.nodes.new("ShaderNodeEmission")
    second.inputs["Strength"].default_value = 2.0
    second.inputs["Color"].default_value = (0.3, 1.0, 0.5, 1.0)
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    add = tree.nodes.new("ShaderNodeAddShader")
    tree.links.new(second.outputs[0], add.inputs[0])
    tree.links.new(diffuse.outputs[0], add.inputs[1])
    fac = tree.nodes.new("ShaderNodeValue")
    fac.outputs[0].default_value = 0.3
    mix = tree.nodes.new("ShaderNodeMixShader")
    tree.links.new(fac.outputs[0], mix.inputs["Fac"])
    tree.links.new(first.outputs[0], mix.inputs[1])
    tree.links.new(add.outputs[0], mix.inputs[2])
    tree.links.new(mix.outputs[0], output.inputs["Surface"])


LIGHTS = {"point light with a Blackbody colour": _blackbody_point,
          "area light with a Math strength": _math_area,
          "spot light with an RGB colour and Light Falloff": _rgb_spot,
          "sun with an Emission strength and a Mix colour": _strong_sun,
          "point light with mixed and added shaders": _mixed_shaders_point}


@pytest.mark.parametrize("label", LIGHTS)
def test_light_node_tree_matches_cycles(fresh, label):
    scene = scenes.empty_scene(40, 40)
    _floor()
    LIGHTS[label]()
    scenes.add_camera((0, 0, 6), (0, 0, 0), lens=30.0)
    renders = [scenes.render(scene, e, 256, seed, bounces=0) for e in ("CLRT", "CYCLES") for seed in (1, 2)]
    compare.compare(*renders, label)


def _export(bpy):
    from addon.engine import CLRTRenderEngine
    scene = bpy.context.scene
    scenes.configure(scene, "CLRT", 1, bounces=0)
    scene.render.resolution_x = scene.render.resolution_y = 8
    bpy.ops.render.render()
    return CLRTRenderEngine.last_export


def test_a_tree_reading_the_shading_point_warns_once(fresh):
    """Light Falloff's Linear output (the distance to the light) into Strength, a Noise Texture at its default
    coordinates into Color, the light used by two objects: one warning per node, naming the node and the light;
    the inputs those nodes feed keep their own values (Strength 4, Color the Emission's own), so the light's
    record is its colour x power x 4 x that colour."""
    import bpy
    import numpy as np
    _floor()
    lamp = scenes.add_light('POINT', (0, 0, 1.5), energy=50.0, color=(1.0, 0.5, 0.25))
    tree, emission = _tree(lamp.data)
    emission.inputs["Strength"].default_value = 4.0
    emission.inputs["Color"].default_value = (0.2, 0.4, 0.8, 1.0)
    falloff = tree.nodes.new("ShaderNodeLightFalloff")
    tree.links.new(falloff.outputs["Linear"], emission.inputs["Strength"])
    noise = tree.nodes.new("ShaderNodeTexNoise")
    tree.links.new(noise.outputs["Color"], emission.inputs["Color"])
    twin = lamp.copy()  # a second object sharing the light datablock
    twin.location = (1, 0, 1.5)
    bpy.context.scene.collection.objects.link(twin)
    scenes.add_camera((0, 0, 6), (0, 0, 0), lens=30.0)
    arrays, stats = _export(bpy)
    for node in (falloff, noise):
        said = [w for w in stats.warnings if repr(node.name) in w]
        assert len(said) == 1 and repr(lamp.data.name) in said[0], stats.warnings
    assert "distance" in next(w for w in stats.warnings if repr(falloff.name) in w)
    assert "shading point" in next(w for w in stats.warnings if repr(noise.name) in w)
    want = np.array([1.0, 0.5, 0.25]) * 50.0 / (4 * math.pi) * 4.0 * np.array([0.2, 0.4, 0.8])
    assert len(arrays.lights) == 2
    for rec in arrays.lights:
        np.testing.assert_allclose(rec["color"][:3], want, rtol=1e-6)


def test_a_tree_that_emits_nothing_leaves_the_light_out(fresh):
    """Emission Strength 0 (through a Value node), a black Emission colour, a Light Output with nothing linked:
    no light in CLRT's table, and Cycles renders all three black."""
    import bpy
    import numpy as np
    _floor()
    dark = scenes.add_light('POINT', (0, 0, 1.5), energy=100.0)
    tree, emission = _tree(dark.data)
    zero = tree.nodes.new("ShaderNodeValue")
    zero.outputs[0].default_value = 0.0
    tree.links.new(zero.outputs[0], emission.inputs["Strength"])
    black = scenes.add_light('AREA', (0.5, 0, 1.0), energy=50.0, size=0.5)
    _, emission = _tree(black.data)
    emission.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    unlinked = scenes.add_light('SUN', (0, 0, 3), energy=3.0)  # nothing into the Light Output's Surface
    tree, _ = _tree(unlinked.data)
    output = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputLight")
    tree.links.remove(output.inputs["Surface"].links[0])
    scenes.add_camera((0, 0, 6), (0, 0, 0), lens=30.0)
    arrays, stats = _export(bpy)
    assert len(arrays.lights) == 0 and stats.lights == 0
    scene = bpy.context.scene
    cycles = scenes.render(scene, "CYCLES", 16, 1, bounces=0)["Combined"][..., :3]
    clrt = scenes.render(scene, "CLRT", 16, 1, bounces=0)["Combined"][..., :3]
    assert float(np.abs(cycles).max()) == 0.0 and float(np.abs(clrt).max()) == 0.0


def test_an_unchanged_tree_is_evaluated_once(fresh):
    """Three exports (frames) of a Blackbody light run the device once; an edited temperature runs it again."""
    import bpy
    from addon.core import constant_programs
    _floor()
    _blackbody_point()
    scenes.add_camera((0, 0, 6), (0, 0, 0), lens=30.0)
    constant_programs.clear_cache()
    before = constant_programs.runs
    first = [_export(bpy)[0].lights["color"].copy() for _ in range(3)]
    assert constant_programs.runs == before + 1
    assert all((c == first[0]).all() for c in first)
    lamp = next(o for o in bpy.context.scene.objects if o.type == 'LIGHT')
    next(n for n in lamp.data.node_tree.nodes if n.bl_idname == "ShaderNodeBlackbody").inputs[0].default_value = 5000
    edited = _export(bpy)[0].lights["color"]
    assert constant_programs.runs == before + 2 and not (edited == first[0]).all()


def test_a_device_that_cannot_run_the_tree_leaves_the_light_its_own_colour(fresh):
    """No OpenCL device for the light's program: a warning naming the light, and its plain colour x power."""
    import bpy
    import numpy as np
    from addon import export
    from addon.core import constant_programs
    from addon.core.errors import DeviceError
    _floor()
    _blackbody_point()
    scenes.add_camera((0, 0, 6), (0, 0, 0), lens=30.0)
    constant_programs.clear_cache()

    def no_device():
        raise DeviceError("no OpenCL device (test)")

    arrays, stats = export.export_scene(bpy.context.evaluated_depsgraph_get(), light_device=no_device)
    lamp = next(o for o in bpy.context.scene.objects if o.type == 'LIGHT').data
    said = [w for w in stats.warnings if repr(lamp.name) in w]
    assert len(said) == 1 and "no OpenCL device (test)" in said[0], stats.warnings
    np.testing.assert_allclose(arrays.lights["color"][0, :3], np.array(lamp.color[:3]) * lamp.energy / (4 * math.pi),
                               rtol=1e-6)
