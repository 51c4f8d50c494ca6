"""Material node trees -> core closures (core.materials.Closure) plus each material's emission and albedo.

The conversion walks the shader tree from the active Material Output's Surface input. Every shader node it
reaches with a non-zero weight becomes closures:

- Principled BSDF: one "bsdf" closure (Base Color, Metallic, Roughness, IOR, Specular IOR Level, Specular Tint,
  Transmission Weight, Coat Weight / Roughness / IOR, Normal map); its Emission Color x Strength goes to the
  material's emission; an Alpha below 1 (or from a texture) splits it into the BSDF with weight alpha and a
  "transparent" closure with weight 1 - alpha.
- Diffuse (Lambertian), Glossy / Anisotropic (a GGX conductor with F0 = Color), Glass ("glass": Cycles' Glass
  BSDF, Color tints reflection and refraction), Refraction ("refraction": the transmitted lobe only), Transparent.
- Emission: weight x Color x Strength added to the material's emission (no closure).
- Mix Shader: the two sides get weight x (1 - Fac) and weight x Fac; a Fac from an Image Texture becomes the
  closures' weight texture (inverted on the first side). Add Shader: both sides keep the weight.
- Reroutes are looked through; a muted node passes its first shader input on, as Blender does.

Inputs may come from an Image Texture node where the core has a texture slot (Base Color, Metallic, Roughness,
Principled Alpha, Mix Fac, and a tangent-space Normal Map's Color). Anything else linked into an input (Math,
Color Ramp, RGB Curves, ...) is named once per material in the render report and the input's own (unlinked)
value is used. Shader nodes CLRT does not render (Subsurface Scattering, Sheen, Toon, Translucent, Holdout,
groups, ...) are named too and render as a Lambertian surface of their Color input (else the viewport colour).
"""

from dataclasses import dataclass, field, replace

import numpy as np

from ..core.materials import Closure
from .node_tree import active_output, linked_node, socket_value, uses_nodes

DEFAULT_ALBEDO = (0.8, 0.8, 0.8)  # Cycles' default surface for objects without a material


_DISTRIBUTION_NAMES = {"BECKMANN": "Beckmann", "ASHIKHMIN_SHIRLEY": "Ashikhmin-Shirley"}
_RENDERED_DISTRIBUTIONS = ("GGX", "MULTI_GGX")

# Principled inputs CLRT does not render, and the value at which they do nothing.
_PRINCIPLED_IGNORED = (("Subsurface Weight", 0.0), ("Sheen Weight", 0.0), ("Anisotropic", 0.0),
                       ("Thin Film Thickness", 0.0), ("Diffuse Roughness", 0.0))

# Shader nodes the walk understands (the others are named and become a Lambertian fallback).
_SHADER_HANDLERS = {}


def _handles(*kinds):
    def register(method):
        for kind in kinds:
            _SHADER_HANDLERS[kind] = method
        return method
    return register


@dataclass(frozen=True)
class Weight:
    """A closure's mixing weight: value, or value x texture (x (1 - texture) when inverted)."""
    value: float = 1.0
    texture: object = None  # core.materials.TextureRef
    invert: bool = False

    def scaled(self, factor):
        return replace(self, value=self.value * factor)


@dataclass
class MaterialSurface:
    """One converted material: its closures, emitted radiance, Denoising Albedo colour, and what CLRT could not
    render (the render report's warning)."""
    closures: list = field(default_factory=list)
    emission: np.ndarray = field(default_factory=lambda: np.zeros(3))
    albedo: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_ALBEDO, np.float64))
    problems: list = field(default_factory=list)


def lambertian(color, weight=Weight()):
    return Closure(weight=weight.value, weight_texture=weight.texture, weight_invert=weight.invert,
                   base_color=tuple(np.maximum(color, 0.0)), specular_ior_level=0.0)


class _TreeWalk:
    """Converts one material's node tree; collects closures, emission and problems (each named once)."""

    def __init__(self, material, textures):
        self.material = material
        self.textures = textures
        self.result = MaterialSurface()
        self._named_nodes = set()

    # --- problems ------------------------------------------------------------------------------------------
    def note(self, message):
        if message not in self.result.problems:
            self.result.problems.append(message)

    def unsupported_link(self, node, into):
        """A node CLRT cannot evaluate feeds `into` (text naming an input): name the node once."""
        if node.name in self._named_nodes:
            return
        self._named_nodes.add(node.name)
        self.note(f"the {node.bl_label or node.bl_idname} node {node.name!r} is not supported (linked into "
                  f"{into}; using that input's own value)")

    def check_distribution(self, node):
        """Whether the node asks for Multiscatter GGX (Blender's default; the closure's `multiscatter`: CLRT
        scales its single-scattering GGX lobes by their missing energy, as Cycles). GGX renders as is; any other
        distribution is named and rendered as GGX."""
        distribution = getattr(node, "distribution", "GGX")
        if distribution not in _RENDERED_DISTRIBUTIONS:
            name = _DISTRIBUTION_NAMES.get(distribution, distribution)
            self.note(f"{node.name}: {name} is not supported yet (rendered as GGX)")
        return distribution == "MULTI_GGX"

    # --- inputs ----------------------------------------------------------------------------------------------
    def image_reference(self, image_node, from_socket, into):
        """A TextureRef for an Image Texture output, or None (named as a problem) when it cannot be used."""
        if self.textures is None:
            self.unsupported_link(image_node, into)
            return None
        vector = image_node.inputs.get("Vector")
        if vector is not None and linked_node(vector) is not None:
            self.note(f"{image_node.name}: a linked Vector input is not supported (the active UV map is used)")
        if getattr(image_node, "projection", "FLAT") != "FLAT":
            self.note(f"{image_node.name}: only Flat projection is supported")
        if image_node.interpolation not in ("Linear", "Closest"):
            self.note(f"{image_node.name}: {image_node.interpolation} interpolation is not supported (Linear)")
        return self.textures.reference(image_node, from_socket)  # None: no pixels, TextureTable warned

    def value(self, node, name, default, texture=False):
        """(value, TextureRef or None) of an input: its own value, and a texture when an Image Texture feeds it
        and `texture` says the core can read one there. Other links are named and fall back to the value."""
        socket = node.inputs.get(name)
        if socket is None:
            return default, None
        own = socket_value(socket)
        found = linked_node(socket)
        if found is None:
            return own, None
        source, from_socket = found
        into = f"{node.name} {name}"
        if texture and source.bl_idname == "ShaderNodeTexImage":
            return own, self.image_reference(source, from_socket, into)
        self.unsupported_link(source, into)
        return own, None

    def constant(self, node, name, default):
        return self.value(node, name, default)[0]

    def normal_map(self, node, closure):
        """A tangent-space Normal Map node with an Image Texture Color in the node's Normal input -> the closure's
        normal_texture and normal_strength."""
        socket = node.inputs.get("Normal")
        found = linked_node(socket) if socket is not None else None
        if found is None:
            return
        source = found[0]
        into = f"{node.name} Normal"
        if source.bl_idname != "ShaderNodeNormalMap":
            self.unsupported_link(source, into)
            return
        if source.space != "TANGENT":
            self.note(f"{source.name}: only Tangent Space normal maps are supported (ignored)")
            return
        color = linked_node(source.inputs["Color"])
        if color is None:
            return  # the Normal Map's own colour is the flat normal
        if color[0].bl_idname != "ShaderNodeTexImage":
            self.unsupported_link(color[0], f"{source.name} Color")
            return
        ref = self.image_reference(color[0], color[1], f"{source.name} Color")
        if ref is not None:
            closure.normal_texture = ref
            closure.normal_strength = max(self.constant(source, "Strength", 1.0), 0.0)

    # --- the walk --------------------------------------------------------------------------------------------
    def shader(self, socket, weight):
        """Add the closures of whatever feeds a shader input, at `weight`."""
        if weight.value <= 0.0:
            return
        found = linked_node(socket)
        if found is None:
            return  # an unconnected shader input adds nothing (Cycles: no closure)
        node = found[0]
        if node.mute:
            through = [s for s in node.inputs if s.type == "SHADER"]
            if through:
                self.shader(through[0], weight)
            return
        handler = _SHADER_HANDLERS.get(node.bl_idname)
        if handler is None:
            self.unsupported_shader(node, weight)
        else:
            handler(self, node, weight)

    def add_closure(self, closure, weight):
        closure.weight, closure.weight_texture, closure.weight_invert = weight.value, weight.texture, weight.invert
        self.result.closures.append(closure)
        return closure

    def add_emission(self, radiance, weight, node):
        radiance = np.maximum(np.asarray(radiance, np.float64), 0.0)
        if not radiance.any():
            return
        if weight.texture is not None:
            self.note(f"{node.name}: emission under a textured factor is not supported (the texture is ignored)")
        self.result.emission = self.result.emission + weight.value * radiance

    def unsupported_shader(self, node, weight):
        self.note(f"the {node.bl_label or node.bl_idname} node {node.name!r} is not supported (rendered as a "
                  f"Lambertian surface of its colour)")
        color_socket = node.inputs.get("Color") or node.inputs.get("Base Color")
        if color_socket is not None and color_socket.type == "RGBA":
            color = socket_value(color_socket)
        else:
            color = np.asarray(self.material.diffuse_color[:3], np.float64)
        self.add_closure(lambertian(color), weight)

    @_handles("ShaderNodeMixShader")
    def mix(self, node, weight):
        fac, texture = self.value(node, node.inputs[0].name, 0.5, texture=True)
        first, second, _ = self.split(weight, float(np.clip(fac, 0.0, 1.0)), texture, node,
                                      "a textured factor under another textured factor", "its own value")
        self.shader(node.inputs[1], first)
        self.shader(node.inputs[2], second)

    def split(self, weight, fac, texture, node, what, value_name):
        """(weight x (1 - fac), weight x fac, False) for a factor in [0, 1] (Mix Shader's Fac, Principled Alpha),
        or, with an Image Texture feeding it, the texture on both (inverted on the first) and True. A closure
        weight holds one texture: a textured factor under an already textured weight warns and uses fac."""
        if texture is not None and weight.texture is not None:
            self.note(f"{node.name}: {what} is not supported (using {value_name} {fac:g})")
            texture = None
        if texture is not None:
            return Weight(weight.value, texture, invert=True), Weight(weight.value, texture, invert=False), True
        return weight.scaled(1.0 - fac), weight.scaled(fac), False

    @_handles("ShaderNodeAddShader")
    def add(self, node, weight):
        self.shader(node.inputs[0], weight)
        self.shader(node.inputs[1], weight)

    @_handles("ShaderNodeEmission")
    def emission(self, node, weight):
        color = self.constant(node, "Color", np.ones(3))
        self.add_emission(color * self.constant(node, "Strength", 1.0), weight, node)

    @_handles("ShaderNodeBsdfDiffuse")
    def diffuse(self, node, weight):
        color, texture = self.value(node, "Color", np.full(3, 0.8), texture=True)
        if self.constant(node, "Roughness", 0.0) > 0.0:
            self.note(f"{node.name}: Diffuse Roughness (Oren-Nayar) is not supported yet (Lambertian)")
        closure = lambertian(color)
        closure.base_color_texture = texture
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    @_handles("ShaderNodeBsdfGlossy", "ShaderNodeBsdfAnisotropic")  # Blender 4.0 merged them
    def glossy(self, node, weight):
        color, color_texture = self.value(node, "Color", np.full(3, 0.8), texture=True)
        roughness, roughness_texture = self.value(node, "Roughness", 0.5, texture=True)
        multiscatter = self.check_distribution(node)
        if self.constant(node, "Anisotropy", 0.0):
            self.note(f"{node.name}: Anisotropy is not supported yet (ignored)")
        closure = Closure(base_color=tuple(np.maximum(color, 0.0)), metallic=1.0,
                          roughness=float(np.clip(roughness, 0.0, 1.0)), specular_ior_level=0.0,
                          base_color_texture=color_texture, roughness_texture=roughness_texture,
                          multiscatter=multiscatter)
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    def _transmissive(self, node, weight, kind):
        color, color_texture = self.value(node, "Color", np.ones(3), texture=True)
        roughness, roughness_texture = self.value(node, "Roughness", 0.0, texture=True)
        ior = max(self.constant(node, "IOR", 1.5), 1e-3)
        # Cycles compensates the Glass BSDF's Multiscatter GGX; the Refraction BSDF has no such distribution
        multiscatter = self.check_distribution(node) and kind == "glass"
        if self.constant(node, "Thin Film Thickness", 0.0) > 0.0:
            self.note(f"{node.name}: Thin Film is not supported yet (ignored)")
        color = tuple(np.maximum(color, 0.0))
        closure = Closure(kind=kind, base_color=color, specular_tint=color, metallic=0.0,
                          roughness=float(np.clip(roughness, 0.0, 1.0)), ior=ior, specular_ior_level=0.5,
                          transmission=1.0, base_color_texture=color_texture, roughness_texture=roughness_texture,
                          multiscatter=multiscatter)
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    @_handles("ShaderNodeBsdfGlass")
    def glass(self, node, weight):
        self._transmissive(node, weight, "glass")

    @_handles("ShaderNodeBsdfRefraction")
    def refraction(self, node, weight):
        self._transmissive(node, weight, "refraction")

    @_handles("ShaderNodeBsdfTransparent")
    def transparent(self, node, weight):
        color = self.constant(node, "Color", np.ones(3))
        if np.any(np.abs(color - 1.0) > 1e-6):
            self.note(f"{node.name}: a tinted Transparent BSDF is not supported (rendered as white)")
        self.add_closure(Closure(kind="transparent"), weight)

    @_handles("ShaderNodeBsdfPrincipled")
    def principled(self, node, weight):
        base, base_texture = self.value(node, "Base Color", np.full(3, 0.8), texture=True)
        metallic, metallic_texture = self.value(node, "Metallic", 0.0, texture=True)
        roughness, roughness_texture = self.value(node, "Roughness", 0.5, texture=True)
        alpha, alpha_texture = self.value(node, "Alpha", 1.0, texture=True)
        closure = Closure(
            base_color=tuple(np.maximum(base, 0.0)), metallic=float(np.clip(metallic, 0.0, 1.0)),
            roughness=float(np.clip(roughness, 0.0, 1.0)), ior=max(self.constant(node, "IOR", 1.5), 1e-3),
            specular_ior_level=max(self.constant(node, "Specular IOR Level", 0.5), 0.0),
            specular_tint=tuple(np.maximum(self.constant(node, "Specular Tint", np.ones(3)), 0.0)),
            transmission=float(np.clip(self.constant(node, "Transmission Weight", 0.0), 0.0, 1.0)),
            coat_weight=float(np.clip(self.constant(node, "Coat Weight", 0.0), 0.0, 1.0)),
            coat_roughness=float(np.clip(self.constant(node, "Coat Roughness", 0.03), 0.0, 1.0)),
            coat_ior=max(self.constant(node, "Coat IOR", 1.5), 1e-3),
            base_color_texture=base_texture, metallic_texture=metallic_texture,
            roughness_texture=roughness_texture)
        self.normal_map(node, closure)
        for name, neutral in _PRINCIPLED_IGNORED:
            if name in node.inputs and self.constant(node, name, neutral) != neutral:
                self.note(f"{node.name}: {name} is not supported yet (ignored)")
        if closure.coat_weight > 0.0:
            tint = self.constant(node, "Coat Tint", np.ones(3))
            if np.any(np.abs(np.asarray(tint) - 1.0) > 1e-6):
                self.note(f"{node.name}: a non-white Coat Tint is not supported yet (white)")
            if "Coat Normal" in node.inputs and linked_node(node.inputs["Coat Normal"]) is not None:
                self.note(f"{node.name}: Coat Normal is not supported yet (the surface normal is used)")
        if (closure.metallic > 0 or metallic_texture is not None or closure.specular_ior_level > 0
                or closure.transmission > 0 or closure.coat_weight > 0):
            closure.multiscatter = self.check_distribution(node)

        alpha = float(np.clip(alpha, 0.0, 1.0))
        transparent_weight, surface_weight, textured = self.split(
            weight, alpha, alpha_texture, node, "a textured Alpha under a textured factor", "Alpha")
        if textured or surface_weight.value > 0.0:
            self.add_closure(closure, surface_weight)
        if textured or alpha < 1.0:
            self.add_closure(Closure(kind="transparent"), transparent_weight)
        # Cycles scales the Principled emission by the closure weight and alpha as well.
        emission = self.constant(node, "Emission Color", np.ones(3)) * self.constant(node, "Emission Strength", 0.0)
        self.add_emission(emission, surface_weight, node)

    # --- the material ----------------------------------------------------------------------------------------
    def run(self):
        material, result = self.material, self.result
        if not uses_nodes(material):
            result.closures.append(lambertian(np.asarray(material.diffuse_color[:3], np.float64)))
            result.albedo = np.asarray(material.diffuse_color[:3], np.float64)
            return result
        out = active_output(material.node_tree, "ShaderNodeOutputMaterial")
        if out is None or linked_node(out.inputs["Surface"]) is None:
            self.note("no shader is connected to the Material Output (black)")
        else:
            self.shader(out.inputs["Surface"], Weight())
        if out is not None:
            for name in ("Volume", "Displacement"):
                if name in out.inputs and linked_node(out.inputs[name]) is not None:
                    self.note(f"the Material Output's {name} is not supported (ignored)")
        shaded = [c for c in result.closures if c.kind != "transparent"]
        total = sum(c.weight for c in shaded)
        result.albedo = (sum(np.asarray(c.base_color) * c.weight for c in shaded) / total if total > 0
                         else np.zeros(3))
        if not result.closures:
            # Emission only (or nothing): a closure of zero weight scatters nothing and keeps the record valid.
            result.closures.append(Closure(weight=0.0, base_color=(0.0, 0.0, 0.0)))
        return result


def surface_of(material, textures=None):
    """MaterialSurface of one material (textures: export.textures.TextureTable, or None for no textures)."""
    return _TreeWalk(material, textures).run()


class MaterialTable:
    """Global material table; index 0 is the default surface. Each material is converted (and warned about) once."""

    def __init__(self, warn, textures=None):
        self.warn = warn
        self.textures = textures  # export.textures.TextureTable: Image Texture nodes become references into it
        self.surfaces = [MaterialSurface(closures=[lambertian(np.asarray(DEFAULT_ALBEDO))])]
        self._index = {}

    def index(self, material):
        if material is None:
            return 0
        key = material.original.name_full if hasattr(material, "original") else material.name_full
        found = self._index.get(key)
        if found is None:
            surface = surface_of(material, self.textures)
            if surface.problems:
                self.warn(f"Material {material.name!r}: " + "; ".join(surface.problems))
            found = len(self.surfaces)
            self.surfaces.append(surface)
            self._index[key] = found
        return found

    def slot_table(self, obj):
        """Global material index for each of an object's material slots (at least one entry)."""
        ids = [self.index(slot.material) for slot in obj.material_slots]
        return np.asarray(ids or [0], np.int32)

    def arrays(self):
        """(albedo (M, 3) in [0, 1], emission (M, 3) >= 0) float32."""
        return (np.clip(np.asarray([s.albedo for s in self.surfaces], np.float32), 0.0, 1.0),
                np.maximum(np.asarray([s.emission for s in self.surfaces], np.float32), 0.0))

    def closures(self):
        """Per material, its list of core Closures."""
        return [list(s.closures) for s in self.surfaces]

    def scene_arrays(self):
        """Every material array as SceneArrays keyword arguments: material_albedo, material_emission, closures."""
        albedo, emission = self.arrays()
        return {"material_albedo": albedo, "material_emission": emission, "closures": self.closures()}
