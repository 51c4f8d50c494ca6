"""The Attribute node and the named Color Attribute (export/attributes.py, export/shader_graph.py, kernels/svm.cl
svm_attribute) against Cycles: mesh attributes of every domain and the common types, a UV map by name, a missing
attribute, rendered as emission (camera rays see it directly: the only noise is the pixel filter's offsets across
the attribute's gradients and face edges) and as a Principled Base Color.

The channels' interpolation and the outputs' definitions are tested against numpy in tests/core/test_attributes.py."""

import numpy as np
import pytest

from . import scenes
from .test_materials import convert, empty_material, shader_node
from .test_principled import render_clrt

pytestmark = pytest.mark.blender

# A 2x2-face plane over [-1, 1]^2, filling an orthographic 16x16 view.
VERTS = [(x, y, 0.0) for y in (-1.0, 0.0, 1.0) for x in (-1.0, 0.0, 1.0)]
FACES = [(0, 1, 4, 3), (1, 2, 5, 4), (3, 4, 7, 6), (4, 5, 8, 7)]
SIZE = 16
SAMPLES = 1024
FIELD = {"FLOAT": "value", "INT": "value", "INT8": "value", "BOOLEAN": "value", "FLOAT_VECTOR": "vector",
         "FLOAT2": "vector", "INT32_2D": "value", "FLOAT_COLOR": "color", "BYTE_COLOR": "color",
         "QUATERNION": "value"}


def random_values(data_type, count, rng):
    """Per element values for one attribute, in ranges that emit visibly."""
    if data_type == "FLOAT":
        return rng.uniform(0.05, 0.95, count)
    if data_type in ("INT", "INT8"):
        return rng.integers(0, 3, count)
    if data_type == "BOOLEAN":
        return rng.integers(0, 2, count).astype(bool)
    if data_type == "FLOAT_VECTOR":
        return rng.uniform(0.05, 0.95, (count, 3))
    if data_type == "FLOAT2":
        return rng.uniform(0.05, 0.95, (count, 2))
    if data_type == "INT32_2D":
        return rng.integers(0, 3, (count, 2))
    return np.concatenate([rng.uniform(0.05, 0.95, (count, 3)), rng.uniform(0.2, 1.0, (count, 1))], 1)


def add_attribute(mesh, name, data_type, domain, seed):
    attr = mesh.attributes.new(name, data_type, domain)
    values = random_values(data_type, len(attr.data), np.random.default_rng(seed))
    # foreach_set reads the array's buffer: give it the property's own item type
    dtype = bool if data_type == "BOOLEAN" else np.int32 if data_type in ("INT", "INT8", "INT32_2D") else np.float32
    attr.data.foreach_set(FIELD[data_type], values.astype(dtype).ravel())
    mesh.update()
    return attr


def combine(nodes, links, r, g, b):
    """A Combine Color of three float sockets (or numbers)."""
    node = nodes.new("ShaderNodeCombineColor")
    for k, v in enumerate((r, g, b)):
        if isinstance(v, (int, float)):
            node.inputs[k].default_value = v
        else:
            links.new(v, node.inputs[k])
    return node


def emitting(name):
    mat, nodes, links, out = empty_material(name)
    emission = shader_node(nodes, "ShaderNodeEmission")
    links.new(emission.outputs[0], out.inputs["Surface"])
    return mat, nodes, links, emission


def attribute_node(nodes, name):
    node = nodes.new("ShaderNodeAttribute")
    node.attribute_name = name
    return node


def rgb_fac_alpha(nodes, links, node, color="Color"):
    """Emission colour (red of Color, Fac, Alpha) of an Attribute node."""
    sep = nodes.new("ShaderNodeSeparateColor")
    links.new(node.outputs[color], sep.inputs[0])
    return combine(nodes, links, sep.outputs[0], node.outputs[2], node.outputs["Alpha"])


def render_both(scene, mat):
    """(CLRT, CLRT at another seed, Cycles) emission images."""
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    clrt, again = (render_clrt(scene_bpy(), scene, SAMPLES, seed, 0)[0]["Combined"][..., :3] for seed in (1, 2))
    cycles = scenes.render(scene, "CYCLES", SAMPLES, 1, bounces=0)["Combined"][..., :3]
    import os
    if os.environ.get("CLRT_MEASURE"):
        d, n = clrt[INNER] - cycles[INNER], clrt[INNER] - again[INNER]
        print(f"\nMEASURE max {np.abs(d).max():.3g} mean {d.mean():.3g} seed-to-seed max {np.abs(n).max():.3g} "
              f"range {cycles[INNER].max():.3g}")
    return clrt, again, cycles


def scene_bpy():
    import bpy
    return bpy


def set_up(scene):
    scene.render.resolution_x = scene.render.resolution_y = SIZE
    scenes.add_camera((0, 0, 5), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)


INNER = (slice(1, -1), slice(1, -1))


def assert_like_cycles(clrt, again, cycles):
    """Inner pixels within three times CLRT's own seed-to-seed difference (the filter noise of this scene in this
    run; measured: CLRT - Cycles at most 2.2 times it where it is above 2e-4) plus 5e-4 (the smooth scenes' floor:
    measured 1.9e-4 with no noise to speak of), the mean within 1e-4 (measured at most 3.7e-5); a corner order
    mixed up or a wrong conversion is off by tenths."""
    diff, noise = clrt[INNER] - cycles[INNER], np.abs(clrt[INNER] - again[INNER]).max()
    assert np.abs(diff).max() < 3 * noise + 5e-4, (np.abs(diff).max(), noise)
    assert abs(diff.mean()) < 1e-4
    assert cycles[INNER].max() > 0.1  # the attribute did reach Cycles' shader


@pytest.mark.parametrize("data_type, domain", [
    ("FLOAT", "POINT"), ("FLOAT_COLOR", "FACE"), ("BYTE_COLOR", "CORNER"), ("FLOAT_VECTOR", "CORNER"),
    ("INT", "FACE"), ("BOOLEAN", "POINT"), ("INT8", "CORNER"), ("FLOAT", "EDGE"), ("FLOAT2", "POINT"),
    ("QUATERNION", "CORNER")])
def test_mesh_attribute_matches_cycles(fresh, bpy_clrt, data_type, domain):
    """A generic attribute on the plane, emitted as (red of Color, Fac, Alpha) of an Attribute node: Cycles'
    conversion of each type (a number f is (f, f, f) with Fac f and alpha 1, a 2D value (x, y, 0) with Fac x, a
    colour keeps its alpha, a quaternion is the float4 (w, x, y, z), Fac is the average), each domain spread onto
    the corners as Cycles does (an edge value averaged onto its vertices).

    Measured (PoCL, bpy 5.0.1): inner pixels within 5.9e-3 of Cycles (integer corners, whose steps of up to 2
    between faces are the steepest; CLRT's seed-to-seed difference there 2.7e-3), 1.9e-4 for the smooth float
    points, mean signed difference at most 3.7e-5."""
    scene = fresh
    set_up(scene)
    mat, nodes, links, emission = emitting("Attribute")
    node = attribute_node(nodes, "attr")
    links.new(rgb_fac_alpha(nodes, links, node).outputs[0], emission.inputs["Color"])
    obj = scenes.mesh_object("Plane", VERTS, FACES, mat=mat)
    add_attribute(obj.data, "attr", data_type, domain, seed=11)
    clrt, again, cycles = render_both(scene, mat)
    assert_like_cycles(clrt, again, cycles)


@pytest.mark.parametrize("data_type", ["INT32_2D", "FLOAT4X4"])
def test_types_cycles_does_not_read_are_missing(fresh, bpy_clrt, data_type):
    """A 2D integer or matrix attribute: Cycles renders it as a missing attribute (Color and Fac 0, Alpha 1,
    measured); so does CLRT, and its export says so. No noise: a constant image (equal to 1e-5)."""
    from addon.export import export_scene
    scene = fresh
    set_up(scene)
    mat, nodes, links, emission = emitting("Unread")
    node = attribute_node(nodes, "attr")
    links.new(rgb_fac_alpha(nodes, links, node).outputs[0], emission.inputs["Color"])
    obj = scenes.mesh_object("Plane", VERTS, FACES, mat=mat)
    attr = obj.data.attributes.new("attr", data_type, "POINT")
    width = len(attr.data[0].value) if data_type != "FLOAT4X4" else 16
    attr.data.foreach_set("value", np.full(width * len(attr.data), 1, np.int32 if data_type == "INT32_2D"
                                           else np.float32))
    obj.data.update()
    _, stats = export_scene(bpy_clrt.context.evaluated_depsgraph_get())
    assert any("'attr'" in w and data_type in w for w in stats.warnings), stats.warnings
    clrt = render_clrt(bpy_clrt, scene, 4, 1, 0)[0]["Combined"][..., :3]
    cycles = scenes.render(scene, "CYCLES", 4, 1, bounces=0)["Combined"][..., :3]
    np.testing.assert_allclose(clrt[INNER], cycles[INNER], atol=1e-5)
    np.testing.assert_allclose(cycles[INNER], np.broadcast_to([0.0, 0.0, 1.0], cycles[INNER].shape), atol=1e-5)


def test_named_color_attribute_and_uv_map_by_name_match_cycles(fresh, bpy_clrt):
    """A named Color Attribute node reading a byte corner colour that is not the render colour attribute (its
    Color's red and Alpha), and an Attribute node naming the second, non-active UV map (its Vector (u, v, 0), Fac
    u), emitted as (red, Fac + z, alpha / 2 + v / 2).

    Measured (PoCL, bpy 5.0.1): inner pixels within 7.8e-4 of Cycles (seed-to-seed 5.2e-4), mean signed difference
    4e-7."""
    scene = fresh
    set_up(scene)
    mat, nodes, links, emission = emitting("Named")
    colour = nodes.new("ShaderNodeVertexColor")
    colour.layer_name = "Paint"
    uv = attribute_node(nodes, "Second")
    sep_colour, sep_uv = nodes.new("ShaderNodeSeparateColor"), nodes.new("ShaderNodeSeparateXYZ")
    links.new(colour.outputs["Color"], sep_colour.inputs[0])
    links.new(uv.outputs["Vector"], sep_uv.inputs[0])
    green = shader_math(nodes, links, "ADD", uv.outputs[2], sep_uv.outputs[2])  # Fac (u) + z (0)
    blue = shader_math(nodes, links, "MULTIPLY_ADD", colour.outputs["Alpha"], 0.5)  # alpha / 2 + v / 2
    links.new(shader_math(nodes, links, "MULTIPLY", sep_uv.outputs[1], 0.5).outputs[0], blue.inputs[2])
    links.new(combine(nodes, links, sep_colour.outputs[0], green.outputs[0], blue.outputs[0]).outputs[0],
              emission.inputs["Color"])
    obj = scenes.mesh_object("Plane", VERTS, FACES, mat=mat)
    mesh = obj.data
    render = mesh.color_attributes.new("Render", "FLOAT_COLOR", "CORNER")
    mesh.color_attributes.render_color_index = 0
    for item in render.data:
        item.color = (0.9, 0.1, 0.1, 1.0)
    add_attribute(mesh, "Paint", "BYTE_COLOR", "CORNER", seed=5)
    mesh.uv_layers.new(name="First")
    second = mesh.uv_layers.new(name="Second")
    mesh.uv_layers.active = mesh.uv_layers["First"]
    mesh.uv_layers["First"].active_render = True
    rng = np.random.default_rng(3)
    second.data.foreach_set("uv", rng.uniform(0.05, 0.95, 2 * len(second.data)).astype(np.float32))
    mesh.update()
    clrt, again, cycles = render_both(scene, mat)
    assert_like_cycles(clrt, again, cycles)
    assert cycles[INNER][..., 2].max() > 0.1


def test_uv_map_node_by_name_matches_cycles(fresh, bpy_clrt):
    """A UV Map node naming the second, non-active UV map, read directly and through an Image Texture (a 2x2
    image, Closest): the emission is (u, v, 0) + the image's colour / 4 (a Mix Add at factor 0.25). Before named
    maps were read, this rendered the active map (the first, all zeros here).

    Measured (PoCL, bpy 5.0.1): inner pixels within 1.2e-3 of Cycles (seed-to-seed 1.2e-3: the image's texel
    edges), mean signed difference 3e-6."""
    import bpy
    scene = fresh
    set_up(scene)
    mat, nodes, links, emission = emitting("UV map")
    uv = nodes.new("ShaderNodeUVMap")
    uv.uv_map = "Second"
    image = bpy.data.images.new("Checker", 2, 2, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    image.pixels.foreach_set(np.array([0.8, 0.2, 0.4, 1, 0.1, 0.9, 0.3, 1, 0.5, 0.5, 0.9, 1, 0.2, 0.1, 0.7, 1],
                                      np.float32))
    tex = nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation = image, "Closest"
    links.new(uv.outputs["UV"], tex.inputs["Vector"])
    add = nodes.new("ShaderNodeMix")
    add.data_type, add.blend_type = "RGBA", "ADD"
    add.inputs["Factor"].default_value = 0.25
    links.new(uv.outputs["UV"], add.inputs["A"])
    links.new(tex.outputs["Color"], add.inputs["B"])
    links.new(add.outputs["Result"], emission.inputs["Color"])
    obj = scenes.mesh_object("Plane", VERTS, FACES, mat=mat)
    mesh = obj.data
    first = mesh.uv_layers.new(name="First")
    second = mesh.uv_layers.new(name="Second")
    first.data.foreach_set("uv", np.zeros(2 * len(first.data), np.float32))
    mesh.uv_layers.active = first
    first.active_render = True
    second.data.foreach_set("uv", np.random.default_rng(9).uniform(0.05, 0.95, 2 * len(second.data)).astype(np.float32))
    mesh.update()
    clrt, again, cycles = render_both(scene, mat)
    assert_like_cycles(clrt, again, cycles)


def test_missing_attribute_matches_cycles(fresh, bpy_clrt):
    """Two planes share one material; only the left one has the attribute. Where it is missing Cycles' Attribute
    gives Color 0, Fac 0 and Alpha 1, a named Color Attribute Alpha 0: emitted as (Attribute Alpha, Color
    Attribute Alpha, Fac + Color's red + 0.25), the right plane is (1, 0, 0.25), the left its values. No noise
    but the filter's at the planes' edges (those pixels are left out)."""
    scene = fresh
    set_up(scene)
    mat, nodes, links, emission = emitting("Missing")
    node = attribute_node(nodes, "attr")
    colour = nodes.new("ShaderNodeVertexColor")
    colour.layer_name = "attr"
    sep = nodes.new("ShaderNodeSeparateColor")
    links.new(node.outputs["Color"], sep.inputs[0])
    total = shader_math(nodes, links, "ADD", node.outputs[2], sep.outputs[0])
    total = shader_math(nodes, links, "ADD", total.outputs[0], 0.25)
    links.new(combine(nodes, links, node.outputs["Alpha"], colour.outputs["Alpha"], total.outputs[0]).outputs[0],
              emission.inputs["Color"])
    left = scenes.mesh_object("Left", VERTS, FACES, mat=mat)
    add_attribute(left.data, "attr", "FLOAT_COLOR", "FACE", seed=2)
    right = scenes.mesh_object("Right", VERTS, FACES, mat=mat)
    left.scale = right.scale = (0.5, 1.0, 1.0)
    left.location, right.location = (-0.5, 0.0, 0.0), (0.5, 0.0, 0.0)
    bpy_clrt.context.view_layer.update()
    clrt, again, cycles = render_both(scene, mat)
    keep = np.ones((SIZE, SIZE), bool)
    keep[:, SIZE // 2 - 1:SIZE // 2 + 1] = False  # the planes' common edge
    keep[:, SIZE // 4 - 1:SIZE // 4 + 1] = keep[:, 3 * SIZE // 4 - 1:3 * SIZE // 4 + 1] = False  # face edges
    keep[SIZE // 2 - 1:SIZE // 2 + 1] = False
    keep[0], keep[-1], keep[:, 0], keep[:, -1] = False, False, False, False
    np.testing.assert_allclose(clrt[keep], cycles[keep], atol=1e-3)
    right_side = cycles[:, SIZE // 2 + 1:-1][keep[:, SIZE // 2 + 1:-1]]
    np.testing.assert_allclose(right_side, np.broadcast_to([1.0, 0.0, 0.25], right_side.shape), atol=1e-3)  # Cycles' own missing values, so the test checks what it thinks


def shader_math(nodes, links, op, a, b):
    node = nodes.new("ShaderNodeMath")
    node.operation = op
    for k, v in enumerate((a, b)):
        if isinstance(v, (int, float)):
            node.inputs[k].default_value = v
        else:
            links.new(v, node.inputs[k])
    return node


def object_attribute_material(name, kind):
    """Emission (red of Color, Fac, Alpha) of an Object / Instancer Attribute node."""
    mat, nodes, links, emission = emitting(f"{kind} {name}")
    node = attribute_node(nodes, name)
    node.attribute_type = kind
    links.new(rgb_fac_alpha(nodes, links, node).outputs[0], emission.inputs["Color"])
    return mat


def four_planes(mat):
    """Four planes in a row (each 0.5 wide, filling the view), sharing `mat`."""
    objs = []
    for k in range(4):
        obj = scenes.mesh_object(f"P{k}", VERTS, FACES, mat=mat)
        obj.scale = (0.25, 1.0, 1.0)
        obj.location = (-0.75 + 0.5 * k, 0.0, 0.0)
        objs.append(obj)
    return objs


def columns(image):
    """Each plane's pixels (its 4 columns, less the one at each of its edges), rows 1 .. -1."""
    return [image[1:-1, 4 * k + 1:4 * k + 3] for k in range(4)]


@pytest.mark.parametrize("name", ["tint", "color"])
def test_object_attribute_matches_cycles(fresh, bpy_clrt, name):
    """An Object attribute: the custom property "tint" of each object (a float array of 3, of 4, a float, none) or
    the RNA property "color" (the object colour), as each engine reads it per object: red of Color, Fac (the
    average) and Alpha (1 for a number or a 3-array, 0 where the property is missing). Constant per plane: no noise
    but the filter's at the planes' edges (those columns are left out); measured: equal to 1e-6."""
    scene = fresh
    set_up(scene)
    mat = object_attribute_material(name, "OBJECT")
    objs = four_planes(mat)
    objs[0]["tint"] = (0.2, 0.5, 0.8)
    objs[1]["tint"] = (0.9, 0.3, 0.6, 0.4)
    objs[2]["tint"] = 0.35
    for obj, colour in zip(objs, [(0.1, 0.2, 0.3, 1.0), (0.7, 0.6, 0.2, 0.5), (0.4, 0.9, 0.1, 0.25),
                                  (0.3, 0.3, 0.8, 0.75)]):
        obj.color = colour
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    clrt = render_clrt(bpy_clrt, scene, 16, 1, 0)[0]["Combined"][..., :3]
    cycles = scenes.render(scene, "CYCLES", 16, 1, bounces=0)["Combined"][..., :3]
    for k, (ours, theirs) in enumerate(zip(columns(clrt), columns(cycles))):
        np.testing.assert_allclose(ours, theirs, atol=1e-5, err_msg=f"plane {k}")
    assert np.ptp(np.stack([c.mean((0, 1)) for c in columns(cycles)]), axis=0).max() > 0.1  # planes differ


def test_an_object_attribute_named_like_a_collection_is_missing_and_fast(fresh, bpy_clrt):
    """An Object attribute named like an RNA path to a collection ("data.vertices") reads as missing, as Cycles
    reads only numbers and arrays of up to 4 floats, and costs no more than any name: the lookup listed the
    collection first, a Python object per vertex (measured 0.12-0.24 s per instance for 90,601 vertices, 31 s for an
    export of many instances). Bound: the fastest of 5 lookups under 20 ms (measured 0.01 ms), a sixth of the
    old cost. Short paths still resolve: "location" is (x, y, z, 1), "data.vertices[1].co" a vertex."""
    import time
    import bpy
    from addon.export import attributes
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=300, y_subdivisions=300, size=2, location=(0.5, 0.25, 0.0))
    obj = bpy.context.active_object
    assert len(obj.data.vertices) == 90601
    seconds = []
    for _ in range(5):
        start = time.perf_counter()
        value = attributes.instance_rgba(None, obj, "OBJECT", "data.vertices")
        seconds.append(time.perf_counter() - start)
    assert value == (0.0, 0.0, 0.0, 0.0)  # missing
    assert min(seconds) < 0.02, seconds
    assert attributes.instance_rgba(None, obj, "OBJECT", "location") == (0.5, 0.25, 0.0, 1.0)
    co = tuple(obj.data.vertices[1].co)
    np.testing.assert_allclose(attributes.instance_rgba(None, obj, "OBJECT", "data.vertices[1].co"), (*co, 1.0))


def test_instancer_attribute_matches_cycles(fresh, bpy_clrt):
    """An Instancer attribute on a collection instanced by two empties, each with its own "tint" (one a colour
    array, one a float), and the plane itself with another: an instance reads its instancer's property; the plane
    left in the scene (not an instance) reads its own. Measured: equal to 1e-6."""
    import bpy
    scene = fresh
    set_up(scene)
    mat = object_attribute_material("tint", "INSTANCER")
    plane = scenes.mesh_object("Source", VERTS, FACES, mat=mat)
    plane.scale = (0.25, 1.0, 1.0)
    plane.location = (-0.75, 0.0, 0.0)
    plane["tint"] = (0.8, 0.1, 0.1, 1.0)
    collection = bpy.data.collections.new("Instanced")
    collection.objects.link(plane)
    for k, tint in ((1, (0.2, 0.7, 0.4, 0.5)), (2, 0.6)):
        empty = bpy.data.objects.new(f"Instancer{k}", None)
        empty.instance_type = "COLLECTION"
        empty.instance_collection = collection
        empty.location = (0.5 * k, 0.0, 0.0)
        empty["tint"] = tint
        scene.collection.objects.link(empty)
    bpy.context.view_layer.update()
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    clrt = render_clrt(bpy_clrt, scene, 16, 1, 0)[0]["Combined"][..., :3]
    cycles = scenes.render(scene, "CYCLES", 16, 1, bounces=0)["Combined"][..., :3]
    for k, (ours, theirs) in enumerate(zip(columns(clrt)[:3], columns(cycles)[:3])):
        np.testing.assert_allclose(ours, theirs, atol=1e-5, err_msg=f"plane {k}")
    assert np.ptp(np.stack([c.mean((0, 1)) for c in columns(cycles)[:3]]), axis=0).max() > 0.1


def test_view_layer_attribute_matches_cycles(fresh, bpy_clrt):
    """View Layer attributes, one constant for the render: a view layer's custom property (a colour array), a
    scene's (a float), a world's (an integer), the RNA path "frame_current" of the scene, and a missing name, each
    on its own plane as (red of Color, Fac, Alpha). Measured: equal to 1e-6."""
    import bpy
    scene = fresh
    set_up(scene)
    view_layer = bpy.context.view_layer
    view_layer["layer_tint"] = (0.3, 0.6, 0.9, 0.5)
    scene["scene_tint"] = 0.45
    scene.world["world_tint"] = 2
    scene.frame_current = 3
    names = ["layer_tint", "scene_tint", "world_tint", "frame_current"]
    for k, name in enumerate(names):
        mat = object_attribute_material(name, "VIEW_LAYER")
        obj = scenes.mesh_object(f"P{k}", VERTS, FACES, mat=mat)
        obj.scale = (0.25, 1.0, 1.0)
        obj.location = (-0.75 + 0.5 * k, 0.0, 0.0)
    missing, nodes, links, emission = emitting("Missing")
    node = attribute_node(nodes, "nothing")
    node.attribute_type = "VIEW_LAYER"
    links.new(rgb_fac_alpha(nodes, links, node).outputs[0], emission.inputs["Color"])
    clrt = render_clrt(bpy_clrt, scene, 16, 1, 0)[0]["Combined"][..., :3]
    cycles = scenes.render(scene, "CYCLES", 16, 1, bounces=0)["Combined"][..., :3]
    for k, (ours, theirs) in enumerate(zip(columns(clrt), columns(cycles))):
        np.testing.assert_allclose(ours, theirs, atol=1e-5, err_msg=names[k])
    assert np.ptp(np.stack([c.mean((0, 1)) for c in columns(cycles)]), axis=0).max() > 0.1
    obj = bpy.data.objects["P3"]
    obj.data.materials[0] = missing
    clrt = render_clrt(bpy_clrt, scene, 16, 1, 0)[0]["Combined"][..., :3]
    cycles = scenes.render(scene, "CYCLES", 16, 1, bounces=0)["Combined"][..., :3]
    np.testing.assert_allclose(columns(clrt)[3], columns(cycles)[3], atol=1e-5, err_msg="missing")


def test_attribute_driven_principled_matches_cycles(fresh, bpy_clrt):
    """The sphere on the floor (test_materials.sphere_on_floor) with a Principled BSDF whose Base Color is a point
    colour attribute (a colour field over the sphere's vertices) and whose Roughness is a face float attribute's
    Fac: the whole image with compare.py's bounds, then the sphere per colour channel, 512 samples, two seeds each.

    Measured (PoCL, bpy 5.0.1): image mean -0.43/-0.26/-0.38% (R/G/B), noise ratio 1.26, sphere within 0.07%;
    the worst 8x8 block 3.3% from Cycles (about 2.8x the default 1% bound). That is the Principled sphere's own
    difference, not the attributes': with the roughness constant, the same scene with its Base Color from the
    attribute and from Object coordinates (the same linear field: a point attribute is interpolated as the
    positions are) gives images equal within 5e-7 in either engine and the same comparison to the last digit
    (worst block 3.4%); test_shader_nodes' Ramped Principled allows 5% in its blocks for the same reason."""
    from .test_materials import compare_sphere, sphere_on_floor

    def make():
        mat, nodes, links, out = empty_material("Attribute Principled")
        bsdf = shader_node(nodes, "ShaderNodeBsdfPrincipled")
        links.new(bsdf.outputs[0], out.inputs["Surface"])
        links.new(attribute_node(nodes, "paint").outputs["Color"], bsdf.inputs["Base Color"])
        links.new(attribute_node(nodes, "rough").outputs[2], bsdf.inputs["Roughness"])
        return mat

    scene = sphere_on_floor(make)
    sphere = next(o for o in scene.objects if o.name.startswith("Sphere"))
    mesh = sphere.data
    co = np.empty(3 * len(mesh.vertices), np.float32)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3) / 0.6
    paint = mesh.attributes.new("paint", "FLOAT_COLOR", "POINT")
    rgba = np.concatenate([0.5 + 0.45 * co, np.ones((co.shape[0], 1))], 1)
    paint.data.foreach_set("color", rgba.astype(np.float32).ravel())
    rough = mesh.attributes.new("rough", "FLOAT", "FACE")
    # a function of each face's centre (the primitive's face order differs from one Blender process to the next)
    centres = np.empty(3 * len(mesh.polygons), np.float32)
    mesh.polygons.foreach_get("center", centres)
    x, y, z = centres.reshape(-1, 3).T / 0.6
    rough.data.foreach_set("value", (0.5 + 0.3 * np.sin(9.0 * x) * np.cos(7.0 * y + 3.0 * z)).astype(np.float32))
    mesh.update()
    compare_sphere(bpy_clrt, scene, 512, "Attribute-driven Principled", local_systematic=0.05, reason=(
        "the Principled sphere's blocks differ from Cycles by 3-4% whether its Base Color comes from an "
        "attribute or from Object coordinates (measured identical), as in test_shader_nodes' Ramped Principled"))


def test_world_attributes_match_cycles(fresh, bpy_clrt):
    """A world whose Background colour is (red of a View Layer attribute's Color, a Geometry attribute's Alpha, an
    Object attribute's Fac): the view layer's property, and what the background reads for the others (a missing
    attribute's alpha 1, an object's zero). The camera sees only the world: no noise (equal to 1e-5)."""
    import bpy
    scene = fresh
    set_up(scene)
    bpy.context.view_layer["sky"] = (0.35, 0.2, 0.1)
    tree = scene.world.node_tree
    background = tree.nodes["Background"]
    background.inputs["Strength"].default_value = 1.0
    nodes, links = tree.nodes, tree.links
    layer, geometry, obj = (attribute_node(nodes, name) for name in ("sky", "paint", "tint"))
    layer.attribute_type, obj.attribute_type = "VIEW_LAYER", "OBJECT"
    sep = nodes.new("ShaderNodeSeparateColor")
    links.new(layer.outputs["Color"], sep.inputs[0])
    links.new(combine(nodes, links, sep.outputs[0], geometry.outputs["Alpha"], obj.outputs[2]).outputs[0],
              background.inputs["Color"])
    clrt = render_clrt(bpy_clrt, scene, 4, 1, 0)[0]["Combined"][..., :3]
    cycles = scenes.render(scene, "CYCLES", 4, 1, bounces=0)["Combined"][..., :3]
    np.testing.assert_allclose(clrt, cycles, atol=1e-5)
    np.testing.assert_allclose(cycles, np.broadcast_to([0.35, 1.0, 0.0], cycles.shape), atol=1e-5)


def test_geometry_nodes_instance_attribute_matches_cycles(fresh, bpy_clrt):
    """Geometry nodes put four planes on a line (Instance on Points) and store a float "tint" on the instance
    domain (0.1 + 0.25 x index), joined with the host's own (tiny) mesh; the host has its own "tint" property
    too. An Instancer attribute reads the
    instance attribute first, as Cycles: (red of Color, Fac, Alpha) = (tint, tint, 1) per plane. Constant per
    plane: equal to 1e-5."""
    import bpy
    scene = fresh
    set_up(scene)
    mat = object_attribute_material("tint", "INSTANCER")
    host = scenes.mesh_object("Host", *scenes.quad(0.01), location=(0, 0, -1))
    host["tint"] = 0.9
    tree = bpy.data.node_groups.new("Line", "GeometryNodeTree")
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes, links = tree.nodes, tree.links
    line = nodes.new("GeometryNodeMeshLine")
    line.inputs["Count"].default_value = 4
    line.inputs["Start Location"].default_value = (-0.75, 0.0, 0.0)
    line.inputs["Offset"].default_value = (0.5, 0.0, 0.0)
    plane = nodes.new("GeometryNodeMeshGrid")
    plane.inputs["Size X"].default_value, plane.inputs["Size Y"].default_value = 0.5, 2.0
    plane.inputs["Vertices X"].default_value = plane.inputs["Vertices Y"].default_value = 2
    setmat = nodes.new("GeometryNodeSetMaterial")
    setmat.inputs["Material"].default_value = mat
    links.new(plane.outputs["Mesh"], setmat.inputs["Geometry"])
    inst = nodes.new("GeometryNodeInstanceOnPoints")
    links.new(line.outputs["Mesh"], inst.inputs["Points"])
    links.new(setmat.outputs["Geometry"], inst.inputs["Instance"])
    store = nodes.new("GeometryNodeStoreNamedAttribute")
    store.data_type, store.domain = "FLOAT", "INSTANCE"
    store.inputs["Name"].default_value = "tint"
    index = nodes.new("GeometryNodeInputIndex")
    value = shader_math(nodes, links, "MULTIPLY_ADD", index.outputs[0], 0.25)
    value.inputs[2].default_value = 0.1
    links.new(inst.outputs["Instances"], store.inputs["Geometry"])
    links.new(value.outputs[0], store.inputs["Value"])
    out = nodes.new("NodeGroupOutput")
    join = nodes.new("GeometryNodeJoinGeometry")
    group_in = nodes.new("NodeGroupInput")
    links.new(store.outputs["Geometry"], join.inputs[0])
    links.new(group_in.outputs[0], join.inputs[0])
    links.new(join.outputs[0], out.inputs[0])
    host.modifiers.new("Line", "NODES").node_group = tree
    bpy.context.view_layer.update()
    surface, warnings, _ = convert(mat)
    assert warnings == [] and surface.program is not None
    clrt = render_clrt(bpy_clrt, scene, 16, 1, 0)[0]["Combined"][..., :3]
    cycles = scenes.render(scene, "CYCLES", 16, 1, bounces=0)["Combined"][..., :3]
    for k, (ours, theirs) in enumerate(zip(columns(clrt), columns(cycles))):
        np.testing.assert_allclose(theirs, np.broadcast_to([0.1 + 0.25 * k, 0.1 + 0.25 * k, 1.0], theirs.shape),
                                   atol=1e-5, err_msg=f"Cycles, plane {k}")
        np.testing.assert_allclose(ours, theirs, atol=1e-5, err_msg=f"plane {k}")
