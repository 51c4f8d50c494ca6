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
    unknown = nodes.new("ShaderNodeAttribute")
    links.new(unknown.outputs["Fac"], bsdf.inputs["Metallic"])
    links.new(unknown.outputs["Fac"], bsdf.inputs["IOR"])
    surface, warnings, _ = convert(cyc)
    text = "; ".join(warnings)
    assert text.count(f"'{unknown.name}'") == 1 and "cycle" not in text, text
    assert set(surface.program.bindings[0]) == {"roughness"}
    assert surface.closures[0].metallic == 0.0 and surface.closures[0].ior == pytest.approx(1.5)
