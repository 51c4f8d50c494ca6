"""Material node trees -> rows of the core's material table: base colour, emission radiance, and the Principled
BSDF's metallic, roughness, IOR and Specular IOR Level (core.SceneArrays' material_* arrays).

Supported: a Principled BSDF (Base Color, Metallic, Roughness, IOR, Specular IOR Level, Emission Color x Emission
Strength), Diffuse BSDF (Color: Lambertian), Glossy BSDF (Color, Roughness: a GGX conductor with F0 = Color) or
Emission (Color x Strength) node plugged into the active Material Output's Surface. Principled inputs CLRT does
not render yet (transmission, coat, sheen, subsurface, anisotropy, a tinted specular) and microfacet
distributions other than GGX (Blender's default Multiscatter GGX included) are named in the material's warning. Anything else (other shaders, mix nodes, textures linked into the inputs) falls back to the material's
viewport colour, with one warning per material.
"""

from dataclasses import dataclass, field

import bpy
import numpy as np

DEFAULT_ALBEDO = (0.8, 0.8, 0.8)  # Cycles' default surface for objects without a material


@dataclass
class SurfaceRow:
    """One material as the core renders it. The defaults are a Lambertian surface (no specular layer)."""
    albedo: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_ALBEDO, np.float64))
    emission: np.ndarray = field(default_factory=lambda: np.zeros(3))
    metallic: float = 0.0
    roughness: float = 0.5
    ior: float = 1.5
    specular_ior_level: float = 0.0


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


# Principled inputs that change the look when set, and the value at which they do nothing.
_PRINCIPLED_UNSUPPORTED = (
    (("Transmission Weight", "Transmission"), 0.0),
    (("Coat Weight", "Clearcoat"), 0.0),
    (("Sheen Weight", "Sheen"), 0.0),
    (("Subsurface Weight", "Subsurface"), 0.0),
    (("Anisotropic",), 0.0),
    (("Thin Film Thickness",), 0.0),
)


_DISTRIBUTION_NAMES = {"MULTI_GGX": "Multiscatter GGX", "BECKMANN": "Beckmann", "ASHIKHMIN_SHIRLEY": "Ashikhmin-Shirley"}


def _check_distribution(node, problems):
    """CLRT's microfacet lobes are single-scattering GGX; name any other distribution (Blender's default is
    Multiscatter GGX, which keeps the energy single scattering loses: rough surfaces render darker in CLRT)."""
    distribution = getattr(node, "distribution", "GGX")
    if distribution != "GGX":
        name = _DISTRIBUTION_NAMES.get(distribution, distribution)
        problems.append(f"{name} is not supported yet (rendered as GGX; rough surfaces come out darker)")


def _principled(node, problems):
    row = SurfaceRow()
    row.albedo = input_value(node, ("Base Color",), problems)
    emission = input_value(node, ("Emission Color", "Emission"), problems, np.zeros(3))
    row.emission = emission * input_value(node, ("Emission Strength",), problems, 1.0)
    row.metallic = float(np.clip(input_value(node, ("Metallic",), problems, 0.0), 0.0, 1.0))
    row.roughness = float(np.clip(input_value(node, ("Roughness",), problems, 0.5), 0.0, 1.0))
    row.ior = float(max(input_value(node, ("IOR",), problems, 1.5), 1e-3))
    row.specular_ior_level = float(max(input_value(node, ("Specular IOR Level",), problems, 0.5), 0.0))
    for names, neutral in _PRINCIPLED_UNSUPPORTED:
        value = input_value(node, names, [], neutral)
        if value is not None and np.any(np.asarray(value) != neutral):
            problems.append(f"{names[0]} is not supported yet (ignored)")
    if row.metallic > 0 or row.specular_ior_level > 0:
        _check_distribution(node, problems)
    tint = input_value(node, ("Specular Tint",), [], np.ones(3))
    if tint is not None and np.any(np.asarray(tint) != 1.0):
        problems.append("Specular Tint is not supported yet (white)")
    return row


def surface_of(material):
    """(SurfaceRow, problems) of one material."""
    problems = []
    fallback = SurfaceRow(albedo=np.asarray(material.diffuse_color[:3], np.float64))
    if not uses_nodes(material):
        return fallback, problems
    out = active_output(material.node_tree, "ShaderNodeOutputMaterial")
    found = linked_node(out.inputs["Surface"]) if out is not None else None
    if found is None:
        problems.append("no shader is connected to the Material Output")
        return SurfaceRow(albedo=np.zeros(3)), problems  # Cycles renders an unconnected surface black
    node, _ = found
    kind = node.bl_idname
    if kind == "ShaderNodeBsdfPrincipled":
        return _principled(node, problems), problems
    if kind == "ShaderNodeBsdfDiffuse":
        roughness = input_value(node, ("Roughness",), [], 0.0)
        if roughness:
            problems.append("Diffuse BSDF Roughness (Oren-Nayar) is not supported yet (Lambertian)")
        return SurfaceRow(albedo=input_value(node, ("Color",), problems)), problems
    if kind in ("ShaderNodeBsdfGlossy", "ShaderNodeBsdfAnisotropic"):  # Blender 4.0 merged them
        row = SurfaceRow(albedo=input_value(node, ("Color",), problems), metallic=1.0,
                         roughness=float(np.clip(input_value(node, ("Roughness",), problems, 0.5), 0.0, 1.0)))
        _check_distribution(node, problems)
        if input_value(node, ("Anisotropy",), [], 0.0):
            problems.append("Glossy BSDF Anisotropy is not supported yet (ignored)")
        return row, problems
    if kind == "ShaderNodeEmission":
        color = input_value(node, ("Color",), problems)
        return SurfaceRow(albedo=np.zeros(3),
                          emission=color * input_value(node, ("Strength",), problems, 1.0)), problems
    problems.append(f"the {node.bl_label or kind} node is not supported yet (using the viewport colour)")
    return fallback, problems


class MaterialTable:
    """Global material table; index 0 is the default surface. Each material is converted (and warned about) once."""

    def __init__(self, warn, textures=None):
        self.warn = warn
        self.textures = textures  # export.textures.TextureTable: Image Texture nodes become references into it
        self.rows = [SurfaceRow()]
        self._index = {}

    def index(self, material):
        if material is None:
            return 0
        key = material.original.name_full if hasattr(material, "original") else material.name_full
        found = self._index.get(key)
        if found is None:
            row, problems = surface_of(material)
            if problems:
                self.warn(f"Material {material.name!r}: " + "; ".join(problems))
            found = len(self.rows)
            row.albedo = np.clip(row.albedo, 0.0, 1.0)
            row.emission = np.maximum(row.emission, 0.0)
            self.rows.append(row)
            self._index[key] = found
        return found

    def slot_table(self, obj):
        """Global material index for each of an object's material slots (at least one entry)."""
        ids = [self.index(slot.material) for slot in obj.material_slots]
        return np.asarray(ids or [0], np.int32)

    def arrays(self):
        """(albedo (M, 3), emission (M, 3)) float32."""
        return (np.asarray([r.albedo for r in self.rows], np.float32),
                np.asarray([r.emission for r in self.rows], np.float32))

    def principled_arrays(self):
        """The SceneArrays keyword arguments of the Principled parameters: material_metallic, material_roughness,
        material_ior and material_specular_ior_level, (M,) float32 each."""
        return {f"material_{name}": np.asarray([getattr(r, name) for r in self.rows], np.float32)
                for name in ("metallic", "roughness", "ior", "specular_ior_level")}

    def scene_arrays(self):
        """Every material array as SceneArrays keyword arguments (material_albedo, material_emission and the
        Principled parameters)."""
        albedo, emission = self.arrays()
        return {"material_albedo": albedo, "material_emission": emission, **self.principled_arrays()}
