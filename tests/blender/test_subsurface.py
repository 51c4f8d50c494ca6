"""Subsurface scattering (kernels/subsurface.cl) against Cycles (issue #24): the random walk inside a thick and a
thin object, over both random-walk methods, two base colours, radii, scales and an anisotropy.

- a thick object: a smooth UV sphere of radius 1 (its mean free paths 0.016 to 0.2 of its radius), lit by a sun
  from the upper left and a dim white world, seen from above;
- a thin object: a slab 0.1 thick (a cube scaled to 3 x 3 x 0.1 by its object transform, so the walk runs in an
  instance's space), lit only from behind by a sun 20 degrees off its axis and from the front by the dim world:
  what the camera sees is mostly light that crossed the slab (mean free paths of 0.04 to 0.16 of its thickness);
- the Subsurface Scattering node on the sphere (no specular layer, the entry at the node's IOR and Roughness);
- Subsurface Weight 0.5 on the slab: half the diffuse base walks, half stays an opaque diffuse reflector (the
  choice between the walk and the BSDF with 1 - w of its diffuse base).

Each scene: 32x32 pixels, 32 samples, seeds 1 and 2 in both engines, compared by compare.py (the image, its
quadrants and 8-32 pixel blocks within 5 sigma of both engines' measured noise plus 1%, CLRT's noise within 1.5x
the ratio measured in MEASURED_NOISE_RATIO). Measured (PoCL, bpy 5.0.1): the image means agree within 1.3% per
channel in every case (within 0.6% at 64 samples, the slabs within 0.2% at 128 samples and seeds 3, 4; the issue
asks 3%), the largest excess over a bound 0.35.
Before the walk existed CLRT rendered Subsurface Weight 1 as the opaque diffuse base: the back-lit slab showed
only the world it reflects (about 0.15) where Cycles' is 0.5-0.7."""

import math

import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SIZE = 32
SAMPLES = 32
BOUNCES = 8

# label: (shape, base colour, radius, scale, method, anisotropy[, Subsurface Weight: 1])
CASES = {
    "sphere random walk": ("sphere", (0.8, 0.5, 0.3), (1.0, 1.0, 1.0), 0.2, "RANDOM_WALK", 0.0),
    "sphere skin anisotropic": ("sphere", (0.9, 0.7, 0.6), (1.0, 0.5, 0.25), 0.5, "RANDOM_WALK_SKIN", 0.6),
    "slab random walk": ("slab", (0.8, 0.5, 0.3), (1.0, 1.0, 1.0), 1.0, "RANDOM_WALK", 0.0),
    "slab skin": ("slab", (0.9, 0.9, 0.9), (1.0, 0.5, 0.25), 2.0, "RANDOM_WALK_SKIN", 0.0),
    "sphere subsurface node": ("node", (0.7, 0.6, 0.9), (1.0, 0.6, 0.3), 0.3, "RANDOM_WALK", 0.0),
    "slab half subsurface": ("slab", (0.8, 0.5, 0.3), (1.0, 1.0, 1.0), 1.0, "RANDOM_WALK", 0.0, 0.5),
}


def subsurface_scene(shape, base, radius, scale, method, anisotropy, weight=1.0):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    background = scene.world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (1, 1, 1, 1)
    background.inputs["Strength"].default_value = 0.2
    mat, nodes, links, out = scenes.blank_material("Subsurface")
    if shape == "node":
        node = nodes.new("ShaderNodeSubsurfaceScattering")
        node.falloff = method
        node.inputs["Color"].default_value = (*base, 1)
        node.inputs["Radius"].default_value = radius
        node.inputs["Scale"].default_value = scale
        node.inputs["IOR"].default_value = 1.4
        node.inputs["Roughness"].default_value = 0.6
    else:
        node = nodes.new("ShaderNodeBsdfPrincipled")
        node.subsurface_method = method
        node.inputs["Base Color"].default_value = (*base, 1)
        node.inputs["Roughness"].default_value = 0.5
        node.inputs["Subsurface Weight"].default_value = weight
        node.inputs["Subsurface Radius"].default_value = radius
        node.inputs["Subsurface Scale"].default_value = scale
        node.inputs["Subsurface Anisotropy"].default_value = anisotropy
    links.new(node.outputs[0], out.inputs["Surface"])
    if shape == "slab":
        bpy.ops.mesh.primitive_cube_add(size=1.0)
        obj = bpy.context.object
        obj.scale = (3.0, 3.0, 0.1)
        obj.data.materials.append(mat)
        scenes.add_light('SUN', (0, 0, -3), rotation=(math.pi - math.radians(20), 0, 0), energy=3.0, angle=0.0)
        scenes.add_camera((0, 0, 5), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    else:
        bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=1.0)
        obj = bpy.context.object
        obj.data.shade_smooth()
        obj.data.materials.append(mat)
        scenes.add_light('SUN', (0, 0, 3), rotation=(math.radians(40), 0, math.radians(30)), energy=3.0, angle=0.0)
        scenes.add_camera((0, 0, 5), (0, 0, 0), kind='ORTHO', ortho_scale=2.2)
    return scene


@pytest.mark.parametrize("label", list(CASES))
def test_subsurface_matches_cycles(fresh, label):
    scene = subsurface_scene(*CASES[label])
    renders = [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=BOUNCES)
               for engine in ("CLRT", "CYCLES") for seed in (1, 2)]
    report = compare.compare(*renders, f"subsurface {label}")
    assert abs(report["rel_mean_diff"]).max() < 0.03  # the bound on the means; compare.py holds 1%


def test_procedural_subsurface_inputs_render_as_their_constants(fresh):
    """Subsurface Weight and Scale computed by a shader program (Value nodes linked into them, the sockets' own
    values set to what would differ: weight 0, scale 5) render the image of the same constants: the program's
    values reach the walk (svm_apply_surface) and switch the subsurface build on (SceneArrays.has_subsurface).
    Measured: the same means to the last bit (same numbers drawn); allowed 1e-4 relative."""
    import bpy
    import numpy as np
    scene = subsurface_scene(*CASES["sphere random walk"])
    constant = scenes.render(scene, 'CLRT', 8, seed=1, bounces=BOUNCES)["Combined"][..., :3].mean(axis=(0, 1))
    mat = bpy.data.materials["Subsurface"]
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    node = next(n for n in nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    for name, value, own in (("Subsurface Weight", 1.0, 0.0), ("Subsurface Scale", 0.2, 5.0)):
        source = nodes.new("ShaderNodeValue")
        source.outputs[0].default_value = value
        links.new(source.outputs[0], node.inputs[name])
        node.inputs[name].default_value = own
    procedural = scenes.render(scene, 'CLRT', 8, seed=1, bounces=BOUNCES)["Combined"][..., :3].mean(axis=(0, 1))
    np.testing.assert_allclose(procedural, constant, rtol=1e-4)


def test_export_reads_the_subsurface_inputs_and_names_christensen_burley(fresh):
    """The Principled BSDF's Subsurface inputs become the closure's fields with no warning for the random walks;
    Christensen-Burley is named once and exported as Random Walk (Skin), and so is a Radius with a zero channel; the Subsurface Scattering node becomes a
    closure of Subsurface Weight 1 without a specular layer whose GGX alpha is its Roughness (roughness sqrt)."""
    from .test_materials import convert
    mat, nodes, links, out = scenes.blank_material("Principled SSS")
    node = nodes.new("ShaderNodeBsdfPrincipled")
    node.subsurface_method = "RANDOM_WALK_SKIN"
    for name, value in (("Subsurface Weight", 0.7), ("Subsurface Radius", (0.5, 0.25, 0.125)),
                        ("Subsurface Scale", 0.3), ("Subsurface IOR", 1.3), ("Subsurface Anisotropy", 0.4)):
        node.inputs[name].default_value = value
    links.new(node.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    (c,) = surface.closures
    assert warnings == []
    assert (c.subsurface_weight, c.subsurface_method) == (pytest.approx(0.7), "random_walk_skin")
    assert c.subsurface_radius == pytest.approx((0.5, 0.25, 0.125))
    assert (c.subsurface_scale, c.subsurface_ior, c.subsurface_anisotropy) == pytest.approx((0.3, 1.3, 0.4))
    node.subsurface_method = "BURLEY"
    surface, warnings, _ = convert(mat)
    assert surface.closures[0].subsurface_method == "random_walk_skin"
    assert len(warnings) == 1 and "Christensen-Burley" in warnings[0]
    node.subsurface_method = "RANDOM_WALK"
    node.inputs["Subsurface Radius"].default_value = (1.0, 0.0, 0.5)  # Cycles: G diffuse; CLRT: all channels
    _, warnings, _ = convert(mat)
    assert len(warnings) == 1 and "Radius channel of 0" in warnings[0]

    mat, nodes, links, out = scenes.blank_material("SSS node")
    node = nodes.new("ShaderNodeSubsurfaceScattering")
    node.inputs["Color"].default_value = (0.6, 0.5, 0.4, 1)
    node.inputs["Roughness"].default_value = 0.25
    node.inputs["IOR"].default_value = 1.35
    links.new(node.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    (c,) = surface.closures
    assert warnings == []
    assert (c.subsurface_weight, c.specular_ior_level, c.roughness) == pytest.approx((1.0, 0.0, 0.5))
    assert (c.ior, c.subsurface_ior) == pytest.approx((1.35, 1.35))
    assert c.base_color == pytest.approx((0.6, 0.5, 0.4))
