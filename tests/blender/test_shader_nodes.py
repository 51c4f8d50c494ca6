"""Shader programs from node graphs (export/shader_graph.py): what the export compiles, and whole materials
against Cycles (Math / Color Ramp driven Principled, a Layer Weight mix, a node group, bump on a plane under a
grazing light), with compare.py's bounds.

The node definitions themselves are tested one by one against numpy references in tests/core/test_svm_nodes.py;
here the graphs' wiring (sockets, conversions, groups, muted nodes, Bump's offsets) meets Cycles."""

import math

import numpy as np
import pytest

from . import compare, scenes
from .test_materials import compare_sphere, convert, empty_material, shader_node, sphere_on_floor
from .test_principled import render_clrt

pytestmark = pytest.mark.blender


def math_node(nodes, links, op, a, b=None, clamp=False):
    """A Math node; a and b are numbers or output sockets."""
    node = nodes.new("ShaderNodeMath")
    node.operation = op
    node.use_clamp = clamp
    for k, v in enumerate((a, b)):
        if v is None:
            continue
        if isinstance(v, (int, float)):
            node.inputs[k].default_value = v
        else:
            links.new(v, node.inputs[k])
    return node


def ramped_principled():
    """Principled whose Base Color is a Color Ramp (linear, three stops) of Generated z, Roughness a clamped
    Math (Generated x * 1.5 - 0.2), Metallic a Map Range (smoothstep) of Object y: a sphere whose colour, gloss and
    metalness all change across it."""
    mat, nodes, links, out = empty_material("Ramped")
    bsdf = shader_node(nodes, "ShaderNodeBsdfPrincipled")
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    sep = nodes.new("ShaderNodeSeparateXYZ")
    links.new(coords.outputs["Generated"], sep.inputs[0])
    ramp = nodes.new("ShaderNodeValToRGB")
    stops = ramp.color_ramp.elements
    stops[0].position, stops[0].color = 0.2, (0.9, 0.2, 0.1, 1)
    stops[1].position, stops[1].color = 0.8, (0.1, 0.3, 0.9, 1)
    mid = stops.new(0.5)
    mid.color = (0.9, 0.8, 0.2, 1)
    links.new(sep.outputs["Z"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    rough = math_node(nodes, links, "MULTIPLY_ADD", sep.outputs["X"], 1.5, clamp=True)
    rough.inputs[2].default_value = -0.2
    links.new(rough.outputs[0], bsdf.inputs["Roughness"])
    obj_sep = nodes.new("ShaderNodeSeparateXYZ")
    links.new(coords.outputs["Object"], obj_sep.inputs[0])
    remap = nodes.new("ShaderNodeMapRange")
    remap.interpolation_type = "SMOOTHSTEP"
    remap.inputs["From Min"].default_value = -0.5
    remap.inputs["From Max"].default_value = 0.5
    links.new(obj_sep.outputs["Y"], remap.inputs["Value"])
    links.new(remap.outputs[0], bsdf.inputs["Metallic"])
    return mat


def test_graph_inputs_compile_into_a_program(fresh, bpy_clrt):
    """The ramped Principled: one closure whose base colour, roughness and metallic come from the program (no
    warning); the Color Ramp's table is Blender's own evaluation; a constant-only material gets no program."""
    from addon.core import svm
    mat = ramped_principled()
    surface, warnings, _ = convert(mat)
    assert warnings == []
    assert surface.program is not None
    assert set(surface.program.bindings[0]) == {"base_color", "roughness", "metallic"}
    surface.program.validate()
    ramp = next(n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeValToRGB").color_ramp
    from addon.export.shader_graph import ramp_table
    table = ramp_table(ramp)
    assert table.shape == (svm.RAMP_TABLE_SIZE, 4)
    np.testing.assert_allclose(table[0], (0.9, 0.2, 0.1, 1), atol=1e-6)  # before the first stop: its colour
    t = (100 / 255 - 0.2) / 0.3  # between the first stop (0.2) and the middle one (0.5): linear
    np.testing.assert_allclose(table[100, :3], (1 - t) * np.array([0.9, 0.2, 0.1]) + t * np.array([0.9, 0.8, 0.2]),
                               atol=1e-5)
    plain, _, _, _ = empty_material("Plain")
    bsdf = shader_node(plain.node_tree.nodes, "ShaderNodeBsdfPrincipled", Roughness=0.3)
    plain.node_tree.links.new(bsdf.outputs[0], plain.node_tree.nodes["Material Output"].inputs["Surface"])
    surface, warnings, _ = convert(plain)
    assert surface.program is None and warnings == []


def test_groups_reroutes_muted_nodes_and_cycles(fresh, bpy_clrt):
    """A node group (inlined: its Group Input's socket reads the group node's input), a reroute and a muted Math
    node (passing its first input on) compile; a link that closes a cycle (Blender marks it invalid, and Cycles
    ignores it) is left out, so the graph still compiles; an unsupported node is named once although it feeds
    two inputs, which keep their own values."""
    import bpy
    mat, nodes, links, out = empty_material("Grouped")
    bsdf = shader_node(nodes, "ShaderNodeBsdfDiffuse")
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    group = bpy.data.node_groups.new("Half", "ShaderNodeTree")
    group.interface.new_socket("In", in_out="INPUT", socket_type="NodeSocketFloat")
    group.interface.new_socket("Out", in_out="OUTPUT", socket_type="NodeSocketFloat")
    gin, gout = group.nodes.new("NodeGroupInput"), group.nodes.new("NodeGroupOutput")
    half = math_node(group.nodes, group.links, "MULTIPLY", gin.outputs[0], 0.5)
    links_g = group.links
    links_g.new(half.outputs[0], gout.inputs[0])
    node = nodes.new("ShaderNodeGroup")
    node.node_tree = group
    value = nodes.new("ShaderNodeValue")
    value.outputs[0].default_value = 0.7
    reroute = nodes.new("NodeReroute")
    links.new(value.outputs[0], reroute.inputs[0])
    muted = math_node(nodes, links, "POWER", reroute.outputs[0], 3.0)
    muted.mute = True
    links.new(muted.outputs[0], node.inputs[0])
    links.new(node.outputs[0], bsdf.inputs["Color"])
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    assert set(surface.program.bindings[0]) == {"base_color"}

    cyc, nodes, links, out = empty_material("Cycle")
    bsdf = shader_node(nodes, "ShaderNodeBsdfPrincipled")
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    a = math_node(nodes, links, "ADD", 0.1, 0.2)
    b = math_node(nodes, links, "ADD", a.outputs[0], 0.2)
    links.new(b.outputs[0], a.inputs[0])
    links.new(b.outputs[0], bsdf.inputs["Roughness"])
    unknown = nodes.new("ShaderNodeWireframe")
    links.new(unknown.outputs["Fac"], bsdf.inputs["Metallic"])
    links.new(unknown.outputs["Fac"], bsdf.inputs["IOR"])
    surface, warnings, _ = convert(cyc)
    text = "; ".join(warnings)
    assert text.count(f"'{unknown.name}'") == 1 and "cycle" not in text, text
    assert set(surface.program.bindings[0]) == {"roughness"}
    assert surface.closures[0].metallic == 0.0 and surface.closures[0].ior == pytest.approx(1.5)


# --- CLRT against Cycles -----------------------------------------------------------------------------------------
def test_ramped_principled_matches_cycles(fresh, bpy_clrt):
    """The ramped Principled sphere (Color Ramp of Generated z, Math roughness, Map Range metallic) under the area
    light, 512 samples, two seeds each: the image with compare.py's bounds, then the sphere per colour channel.

    Measured (PoCL, bpy 5.0.1): image mean -0.48/-0.36/-0.39% (R/G/B), worst quadrant 1.07 of the default bound;
    the worst 8x8 block 4.6% below Cycles on the sphere's right rim, where the program makes it rough (roughness
    clamped to 1): the known rough-silhouette difference (test_principled.py: 3.3-4% there for roughness 1; a
    constant Principled sphere here, roughness 0.4, measured 1.8% in the same block)."""
    compare_sphere(bpy_clrt, sphere_on_floor(ramped_principled), 512, "Ramped Principled (shader program)",
                   local_systematic=0.05, reason=(
                       "the rough (1.0) rim of the sphere reads 4.6% darker in CLRT in one 8x8 block, as every rough "
                       "Principled silhouette does (test_principled.py); measured, not yet explained"))


def layer_weight_mix():
    """Mix Shader of an orange Diffuse and a white Glossy (GGX, roughness 0.25) by Layer Weight's Facing (blend
    0.35): glossy towards the silhouette."""
    mat, nodes, links, out = empty_material("Layered")
    diffuse = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.8, 0.35, 0.1))
    glossy = shader_node(nodes, "ShaderNodeBsdfGlossy", Color=(0.9, 0.9, 0.9), Roughness=0.25)
    weight = nodes.new("ShaderNodeLayerWeight")
    weight.inputs["Blend"].default_value = 0.35
    mix = nodes.new("ShaderNodeMixShader")
    links.new(weight.outputs["Facing"], mix.inputs[0])
    links.new(diffuse.outputs[0], mix.inputs[1])
    links.new(glossy.outputs[0], mix.inputs[2])
    links.new(mix.outputs[0], out.inputs["Surface"])
    return mat


def test_layer_weight_mix_matches_cycles(fresh, bpy_clrt):
    """Layer Weight (Facing) as a Mix Shader factor: each closure's weight comes from the program, 512 samples.

    Measured (PoCL, bpy 5.0.1): image mean +0.03%, worst 8x8 block 0.22 of its bound (0.65%)."""
    compare_sphere(bpy_clrt, sphere_on_floor(layer_weight_mix), 512, "Layer Weight mix (shader program)")


def colour_group_material():
    """Base Color from a node group: Object coordinates -> Mapping (rotated, scaled) -> Separate XYZ -> Combine
    Color (HSV: hue from x, saturation 0.7, value from a Map Range of z) -> Gamma 1.4 -> Hue/Saturation (hue
    +0.1) -> Invert 0.2, with a Mix (Multiply) by Fresnel in front of the output."""
    import bpy
    group = bpy.data.node_groups.new("Colour", "ShaderNodeTree")
    group.interface.new_socket("Vector", in_out="INPUT", socket_type="NodeSocketVector")
    group.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
    g, gl = group.nodes, group.links
    gin, gout = g.new("NodeGroupInput"), g.new("NodeGroupOutput")
    mapping = g.new("ShaderNodeMapping")
    mapping.inputs["Rotation"].default_value = (0.3, 0.0, 0.8)
    mapping.inputs["Scale"].default_value = (1.2, 1.0, 0.8)
    mapping.inputs["Location"].default_value = (0.5, 0.5, 0.5)
    gl.new(gin.outputs[0], mapping.inputs["Vector"])
    sep = g.new("ShaderNodeSeparateXYZ")
    gl.new(mapping.outputs[0], sep.inputs[0])
    hue = g.new("ShaderNodeMath")
    hue.operation = "FRACT"
    gl.new(sep.outputs["X"], hue.inputs[0])
    value = g.new("ShaderNodeMapRange")
    value.inputs["From Min"].default_value = 0.0
    value.inputs["From Max"].default_value = 1.0
    value.inputs["To Min"].default_value = 0.3
    value.inputs["To Max"].default_value = 0.95
    gl.new(sep.outputs["Z"], value.inputs["Value"])
    combine = g.new("ShaderNodeCombineColor")
    combine.mode = "HSV"
    combine.inputs[1].default_value = 0.7
    gl.new(hue.outputs[0], combine.inputs[0])
    gl.new(value.outputs[0], combine.inputs[2])
    gamma = g.new("ShaderNodeGamma")
    gamma.inputs["Gamma"].default_value = 1.4
    gl.new(combine.outputs[0], gamma.inputs["Color"])
    hsv = g.new("ShaderNodeHueSaturation")
    hsv.inputs["Hue"].default_value = 0.6
    gl.new(gamma.outputs[0], hsv.inputs["Color"])
    invert = g.new("ShaderNodeInvert")
    invert.inputs["Fac"].default_value = 0.2
    gl.new(hsv.outputs[0], invert.inputs["Color"])
    gl.new(invert.outputs[0], gout.inputs[0])

    mat, nodes, links, out = empty_material("Grouped colour")
    bsdf = shader_node(nodes, "ShaderNodeBsdfPrincipled", Roughness=0.4)
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    node = nodes.new("ShaderNodeGroup")
    node.node_tree = group
    links.new(coords.outputs["Object"], node.inputs[0])
    fresnel = nodes.new("ShaderNodeFresnel")
    fresnel.inputs["IOR"].default_value = 1.8
    mixer = nodes.new("ShaderNodeMix")
    mixer.data_type = "RGBA"
    mixer.blend_type = "MULTIPLY"
    mixer.inputs["Factor"].default_value = 0.6
    links.new(node.outputs[0], mixer.inputs[6])  # A_Color (the Mix node lists every data type's sockets)
    links.new(fresnel.outputs[0], mixer.inputs[7])
    links.new(mixer.outputs[2], bsdf.inputs["Base Color"])
    return mat


def test_node_group_colour_matches_cycles(fresh, bpy_clrt):
    """A node group (Mapping, Separate/Combine HSV, Gamma, Hue/Saturation, Invert) and a Mix Multiply by Fresnel
    drive the Base Color, 512 samples.

    Measured (PoCL, bpy 5.0.1): image mean -0.18/-0.16/-0.13%, worst 16x16 block 1.04 and 8x8 block 1.66 of the
    default bound (2.0%), both on the sphere's right rim, where a constant Principled sphere (roughness 0.4)
    measured 1.8% in the same block (test_principled.py's rough-silhouette difference)."""
    surface, warnings, _ = convert(colour_group_material())
    assert warnings == [] and surface.program is not None
    compare_sphere(bpy_clrt, sphere_on_floor(colour_group_material), 512, "Node group colour (shader program)",
                   local_systematic=0.025, reason=(
                       "the sphere's rim reads 2% darker in CLRT in one 8x8 block, as a constant Principled sphere "
                       "does there (1.8%); measured, not yet explained"))


def bumped_plane(scene_size=64, sun_tilt=78):
    """A diffuse plane seen from above whose normal comes from Bump (strength 1, distance 0.15) of the height
    sin(4 x) cos(3 y) (Object coordinates), lit by a sun 12 degrees above the horizon: the bumps' lit and
    shaded flanks are the image."""
    import bpy
    scene = scenes.empty_scene(scene_size, scene_size)
    mat, nodes, links, out = empty_material("Bumped")
    bsdf = shader_node(nodes, "ShaderNodeBsdfDiffuse", Color=(0.7, 0.7, 0.7))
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
    links.new(bump.outputs[0], bsdf.inputs["Normal"])
    v, f = scenes.quad(4.0)
    scenes.mesh_object("Plane", v, f, mat)
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(sun_tilt), 0, math.radians(30)), energy=4.0, angle=0.01)
    scenes.add_camera((0, 0, 5), (0, 0, 0), lens=50.0)
    return scene


def test_bump_on_a_plane_under_a_grazing_light_matches_cycles(fresh, bpy_clrt):
    """Bump from a Math height graph, evaluated at the shading point and two offset points (the program compiles
    the height three times, stepping by Filter Width x one pixel), under a sun 12 degrees above the horizon, 128
    samples: the bumps' light and shade, with compare.py's bounds. Cycles shades a bent normal's diffuse light
    with a microfacet shadowing term (Conty Estevez et al. 2019), which CLRT applies too (kernels/bsdf.cl
    bump_shadowing): without it CLRT was 8% brighter here.

    Measured (PoCL, bpy 5.0.1): image mean -0.00%, worst 16x16 block 0.77 of its bound; the worst 8x8 block 5.5%
    (the darkest, 0.035, at the bumps' terminator)."""
    scene = bumped_plane()
    clrt = [render_clrt(bpy_clrt, scene, 128, seed, 2)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 128, seed, bounces=2) for seed in (1, 2)]
    flat = np.std(cycles[0]["Combined"][..., 0])
    assert flat > 0.05 * np.mean(cycles[0]["Combined"][..., 0])  # the bumps show: the image is not flat
    compare.compare(*clrt, *cycles, "Bump on a plane (shader program)", local_systematic=0.06, reason=(
        "the darkest 8x8 blocks, where the sun grazes the bumps' terminator, differ by up to 5.5%: there the "
        "height's finite differences (Cycles: ray differentials; CLRT: one pixel's step on the image plane) "
        "decide how much light a pixel gets; the image mean agrees within 0.01%"))


def test_object_info_and_instances_reach_the_program(fresh, bpy_clrt):
    """Object Info's Color and Random come from each instance: two objects sharing one material whose Base
    Color is Object Info > Color export their colours and random numbers per instance (distinct, in [0, 1]:
    a hash of the name for objects that are not instances)."""
    import bpy
    from addon.export import export_scene
    mat, nodes, links, out = empty_material("Per object")
    bsdf = shader_node(nodes, "ShaderNodeBsdfDiffuse")
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    info = nodes.new("ShaderNodeObjectInfo")
    links.new(info.outputs["Color"], bsdf.inputs["Color"])
    colours = {"Red": (0.9, 0.1, 0.1, 1.0), "Blue": (0.1, 0.2, 0.9, 1.0)}
    for k, (name, colour) in enumerate(colours.items()):
        v, f = scenes.quad(1.0)
        obj = scenes.mesh_object(name, [(a + 2 * k, b, z) for a, b, z in v], f, mat)
        obj.color = colour
    scenes.add_camera((1, -4, 2), (1, 0, 0))
    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert stats.warnings == [] and set(stats.shader_programs) == {"Per object"}
    got = sorted(map(tuple, np.asarray(arrays.instance_color, np.float64)))
    np.testing.assert_allclose(got, sorted(colours.values()), atol=1e-6)
    randoms = arrays.instance_random
    assert randoms.shape == (2,) and np.all((randoms >= 0) & (randoms <= 1)) and randoms[0] != randoms[1]


def coordinate_emitter(name, output, scale=1.0, offset=0.0):
    """An Emission material whose colour is a Texture Coordinate output x scale + offset (Vector Math)."""
    mat, nodes, links, out = empty_material(name)
    emission = shader_node(nodes, "ShaderNodeEmission", Strength=1.0)
    links.new(emission.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    vm = nodes.new("ShaderNodeVectorMath")
    vm.operation = "MULTIPLY_ADD"
    vm.inputs[1].default_value = (scale, scale, scale)
    vm.inputs[2].default_value = (offset, offset, offset)
    links.new(coords.outputs[output], vm.inputs[0])
    absolute = nodes.new("ShaderNodeVectorMath")
    absolute.operation = "ABSOLUTE"
    links.new(vm.outputs[0], absolute.inputs[0])
    links.new(absolute.outputs[0], emission.inputs["Color"])
    return mat


def test_texture_coordinates_match_cycles(fresh, bpy_clrt):
    """Texture Coordinate outputs shown as emission, where both engines' images are the coordinates themselves
    (filtered by the pixel filter): Generated on a rotated, scaled and moved box instance (its texture space is
    the mesh's box, the object's transform leaves it alone), Object on a second instance of the same mesh, Camera
    and Window on the backdrop and a card, Normal and Reflection on two spheres. 16 samples, compare.py's bounds.

    Measured (PoCL, bpy 5.0.1): image mean within 0.04% per channel, worst 8x8 block 0.32 of its bound; the two
    images side by side look the same."""
    import bpy
    scene = scenes.empty_scene(64, 48)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(-1.2, 0.5, 0.3), rotation=(0.4, 0.2, 0.7), scale=(1.3, 0.8, 0.6))
    cube = bpy.context.object
    cube.data.materials.append(coordinate_emitter("Generated", "Generated"))
    twin = cube.copy()  # a linked duplicate: the same mesh, another transform
    twin.location = (0.2, 0.8, -0.6)
    twin.rotation_euler = (-0.3, 0.5, 0.1)
    twin.data = cube.data
    scene.collection.objects.link(twin)
    twin.material_slots[0].link = "OBJECT"
    twin.material_slots[0].material = coordinate_emitter("Object", "Object", 0.6, 0.5)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=0.6, location=(1.3, 0.0, 0.2))
    sphere = bpy.context.object
    sphere.data.shade_smooth()
    sphere.data.materials.append(coordinate_emitter("Normal", "Normal", 0.5, 0.5))
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=0.4, location=(1.0, -0.6, -0.8))
    ball = bpy.context.object
    ball.data.shade_smooth()
    ball.data.materials.append(coordinate_emitter("Reflection", "Reflection", 0.5, 0.5))
    v, f = scenes.quad(12.0)
    back = scenes.mesh_object("Backdrop", [(x, 3.0, z) for x, z, _ in v], f, coordinate_emitter("Window", "Window"))
    v, f = scenes.quad(1.2)
    scenes.mesh_object("Camera card", [(x - 0.2, -1.0, z - 1.0) for x, z, _ in v], f,
                       coordinate_emitter("Camera", "Camera", 0.3))
    scenes.add_camera((0, -6, 0.3), (0, 0, 0), lens=40.0)
    clrt = [render_clrt(bpy_clrt, scene, 16, seed, 0)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 16, seed, bounces=0) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, "Texture coordinates (shader program)")


def test_image_texture_inside_a_graph_matches_cycles(fresh, bpy_clrt):
    """An Image Texture read by the program: its Vector from a Mapping (Texture Coordinate UV, scaled 2.5 and
    rotated 20 degrees, Point type), its Color through Hue/Saturation into an Emission, on a plane that fills an
    orthographic view, 16 samples. Mapping the UVs was unsupported before programs (the UV map was used).

    Measured (PoCL, bpy 5.0.1): image mean within 0.25% per channel, worst 8x8 block 0.37 of its bound."""
    import bpy
    scene = scenes.empty_scene(48, 48)
    image = scenes.image_from_pixels("Checks", scenes.checker_pixels(16, 4, (0.9, 0.3, 0.1), (0.1, 0.4, 0.8)),
                                     colorspace="Non-Color")
    mat, nodes, links, out = empty_material("Mapped image")
    emission = shader_node(nodes, "ShaderNodeEmission", Strength=1.0)
    links.new(emission.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    mapping = nodes.new("ShaderNodeMapping")
    mapping.inputs["Scale"].default_value = (2.5, 2.5, 1.0)
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(20))
    links.new(coords.outputs["UV"], mapping.inputs["Vector"])
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = "Closest"
    links.new(mapping.outputs[0], tex.inputs["Vector"])
    hsv = nodes.new("ShaderNodeHueSaturation")
    hsv.inputs["Hue"].default_value = 0.6
    links.new(tex.outputs["Color"], hsv.inputs["Color"])
    links.new(hsv.outputs[0], emission.inputs["Color"])
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    bpy.ops.mesh.primitive_plane_add(size=2.0)
    bpy.context.object.data.materials.append(mat)
    scenes.add_camera((0, 0, 3), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    clrt = [render_clrt(bpy_clrt, scene, 16, seed, 0)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 16, seed, bounces=0) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, "Mapped image texture (shader program)")


def test_world_program_matches_cycles(fresh, bpy_clrt):
    """A world whose Background Color is a Mix (Color) by Light Path's Is Camera Ray: the camera sees orange, the
    scene is lit blue, plus a Math-driven Strength (Texture Coordinate Generated z: brighter overhead). A grey
    sphere on a grey floor under it, no lights, 256 samples, compare.py's bounds.

    Measured (PoCL, bpy 5.0.1): image mean within 0.01% per channel, worst 8x8 block 0.15 of its bound. (The
    world's Generated coordinates are the direction itself: read through the mesh texture-space mapping, they
    were off by 30% here.)"""
    import bpy
    scene = scenes.empty_scene(64, 48)
    world = scene.world
    nodes, links = world.node_tree.nodes, world.node_tree.links
    background = nodes["Background"]
    path = nodes.new("ShaderNodeLightPath")
    mix = nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.inputs[6].default_value = (0.2, 0.4, 0.9, 1.0)  # A: what lights the scene
    mix.inputs[7].default_value = (0.9, 0.5, 0.2, 1.0)  # B: what the camera sees
    links.new(path.outputs["Is Camera Ray"], mix.inputs["Factor"])
    links.new(mix.outputs[2], background.inputs["Color"])
    coords = nodes.new("ShaderNodeTexCoord")
    sep = nodes.new("ShaderNodeSeparateXYZ")
    links.new(coords.outputs["Generated"], sep.inputs[0])
    strength = math_node(nodes, links, "MULTIPLY_ADD", sep.outputs["Z"], 0.8)
    strength.inputs[2].default_value = 1.0
    links.new(strength.outputs[0], background.inputs["Strength"])
    v, f = scenes.quad(12.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.5, 0.5, 0.5)))
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, radius=0.6, location=(0, 0, 0.6))
    sphere = bpy.context.object
    sphere.data.shade_smooth()
    sphere.data.materials.append(scenes.material("Grey", (0.7, 0.7, 0.7)))
    scenes.add_camera((0, -3.6, 1.4), (-0.3, 0, 0.45), lens=35.0)
    from addon.export import export_scene
    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert arrays.world_program is not None and stats.warnings == []
    clrt = [render_clrt(bpy_clrt, scene, 256, seed, 4)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 256, seed, bounces=4) for seed in (1, 2)]
    top = cycles[0]["Combined"][:4, :, :3].mean(axis=(0, 1))
    assert top[0] > top[2]  # the camera sees the orange sky
    compare.compare(*clrt, *cycles, "World program (shader program)")


@pytest.mark.parametrize("interpolation", ["CONSTANT", "EASE", "CARDINAL", "B_SPLINE"])
def test_color_ramp_and_rgb_curves_match_cycles(fresh, bpy_clrt, interpolation):
    """Emission = RGB Curves (a bent combined curve and red curve, points past [0, 1] so the table extrapolates)
    of a Color Ramp (four stops, each interpolation) of UV x on a plane filling an orthographic view: both
    engines show the baked tables themselves, 16 samples, compare.py's bounds.

    Measured (PoCL, bpy 5.0.1): image means within 0.25% per channel; worst 8x8 block 0.67 of its bound
    (Constant, at its steps) and 0.21 (Ease, Cardinal, B-Spline)."""
    import bpy
    scene = scenes.empty_scene(64, 16)
    mat, nodes, links, out = empty_material("Ramp " + interpolation)
    emission = shader_node(nodes, "ShaderNodeEmission", Strength=1.0)
    links.new(emission.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    sep = nodes.new("ShaderNodeSeparateXYZ")
    links.new(coords.outputs["UV"], sep.inputs[0])
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.interpolation = interpolation
    stops = ramp.color_ramp.elements
    stops[0].position, stops[0].color = 0.1, (0.05, 0.1, 0.6, 1)
    stops[1].position, stops[1].color = 0.9, (1.0, 0.9, 0.2, 1)
    for pos, colour in ((0.35, (0.9, 0.1, 0.1, 1)), (0.6, (0.1, 0.8, 0.3, 1))):
        stops.new(pos).color = colour
    links.new(sep.outputs["X"], ramp.inputs["Fac"])
    curves = nodes.new("ShaderNodeRGBCurve")
    mapping = curves.mapping
    combined = mapping.curves[3]
    combined.points[0].location = (-0.2, 0.05)
    combined.points[1].location = (1.2, 0.9)
    combined.points.new(0.5, 0.7)
    mapping.curves[0].points.new(0.3, 0.5)
    mapping.update()
    links.new(ramp.outputs["Color"], curves.inputs["Color"])
    links.new(curves.outputs[0], emission.inputs["Color"])
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    bpy.ops.mesh.primitive_plane_add(size=2.0)
    plane = bpy.context.object
    plane.scale = (1.0, 0.25, 1.0)
    plane.data.materials.append(mat)
    scenes.add_camera((0, 0, 3), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    clrt = [render_clrt(bpy_clrt, scene, 16, seed, 0)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 16, seed, bounces=0) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, f"Color Ramp {interpolation} and RGB Curves (shader program)")


def test_mapped_normal_map_matches_cycles(bpy_clrt):
    """A tangent-space Normal Map whose image's Vector is a Mapping (UV scaled 2 x 1.5, so the four tilted bands
    repeat): the program reads the image and applies the Normal Map (the texture path cannot map UVs). The plane
    and sun of test_textures.py's normal-map comparison, its 1.5% bound.

    Measured (PoCL, bpy 5.0.1): image mean within 0.01%, worst 8x8 block 0.016% from Cycles (the bent normal's
    bump shadowing included, as Cycles applies it to normal maps too)."""
    from .test_textures import SAMPLES, normal_map_pixels
    scene = scenes.empty_scene(48, 48)
    image = scenes.image_from_pixels("Normals", normal_map_pixels(), "Non-Color")
    mat = scenes.textured_material("Normals", image, interpolation="Closest", normal_strength=0.8)
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    tex = next(n for n in nodes if n.bl_idname == "ShaderNodeTexImage")
    coords, mapping = nodes.new("ShaderNodeTexCoord"), nodes.new("ShaderNodeMapping")
    mapping.inputs["Scale"].default_value = (2.0, 1.5, 1.0)
    links.new(coords.outputs["UV"], mapping.inputs["Vector"])
    links.new(mapping.outputs[0], tex.inputs["Vector"])
    surface, warnings, _ = convert(mat)
    assert warnings == [] and set(surface.program.bindings[0]) == {"normal"}
    scenes.textured_plane(scene, mat, sun_rotation=(40.0, 0.0, 60.0))
    clrt = [render_clrt(bpy_clrt, scene, SAMPLES, seed, 4)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", SAMPLES, seed) for seed in (1, 2)]
    report = compare.compare(*clrt, *cycles, "mapped normal map (shader program)")
    assert report["worst_block_rel_diff"] < 0.015, report


SPECTRAL_VALUES = {"ShaderNodeBlackbody": (500.0, 900.0, 1500.0, 3000.0, 6500.0, 10000.0, 15000.0),
                   "ShaderNodeWavelength": (379.0, 400.0, 450.0, 500.0, 550.0, 600.0, 650.0, 700.0, 779.0)}


@pytest.mark.parametrize("kind", sorted(SPECTRAL_VALUES))
def test_blackbody_and_wavelength_match_cycles(fresh, bpy_clrt, kind):
    """An emitting plane filling a 2x2 orthographic view, its colour a Blackbody or Wavelength node whose input is
    a Math node (value + 0, so the program computes it): one value edit and render per temperature or wavelength,
    each engine's pixels against the other's. Camera rays see the emission directly, so neither render has noise
    and the bound is the definitions' own difference.

    Measured (PoCL, bpy 5.0.1): Wavelength within 2.4e-4 of Cycles relative to the brightest component (the
    tables agree: 379 and 779 nm, where the rounding shows, are within 2e-4 relative; the rest is Cycles' XYZ ->
    scene-linear matrix, which it derives from the OpenColorIO config's ACES chain, against the sRGB one);
    Blackbody within 8.9e-3 at 800 K and below (0.17% of the red; Cycles evaluates a fit of what CLRT sums) and
    6.1e-4 elsewhere (6500 K)."""
    scene = fresh
    scene.render.resolution_x = scene.render.resolution_y = 2
    mat, nodes, links, out = empty_material(kind)
    emission = shader_node(nodes, "ShaderNodeEmission")
    links.new(emission.outputs[0], out.inputs["Surface"])
    node = nodes.new(kind)
    value = math_node(nodes, links, "ADD", 0.0, 0.0)
    links.new(value.outputs[0], node.inputs[0])
    links.new(node.outputs[0], emission.inputs["Color"])
    scenes.mesh_object("Plane", *scenes.quad(10.0), mat=mat)
    scenes.add_camera((0, 0, 5), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    for v in SPECTRAL_VALUES[kind]:
        value.inputs[0].default_value = v
        clrt = render_clrt(bpy_clrt, scene, 1, 1, 0)[0]["Combined"][..., :3].reshape(-1, 3)
        cycles = scenes.render(scene, "CYCLES", 1, 1, bounces=0)["Combined"][..., :3].reshape(-1, 3)
        assert np.ptp(cycles, axis=0).max() < 1e-6  # a uniform image: the emission itself
        diff = np.abs(clrt - cycles).max()
        bound = 4e-4 * cycles.max() + 1e-6 if kind == "ShaderNodeWavelength" else (1.2e-2 if v < 1000 else 1e-3)
        assert diff < bound, (v, clrt[0], cycles[0])


@pytest.mark.parametrize("domain, data_type", [("CORNER", "FLOAT_COLOR"), ("POINT", "BYTE_COLOR")])
def test_color_attribute_matches_cycles(fresh, bpy_clrt, domain, data_type):
    """A 2x2-face plane whose render colour attribute (corner floats, or point bytes in sRGB) varies per corner,
    emitting Color Attribute (empty name: the render attribute) times 1, plus its Alpha in blue through a Combine:
    an orthographic 16x16 view, 1024 samples. Camera rays see the emission directly, so the only noise is the
    pixel filter's offsets across the colour gradients (which fall as 1/sqrt(samples): 9.4e-3 at 64 samples).

    Measured (PoCL, bpy 5.0.1): inner pixels within 1.8e-3 of Cycles (corner floats; CLRT's own seed-to-seed
    difference 1.1e-3) and 2.8e-4 (point bytes); mean signed difference -8e-6 and 5e-6. Interchanged corners
    (a wrong barycentric order) would differ by tenths."""
    scene = fresh
    scene.render.resolution_x = scene.render.resolution_y = 16
    mat, nodes, links, out = empty_material("Colours")
    emission = shader_node(nodes, "ShaderNodeEmission")
    links.new(emission.outputs[0], out.inputs["Surface"])
    attr = nodes.new("ShaderNodeVertexColor")
    sep, comb = nodes.new("ShaderNodeSeparateColor"), nodes.new("ShaderNodeCombineColor")
    links.new(attr.outputs["Color"], sep.inputs[0])
    links.new(sep.outputs[0], comb.inputs[0])
    links.new(sep.outputs[1], comb.inputs[1])
    links.new(attr.outputs["Alpha"], comb.inputs[2])
    links.new(comb.outputs[0], emission.inputs["Color"])
    verts = [(x, y, 0.0) for y in (-1.0, 0.0, 1.0) for x in (-1.0, 0.0, 1.0)]
    faces = [(0, 1, 4, 3), (1, 2, 5, 4), (3, 4, 7, 6), (4, 5, 8, 7)]
    obj = scenes.mesh_object("Plane", verts, faces, mat=mat)
    mesh = obj.data
    layer = mesh.color_attributes.new("Col", data_type, domain)
    mesh.color_attributes.render_color_index = 0
    rng = np.random.default_rng(7)
    for item in layer.data:
        item.color = (*rng.uniform(0.05, 0.95, 3), rng.uniform(0.2, 1.0))
    mesh.update()
    scenes.add_camera((0, 0, 5), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    clrt = render_clrt(bpy_clrt, scene, 1024, 1, 0)[0]["Combined"][..., :3]
    cycles = scenes.render(scene, "CYCLES", 1024, 1, bounces=0)["Combined"][..., :3]
    inner = (slice(1, -1), slice(1, -1))
    assert np.abs(clrt[inner] - cycles[inner]).max() < 4e-3
    assert abs((clrt[inner] - cycles[inner]).mean()) < 1e-4
