"""Whole materials with procedural textures against Cycles (compare.py's bounds): a Principled sphere whose Base
Color and Roughness come from a Noise Texture, and one whose Base Color is a Color Ramp of a Voronoi distance.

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


def test_texture_mapping_other_than_identity_is_named(fresh, bpy_clrt):
    """Cycles applies a texture node's own Texture Mapping; CLRT does not yet, so it warns naming the node and
    renders the input's own value instead of a wrong texture."""
    mat = noise_principled()
    noise = next(n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeTexNoise")
    noise.texture_mapping.scale = (2.0, 1.0, 1.0)
    surface, warnings, _ = convert(mat)
    assert any("Texture Mapping" in w and noise.name in w for w in warnings), warnings
    assert surface.program is None or "base_color" not in surface.program.bindings.get(0, {})


def test_noise_principled_matches_cycles(fresh, bpy_clrt):
    """512 samples, two seeds per engine; compare.py's bounds and the sphere's mean per channel.

    Measured (PoCL, bpy 5.0.1): image mean -0.37% (R, G, B), worst quadrant 0.70 of its bound at the default 1%; the worst 8x8
    block, on the sphere's rim, 2.9% below Cycles (hence local_systematic 3%, RIM); noise ratio 0.99."""
    compare_sphere(bpy_clrt, sphere_on_floor(noise_principled), 512, "Noise Principled (texture program)",
                   local_systematic=0.03, reason=RIM)


def test_ramped_voronoi_matches_cycles(fresh, bpy_clrt):
    """512 samples, two seeds per engine; compare.py's bounds and the sphere's mean per channel.

    Measured (PoCL, bpy 5.0.1): image mean -0.31% / -0.13% / -0.27%, worst quadrant 0.58 of its bound at 1%; the worst
    8x8 block, on the rim, 2.5% below Cycles (RIM); noise ratio 1.03."""
    compare_sphere(bpy_clrt, sphere_on_floor(ramped_voronoi), 512, "Ramped Voronoi (texture program)",
                   local_systematic=0.03, reason=RIM)
