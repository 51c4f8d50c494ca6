"""Whole materials with procedural textures against Cycles (compare.py's bounds): a Principled sphere whose Base
Color and Roughness come from a Noise Texture, one whose Base Color is a Color Ramp of a Voronoi distance, a
plane bumped by a Noise height, and a world whose colour is a Noise Texture.

The textures themselves are held to Cycles pixel by pixel in tests/blender/test_svm_textures.py; here they meet
the rest of the chain: Generated coordinates of a real mesh (the unlinked Vector), conversions into closure
inputs, the Color Ramp, shading and light transport."""

import pytest

from .test_materials import compare_sphere, convert, empty_material, shader_node, sphere_on_floor

pytestmark = pytest.mark.blender


def noise_principled():
    """Principled: Base Color = Noise Color (3D fBm, scale 4, detail 3), Roughness = Noise Fac."""
    mat, nodes, links, out = empty_material("Noise Principled")
    bsdf = shader_node(nodes, "ShaderNodeBsdfPrincipled")
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    noise = nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 4.0
    noise.inputs["Detail"].default_value = 3.0
    noise.inputs["Roughness"].default_value = 0.55
    links.new(noise.outputs["Color"], bsdf.inputs["Base Color"])
    links.new(noise.outputs["Fac"], bsdf.inputs["Roughness"])
    return mat


def ramped_voronoi():
    """Principled (roughness 0.5): Base Color = a three-stop Color Ramp of Voronoi F1's Distance (3D, scale 6)."""
    mat, nodes, links, out = empty_material("Ramped Voronoi")
    bsdf = shader_node(nodes, "ShaderNodeBsdfPrincipled", Roughness=0.5)
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    voronoi = nodes.new("ShaderNodeTexVoronoi")
    voronoi.inputs["Scale"].default_value = 6.0
    ramp = nodes.new("ShaderNodeValToRGB")
    stops = ramp.color_ramp.elements
    stops[0].position, stops[0].color = 0.1, (0.9, 0.7, 0.1, 1)
    stops[1].position, stops[1].color = 0.7, (0.05, 0.1, 0.6, 1)
    mid = stops.new(0.35)
    mid.color = (0.8, 0.15, 0.1, 1)
    links.new(voronoi.outputs["Distance"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


RIM = ("the sphere's silhouette against the grey world reads 10-18% darker in CLRT on a 1-pixel rim at its top "
       "right (R/B), as the rough dielectric spheres of test_principled.py do with constant inputs: one 8x8 block "
       "there is 2-3% off; inside the rim the pixels agree within about 1%; measured, not yet explained")


@pytest.mark.parametrize("make", [noise_principled, ramped_voronoi])
def test_texture_material_compiles_without_warning(fresh, bpy_clrt, make):
    surface, warnings, _ = convert(make())
    assert warnings == []
    assert surface.program is not None and "base_color" in surface.program.bindings[0]
    surface.program.validate()


def test_texture_mapping_compiles(fresh, bpy_clrt):
    """A node's own Texture Mapping (scale, then also remapped axes) compiles into the program without a warning
    (tests/blender/test_svm_textures.py renders every mapping type against Cycles)."""
    mat = noise_principled()
    noise = next(n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeTexNoise")
    noise.texture_mapping.scale = (2.0, 1.0, 1.0)
    surface, warnings, _ = convert(mat)
    assert warnings == [] and "base_color" in surface.program.bindings[0]
    records = len(surface.program.records)
    noise.texture_mapping.mapping_x = 'Y'
    surface, warnings, _ = convert(mat)
    assert warnings == [] and len(surface.program.records) > records  # the remap's instructions


def test_noise_principled_matches_cycles(fresh, bpy_clrt):
    """512 samples, two seeds per engine; compare.py's bounds and the sphere's mean per channel.

    Measured (PoCL, bpy 5.0.1): image mean -0.37% (R, G, B), worst quadrant 0.70 of its bound at the default
    1%; the worst 8x8 block, on the sphere's rim, 2.9% below Cycles (hence local_systematic 3%, RIM); noise ratio
    0.99."""
    compare_sphere(bpy_clrt, sphere_on_floor(noise_principled), 512, "Noise Principled (texture program)",
                   local_systematic=0.03, reason=RIM)


def test_ramped_voronoi_matches_cycles(fresh, bpy_clrt):
    """512 samples, two seeds per engine; compare.py's bounds and the sphere's mean per channel.

    Measured (PoCL, bpy 5.0.1): image mean -0.31% / -0.13% / -0.27%, worst quadrant 0.58 of its bound at 1%; the worst
    8x8 block, on the rim, 2.5% below Cycles (RIM); noise ratio 1.03."""
    compare_sphere(bpy_clrt, sphere_on_floor(ramped_voronoi), 512, "Ramped Voronoi (texture program)",
                   local_systematic=0.03, reason=RIM)


def noise_bumped_plane(sun_tilt=55):
    """A diffuse plane seen from above whose normal is Bump (strength 1, distance 0.1) of a Noise Fac (3D fBm,
    scale 3, detail 2, Object coordinates), under a sun 35 degrees above the horizon."""
    import math

    from . import scenes
    scene = scenes.empty_scene(64, 64)
    mat, nodes, links, out = empty_material("Noise Bump")
    bsdf = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.7, 0.7, 0.7))
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    noise = nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 3.0
    noise.inputs["Detail"].default_value = 2.0
    links.new(coords.outputs["Object"], noise.inputs["Vector"])
    bump = nodes.new("ShaderNodeBump")
    bump.inputs["Strength"].default_value = 1.0
    bump.inputs["Distance"].default_value = 0.1
    links.new(noise.outputs["Fac"], bump.inputs["Height"])
    links.new(bump.outputs[0], bsdf.inputs["Normal"])
    v, f = scenes.quad(4.0)
    scenes.mesh_object("Plane", v, f, mat)
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(sun_tilt), 0, math.radians(30)), energy=4.0,
                     angle=0.01)
    scenes.add_camera((0, 0, 5), (0, 0, 0), lens=50.0)
    return scene


def test_noise_bump_matches_cycles(fresh, bpy_clrt):
    """Bump of a Noise height: the program evaluates the Noise at the shading point and at two points a pixel's
    step away (Generated/Object coordinates moved by Bump's offsets), 128 samples, compare.py's bounds.

    Measured (PoCL, bpy 5.0.1): image mean -0.01%, worst 8x8 block 0.25 of its bound (0.28% off); noise ratio
    0.79."""
    import numpy as np

    from . import compare, scenes
    from .test_principled import render_clrt
    scene = noise_bumped_plane()
    clrt = [render_clrt(bpy_clrt, scene, 128, seed, 2)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 128, seed, bounces=2) for seed in (1, 2)]
    image = cycles[0]["Combined"][..., 0]
    assert np.std(image) > 0.05 * np.mean(image)  # the bumps show
    compare.compare(*clrt, *cycles, "Noise bump (texture program)")


def test_noise_world_matches_cycles(fresh, bpy_clrt):
    """A world whose Background Color is a Noise Texture's Color (3D fBm, scale 3, detail 3; the unlinked Vector
    is the world's Generated coordinates, the direction), strength 1: the camera sees the noise sky, and it
    lights a grey sphere on a grey floor (no lights), 256 samples, compare.py's bounds.

    Measured (PoCL, bpy 5.0.1): image mean within 0.01% per channel, worst 8x8 block 0.19 of its bound (0.45%
    off); noise ratio 0.62."""
    import bpy

    from . import compare, scenes
    from .test_principled import render_clrt
    scene = scenes.empty_scene(64, 48)
    nodes, links = scene.world.node_tree.nodes, scene.world.node_tree.links
    background = nodes["Background"]
    background.inputs["Strength"].default_value = 1.0
    noise = nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 3.0
    noise.inputs["Detail"].default_value = 3.0
    links.new(noise.outputs["Color"], background.inputs["Color"])
    v, f = scenes.quad(12.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.5, 0.5, 0.5)))
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, radius=0.6, location=(0, 0, 0.6))
    sphere = bpy.context.object
    sphere.data.shade_smooth()
    sphere.data.materials.append(scenes.material("Grey", (0.7, 0.7, 0.7)))
    scenes.add_camera((0, -3.6, 1.4), (-0.3, 0.0, 1.2), lens=35.0)
    clrt = [render_clrt(bpy_clrt, scene, 256, seed, 4)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 256, seed, bounces=4) for seed in (1, 2)]
    sky = cycles[0]["Combined"][:12, :, :3]  # the top rows see the world
    assert sky.std(axis=(0, 1)).min() > 0.03  # the noise shows in every channel: not a flat sky
    compare.compare(*clrt, *cycles, "Noise world (texture program)")
