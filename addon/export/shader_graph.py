"""Shader node graphs -> shader programs (core/svm.py): what feeds a closure input (Math, Color Ramp, Texture
Coordinate, Mapping, Bump, ...) compiled into instructions the device interpreter runs per shading point
(kernels/svm_run.cl).

`GraphCompiler.input(socket, want)` returns a core.svm.Value holding that input's value at the shading point, or
None when something on the way cannot be compiled: the material walk then names the node once and uses the
input's own value, as before programs existed. Node groups are inlined (their Group Input/Output looked through),
reroutes and muted nodes looked through (a muted node passes its internal link on), and a cycle in the graph is
refused with a warning.

Adding a node: a method decorated with @_node("ShaderNodeX") that returns (Value, kind) for the requested output
socket, built with the ProgramBuilder (`self.b`) from its inputs (`self.input(node.inputs[...], kind)`). Kinds
are "float", "vector" and "color" (a colour is a vector in registers; the kinds decide Blender's implicit
conversions). Procedural textures are compiled by export/texture_nodes.py, whose TEXTURE_NODES table this module
reads (see `emit_texture`); neither module imports the other's compiler (a node function gets the GraphCompiler as
its first argument).
"""

import numpy as np

from ..core import svm
from ..core import svm_textures
from ..core.svm import ProgramBuilder
from .attributes import AttributeChannels
from .texture_nodes import TEXTURE_NODES
from .unsupported import Unsupported

# bl_idname -> method(compiler, node, output socket) -> (Value, kind)
_NODES = {}


def _node(*kinds):
    def register(method):
        for kind in kinds:
            _NODES[kind] = method
        return method
    return register


class GraphCycle(Exception):
    pass


_SOCKET_KINDS = {"VALUE": "float", "INT": "float", "BOOLEAN": "float", "VECTOR": "vector", "RGBA": "color"}


def _by_identifier(sockets, identifier):
    for s in sockets:
        if s.identifier == identifier:
            return s
    return None


class GraphCompiler:
    """Compiles the inputs of one material's closures into one program."""

    def __init__(self, textures=None, note=None, attributes=None):
        self.b = ProgramBuilder()
        self.textures = textures  # export.textures.TextureTable for Image Texture nodes read in a program
        # export.attributes.AttributeChannels: the attribute names read, each a channel of the scene (the world's
        # own registry goes nowhere: the background reads every attribute as missing, as Cycles does)
        self.attributes = attributes if attributes is not None else AttributeChannels()
        self.note = note or (lambda message, node=None: None)  # note(message, node): a problem, once per node
        self._memo = {}
        self._visiting = set()
        self._groups = ()  # the group nodes we are inside, outermost first
        self._bump = 0  # 0, or the Bump offset (1, 2) the height being compiled is evaluated at
        self.origins = {}  # builder instruction index -> the node that emitted it (see _compile)

    # --- entry point -----------------------------------------------------------------------------------------
    def input(self, socket, want):
        """A Value for an input socket converted to `want` ("float", "vector", "color"), or None (noted) when
        the graph feeding it cannot be compiled."""
        try:
            return self._socket(socket, want)
        except Unsupported as e:
            self.note(f"{e} is not supported (linked into {socket.node.name} {socket.name}; using that input's "
                      f"own value)", e.node)
        except GraphCycle:
            self.note(f"the node graph feeding {socket.node.name} {socket.name} has a cycle (using that input's "
                      f"own value)")
        except svm.ProgramError as e:
            self.note(f"{socket.node.name} {socket.name}: {e} (using that input's own value)")
        return None

    # --- sockets and conversions -----------------------------------------------------------------------------
    def constant(self, socket, want):
        value = getattr(socket, "default_value", 0.0)
        try:
            arr = np.asarray(value[:], np.float64)
        except TypeError:
            arr = np.asarray([float(value)])
        kind = _SOCKET_KINDS.get(socket.type, "float")
        if kind == "float":
            return self.convert(self.b.const(float(arr[0])), "float", want)
        return self.convert(self.b.const(arr[:3]), kind, want)

    def convert(self, value, kind, want):
        """Blender's implicit conversions between socket kinds."""
        if kind == want or {kind, want} == {"vector", "color"}:
            return value
        if want == "float":
            return self.b.convert("luminance" if kind == "color" else "average", value)
        return self.b.convert("splat", value)

    def _socket(self, socket, want):
        """The value of an input socket (its link, or its own value).

        Group boundaries are crossed in this loop, not by recursion: into a Group node (to the input of its
        Group Output that feeds the output read) and out through a Group Input (to the group node's input), so
        groups nested 500 deep cost no Python stack (each level used to take six frames: Python's recursion
        limit, or bpy's 'couldn't create BPy_rna object', stopped the export at 60-90 levels; Cycles flattens
        them). Each boundary converts to its socket's kind on the way out, in order, as compiling each level
        did; the node finally reached is compiled (and memoised) under the group context found."""
        saved = self._groups
        through = []  # the kinds of the boundary sockets crossed, outermost first: converted to, innermost first
        seen = set()
        try:
            while True:
                link = self._link(socket)
                if link is None:
                    value, kind = self.constant(socket, _SOCKET_KINDS.get(socket.type, "float")), \
                        _SOCKET_KINDS.get(socket.type, "float")
                    break
                node, out = link
                kind_name = node.bl_idname if node is not None else None
                if kind_name not in ("ShaderNodeGroup", "NodeGroupInput"):
                    value, kind = self.output(node, out)
                    break
                place = (tuple(g.as_pointer() for g in self._groups), node.as_pointer(), out.identifier)
                if place in seen:
                    raise GraphCycle()
                seen.add(place)
                through.append(_SOCKET_KINDS.get(out.type, "float"))
                if kind_name == "ShaderNodeGroup":
                    socket = self._group_output_socket(node, out)
                    self._groups = self._groups + (node,)
                    continue
                if not self._groups:
                    raise Unsupported(node, "a Group Input outside a group")
                group = self._groups[-1]
                socket = _by_identifier(group.inputs, out.identifier)
                if socket is None:  # an input the group node lacks (a stale interface): Blender reads zero
                    value, kind = self.b.const(0.0), through.pop()
                    break
                self._groups = self._groups[:-1]
        finally:
            self._groups = saved
        for boundary in reversed(through):
            value, kind = self.convert(value, kind, boundary), boundary
        return self.convert(value, kind, want)

    def _link(self, socket):
        """(node, output socket) feeding an input, through reroutes, muted nodes and group boundaries; None when
        unlinked (then the socket's own value counts)."""
        while socket.is_linked:
            link = socket.links[0]
            if getattr(link, "is_muted", False) or not getattr(link, "is_valid", True):
                return None
            node, out = link.from_node, link.from_socket
            if node.bl_idname == "NodeReroute":
                socket = node.inputs[0]
                continue
            if node.mute:
                through = [l for l in node.internal_links if l.to_socket == out]
                if not through:
                    return (None, out)  # a muted node without a pass-through gives its output's default
                socket = through[0].from_socket
                continue
            return node, out
        return None

    def output(self, node, out):
        """(Value, kind) of a node's output socket, compiled once per group context and Bump offset."""
        if node is None:  # muted without a pass-through: Blender outputs zero
            return self.b.const(0.0), _SOCKET_KINDS.get(out.type, "float")
        key = (tuple(g.as_pointer() for g in self._groups), self._bump, node.as_pointer(), out.identifier)
        found = self._memo.get(key)
        if found is not None:
            return found
        if key in self._visiting:
            raise GraphCycle()
        self._visiting.add(key)
        try:
            result = self._compile(node, out)
        finally:
            self._visiting.discard(key)
        self._memo[key] = result
        return result

    def _compile(self, node, out):
        """Compile one node's output, and note it as the origin of the instructions it emitted itself (the nodes
        it reads were compiled first and keep theirs): `origins[k]` is the node of the builder's k-th
        instruction, so a property of the encoded program (an opcode that reads the shading point) can be
        traced to a node by name."""
        start = len(self.b.instructions)
        result = self._compile_node(node, out)
        for k in range(start, len(self.b.instructions)):
            self.origins.setdefault(k, node)
        return result

    def _compile_node(self, node, out):
        kind = node.bl_idname
        method = _NODES.get(kind)
        if method is not None:
            return method(self, node, out)
        function = TEXTURE_NODES.get(kind)
        if function is not None:
            return function(self, node, out)
        raise Unsupported(node)

    def inp(self, node, key, want):
        """A node input by name or identifier (first match), as `want`."""
        socket = node.inputs.get(key) or _by_identifier(node.inputs, key)
        if socket is None:
            raise Unsupported(node, f"no input {key!r}")
        return self._socket(socket, want)

    def linked(self, node, key):
        socket = node.inputs.get(key) or _by_identifier(node.inputs, key)
        return socket is not None and self._link(socket) is not None

    # --- groups ----------------------------------------------------------------------------------------------
    @staticmethod
    def _group_output_node(tree):
        outs = [n for n in tree.nodes if n.bl_idname == "NodeGroupOutput"]
        for n in outs:
            if getattr(n, "is_active_output", False):
                return n
        return outs[0] if outs else None

    def _group_output_socket(self, node, out):
        """The input of a Group node's Group Output that feeds its output `out`."""
        tree = node.node_tree
        if tree is None:
            raise Unsupported(node, "no node group")
        gout = self._group_output_node(tree)
        if gout is None:
            raise Unsupported(node, "the group has no Group Output")
        socket = _by_identifier(gout.inputs, out.identifier)
        if socket is None:
            raise Unsupported(node, f"the group has no output {out.name!r}")
        return socket

    # --- textures --------------------------------------------------------------------------------------------
    def texture_vector(self, node, default="generated"):
        """A texture node's Vector input: its link, or the coordinates Blender uses when it is unlinked."""
        socket = node.inputs.get("Vector")
        if socket is not None and self._link(socket) is not None:
            return self._socket(socket, "vector")
        return self.b.geometry(default)

    def emit_texture(self, opcode, variant, vector, inputs=(), constants=None):
        """One texture instruction (opcode in SVM_TEXTURE_FIRST .. LAST) as types.h encodes it: the Vector and the
        first six inputs in the header, up to 16 more in the first data record, then the constant records
        (core/svm_textures.emit, which export/texture_nodes.py's nodes use through their own encoders)."""
        if not svm.SVM_TEXTURE_FIRST <= opcode <= svm.SVM_TEXTURE_LAST:
            raise ValueError(f"texture opcodes are {svm.SVM_TEXTURE_FIRST}..{svm.SVM_TEXTURE_LAST}")
        return svm_textures.emit(self.b, opcode, variant, vector, inputs, constants)


# --- input and coordinate nodes ----------------------------------------------------------------------------
@_node("ShaderNodeValue")
def _value(c, node, out):
    return c.b.const(float(node.outputs[0].default_value)), "float"


@_node("ShaderNodeRGB")
def _rgb(c, node, out):
    return c.b.const(np.asarray(node.outputs[0].default_value[:3], np.float64)), "color"


_TEXCOORD = {"Generated": "generated", "Normal": "object_normal", "UV": "uv", "Object": "object",
             "Camera": "camera", "Window": "window", "Reflection": "reflection"}


@_node("ShaderNodeTexCoord")
def _texcoord(c, node, out):
    if out.name == "Object" and getattr(node, "object", None) is not None:
        raise Unsupported(node, "Object output of another object")
    which = _TEXCOORD.get(out.name)
    if which is None:
        raise Unsupported(node, f"output {out.name}")
    return c.b.geometry(which), "vector"


@_node("ShaderNodeUVMap")
def _uvmap(c, node, out):
    """UV Map: an empty name is the active render UV map; a named map is read as the attribute of that name (a
    mesh's UV maps are 2D corner attributes; zero where a mesh has no such map, as in Cycles)."""
    if getattr(node, "from_instancer", False):
        raise Unsupported(node, "From Instancer")
    name = getattr(node, "uv_map", "")
    if name:
        return c.b.attribute(c.attributes.channel(name), "vector"), "vector"
    return c.b.geometry("uv"), "vector"


# Nodes whose outputs are quantities the interpreter's context already holds (SVM_GEOM_*): output -> (quantity,
# kind). Outputs not listed are unsupported.
_CONTEXT_OUTPUTS = {
    "ShaderNodeNewGeometry": {"Position": ("position", "vector"), "Normal": ("normal", "vector"),
                              "True Normal": ("true_normal", "vector"), "Incoming": ("incoming", "vector"),
                              "Backfacing": ("backfacing", "float")},
    "ShaderNodeObjectInfo": {"Location": ("object_location", "vector"), "Random": ("object_random", "float"),
                             "Color": ("object_color", "color")},
    # point clouds and curves (core/round_primitives.py); zero on meshes, as in Cycles
    "ShaderNodePointInfo": {"Position": ("point_position", "vector"), "Radius": ("point_radius", "float")},
    "ShaderNodeHairInfo": {"Intercept": ("hair_intercept", "float"), "Is Strand": ("hair_is_strand", "float")},
}


@_node(*_CONTEXT_OUTPUTS)
def _context_output(c, node, out):
    found = _CONTEXT_OUTPUTS[node.bl_idname].get(out.name)
    if found is None:
        raise Unsupported(node, f"output {out.name}")
    return c.b.geometry(found[0]), found[1]


_LIGHT_PATH = {"Is Camera Ray": "is_camera_ray", "Is Diffuse Ray": "is_diffuse_ray", "Is Glossy Ray": "is_glossy_ray",
               "Is Transmission Ray": "is_transmission_ray", "Is Reflection Ray": "is_reflection_ray",
               "Is Singular Ray": "is_singular_ray", "Ray Length": "ray_length",
               "Ray Depth": "ray_depth", "Diffuse Depth": "diffuse_depth", "Glossy Depth": "glossy_depth",
               "Transmission Depth": "transmission_depth"}


@_node("ShaderNodeLightPath")
def _light_path(c, node, out):
    if out.name in ("Is Shadow Ray", "Is Volume Scatter Ray", "Transparent Depth", "Portal Depth"):
        return c.b.const(0.0), "float"  # the shade stage never sees these rays
    found = _LIGHT_PATH.get(out.name)
    if found is None:
        raise Unsupported(node, f"output {out.name}")
    return c.b.geometry(found), "float"


@_node("ShaderNodeVertexColor")
def _color_attribute(c, node, out):
    """Color Attribute: an empty name is the mesh's render colour attribute (export/meshes.py render_colors); a
    named one reads that attribute's channel (export/attributes.py), black with alpha 0 where a mesh lacks it, as
    Cycles' svm_node_vertex_color."""
    name = getattr(node, "layer_name", "")
    if name:
        channel = c.attributes.channel(name)
        if out.name == "Alpha":
            return c.b.attribute(channel, "alpha", missing_alpha=0.0), "float"
        return c.b.attribute(channel, "vector"), "color"
    value = c.b.geometry("color_attribute")
    if out.name == "Alpha":
        return c.b.convert("alpha", value), "float"
    return value, "color"


_ATTRIBUTE_OUTPUTS = {"Color": ("vector", "color"), "Vector": ("vector", "vector"), "Fac": ("fac", "float"),
                      "Alpha": ("alpha", "float")}


@_node("ShaderNodeAttribute")
def _attribute(c, node, out):
    """Attribute (Geometry): the mesh's attribute of that name on the hit's triangle, as Cycles' svm_node_attr
    reads it: Color and Vector its value, Fac the average of its components, Alpha its alpha (1 but for colours);
    zero, alpha 1, where a mesh lacks it (an empty name never exists). Object and Instancer: each instance's value
    of the property (export/attributes.py instance_rgba). View Layer: one value for the render, folded into a
    constant here (attributes.view_layer_rgba)."""
    kind = getattr(node, "attribute_type", "GEOMETRY")
    if kind not in ("GEOMETRY", "OBJECT", "INSTANCER", "VIEW_LAYER"):
        raise Unsupported(node, f"{kind.replace('_', ' ').title()} attributes")
    found = _ATTRIBUTE_OUTPUTS.get(out.identifier)  # identifiers: Blender 5 names Fac "Factor"
    if found is None:
        raise Unsupported(node, f"output {out.name}")
    output, socket_kind = found
    name = node.attribute_name
    if kind == "VIEW_LAYER":
        rgba = np.asarray(c.attributes.view_layer_rgba(name), np.float64)
        value = {"vector": rgba[:3], "fac": float(np.float32(rgba[:3].astype(np.float32).sum()) / np.float32(3.0)),
                 "alpha": rgba[3]}[output]
        return c.b.const(value), socket_kind
    if kind != "GEOMETRY":
        return c.b.attribute(c.attributes.instance_channel(kind, name), output, instance=True), socket_kind
    if not name:
        return c.b.const(1.0 if output == "alpha" else 0.0), socket_kind
    return c.b.attribute(c.attributes.channel(name), output), socket_kind


# --- math ------------------------------------------------------------------------------------------------------
@_node("ShaderNodeMath")
def _math(c, node, out):
    op = node.operation
    if op not in svm.MATH_OPS:
        raise Unsupported(node, f"operation {op}")
    a, b, d = (c._socket(node.inputs[k], "float") for k in range(3))
    return c.b.math(op, a, b, d, clamp=node.use_clamp), "float"


@_node("ShaderNodeVectorMath")
def _vector_math(c, node, out):
    op = node.operation
    if op not in svm.VECTOR_MATH_OPS:
        raise Unsupported(node, f"operation {op}")
    a, b, d = (c._socket(node.inputs[k], "vector") for k in range(3))
    if op in ("SCALE", "REFRACT"):
        d = c._socket(node.inputs[3], "float")
    value = out.name == "Value"
    result = c.b.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS[op], (a, b, d), svm.SVM_FLAG_VALUE if value else 0)
    return result, "float" if value else "vector"


@_node("ShaderNodeMix")
def _mix(c, node, out):
    kind = node.data_type
    clamp_factor = svm.SVM_FLAG_CLAMP_FACTOR if node.clamp_factor else 0
    if kind == "FLOAT":
        args = (c.inp(node, "Factor_Float", "float"), c.inp(node, "A_Float", "float"), c.inp(node, "B_Float", "float"))
        return c.b.emit(svm.SVM_MIX, svm.SVM_MIX_FLOAT, args, clamp_factor), "float"
    if kind == "VECTOR":
        uniform = node.factor_mode == "UNIFORM"
        fac = c.inp(node, "Factor_Float", "float") if uniform else c.inp(node, "Factor_Vector", "vector")
        args = (fac, c.inp(node, "A_Vector", "vector"), c.inp(node, "B_Vector", "vector"))
        return c.b.emit(svm.SVM_MIX, svm.SVM_MIX_VECTOR if uniform else svm.SVM_MIX_VECTOR_NONUNIFORM, args,
                        clamp_factor), "vector"
    if kind == "RGBA":
        blend = node.blend_type
        if blend not in svm.BLEND_MODES:
            raise Unsupported(node, f"blend mode {blend}")
        args = (c.inp(node, "Factor_Float", "float"), c.inp(node, "A_Color", "color"), c.inp(node, "B_Color", "color"))
        flags = clamp_factor | (svm.SVM_FLAG_CLAMP if node.clamp_result else 0)
        return c.b.emit(svm.SVM_MIX, svm.SVM_MIX_COLOR + svm.BLEND_MODES[blend], args, flags), "color"
    raise Unsupported(node, f"{kind} data")


@_node("ShaderNodeMixRGB")
def _mix_rgb(c, node, out):
    blend = node.blend_type
    if blend not in svm.BLEND_MODES:
        raise Unsupported(node, f"blend mode {blend}")
    args = (c.inp(node, "Fac", "float"), c.inp(node, "Color1", "color"), c.inp(node, "Color2", "color"))
    flags = svm.SVM_FLAG_CLAMP_FACTOR | (svm.SVM_FLAG_CLAMP if node.use_clamp else 0)
    return c.b.emit(svm.SVM_MIX, svm.SVM_MIX_COLOR + svm.BLEND_MODES[blend], args, flags), "color"


@_node("ShaderNodeMapRange")
def _map_range(c, node, out):
    if node.data_type != "FLOAT":
        raise Unsupported(node, "vector data")
    kind = node.interpolation_type
    args = tuple(c._socket(node.inputs[k], "float") for k in range(6))  # Value, From/To Min/Max, Steps
    return c.b.emit(svm.SVM_MAP_RANGE, getattr(svm, f"SVM_MAP_RANGE_{kind}"), args,
                    svm.SVM_FLAG_CLAMP if node.clamp else 0), "float"


@_node("ShaderNodeClamp")
def _clamp(c, node, out):
    args = (c.inp(node, "Value", "float"), c.inp(node, "Min", "float"), c.inp(node, "Max", "float"))
    return c.b.emit(svm.SVM_CLAMP, 1 if node.clamp_type == "RANGE" else 0, args), "float"


# --- colour ----------------------------------------------------------------------------------------------------
def ramp_table(color_ramp, size=svm.RAMP_TABLE_SIZE):
    """A Color Ramp baked as Cycles bakes it: `size` RGBA samples of Blender's own evaluation over [0, 1]."""
    return np.asarray([color_ramp.evaluate(i / (size - 1)) for i in range(size)], np.float32)


@_node("ShaderNodeValToRGB")
def _color_ramp(c, node, out):
    ramp = node.color_ramp
    table = ramp_table(ramp)
    value = c.b.emit(svm.SVM_RAMP, 0 if ramp.interpolation == "CONSTANT" else 1, (c.inp(node, "Fac", "float"),),
                     records=table)
    if out.name == "Alpha":
        return c.b.convert("alpha", value), "float"
    return value, "color"


def curves_records(mapping, size=svm.RAMP_TABLE_SIZE):
    """RGB Curves baked as Cycles bakes them: the x range of every curve's points (at least [0, 1]), then `size`
    samples of R(C(x)), G(C(x)), B(C(x)) over it."""
    mapping.initialize()
    curves = list(mapping.curves)
    lo = min([0.0] + [cm.points[0].location[0] for cm in curves[:4]])
    hi = max([1.0] + [cm.points[len(cm.points) - 1].location[0] for cm in curves[:4]])
    table = np.zeros((size, 4), np.float32)
    for i in range(size):
        x = lo + i / (size - 1) * (hi - lo)
        combined = mapping.evaluate(curves[3], x)
        table[i, :3] = [mapping.evaluate(curves[k], combined) for k in range(3)]
    return np.concatenate([np.array([[lo, 1.0 / (hi - lo), 0, 0]], np.float32), table])


@_node("ShaderNodeRGBCurve")
def _rgb_curves(c, node, out):
    records = curves_records(node.mapping)
    args = (c.inp(node, "Fac", "float"), c.inp(node, "Color", "color"))
    return c.b.emit(svm.SVM_CURVES, 0, args, records=records), "color"


@_node("ShaderNodeSeparateXYZ", "ShaderNodeSeparateRGB", "ShaderNodeSeparateColor")
def _separate(c, node, out):
    mode = getattr(node, "mode", "RGB")
    space = getattr(svm, f"SVM_COLOR_{mode}")
    k = [s.identifier for s in node.outputs].index(out.identifier)
    source = c._socket(node.inputs[0], "vector")
    return c.b.emit(svm.SVM_SEPARATE, space | (k << 2), (source,)), "float"


@_node("ShaderNodeCombineXYZ", "ShaderNodeCombineRGB", "ShaderNodeCombineColor")
def _combine(c, node, out):
    mode = getattr(node, "mode", "RGB")
    args = tuple(c._socket(node.inputs[k], "float") for k in range(3))
    kind = "vector" if node.bl_idname == "ShaderNodeCombineXYZ" else "color"
    return c.b.emit(svm.SVM_COMBINE, getattr(svm, f"SVM_COLOR_{mode}"), args), kind


@_node("ShaderNodeInvert")
def _invert(c, node, out):
    return c.b.emit(svm.SVM_INVERT, 0, (c.inp(node, "Fac", "float"), c.inp(node, "Color", "color"))), "color"


@_node("ShaderNodeGamma")
def _gamma(c, node, out):
    return c.b.emit(svm.SVM_GAMMA, 0, (c.inp(node, "Color", "color"), c.inp(node, "Gamma", "float"))), "color"


@_node("ShaderNodeBrightContrast")
def _bright_contrast(c, node, out):
    args = (c.inp(node, "Color", "color"), c.inp(node, "Bright", "float"), c.inp(node, "Contrast", "float"))
    return c.b.emit(svm.SVM_BRIGHT_CONTRAST, 0, args), "color"


@_node("ShaderNodeHueSaturation")
def _hue_saturation(c, node, out):
    args = (c.inp(node, "Hue", "float"), c.inp(node, "Saturation", "float"), c.inp(node, "Value", "float"),
            c.inp(node, "Fac", "float"), c.inp(node, "Color", "color"))
    return c.b.emit(svm.SVM_HSV, 0, args), "color"


@_node("ShaderNodeRGBToBW")
def _rgb_to_bw(c, node, out):
    return c.b.convert("luminance", c.inp(node, "Color", "color")), "float"


# --- shading-dependent -----------------------------------------------------------------------------------------
def _normal_input(c, node):
    return c.inp(node, "Normal", "vector") if c.linked(node, "Normal") else None


@_node("ShaderNodeFresnel")
def _fresnel(c, node, out):
    return c.b.emit(svm.SVM_FRESNEL, 0, (c.inp(node, "IOR", "float"), _normal_input(c, node))), "float"


@_node("ShaderNodeLayerWeight")
def _layer_weight(c, node, out):
    variant = 1 if out.name == "Facing" else 0
    return c.b.emit(svm.SVM_LAYER_WEIGHT, variant, (c.inp(node, "Blend", "float"), _normal_input(c, node))), "float"


@_node("ShaderNodeMapping")
def _mapping(c, node, out):
    kind = node.vector_type
    vector = c.inp(node, "Vector", "vector")
    location = c.inp(node, "Location", "vector") if kind in ("POINT", "TEXTURE") else c.b.const(np.zeros(3))
    args = (vector, location, c.inp(node, "Rotation", "vector"), c.inp(node, "Scale", "vector"))
    return c.b.emit(svm.SVM_MAPPING, getattr(svm, f"SVM_MAPPING_{kind}"), args), "vector"


@_node("ShaderNodeBump")
def _bump(c, node, out):
    """Cycles' Bump: the height evaluated at P, P + dPdx and P + dPdy (each a compile of the height's graph with
    the shading point moved), then the perturbed normal."""
    if c._bump:
        raise Unsupported(node, "a Bump inside another Bump's height")
    normal = _normal_input(c, node)
    if not c.linked(node, "Height"):
        return (normal if normal is not None else c.b.geometry("normal")), "vector"
    heights = []
    # Filter Width (Blender 4.2 on): the fraction of the footprint the height samples step by; before it, 1
    width = c.inp(node, "Filter Width", "float") if node.inputs.get("Filter Width") else c.b.const(1.0)
    for offset in (1, 2):
        c.b.emit(svm.SVM_BUMP_OFFSET, offset, (width,), result=False)
        c._bump = offset
        try:
            heights.append(c.inp(node, "Height", "float"))
        finally:
            c._bump = 0
    c.b.emit(svm.SVM_BUMP_OFFSET, 0, result=False)
    h = c.inp(node, "Height", "float")
    args = (c.inp(node, "Strength", "float"), c.inp(node, "Distance", "float"), h, heights[0], heights[1], normal)
    return c.b.emit(svm.SVM_BUMP, 1 if node.invert else 0, args), "vector"


def normal_map(c, node):
    """A tangent-space Normal Map node as an instruction (its Color and Strength compiled)."""
    if node.space != "TANGENT":
        raise Unsupported(node, f"{node.space.title()} space")
    args = (c.inp(node, "Color", "color"), c.inp(node, "Strength", "float"))
    return c.b.emit(svm.SVM_NORMAL_MAP, 0, args)


@_node("ShaderNodeNormalMap")
def _normal_map(c, node, out):
    return normal_map(c, node), "vector"


@_node("ShaderNodeLightFalloff")
def _light_falloff(c, node, out):
    """Cycles' Light Falloff (svm_node_light_falloff): Quadratic passes its Strength through, since the physical
    inverse-square falloff is the light's own, and Linear and Constant multiply it by the ray length and its square;
    a Smooth above 0 then multiplies by r^2 / (Smooth + r^2). Only the Quadratic output without Smooth is a
    plain value; the others need the distance from the light, which no context here gives the node."""
    smooth = node.inputs["Smooth"]
    if out.name == "Quadratic" and not c.linked(node, "Smooth") and float(smooth.default_value) <= 0.0:
        return c.inp(node, "Strength", "float"), "float"
    detail = f"its {out.name} output" if out.name != "Quadratic" else "a Smooth above 0"
    raise Unsupported(node, f"{detail} depends on the distance to the light")


# --- spectral (kernels/svm_spectral.cl) ------------------------------------------------------------------------
@_node("ShaderNodeBlackbody")
def _blackbody(c, node, out):
    return c.b.emit(svm.SVM_BLACKBODY, 0, (c.inp(node, "Temperature", "float"),)), "color"


@_node("ShaderNodeWavelength")
def _wavelength(c, node, out):
    return c.b.emit(svm.SVM_WAVELENGTH, 0, (c.inp(node, "Wavelength", "float"),)), "color"




@_node("ShaderNodeTexImage")
def _image(c, node, out):
    """An Image Texture read inside a program (its Vector linked, or its output feeding other nodes)."""
    if c.textures is None:
        raise Unsupported(node, "no textures")
    if node.projection != "FLAT":
        raise Unsupported(node, f"{node.projection.title()} projection")
    ref = c.textures.reference(node, node.outputs["Color"], vector_in_program=True)
    if ref is None:
        raise Unsupported(node, "no pixels")
    uv = c.texture_vector(node, default="uv")
    value = c.b.emit(svm.SVM_IMAGE, 0, (uv,), ref.index << 1)
    if out.name == "Alpha":
        return c.b.convert("alpha", value), "float"
    return value, "color"
