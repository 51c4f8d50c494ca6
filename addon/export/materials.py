"""Material node trees -> (albedo, emission radiance) rows of the core's material table.

Supported: a Principled BSDF (Base Color, Emission Color x Emission Strength), Diffuse BSDF (Color) or Emission
(Color x Strength) node plugged into the active Material Output's Surface. Anything else (other shaders, mix
nodes, textures linked into the inputs) falls back to the material's viewport colour, with one warning per
material.
"""

import bpy
import numpy as np

DEFAULT_ALBEDO = (0.8, 0.8, 0.8)  # Cycles' default surface for objects without a material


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
    """The node feeding an input socket, looking through reroutes; None when unlinked."""
    while socket.is_linked:
        link = socket.links[0]
        node = link.from_node
        if node.bl_idname == "NodeReroute":
            socket = node.inputs[0]
            continue
        return node, link.from_socket
    return None


def input_value(node, names, problems, default=None):
    """An input's unlinked value (any of `names`, for renamed sockets); a linked input is noted in `problems`."""
    for name in names:
        socket = node.inputs.get(name)
        if socket is None:
            continue
        if socket.is_linked:
            problems.append(f"{node.name}.{name} is linked")
        value = socket.default_value
        try:
            return np.asarray(value[:3], np.float64)
        except TypeError:
            return float(value)
    return default


def surface_of(material):
    """(albedo, emission, problems) of one material."""
    problems = []
    fallback = np.asarray(material.diffuse_color[:3], np.float64)
    zero = np.zeros(3)
    if not uses_nodes(material):
        return fallback, zero, problems
    out = active_output(material.node_tree, "ShaderNodeOutputMaterial")
    found = linked_node(out.inputs["Surface"]) if out is not None else None
    if found is None:
        problems.append("no shader is connected to the Material Output")
        return np.zeros(3), zero, problems  # Cycles renders an unconnected surface black
    node, _ = found
    kind = node.bl_idname
    if kind == "ShaderNodeBsdfPrincipled":
        albedo = input_value(node, ("Base Color",), problems)
        emission = input_value(node, ("Emission Color", "Emission"), problems, zero)
        strength = input_value(node, ("Emission Strength",), problems, 1.0)
        for name in ("Metallic", "Transmission Weight", "Transmission"):
            value = input_value(node, (name,), [], 0.0)
            if value and value > 0:
                problems.append(f"{name} is not supported yet (rendered as diffuse)")
                break
        return albedo, emission * strength, problems
    if kind == "ShaderNodeBsdfDiffuse":
        return input_value(node, ("Color",), problems), zero, problems
    if kind == "ShaderNodeEmission":
        color = input_value(node, ("Color",), problems)
        return zero, color * input_value(node, ("Strength",), problems, 1.0), problems
    problems.append(f"the {node.bl_label or kind} node is not supported yet (using the viewport colour)")
    return fallback, zero, problems


class MaterialTable:
    """Global material table; index 0 is the default surface. Each material is converted (and warned about) once."""

    def __init__(self, warn):
        self.warn = warn
        self.albedo = [np.asarray(DEFAULT_ALBEDO, np.float64)]
        self.emission = [np.zeros(3)]
        self._index = {}

    def index(self, material):
        if material is None:
            return 0
        key = material.original.name_full if hasattr(material, "original") else material.name_full
        found = self._index.get(key)
        if found is None:
            albedo, emission, problems = surface_of(material)
            if problems:
                self.warn(f"Material {material.name!r}: " + "; ".join(problems))
            found = len(self.albedo)
            self.albedo.append(np.clip(albedo, 0.0, 1.0))
            self.emission.append(np.maximum(emission, 0.0))
            self._index[key] = found
        return found

    def slot_table(self, obj):
        """Global material index for each of an object's material slots (at least one entry)."""
        ids = [self.index(slot.material) for slot in obj.material_slots]
        return np.asarray(ids or [0], np.int32)

    def arrays(self):
        return np.asarray(self.albedo, np.float32), np.asarray(self.emission, np.float32)
