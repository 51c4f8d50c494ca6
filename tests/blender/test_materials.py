"""Material node trees -> closures: the export against the node values each test sets, and CLRT against Cycles
for the shader setups (Mix, Add, Principled Alpha, glass, coat).

Both sides use the GGX distribution wherever a node has one (Multiscatter GGX is compared in
test_multiscatter.py), Filter Glossy 0 (Cycles' default 1 blurs
glossy paths after a diffuse bounce) and the same bounce limits.
"""

import math

import numpy as np
import pytest

from . import compare, scenes
from .test_principled import render_clrt

pytestmark = pytest.mark.blender


# --- building node trees -----------------------------------------------------------------------------------------
def empty_material(name):
    """A material whose tree holds only its Material Output; returns (material, nodes, links, output)."""
    import bpy
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    for n in list(nodes):
        if n.bl_idname != "ShaderNodeOutputMaterial":
            nodes.remove(n)
    return mat, nodes, links, nodes["Material Output"]


def shader_node(nodes, kind, distribution="GGX", **inputs):
    node = nodes.new(kind)
    if hasattr(node, "distribution"):
        node.distribution = distribution
    for name, value in inputs.items():
        name = name.replace("_", " ")
        socket = node.inputs[name]
        socket.default_value = (*value, 1.0) if socket.type == "RGBA" else value
    return node


def mix(nodes, links, fac, first, second):
    node = nodes.new("ShaderNodeMixShader")
    node.inputs[0].default_value = fac
    links.new(first.outputs[0], node.inputs[1])
    links.new(second.outputs[0], node.inputs[2])
    return node


def image(name, values):
    """A tiny float image (no colour management), so TextureTable reads back exactly these RGBA values."""
    import bpy
    img = bpy.data.images.new(name, 2, 2, alpha=True, float_buffer=True)
    img.pixels.foreach_set(np.tile(np.asarray(values, np.float32), 4))
    return img


def image_node(nodes, img):
    node = nodes.new("ShaderNodeTexImage")
    node.image = img
    return node


def convert(mat):
    """(MaterialSurface, warnings) of one material through a MaterialTable with a texture table."""
    from addon.export import materials, textures
    warnings = []
    texture_table = textures.TextureTable(warnings.append)
    table = materials.MaterialTable(warnings.append, texture_table)
    index = table.index(mat)
    return table.surfaces[index], warnings, texture_table


def bsdfs(surface):
    return [c for c in surface.closures if c.kind != "transparent"]


# --- export ------------------------------------------------------------------------------------------------------
def test_mix_shader_weights_follow_the_factor(fresh, bpy_clrt):
    """Mix Fac 0.3 of Diffuse and Glossy -> weights 0.7 and 0.3 with each node's own colour and roughness; a Mix
    nested inside another multiplies the factors down the tree."""
    mat, nodes, links, out = empty_material("Mix")
    diffuse = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.2, 0.4, 0.6))
    glossy = shader_node(nodes, "ShaderNodeBsdfGlossy", Color=(0.9, 0.8, 0.7), Roughness=0.35)
    links.new(mix(nodes, links, 0.3, diffuse, glossy).outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    assert warnings == []
    d, g = surface.closures
    assert d.weight == pytest.approx(0.7) and g.weight == pytest.approx(0.3)
    np.testing.assert_allclose(d.base_color, [0.2, 0.4, 0.6], rtol=1e-6)
    assert d.metallic == 0.0 and d.specular_ior_level == 0.0  # Lambertian: no specular layer
    np.testing.assert_allclose(g.base_color, [0.9, 0.8, 0.7], rtol=1e-6)
    assert g.kind == "glossy" and g.metallic == 1.0 and g.roughness == pytest.approx(0.35)
    # The Denoising Albedo colour is the weight-averaged base colour.
    np.testing.assert_allclose(surface.albedo, 0.7 * np.array([0.2, 0.4, 0.6]) + 0.3 * np.array([0.9, 0.8, 0.7]),
                               rtol=1e-6)

    nested, nodes, links, out = empty_material("Nested")
    a = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(1, 0, 0))
    b = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0, 1, 0))
    c = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0, 0, 1))
    inner = mix(nodes, links, 0.6, a, b)
    links.new(mix(nodes, links, 0.25, inner, c).outputs[0], out.inputs["Surface"])
    surface, _, _ = convert(nested)
    weights = {tuple(np.round(cl.base_color, 3)): cl.weight for cl in surface.closures}
    assert weights[(1, 0, 0)] == pytest.approx(0.75 * 0.4)
    assert weights[(0, 1, 0)] == pytest.approx(0.75 * 0.6)
    assert weights[(0, 0, 1)] == pytest.approx(0.25)


def test_add_shader_keeps_both_weights_and_emission_is_summed(fresh, bpy_clrt):
    """Add(Diffuse, Emission) -> one closure of weight 1 and the emission Color x Strength; under a Mix of
    factor 0.4 both are scaled by 0.4; a Reroute between nodes changes nothing."""
    mat, nodes, links, out = empty_material("Add")
    diffuse = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.5, 0.5, 0.5))
    emission = shader_node(nodes, "ShaderNodeEmission", Color=(1.0, 0.5, 0.25), Strength=3.0)
    add = nodes.new("ShaderNodeAddShader")
    links.new(diffuse.outputs[0], add.inputs[0])
    reroute = nodes.new("NodeReroute")
    links.new(emission.outputs[0], reroute.inputs[0])
    links.new(reroute.outputs[0], add.inputs[1])
    transparent = shader_node(nodes, "ShaderNodeBsdfTransparent")
    top = nodes.new("ShaderNodeMixShader")
    top.inputs[0].default_value = 0.4
    links.new(transparent.outputs[0], top.inputs[1])
    links.new(add.outputs[0], top.inputs[2])
    links.new(top.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    assert warnings == []
    kinds = {c.kind: c.weight for c in surface.closures}
    assert kinds == {"transparent": pytest.approx(0.6), "bsdf": pytest.approx(0.4)}
    np.testing.assert_allclose(surface.emission, 0.4 * 3.0 * np.array([1.0, 0.5, 0.25]), rtol=1e-6)


def test_principled_inputs_become_one_closure(fresh, bpy_clrt):
    """Every Principled input CLRT renders lands in the closure with the value set on the node."""
    mat, nodes, links, out = empty_material("Principled")
    node = shader_node(nodes, "ShaderNodeBsdfPrincipled", Base_Color=(0.9, 0.7, 0.5), Metallic=0.25,
                       Roughness=0.4, IOR=1.33, Specular_IOR_Level=0.7, Specular_Tint=(0.9, 1.0, 0.8),
                       Transmission_Weight=0.6, Coat_Weight=0.8, Coat_Roughness=0.15, Coat_IOR=1.6,
                       Emission_Color=(1.0, 0.9, 0.8), Emission_Strength=2.5)
    links.new(node.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    assert warnings == []
    (c,) = surface.closures
    np.testing.assert_allclose(c.base_color, [0.9, 0.7, 0.5], rtol=1e-6)
    np.testing.assert_allclose(c.specular_tint, [0.9, 1.0, 0.8], rtol=1e-6)
    for name, expected in (("metallic", 0.25), ("roughness", 0.4), ("ior", 1.33), ("specular_ior_level", 0.7),
                           ("transmission", 0.6), ("coat_weight", 0.8), ("coat_roughness", 0.15),
                           ("coat_ior", 1.6), ("weight", 1.0)):
        assert getattr(c, name) == pytest.approx(expected), name
    np.testing.assert_allclose(surface.emission, 2.5 * np.array([1.0, 0.9, 0.8]), rtol=1e-6)


def test_principled_alpha_splits_into_surface_and_transparent(fresh, bpy_clrt):
    """Alpha 0.35 -> the BSDF at weight 0.35 and a transparent closure at 0.65; the emission is scaled by alpha
    as Cycles does. A textured Alpha gives both closures the same texture, the transparent one inverted."""
    mat, nodes, links, out = empty_material("Alpha")
    node = shader_node(nodes, "ShaderNodeBsdfPrincipled", Alpha=0.35, Emission_Color=(1, 1, 1),
                       Emission_Strength=2.0)
    links.new(node.outputs[0], out.inputs["Surface"])
    surface, _, _ = convert(mat)
    kinds = {c.kind: c for c in surface.closures}
    assert kinds["bsdf"].weight == pytest.approx(0.35) and kinds["transparent"].weight == pytest.approx(0.65)
    np.testing.assert_allclose(surface.emission, [0.7, 0.7, 0.7], rtol=1e-6)

    textured, nodes, links, out = empty_material("Alpha texture")
    node = shader_node(nodes, "ShaderNodeBsdfPrincipled")
    tex = image_node(nodes, image("Mask", (0.1, 0.2, 0.3, 0.5)))
    links.new(tex.outputs["Alpha"], node.inputs["Alpha"])
    links.new(node.outputs[0], out.inputs["Surface"])
    surface, warnings, table = convert(textured)
    assert warnings == [] or all("Multiscatter" in w for w in warnings), warnings
    kinds = {c.kind: c for c in surface.closures}
    assert kinds["bsdf"].weight_texture == kinds["transparent"].weight_texture
    ref = kinds["bsdf"].weight_texture
    assert ref.alpha and table.textures[ref.index].name == "Mask"
    assert not kinds["bsdf"].weight_invert and kinds["transparent"].weight_invert
    assert kinds["bsdf"].weight == 1.0 and kinds["transparent"].weight == 1.0


def test_textured_mix_factor_and_textured_inputs(fresh, bpy_clrt):
    """A Mix Fac from an Image Texture's Color -> the texture on both sides' weights, inverted for the first;
    Base Color / Roughness / Metallic from textures and a tangent-space Normal Map land in their closure slots.
    A second textured factor below the first is not representable: it warns and uses its own value."""
    mat, nodes, links, out = empty_material("Textured")
    mask = image_node(nodes, image("Mask", (0.3, 0.3, 0.3, 1.0)))
    colour = image_node(nodes, image("Colour", (0.2, 0.5, 0.1, 1.0)))
    normal = image_node(nodes, image("Normal", (0.5, 0.5, 1.0, 1.0)))
    principled = shader_node(nodes, "ShaderNodeBsdfPrincipled", Metallic=1.0)
    links.new(colour.outputs["Color"], principled.inputs["Base Color"])
    links.new(mask.outputs["Color"], principled.inputs["Roughness"])
    links.new(mask.outputs["Alpha"], principled.inputs["Metallic"])
    normal_map = nodes.new("ShaderNodeNormalMap")
    normal_map.inputs["Strength"].default_value = 0.7
    links.new(normal.outputs["Color"], normal_map.inputs["Color"])
    links.new(normal_map.outputs[0], principled.inputs["Normal"])
    diffuse = shader_node(nodes, "ShaderNodeBsdfDiffuse")
    top = mix(nodes, links, 0.5, diffuse, principled)
    links.new(mask.outputs["Color"], top.inputs[0])
    links.new(top.outputs[0], out.inputs["Surface"])
    surface, warnings, table = convert(mat)
    assert all("Multiscatter" in w for w in warnings), warnings
    d, p = surface.closures
    names = [t.name for t in table.textures]
    assert names[d.weight_texture.index] == "Mask" and d.weight_invert and not d.weight_texture.alpha
    assert p.weight_texture == d.weight_texture and not p.weight_invert
    assert d.weight == 1.0 and p.weight == 1.0
    assert names[p.base_color_texture.index] == "Colour"
    assert names[p.roughness_texture.index] == "Mask" and not p.roughness_texture.alpha
    assert names[p.metallic_texture.index] == "Mask" and p.metallic_texture.alpha
    assert names[p.normal_texture.index] == "Normal" and p.normal_strength == pytest.approx(0.7)

    nested, nodes, links, out = empty_material("Nested textures")
    mask = image_node(nodes, image("Mask2", (0.3, 0.3, 0.3, 1.0)))
    a, b, c = (shader_node(nodes, "ShaderNodeBsdfDiffuse") for _ in range(3))
    inner = mix(nodes, links, 0.2, a, b)
    links.new(mask.outputs["Color"], inner.inputs[0])
    outer = mix(nodes, links, 0.5, inner, c)
    links.new(mask.outputs["Color"], outer.inputs[0])
    links.new(outer.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(nested)
    assert len(warnings) == 1 and "textured factor" in warnings[0] and inner.name in warnings[0], warnings
    first, second, third = surface.closures
    # The inner Mix keeps its own factor 0.2 under the outer texture's inverted weight.
    assert first.weight == pytest.approx(0.8) and second.weight == pytest.approx(0.2)
    assert first.weight_invert and second.weight_invert and not third.weight_invert


def test_glass_refraction_transparent_and_diffuse_nodes(fresh, bpy_clrt):
    """Glass -> a "glass" closure (Cycles' Glass BSDF) with its Color, IOR and roughness; Refraction -> a
    "refraction" closure; a tinted Transparent warns and is white."""
    mat, nodes, links, out = empty_material("Glass")
    glass = shader_node(nodes, "ShaderNodeBsdfGlass", Color=(0.9, 0.95, 1.0), Roughness=0.2, IOR=1.45)
    links.new(glass.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    assert warnings == []
    (c,) = surface.closures
    assert c.kind == "glass"
    assert c.ior == pytest.approx(1.45) and c.roughness == pytest.approx(0.2)
    np.testing.assert_allclose(c.base_color, [0.9, 0.95, 1.0], rtol=1e-6)
    np.testing.assert_allclose(c.specular_tint, [0.9, 0.95, 1.0], rtol=1e-6)

    mat, nodes, links, out = empty_material("Refraction")
    refraction = shader_node(nodes, "ShaderNodeBsdfRefraction", Color=(0.8, 0.9, 1.0), IOR=1.33)
    transparent = shader_node(nodes, "ShaderNodeBsdfTransparent", Color=(1.0, 0.5, 0.5))
    links.new(mix(nodes, links, 0.25, refraction, transparent).outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    r, t = surface.closures
    assert r.kind == "refraction" and r.transmission == 1.0 and r.ior == pytest.approx(1.33)
    assert t.kind == "transparent" and t.weight == pytest.approx(0.25)
    assert len(warnings) == 1 and "tinted Transparent" in warnings[0], warnings


def test_unsupported_nodes_warn_once_and_use_the_socket_value(fresh, bpy_clrt):
    """A Wireframe node feeding two inputs and a Vector Transform feeding Base Color (nodes the shader programs do
    not compile): each named once in the material's one warning, the inputs keep their own values. An unsupported shader node renders as a Lambertian surface
    of its Color, and says so. A material used by two objects warns once in the whole export."""
    import bpy
    from addon.export import export_scene

    mat, nodes, links, out = empty_material("Odd")
    node = shader_node(nodes, "ShaderNodeBsdfPrincipled", Base_Color=(0.3, 0.6, 0.9), Roughness=0.45,
                       Metallic=0.15, distribution="MULTI_GGX")
    math_node = nodes.new("ShaderNodeWireframe")
    links.new(math_node.outputs["Fac"], node.inputs["Roughness"])
    links.new(math_node.outputs["Fac"], node.inputs["IOR"])
    ramp = nodes.new("ShaderNodeVectorTransform")
    links.new(ramp.outputs[0], node.inputs["Base Color"])
    links.new(node.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    assert len(warnings) == 1, warnings
    message = warnings[0]
    assert message.startswith("Material 'Odd'")
    assert message.count(repr(math_node.name)) == 1 and message.count(repr(ramp.name)) == 1, message
    assert "Multiscatter GGX" not in message  # rendered (tests/blender/test_multiscatter.py)
    (c,) = surface.closures
    assert c.roughness == pytest.approx(0.45) and c.ior == pytest.approx(1.5) and c.metallic == pytest.approx(0.15)
    np.testing.assert_allclose(c.base_color, [0.3, 0.6, 0.9], rtol=1e-6)
    assert c.base_color_texture is None and c.roughness_texture is None

    toon, nodes, links, out = empty_material("Toon")
    toon_node = nodes.new("ShaderNodeBsdfToon")
    toon_node.inputs["Color"].default_value = (0.1, 0.7, 0.2, 1)
    links.new(toon_node.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(toon)
    assert len(warnings) == 1 and repr(toon_node.name) in warnings[0], warnings
    (c,) = surface.closures
    np.testing.assert_allclose(c.base_color, [0.1, 0.7, 0.2], rtol=1e-6)
    assert c.metallic == 0.0 and c.specular_ior_level == 0.0

    for x in (-1.0, 1.0):
        v, f = scenes.quad(1.0)
        scenes.mesh_object(f"Quad {x}", [(a + x, b, z) for a, b, z in v], f, mat)
    scenes.add_camera((0, -4, 2), (0, 0, 0))
    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert sum("'Odd'" in w for w in stats.warnings) == 1, stats.warnings
    normalized = arrays.normalized()  # the exported closures pass the core's validation
    assert len(normalized.closures) == normalized.material_count == 2


def test_emission_only_and_unconnected_materials(fresh, bpy_clrt):
    """An Emission-only material scatters nothing (one zero-weight closure) and emits Color x Strength; an
    unconnected Material Output is black, as in Cycles, and says so."""
    mat, nodes, links, out = empty_material("Lamp")
    emission = shader_node(nodes, "ShaderNodeEmission", Color=(1.0, 0.8, 0.6), Strength=4.0)
    links.new(emission.outputs[0], out.inputs["Surface"])
    surface, warnings, _ = convert(mat)
    assert warnings == []
    assert [c.weight for c in surface.closures] == [0.0]
    np.testing.assert_allclose(surface.emission, [4.0, 3.2, 2.4], rtol=1e-6)
    black, _, _, _ = empty_material("Nothing")
    surface, warnings, _ = convert(black)
    assert "no shader is connected" in warnings[0]
    assert [c.weight for c in surface.closures] == [0.0] and not surface.emission.any()


# --- CLRT against Cycles -----------------------------------------------------------------------------------------
SPHERE_CENTRE = (0.0, 0.0, 0.6)
LIGHT_POSITION = (2.5, -1.0, 2.0)


def sphere_on_floor(make_material, width=64, height=48, world=0.5, light=True):
    """One smooth sphere (radius 0.6) with the material `make_material()` builds (after the scene is reset) on a grey diffuse floor under a grey world and, with `light`,
    an area light from the right that casts the sphere's shadow onto the floor to its left, in view."""
    import bpy
    scene = scenes.empty_scene(width, height)
    background = scene.world.node_tree.nodes["Background"]
    background.inputs["Strength"].default_value = 1.0
    background.inputs["Color"].default_value = (world, world, world, 1)
    scene.cycles.blur_glossy = 0.0
    scene.cycles.caustics_reflective = scene.cycles.caustics_refractive = True
    v, f = scenes.quad(12.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.5, 0.5, 0.5)))
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, radius=0.6, location=SPHERE_CENTRE)
    sphere = bpy.context.object
    sphere.data.shade_smooth()
    sphere.data.materials.append(make_material())
    if light:
        aim = np.subtract(SPHERE_CENTRE, LIGHT_POSITION)
        from mathutils import Vector
        rotation = Vector(aim).to_track_quat('-Z', 'Y').to_euler()
        scenes.add_light('AREA', LIGHT_POSITION, rotation=rotation, energy=150.0, size=1.5)
    scenes.add_camera((0, -3.6, 1.4), (-0.3, 0, 0.45), lens=35.0)
    return scene


def render_both(bpy, scene, samples, bounces=6):
    """([CLRT seed 1, seed 2], [Cycles seed 1, seed 2]) Combined passes of one scene."""
    clrt = [render_clrt(bpy, scene, samples, seed, bounces)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed, bounces=bounces) for seed in (1, 2)]
    return clrt, cycles


def sphere_mask(scene, name="Sphere", radius=0.6, inner=0.75):
    """Boolean (H, W) mask of the inner part of a sphere's disk on screen (away from its silhouette, where the
    pixel filter mixes in the background)."""
    import bpy
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector
    bpy.context.view_layer.update()  # the camera's matrix_world is stale until the depsgraph is evaluated
    obj = scene.objects[name]
    w, h = scene.render.resolution_x, scene.render.resolution_y
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    centre = world_to_camera_view(scene, scene.camera, obj.location)
    right = scene.camera.matrix_world.to_3x3() @ Vector((radius, 0, 0))
    edge = world_to_camera_view(scene, scene.camera, obj.location + right)
    cx, cy, r = centre.x * w, (1 - centre.y) * h, abs(edge.x - centre.x) * w
    return (xx - cx) ** 2 + (yy - cy) ** 2 < (inner * r) ** 2


def shadow_mask(scene, radius_px=3.0):
    """Pixels around the centre of the sphere's shadow on the floor: where the line from the light's centre
    through the sphere's centre meets the floor (z = 0)."""
    import bpy
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector
    bpy.context.view_layer.update()
    light, centre = np.asarray(LIGHT_POSITION), np.asarray(SPHERE_CENTRE)
    point = light + (centre - light) * (light[2] / (light[2] - centre[2]))
    w, h = scene.render.resolution_x, scene.render.resolution_y
    screen = world_to_camera_view(scene, scene.camera, Vector(point))
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    return (xx - screen.x * w) ** 2 + (yy - (1 - screen.y) * h) ** 2 < radius_px ** 2


def region_mean_noise(a, b, mask):
    """Standard deviation of one render's mean over the region, per colour channel, from two renders that
    differ only in seed: the per-pixel variance (a - b)^2 / 2 summed over the region's n pixels, over n^2.
    That has n degrees of freedom where the difference of the two region means has one (a single pair often
    comes out far below its expectation). It takes the pixels as independent: true of CLRT's per-pixel random
    streams, and an overestimate for Cycles, whose blue-noise pixels partly cancel."""
    d = a["Combined"][mask, :3].astype(np.float64) - b["Combined"][mask, :3].astype(np.float64)
    return np.sqrt((d ** 2 / 2).sum(axis=0)) / d.shape[0]


def assert_region_matches(clrt, cycles, mask, label):
    """The region's mean per colour channel (over both seeds) within 3% plus 3 sigma of the difference of one
    CLRT and one Cycles render's mean (region_mean_noise of each engine)."""
    c = [r["Combined"][mask, :3].astype(np.float64).mean(axis=0) for r in clrt]
    y = [r["Combined"][mask, :3].astype(np.float64).mean(axis=0) for r in cycles]
    mean_c, mean_y = np.mean(c, axis=0), np.mean(y, axis=0)
    noise_c, noise_y = region_mean_noise(*clrt, mask), region_mean_noise(*cycles, mask)
    noise = np.sqrt(noise_c ** 2 + noise_y ** 2)
    rel = (mean_c - mean_y) / mean_y
    print(f"{label}: CLRT {mean_c.round(4)}, Cycles {mean_y.round(4)}, relative {rel.round(4)}, noise "
          f"{(noise / mean_y).round(4)} (CLRT {(noise_c / mean_y).round(4)}, Cycles {(noise_y / mean_y).round(4)})")
    assert np.all(np.abs(mean_c - mean_y) < 0.03 * mean_y + 3 * noise), (label, mean_c, mean_y)


def compare_sphere(bpy, scene, samples, label, bounces=6, **wider):
    """The whole image with compare.py's bounds (per channel: image, quadrants and blocks within 5 sigma of the
    measured noise plus 1%; CLRT's noise ratio to Cycles guarded), then the sphere on its own per colour channel
    (assert_region_matches)."""
    clrt, cycles = render_both(bpy, scene, samples, bounces)
    compare.compare(*clrt, *cycles, label, **wider)
    assert_region_matches(clrt, cycles, sphere_mask(scene), label + ", sphere")
    return clrt, cycles


def test_mix_of_diffuse_and_glossy_matches_cycles(fresh, bpy_clrt):
    """Mix Shader (Fac 0.4) of an orange Diffuse and a white Glossy (GGX, roughness 0.3) sphere against Cycles,
    256 samples, two seeds each.

    Measured (PoCL, bpy 5.0.1, re-measured for issue 16): image mean +0.13% (worst region 0.35 of its bound);
    sphere +0.55% / +0.73% / +0.92% (R/G/B) against a bound of 3% + 3 sigma, sigma 0.6-0.8% of the mean (CLRT;
    Cycles' 0.1-0.2%), with the Glossy BSDF then a Schlick conductor (a Glossy-only sphere about +3%); since 12-25
    it keeps its Color at every angle, as Cycles' (test_principled_furnace.py's glossy grid)."""
    bpy = bpy_clrt

    def make():
        mat, nodes, links, out = empty_material("Mix")
        diffuse = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.8, 0.35, 0.1))
        glossy = shader_node(nodes, "ShaderNodeBsdfGlossy", Color=(0.9, 0.9, 0.9), Roughness=0.3)
        links.new(mix(nodes, links, 0.4, diffuse, glossy).outputs[0], out.inputs["Surface"])
        return mat
    compare_sphere(bpy, sphere_on_floor(make), 1024, "Mix(Diffuse, Glossy)")


def test_add_of_diffuse_and_emission_matches_cycles(fresh, bpy_clrt):
    """Add Shader of a blue Diffuse and an orange Emission (strength 0.6): the sphere glows and lights the floor
    (the emission is found by BSDF sampling only, on both engines' floors), 256 samples, two seeds each.

    Measured (PoCL, bpy 5.0.1): image mean +0.01%, worst block 0.31 of its bound; sphere -0.04% / -0.1% / -0.2%
    (sigma 0.2-1.1%)."""
    bpy = bpy_clrt

    def make():
        mat, nodes, links, out = empty_material("Add")
        diffuse = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.1, 0.3, 0.7))
        emission = shader_node(nodes, "ShaderNodeEmission", Color=(1.0, 0.5, 0.1), Strength=0.6)
        add = nodes.new("ShaderNodeAddShader")
        links.new(diffuse.outputs[0], add.inputs[0])
        links.new(emission.outputs[0], add.inputs[1])
        links.new(add.outputs[0], out.inputs["Surface"])
        return mat
    compare_sphere(bpy, sphere_on_floor(make), 256, "Add(Diffuse, Emission)")


def test_principled_alpha_matches_cycles(fresh, bpy_clrt):
    """A red Principled sphere (roughness 0.5) with Alpha 0.5 over the floor: stochastic transparency in camera,
    bounce and shadow rays (the sphere's shadow is half as dark), 256 samples, two seeds each.

    Measured (PoCL, bpy 5.0.1, re-measured for issue 16; since the export is canonical the same seed gives the
    same image in every process): image mean -0.81% in red (worst region 0.73 of its bound); sphere -1.6 ..
    -1.9% (sigma about 1%); the shadow's centre -0.6 .. -1.0% (sigma 2.1-2.4%)."""
    bpy = bpy_clrt

    def make():
        mat, nodes, links, out = empty_material("Alpha")
        node = shader_node(nodes, "ShaderNodeBsdfPrincipled", Base_Color=(0.8, 0.1, 0.05), Roughness=0.5,
                           Alpha=0.5)
        links.new(node.outputs[0], out.inputs["Surface"])
        return mat
    scene = sphere_on_floor(make, world=0.15)  # a dim world, so the area light's shadow stands out
    clrt, cycles = compare_sphere(bpy, scene, 256, "Principled Alpha 0.5")
    # Shadow rays pass the sphere with probability 1 - alpha too: the shadow's centre is half lit.
    assert_region_matches(clrt, cycles, shadow_mask(scene), "Principled Alpha 0.5, shadow")


def test_glass_sphere_matches_cycles(fresh, bpy_clrt):
    """Smooth (roughness 0) and rough (0.3) Glass BSDF spheres, IOR 1.45, lit only by the grey world (no light
    whose caustics would need light sampling through glass: every path through the glass reaches the world by
    BSDF sampling in both engines), 8 bounces, 256 samples, two seeds each; the floor seen through the sphere is
    part of the sphere region.

    Measured (PoCL, bpy 5.0.1): roughness 0: image mean -0.06%, worst block 0.16 of its bound, sphere -0.07%
    (sigma 0.19%); roughness 0.3: image +0.01%, worst block 0.18, sphere +0.25% (sigma 0.23%); coloured, roughness
    0.1: image -0.03%, worst block 0.15, sphere +0.13 .. +0.16% per channel (sigma 0.2-0.5%). Before the
    transmission BSDF landed, the smooth sphere's blocks were 8.5x their bound."""
    bpy = bpy_clrt
    # White, then a coloured glass: Cycles' Glass BSDF tints reflection (F x Color) and refraction ((1 - F) x
    # Color) alike, unlike a Principled transmission (white reflection, Base Color after two crossings).
    for roughness, colour in ((0.0, (1.0, 1.0, 1.0)), (0.3, (1.0, 1.0, 1.0)), (0.1, (0.9, 0.5, 0.2))):
        def make():
            mat, nodes, links, out = empty_material(f"Glass {roughness} {colour}")
            node = shader_node(nodes, "ShaderNodeBsdfGlass", Color=colour, Roughness=roughness,
                               IOR=1.45)
            links.new(node.outputs[0], out.inputs["Surface"])
            return mat
        scene = sphere_on_floor(make, world=1.0, light=False)
        compare_sphere(bpy, scene, 256, f"Glass roughness {roughness} colour {colour}", bounces=8)


def test_principled_transmission_matches_cycles(fresh, bpy_clrt):
    """A Principled BSDF with Transmission Weight 1 (roughness 0.1, IOR 1.5, a light blue base colour that tints
    the refraction), world light only as in the glass test, 8 bounces, 256 samples, two seeds each.

    Measured (PoCL, bpy 5.0.1): image mean -0.02%, worst block 0.39 of its bound; sphere +0.13% / +0.14% /
    +0.16% (sigma 0.2%)."""
    bpy = bpy_clrt

    def make():
        mat, nodes, links, out = empty_material("Principled glass")
        node = shader_node(nodes, "ShaderNodeBsdfPrincipled", Base_Color=(0.7, 0.85, 1.0), Roughness=0.1,
                           Transmission_Weight=1.0)
        links.new(node.outputs[0], out.inputs["Surface"])
        return mat
    compare_sphere(bpy, sphere_on_floor(make, world=1.0, light=False), 256, "Principled transmission",
                   bounces=8)


def test_coated_sphere_matches_cycles(fresh, bpy_clrt):
    """A rough red Principled base (roughness 0.6) under a smooth coat (Coat Weight 1, Coat Roughness 0.05, IOR
    1.5): lit by the world alone (256 samples), and by the area light and a dimmer world (1024 samples), two
    seeds each.

    Measured (PoCL, bpy 5.0.1, re-measured for issue 16): world light: image mean -0.2% (R), worst region 0.89 of
    its bound, sphere +0.22% / +0.77% / +0.77% (sigma 0.2-0.5%); area light: image -0.39% (R), worst region 0.84,
    sphere -0.23% / -0.36% / -0.36% (sigma 0.4-1.0%). Before the BSDF branch's coat landed, the sphere was +56%
    in green and blue."""
    bpy = bpy_clrt

    def make():
        mat, nodes, links, out = empty_material("Coat")
        node = shader_node(nodes, "ShaderNodeBsdfPrincipled", Base_Color=(0.7, 0.1, 0.1), Roughness=0.6,
                           Coat_Weight=1.0, Coat_Roughness=0.05, Coat_IOR=1.5)
        links.new(node.outputs[0], out.inputs["Surface"])
        return mat
    compare_sphere(bpy, sphere_on_floor(make, world=1.0, light=False), 256, "Coat, world light")
    compare_sphere(bpy, sphere_on_floor(make), 1024, "Coat, area light", local_systematic=0.03, reason=(
        "the coat layers by its Fresnel at the view angle where Cycles uses a tabulated albedo (a known difference): "
        "under the area light one 8x8 block of the sphere reads 2.5% below Cycles (R) at 1024 spp, the image "
        "within 1%"))


def test_textured_mix_factor_matches_cycles(fresh, bpy_clrt):
    """Mix Shader of a red and a blue Diffuse with its factor from an Image Texture (4 x 4 float image of
    stripes 0, 0.25, 0.75, 1 along U, Closest): the sphere's UV map picks the blend per stripe in both engines,
    256 samples, two seeds each; the sphere's four quarters seen from the camera are checked one by one.

    Measured (PoCL, bpy 5.0.1): image mean +0.04%, worst block 0.32 of its bound; sphere -0.1% / +0.1% / +0.3%;
    the four quarters within -3.8% .. +2.6% per channel (bounds 3% + 3 sigma, sigma 1.1-3.6%). With the
    texture's inversion swapped between the two sides, a block failed at 1.09x its bound."""
    bpy = bpy_clrt

    def make():
        mat, nodes, links, out = empty_material("Textured mix")
        red = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.8, 0.1, 0.1))
        blue = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.1, 0.2, 0.8))
        top = mix(nodes, links, 0.5, red, blue)
        img = bpy.data.images.new("Stripes", 4, 4, float_buffer=True)
        stripes = np.array([0.0, 0.25, 0.75, 1.0], np.float32)
        pixels = np.ones((4, 4, 4), np.float32)
        pixels[..., :3] = stripes[None, :, None]  # row-major (y, x): the value changes along U
        img.pixels.foreach_set(pixels.ravel())
        tex = image_node(nodes, img)
        tex.interpolation = "Closest"
        links.new(tex.outputs["Color"], top.inputs[0])
        links.new(top.outputs[0], out.inputs["Surface"])
        return mat
    scene = sphere_on_floor(make)
    clrt, cycles = compare_sphere(bpy, scene, 256, "Mix with an image factor")
    disk = sphere_mask(scene)
    columns = np.flatnonzero(disk.any(axis=0))
    for quarter in np.array_split(columns, 4):
        mask = disk.copy()
        mask[:, :quarter[0]] = False
        mask[:, quarter[-1] + 1:] = False
        assert_region_matches(clrt, cycles, mask, f"Mix with an image factor, columns {quarter[0]}-{quarter[-1]}")


def test_refraction_bsdf_matches_cycles(fresh, bpy_clrt):
    """A Refraction BSDF sphere (GGX, roughness 0.1, IOR 1.45, a pale green Color): the refracted lobe only, no
    reflection, lit by the world alone as in the glass test, 8 bounces, 256 samples, two seeds each.

    Measured (PoCL, bpy 5.0.1): image mean +0.00%, worst block 0.37 of its bound; sphere within 0.01% (sigma
    0.2%)."""
    bpy = bpy_clrt

    def make():
        mat, nodes, links, out = empty_material("Refraction")
        node = shader_node(nodes, "ShaderNodeBsdfRefraction", Color=(0.8, 1.0, 0.8), Roughness=0.1, IOR=1.45)
        links.new(node.outputs[0], out.inputs["Surface"])
        return mat
    compare_sphere(bpy, sphere_on_floor(make, world=1.0, light=False), 256, "Refraction BSDF", bounces=8)


def test_textured_alpha_matches_cycles(fresh, bpy_clrt):
    """A Principled sphere whose Alpha comes from an Image Texture's alpha channel (stripes 1, 0.6, 0.2, 0 along
    U, Closest): per-pixel stochastic transparency over the floor, under the area light, 256 samples, two seeds
    each; the sphere's four quarters on screen are checked one by one, and the shadow's centre.

    Measured (PoCL, bpy 5.0.1, stripes turned 45 degrees): image mean -0.5%, worst block 0.38 of its bound; sphere
    -0.9%; quarters -1.6% .. -0.4% (sigma 1.2-1.8%); shadow -1.3% .. -1.7% (sigma 1.7%)."""
    bpy = bpy_clrt

    def make():
        mat, nodes, links, out = empty_material("Textured alpha")
        node = shader_node(nodes, "ShaderNodeBsdfPrincipled", Base_Color=(0.2, 0.6, 0.1), Roughness=0.5)
        img = bpy.data.images.new("Alpha stripes", 4, 4, alpha=True, float_buffer=True)
        pixels = np.ones((4, 4, 4), np.float32)
        pixels[..., 3] = np.array([1.0, 0.6, 0.2, 0.0], np.float32)[None, :]
        img.pixels.foreach_set(pixels.ravel())
        img.alpha_mode = "STRAIGHT"
        tex = image_node(nodes, img)
        tex.interpolation = "Closest"
        links.new(tex.outputs["Alpha"], node.inputs["Alpha"])
        links.new(node.outputs[0], out.inputs["Surface"])
        return mat
    scene = sphere_on_floor(make, world=0.15)
    # Turn the stripes 45 degrees about the sphere's axis: unturned, two stripe boundaries lie exactly on the
    # silhouette, where the two engines' float rounding of U picks different Closest texels (a systematic 3-4%
    # in the edge blocks at 1024 samples that says nothing about the renderers).
    bpy.data.objects["Sphere"].rotation_euler.z = math.radians(45.0)
    clrt, cycles = compare_sphere(bpy, scene, 256, "Textured Alpha", local_systematic=0.035, reason=(
        "one 8x8 block at the stripes' edge reads 3.3% below Cycles (G) with CLRT's Sobol-Burley sampler (1.3x the "
        "noise bound); stochastic alpha keys its decisions on the triangle and launch, not on the sampler's "
        "stratified dimensions, so edges converge differently; the image within 1%"))
    disk = sphere_mask(scene)
    columns = np.flatnonzero(disk.any(axis=0))
    for quarter in np.array_split(columns, 4):
        mask = disk.copy()
        mask[:, :quarter[0]] = False
        mask[:, quarter[-1] + 1:] = False
        assert_region_matches(clrt, cycles, mask, f"Textured Alpha, columns {quarter[0]}-{quarter[-1]}")
    assert_region_matches(clrt, cycles, shadow_mask(scene), "Textured Alpha, shadow")
