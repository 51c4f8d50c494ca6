"""The world -> the core's background: a constant radiance (Background node colour x strength), or an environment
texture times strength."""

from dataclasses import dataclass, field

import numpy as np

from .materials import active_output, input_value, linked_node, uses_nodes


@dataclass
class Background:
    color: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))  # radiance, or the texture's factor
    texture: int = -1  # index into the export's textures of an equirectangular environment; -1: none
    rotation: np.ndarray = None  # (3, 3) world -> environment frame; None: identity


def export_world(world, texture_table, warn):
    """The scene's Background (texture_table: export.textures.TextureTable for environment images)."""
    return Background(color=world_color(world, warn))


def world_color(world, warn):
    if world is None:
        return np.zeros(3, np.float32)
    if not uses_nodes(world):
        return np.asarray(world.color[:3], np.float32)
    out = active_output(world.node_tree, "ShaderNodeOutputWorld")
    found = linked_node(out.inputs["Surface"]) if out is not None else None
    if found is None:
        return np.zeros(3, np.float32)
    node = found[0]
    if node.bl_idname != "ShaderNodeBackground":
        warn(f"World {world.name!r}: the {node.bl_label} node is not supported yet (black background)")
        return np.zeros(3, np.float32)
    problems = []
    color = input_value(node, ("Color",), problems) * input_value(node, ("Strength",), problems, 1.0)
    if problems:
        warn(f"World {world.name!r}: " + "; ".join(problems) + " (environment textures come later; using the "
             "unlinked value)")
    return np.asarray(color, np.float32)
