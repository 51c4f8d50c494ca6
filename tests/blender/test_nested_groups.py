"""Node groups nested hundreds deep, as Cycles renders them: the export crossed each group boundary by recursion
(six Python frames a level), so 60-90 levels stopped it with "couldn't create BPy_rna object" or RecursionError.

The material: Texture Coordinate (Generated) passes down through every level's Group Input (a Vector socket) to
the innermost group, which builds a colour from it (Separate XYZ, Combine Color, Invert), passed back up through
every level's Group Output (a Color socket) into the Base Color. Its flat twin has the same nodes without groups:
the two must compile to the same program, and the nested one must render as Cycles renders it."""

import numpy as np
import pytest

from . import compare, scenes
from .test_materials import convert, empty_material, shader_node

pytestmark = pytest.mark.blender


def colour_nodes(nodes, links, vector_out):
    """Separate XYZ -> Combine Color (x, y, 0.4) -> Invert 0.3, from `vector_out`; returns the Invert's output."""
    sep = nodes.new("ShaderNodeSeparateXYZ")
    links.new(vector_out, sep.inputs[0])
    combine = nodes.new("ShaderNodeCombineColor")
    links.new(sep.outputs["X"], combine.inputs[0])
    links.new(sep.outputs["Y"], combine.inputs[1])
    combine.inputs[2].default_value = 0.4
    invert = nodes.new("ShaderNodeInvert")
    invert.inputs["Fac"].default_value = 0.3
    links.new(combine.outputs[0], invert.inputs["Color"])
    return invert.outputs[0]


def nested_groups(depth):
    """The outermost of `depth` nested groups (Vector in, Color out), the colour nodes in the innermost."""
    import bpy
    inner = None
    for level in range(depth):
        group = bpy.data.node_groups.new(f"Level {depth - level}", "ShaderNodeTree")
        group.interface.new_socket("Vector", in_out="INPUT", socket_type="NodeSocketVector")
        group.interface.new_socket("Color", in_out="OUTPUT", socket_type="NodeSocketColor")
        gin, gout = group.nodes.new("NodeGroupInput"), group.nodes.new("NodeGroupOutput")
        if inner is None:
            result = colour_nodes(group.nodes, group.links, gin.outputs[0])
        else:
            node = group.nodes.new("ShaderNodeGroup")
            node.node_tree = inner
            group.links.new(gin.outputs[0], node.inputs[0])
            result = node.outputs[0]
        group.links.new(result, gout.inputs[0])
        inner = group
    return inner


def material(depth):
    """A Lambertian Principled BSDF whose Base Color comes through `depth` nested groups (0: the flat twin)."""
    mat, nodes, links, out = empty_material(f"Nested {depth}")
    bsdf = shader_node(nodes, "ShaderNodeBsdfPrincipled", Roughness=0.5)
    bsdf.inputs["Specular IOR Level"].default_value = 0.0
    links.new(bsdf.outputs[0], out.inputs["Surface"])
    coords = nodes.new("ShaderNodeTexCoord")
    if depth == 0:
        colour = colour_nodes(nodes, links, coords.outputs["Generated"])
    else:
        node = nodes.new("ShaderNodeGroup")
        node.node_tree = nested_groups(depth)
        links.new(coords.outputs["Generated"], node.inputs[0])
        colour = node.outputs[0]
    links.new(colour, bsdf.inputs["Base Color"])
    return mat


@pytest.mark.parametrize("depth", [100, 500])
def test_deeply_nested_groups_compile_as_their_flat_twin(fresh, bpy_clrt, depth):
    flat, flat_warnings, _ = convert(material(0))
    nested, warnings, _ = convert(material(depth))
    assert warnings == [] == flat_warnings
    assert nested.program is not None and flat.program is not None
    np.testing.assert_array_equal(nested.program.records, flat.program.records)
    assert nested.program.bindings == flat.program.bindings


def test_a_hundred_nested_groups_render_as_in_cycles(fresh, bpy_clrt):
    """The 100-deep material on the sun-lit plane of the texture tests (Generated coordinates span the plane),
    against Cycles through compare.py (two seeds each, direct light only)."""
    scene = scenes.empty_scene(48, 48)
    scenes.textured_plane(scene, material(100))
    renders = [scenes.render(scene, e, 64, seed, bounces=0) for e in ("CLRT", "CYCLES") for seed in (1, 2)]
    report = compare.compare(*renders, "a hundred nested groups")
    assert report["worst_block_rel_diff"] < 0.01, report
