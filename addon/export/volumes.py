"""A Material Output's or World Output's Volume input as a homogeneous medium (core SceneArrays.world_volume /
material_volume records: (sigma_s rgb, g), (sigma_a rgb, 0), (emission rgb, boundary)).

The coefficients are Cycles' (kernel/svm/closure.h): Volume Scatter scatters Color x Density and absorbs nothing;
Volume Absorption absorbs (1 - Color) x Density; Principled Volume scatters Color x Density and absorbs
max(1 - Color, 0) x max(1 - sqrt(Absorption Color), 0) x Density. Add Shader sums media, Mix Shader with an
unlinked Factor weighs them; the anisotropy of a sum is the scattering-weighted mean of its parts' (exact for a
single HG lobe, an approximation of Cycles' one-lobe-per-closure sampling otherwise).

Emission (radiance per unit length, not scaled by Density, as Cycles' emission_setup in a volume): the Emission
shader's Color x Strength; the Principled Volume's Emission Strength x Emission Color plus its blackbody term,
Blackbody Tint x sigma_SB 1e-6 / pi x mix(1, T^4, Blackbody Intensity) x the Blackbody node's colour of T (Cycles'
Stefan-Boltzmann scaling; the colour is computed by the device's own Blackbody, core/constant_programs.py).
Linked inputs (procedural or grid densities) and other phase functions are not supported: each is named in
`problems` and its unlinked value is used."""

import numpy as np

from ..core import constant_programs, svm
from ..core.errors import DeviceError, KernelBuildError
from .node_tree import linked_node, socket_value

# Cycles' svm_node_principled_volume: the Stefan-Boltzmann constant in its units (W m^-2 K^-4 x 1e-6 / pi).
_STEFAN_BOLTZMANN = 5.670373e-8 * 1e-6 / np.pi


class _Medium:
    def __init__(self, sigma_s=(0.0, 0.0, 0.0), sigma_a=(0.0, 0.0, 0.0), g=0.0, emission=(0.0, 0.0, 0.0)):
        self.sigma_s = np.asarray(sigma_s, np.float64)
        self.sigma_a = np.asarray(sigma_a, np.float64)
        self.g = float(g)
        self.emission = np.asarray(emission, np.float64)

    def __add__(self, other):
        total = self.sigma_s.sum() + other.sigma_s.sum()
        g = (self.g * self.sigma_s.sum() + other.g * other.sigma_s.sum()) / total if total > 0 else 0.0
        return _Medium(self.sigma_s + other.sigma_s, self.sigma_a + other.sigma_a, g, self.emission + other.emission)

    def scaled(self, w):
        return _Medium(self.sigma_s * w, self.sigma_a * w, self.g, self.emission * w)


def blackbody_color(kelvin, problems):
    """The Blackbody node's colour of `kelvin` (Linear Rec.709, luminance 1), run by the device's interpreter
    (kernels/svm_spectral.cl svm_blackbody) so the definition exists once; black with a problem where no device
    can run it."""
    b = svm.ProgramBuilder()
    color = b.emit(svm.DEFINES["SVM_BLACKBODY"], 0, (b.const(float(kelvin)),))
    try:
        program = b.finish(keep=(color,))
        return constant_programs.evaluate(program, [program.registers[color]])[0, :3].astype(np.float64)
    except (DeviceError, KernelBuildError, svm.ProgramError) as e:
        problems.append(f"the blackbody colour could not be computed on the OpenCL device ({e}): no blackbody")
        return np.zeros(3)


def _principled_emission(node, problems):
    strength = float(_value(node, "Emission Strength", problems, 0.0))
    emission = np.zeros(3)
    if strength > 0.0:
        emission += strength * np.asarray(_value(node, "Emission Color", problems, np.ones(3))[:3], np.float64)
    intensity = float(_value(node, "Blackbody Intensity", problems, 0.0))
    if intensity > 0.0:
        kelvin = max(float(_value(node, "Temperature", problems, 1000.0)), 0.0)
        power = _STEFAN_BOLTZMANN * ((1.0 - intensity) + intensity * kelvin ** 4)
        tint = np.asarray(_value(node, "Blackbody Tint", problems, np.ones(3))[:3], np.float64)
        if power > 0.0:
            emission += tint * power * blackbody_color(kelvin, problems)
    return emission


def _value(node, name, problems, default):
    socket = node.inputs.get(name)
    if socket is None:
        return default
    if socket.is_linked:
        problems.append(f"{node.name}.{name} is linked (its unlinked value is used)")
    return socket_value(socket)


def _medium(socket, problems, depth=0):
    found = linked_node(socket)
    if found is None or depth > 32:
        return _Medium()
    node, _ = found
    kind = node.bl_idname
    if kind == "ShaderNodeVolumeScatter":
        phase = getattr(node, "phase", "HENYEY_GREENSTEIN")
        if phase != "HENYEY_GREENSTEIN":
            problems.append(f"{node.name}: the {phase} phase function is not supported (Henyey-Greenstein used)")
        color = np.maximum(_value(node, "Color", problems, np.full(3, 0.8)), 0.0)
        density = max(float(_value(node, "Density", problems, 1.0)), 0.0)
        g = float(np.clip(_value(node, "Anisotropy", problems, 0.0), -0.999, 0.999))
        return _Medium(color * density, np.zeros(3), g)
    if kind == "ShaderNodeVolumeAbsorption":
        color = np.maximum(_value(node, "Color", problems, np.full(3, 0.8)), 0.0)
        density = max(float(_value(node, "Density", problems, 1.0)), 0.0)
        return _Medium(np.zeros(3), np.maximum(1.0 - color, 0.0) * density)
    if kind == "ShaderNodeVolumePrincipled":
        color = np.maximum(_value(node, "Color", problems, np.full(3, 0.5)), 0.0)
        density = max(float(_value(node, "Density", problems, 1.0)), 0.0)
        g = float(np.clip(_value(node, "Anisotropy", problems, 0.0), -0.999, 0.999))
        absorption_color = np.maximum(_value(node, "Absorption Color", problems, np.zeros(3)), 0.0)
        absorption = np.maximum(1.0 - color, 0.0) * np.maximum(1.0 - np.sqrt(absorption_color), 0.0)
        return _Medium(color * density, absorption * density, g, _principled_emission(node, problems))
    if kind == "ShaderNodeEmission":
        color = np.asarray(_value(node, "Color", problems, np.ones(3))[:3], np.float64)
        return _Medium(emission=color * float(_value(node, "Strength", problems, 1.0)))
    if kind == "ShaderNodeAddShader":
        return _medium(node.inputs[0], problems, depth + 1) + _medium(node.inputs[1], problems, depth + 1)
    if kind == "ShaderNodeMixShader":
        fac = node.inputs[0]
        if fac.is_linked:
            problems.append(f"{node.name}.Fac is linked (its unlinked value is used)")
        t = float(np.clip(fac.default_value, 0.0, 1.0))
        return (_medium(node.inputs[1], problems, depth + 1).scaled(1.0 - t) +
                _medium(node.inputs[2], problems, depth + 1).scaled(t))
    problems.append(f"the {node.bl_label} node is not supported in a Volume (ignored)")
    return _Medium()


def volume_record(socket, problems, boundary=False):
    """The (3, 4) float32 medium record of what feeds a Volume input, or None where nothing scatters, absorbs or
    emits (`boundary`: the surface is unlinked, so the mesh only bounds the volume)."""
    if socket is None or linked_node(socket) is None:
        return None
    m = _medium(socket, problems)
    if not (m.sigma_s.max() > 0 or m.sigma_a.max() > 0 or np.abs(m.emission).max() > 0):
        return None
    return np.array([[*m.sigma_s, m.g], [*m.sigma_a, 0.0], [*m.emission, 1.0 if boundary else 0.0]], np.float32)
