"""A light's node tree -> the factor its colour x power is multiplied by.

Cycles (blender/light.cpp, kernel/light/sample.h light_sample_shader_eval) gives a light a strength of its colour x
power and evaluates the light's shader at each light sample: the emission of the closures reaching the Light
Output's Surface (an Emission's Color x Strength; Add Shader sums, Mix Shader mixes), times the light type's own
factor (1 / 4 pi for a point light, 1 / area for an area light, ...), times that strength. The node emission is
thus the same plain factor for every light type; a light without a node tree uses Cycles' default light shader,
an Emission of white x 1 (factor 1). A Surface with nothing linked, or a closure that does not emit, gives no
light, and Cycles renders nothing of such a light.

CLRT's kernels never run light programs. A tree whose program reads nothing of the shading point (see
core/svm.CONTEXT_OPCODES) has one value per light: it is run once on the device by core/constant_programs.py
(memoised, so an unchanged tree is not run again for the next frame) and folded into the light's colour. Where
a node reads the shading point (Texture Coordinate, Geometry, an unlinked texture Vector, Light Falloff's Linear
and Constant outputs, ...), the light is warned about once, naming the node, and the input that node feeds uses
its own value: the rest of the tree still counts. Light Falloff's Quadratic output without Smooth is its Strength
(the physical falloff is the light's own), so it compiles to nothing.
"""

import numpy as np

from ..core import constant_programs, svm
from ..core.errors import DeviceError, KernelBuildError
from .node_tree import active_output
from .shader_graph import GraphCompiler
from .unsupported import Unsupported

_EMITTERS = ("ShaderNodeEmission",)
_CONTEXT_NOTE = "reads the shading point, and a light's node tree is evaluated once per light"
_MAX_PASSES = 8  # compiles of one tree, each leaving out the nodes the last one found reading the shading point


class _Plain(Exception):
    """The tree cannot be evaluated: the light keeps its own colour; the message says why."""


class _LightCompiler(GraphCompiler):
    """The shader-graph compiler with some nodes refused (those found reading the shading point)."""

    def __init__(self, refused, note):
        super().__init__(textures=None, note=note)
        self.refused = refused  # node pointers

    def _compile_node(self, node, out):
        if node.as_pointer() in self.refused:
            raise Unsupported(node, _CONTEXT_NOTE)
        if node.bl_idname == "ShaderNodeTexImage":  # images are read at a coordinate (and not uploaded for lights)
            raise Unsupported(node, "an image " + _CONTEXT_NOTE)
        return super()._compile_node(node, out)


def _light_tree(light):
    tree = getattr(light, "node_tree", None)
    if tree is None or not getattr(light, "use_nodes", True):
        return None
    return tree


def emission_factor(light, warn, device=None):
    """The (3,) float64 factor Cycles multiplies the light's colour x power by, or None for a light without a
    node tree (factor 1). Problems are warned once per light, naming the node. `device`: where programs run
    (constant_programs.evaluate's argument: a Device, a function returning one, or None for the default)."""
    tree = _light_tree(light)
    if tree is None:
        return None
    where = f"Light {light.name!r}"
    output = active_output(tree, "ShaderNodeOutputLight")
    if output is None:
        return np.zeros(3)
    # the common tree, an Emission with unlinked inputs, needs no program: Color x Strength, as Cycles' constant
    # emission
    surface = GraphCompiler()._link(output.inputs["Surface"])
    if surface is None or surface[0] is None:
        return np.zeros(3)
    node = surface[0]
    if node.bl_idname in _EMITTERS and not any(node.inputs[k].is_linked for k in ("Color", "Strength")):
        return np.asarray(node.inputs["Color"].default_value[:3], np.float64) * float(
            node.inputs["Strength"].default_value)
    try:
        factor = _evaluated(output, lambda message: warn(f"{where}: {message}"), device)
    except _Plain as e:
        warn(f"{where}: {e}; using the light's own colour")
        return None
    if (factor < 0).any():
        warn(f"{where}: the node tree's emission {np.round(factor, 4).tolist()} is negative in some channel "
             f"(clamped to 0)")
        factor = np.maximum(factor, 0.0)
    return factor


def _evaluated(output, note, device):
    """The emission reaching `output`'s Surface, run on the device; nodes reading the shading point are left out
    (their inputs' own values used), each noted once."""
    refused = set()
    notes = []
    for _ in range(_MAX_PASSES):
        notes.clear()
        compiler = _LightCompiler(refused, lambda message, node=None: notes.append(message))
        emission = _shader(compiler, output.inputs["Surface"])
        if emission is None:
            for message in notes:
                note(message)
            return np.zeros(3)
        try:
            program = compiler.b.finish(keep=(emission,))
        except svm.ProgramError as e:
            raise _Plain(f"the node tree is too large for a shader program ({e})")
        reading = constant_programs.context_instructions(program)
        if not reading:
            break
        if any(k not in compiler.origins for k in reading):
            raise _Plain("its node tree reads the shading point outside any node")
        refused |= {compiler.origins[k].as_pointer() for k in reading}
    else:
        raise _Plain("the node tree reads the shading point in too many places")
    for message in notes:
        note(message)
    try:
        value = constant_programs.evaluate(program, [program.registers[emission]], device)
    except (DeviceError, KernelBuildError) as e:
        raise _Plain(f"its node tree could not be evaluated on the OpenCL device ({e})")
    return value[0, :3].astype(np.float64)


def _shader(c, socket):
    """A Value holding the emission (rgb) of the closures feeding a shader socket, or None for no emission."""
    found = c._link(socket)
    if found is None or found[0] is None:
        return None
    node = found[0]
    kind = node.bl_idname
    if kind in _EMITTERS:
        color = c.input(node.inputs["Color"], "color")
        if color is None:
            color = c.constant(node.inputs["Color"], "color")
        strength = c.input(node.inputs["Strength"], "float")
        if strength is None:
            strength = c.constant(node.inputs["Strength"], "float")
        return c.b.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS["SCALE"], (color, None, strength))
    if kind == "ShaderNodeAddShader":
        a, b = _shader(c, node.inputs[0]), _shader(c, node.inputs[1])
        if a is None or b is None:
            return a if b is None else b
        return c.b.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS["ADD"], (a, b))
    if kind == "ShaderNodeMixShader":
        a, b = _shader(c, node.inputs[1]), _shader(c, node.inputs[2])
        if a is None and b is None:
            return None
        zero = c.b.const(np.zeros(3))
        fac = c.input(node.inputs["Fac"], "float")
        if fac is None:
            fac = c.constant(node.inputs["Fac"], "float")
        # Cycles clamps a Mix Shader's factor to [0, 1]
        return c.b.emit(svm.SVM_MIX, svm.SVM_MIX_VECTOR, (fac, zero if a is None else a, zero if b is None else b),
                        svm.SVM_FLAG_CLAMP_FACTOR)
    if kind == "ShaderNodeBsdfPrincipled":
        strength = node.inputs.get("Emission Strength")
        if strength is not None and (strength.is_linked or float(strength.default_value) != 0.0):
            raise _Plain(f"the Principled BSDF {node.name!r}'s emission on the Light Output is not supported")
        return None
    if kind.startswith("ShaderNodeBsdf") or kind in ("ShaderNodeHoldout", "ShaderNodeSubsurfaceScattering"):
        return None  # closures that do not emit: no light, as in Cycles
    raise _Plain(f"the {node.bl_label or kind} node {node.name!r} on the Light Output is not supported")
