"""Navigating Blender node trees (materials, worlds): the active output, what feeds an input (through reroutes),
an input's own value. Shared by the material and world exports; nothing here knows what a node means."""

import bpy
import numpy as np


def uses_nodes(datablock):
    """Whether a material or world is described by its node tree (Blender 5.0 always uses nodes and deprecates
    the `use_nodes` switch)."""
    if getattr(datablock, "node_tree", None) is None:
        return False
    return bpy.app.version >= (5, 0, 0) or bool(datablock.use_nodes)


def active_output(tree, output_type):
    outputs = [n for n in tree.nodes if n.bl_idname == output_type]
    for node in outputs:
        if getattr(node, "is_active_output", False) and getattr(node, "target", "ALL") in {"ALL", "CYCLES"}:
            return node
    return outputs[0] if outputs else None


def linked_node(socket):
    """(node, output socket) feeding an input socket, looking through reroutes; None when unlinked (or the link
    is muted or comes from a reroute with nothing in front)."""
    while socket.is_linked:
        link = socket.links[0]
        if getattr(link, "is_muted", False):
            return None
        node = link.from_node
        if node.bl_idname == "NodeReroute":
            socket = node.inputs[0]
            continue
        return node, link.from_socket
    return None


def socket_value(socket):
    """An input's own (unlinked) value: a float, or an RGB / XYZ float64 array."""
    value = socket.default_value
    try:
        return np.asarray(value[:3], np.float64)
    except TypeError:
        return float(value)


def input_value(node, names, problems, default=None):
    """An input's unlinked value (any of `names`, for renamed sockets); a linked input is noted in `problems`.
    (The world export reads its inputs this way.)"""
    for name in names:
        socket = node.inputs.get(name)
        if socket is None:
            continue
        if socket.is_linked:
            problems.append(f"{node.name}.{name} is linked")
        return socket_value(socket)
    return default
