"""Material node trees -> core closures (core.materials.Closure) plus each material's emission and albedo.

The conversion walks the shader tree from the active Material Output's Surface input. Every shader node it
reaches with a non-zero weight becomes closures:

- Principled BSDF: one "bsdf" closure (Base Color, Metallic, Roughness, IOR, Specular IOR Level, Specular Tint,
  Transmission Weight, Coat Weight / Roughness / IOR, Sheen Weight / Roughness / Tint, Thin Film Thickness / IOR,
  Subsurface Weight / Radius / Scale / IOR / Anisotropy and the method, Anisotropic / Anisotropic Rotation
  / Tangent (constants; the Tangent from a Tangent node or Cycles' default), Normal map); its Emission Color x Strength goes to the
  material's emission; an Alpha below 1 (or from a texture) splits it into the BSDF with weight alpha and a
  "transparent" closure with weight 1 - alpha.
- Sheen ("sheen": Cycles' Microfiber sheen lobe alone, of Color and Roughness; Ashikhmin warns and renders as it).
- Diffuse (Lambertian), Glossy / Anisotropic ("glossy": a GGX reflection of Color at every angle, as Cycles, with
  its Anisotropy / Rotation / Tangent as the Principled BSDF's), Glass ("glass": Cycles' Glass
  BSDF, Color tints reflection and refraction), Refraction ("refraction": the transmitted lobe only), Transparent,
  Subsurface Scattering (a "bsdf" closure of Subsurface Weight 1 without a specular layer).
- Emission: weight x Color x Strength added to the material's emission (no closure).
- Holdout: a "holdout" closure of its weight (never shaded; a camera ray's hit loses that much alpha).
- Mix Shader: the two sides get weight x (1 - Fac) and weight x Fac; a Fac from an Image Texture becomes the
  closures' weight texture (inverted on the first side). Add Shader: both sides keep the weight.
- Reroutes are looked through; a muted node passes its first shader input on, as Blender does.

Inputs may come from an Image Texture node where the core has a texture slot (Base Color, Metallic, Roughness,
Principled Alpha, Mix Fac, and a tangent-space Normal Map's Color). Other graphs feeding a closure input (Base
Color, Metallic, Roughness, IOR, Specular IOR Level and Tint, Transmission, Coat, Normal and Coat Normal through Bump or Normal Map, Sheen,
Anisotropic / Rotation,
Emission Color and Strength, Mix Shader Fac) compile into the material's shader program (export/shader_graph.py,
core/svm.py), evaluated per shading point on the device. What the compiler cannot evaluate (and a linked Alpha,
which traversal reads without a program) is named once per material in the render report and the input's own
(unlinked) value is used. A material whose inputs are all constants or image textures gets no program and
renders exactly as before. Procedural emission is found by rays only (not by light sampling). Shader nodes CLRT does not render (Toon,
groups, ...) are named too and render as a Lambertian surface of their Color input (else the viewport colour).
"""

from dataclasses import dataclass, field, replace

from . import volumes as volume_records

import numpy as np

from ..core import svm
from ..core.materials import Closure
from .node_tree import active_output, linked_node, socket_value, uses_nodes
from .shader_graph import GraphCompiler
from .textures import _is_plain_uv

DEFAULT_ALBEDO = (0.8, 0.8, 0.8)  # Cycles' default surface for objects without a material


_DISTRIBUTION_NAMES = {"BECKMANN": "Beckmann", "ASHIKHMIN_SHIRLEY": "Ashikhmin-Shirley"}
_RENDERED_DISTRIBUTIONS = ("GGX", "MULTI_GGX")

# Principled inputs CLRT does not render, and the value at which they do nothing.
_PRINCIPLED_IGNORED = ()

# Blender's subsurface methods -> core.materials.SUBSURFACE_METHODS; Christensen-Burley (a diffusion profile, no
# walk) renders as Random Walk (Skin), whose half-diffuse, rough entry is the closest, and is named.
_SUBSURFACE_METHODS = {"RANDOM_WALK": "random_walk", "RANDOM_WALK_SKIN": "random_walk_skin",
                       "BURLEY": "random_walk_skin"}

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
    program: object = None  # core.svm.Value: a factor the material's shader program computes (Mix Shader Fac)

    def scaled(self, factor):
        return replace(self, value=self.value * factor)

    def times(self, value, builder):
        """This weight times a program value."""
        product = value if self.program is None else builder.math("MULTIPLY", self.program, value)
        return replace(self, program=product)


@dataclass
class MaterialSurface:
    """One converted material: its closures, emitted radiance, Denoising Albedo colour, and what CLRT could not
    render (the render report's warning)."""
    closures: list = field(default_factory=list)
    emission: np.ndarray = field(default_factory=lambda: np.zeros(3))
    albedo: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_ALBEDO, np.float64))
    problems: list = field(default_factory=list)
    program: object = None  # core.svm.Program computing closure inputs and emission, or None
    volume: np.ndarray = None  # export.volumes record of the Material Output's Volume, or None


# The kind of value each program-computed input reads (Blender converts to it).
_SLOT_KINDS = {"base_color": "color", "specular_tint": "color", "normal": "vector", "emission_color": "color",
               "coat_tint": "color", "subsurface_radius": "vector", "sheen_tint": "color"}


def lambertian(color, weight=Weight()):
    return Closure(weight=weight.value, weight_texture=weight.texture, weight_invert=weight.invert,
                   base_color=tuple(np.maximum(color, 0.0)), specular_ior_level=0.0)


class _TreeWalk:
    """Converts one material's node tree; collects closures, emission and problems (each named once)."""

    def __init__(self, material, textures, attributes=None, aovs=None):
        self.material = material
        self.aovs = aovs or {}  # the view layer's Shader AOVs: name -> (slot, 'COLOR' or 'VALUE')
        self.textures = textures
        self.result = MaterialSurface()
        self._named_nodes = set()
        self.graph = GraphCompiler(textures, note=self.graph_problem, attributes=attributes)
        self.pending = {}  # closure input (core.svm.INPUTS name, or emission_*/fac) -> program Value
        self.emission_terms = []  # program Values (rgb) added to the emission
        # what added each term of the emission: the Principled closure whose coat and sheen cover it, else None
        self.emission_sources = []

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

    def graph_problem(self, message, node=None):
        """What the shader-graph compiler could not compile: named once per node."""
        if node is not None:
            if node.name in self._named_nodes:
                return
            self._named_nodes.add(node.name)
        self.note(message)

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

    def value(self, node, name, default, texture=False, slot=None):
        """(value, TextureRef or None) of an input: its own value, and a texture when an Image Texture feeds it
        (on its UV map) and `texture` says the core can read one there. Another graph feeding an input with a
        `slot` compiles into the material's program (its Value waits in self.pending[slot] for add_closure);
        what cannot be compiled is named and falls back to the value."""
        socket = node.inputs.get(name)
        if socket is None:
            return default, None
        own = socket_value(socket)
        found = linked_node(socket)
        if found is None and not (slot is not None and socket.is_linked):
            return own, None
        into = f"{node.name} {name}"
        if found is not None:
            source, from_socket = found
            vector = source.inputs.get("Vector") if source.bl_idname == "ShaderNodeTexImage" else None
            plain = vector is None or not vector.is_linked or _is_plain_uv(vector)
            if texture and source.bl_idname == "ShaderNodeTexImage" and (plain or slot is None):
                return own, self.image_reference(source, from_socket, into)
        if slot is not None:
            value = self.graph.input(socket, _SLOT_KINDS.get(slot, "float"))
            if value is not None:
                self.pending[slot] = value
            return own, None
        self.unsupported_link(source, into)
        return own, None

    def procedural_emission(self, color, strength):
        """The program value of Color x Strength when either is procedural (self.pending), else None."""
        pc, ps = self.pending.pop("emission_color", None), self.pending.pop("emission_strength", None)
        if pc is None and ps is None:
            return None
        b = self.graph.b
        return b.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS["SCALE"],
                      (pc if pc is not None else b.const(color), None,
                       ps if ps is not None else b.const(float(strength))))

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
            value = self.graph.input(socket, "vector")  # Bump, Geometry, ...: the program's normal
            if value is not None:
                self.pending["normal"] = value
            return
        if source.space != "TANGENT":
            self.note(f"{source.name}: only Tangent Space normal maps are supported (ignored)")
            return
        color = linked_node(source.inputs["Color"])
        if color is None:
            return  # the Normal Map's own colour is the flat normal
        vector = color[0].inputs.get("Vector") if color[0].bl_idname == "ShaderNodeTexImage" else None
        mapped = vector is not None and vector.is_linked and not _is_plain_uv(vector)
        if color[0].bl_idname != "ShaderNodeTexImage" or mapped or linked_node(source.inputs["Strength"]):
            value = self.graph.input(socket, "vector")  # a computed colour: the program's Normal Map
            if value is not None:
                self.pending["normal"] = value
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
        self.pending = {}
        if handler is None:
            self.unsupported_shader(node, weight)
        else:
            handler(self, node, weight)

    def add_closure(self, closure, weight):
        """Add a closure; the inputs a program computes for it (self.pending) are bound to it."""
        closure.weight, closure.weight_texture, closure.weight_invert = weight.value, weight.texture, weight.invert
        index = len(self.result.closures)
        self.result.closures.append(closure)
        for slot, value in self.pending.items():
            if slot in svm.INPUTS:
                self.graph.b.bind(index, slot, value)
        self.pending = {}
        if weight.program is not None:
            if closure.kind == "transparent":
                self.note("a Transparent BSDF under a procedural Mix factor is not supported (its constant factor "
                          "is used)")
            else:
                self.graph.b.bind(index, "weight", weight.program)
        return closure

    def add_emission(self, radiance, weight, node, procedural=None, layers=None):
        """Add weight x radiance to the emission; `procedural`: a program Value that replaces radiance; `layers`:
        the Principled closure whose coat and sheen the emission is seen through (None: nothing covers it)."""
        if procedural is not None or np.asarray(radiance, np.float64).any():
            self.emission_sources.append(layers)
        if procedural is not None or weight.program is not None:
            b = self.graph.b
            term = procedural if procedural is not None else b.const(np.asarray(radiance, np.float64))
            factor = b.const(float(weight.value))
            if weight.program is not None:
                factor = b.math("MULTIPLY", weight.program, factor)
            self.emission_terms.append(b.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS["SCALE"],
                                              (term, None, factor)))
            return
        radiance = np.asarray(radiance, np.float64)  # signed: a negative Strength subtracts light, as in Cycles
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
        fac, texture = self.value(node, node.inputs[0].name, 0.5, texture=True, slot="fac")
        procedural = self.pending.pop("fac", None)
        if procedural is not None:
            b = self.graph.b
            f = b.math("ADD", procedural, b.const(0.0), clamp=True)
            first, second = weight.times(b.math("SUBTRACT", b.const(1.0), f), b), weight.times(f, b)
        else:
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
        color = self.value(node, "Color", np.ones(3), slot="emission_color")[0]
        strength = self.value(node, "Strength", 1.0, slot="emission_strength")[0]
        self.add_emission(color * strength, weight, node, self.procedural_emission(color, strength))

    @_handles("ShaderNodeBsdfDiffuse")
    def diffuse(self, node, weight):
        color, texture = self.value(node, "Color", np.full(3, 0.8), texture=True, slot="base_color")
        closure = lambertian(color)
        closure.diffuse_roughness = float(np.clip(self.value(node, "Roughness", 0.0, slot="diffuse_roughness")[0],
                                                  0.0, 1.0))
        closure.base_color_texture = texture
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    @_handles("ShaderNodeBsdfTranslucent")
    def translucent(self, node, weight):
        color, texture = self.value(node, "Color", np.full(3, 0.8), texture=True, slot="base_color")
        closure = Closure(kind="translucent", base_color=tuple(np.maximum(color, 0.0)), specular_ior_level=0.0,
                          base_color_texture=texture)
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    @_handles("ShaderNodeBsdfSheen")
    def sheen(self, node, weight):
        """Cycles' Sheen BSDF: the microfiber sheen lobe alone (kernels/sheen.cl), of Color; Ashikhmin (velvet) is
        named and rendered as Microfiber."""
        if getattr(node, "distribution", "MICROFIBER") != "MICROFIBER":
            self.note(f"{node.name}: the Ashikhmin sheen is not supported yet (rendered as Microfiber)")
        color, texture = self.value(node, "Color", np.full(3, 0.8), texture=True, slot="base_color")
        roughness = self.value(node, "Roughness", 0.5, slot="sheen_roughness")[0]
        closure = Closure(kind="sheen", base_color=tuple(np.maximum(color, 0.0)), base_color_texture=texture,
                          specular_ior_level=0.0, sheen_roughness=float(np.clip(roughness, 0.0, 1.0)))
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    @_handles("ShaderNodeBsdfGlossy", "ShaderNodeBsdfAnisotropic")  # Blender 4.0 merged them
    def glossy(self, node, weight):
        color, color_texture = self.value(node, "Color", np.full(3, 0.8), texture=True, slot="base_color")
        roughness, roughness_texture = self.value(node, "Roughness", 0.5, texture=True, slot="roughness")
        multiscatter = self.check_distribution(node)
        closure = Closure(kind="glossy", base_color=tuple(np.maximum(color, 0.0)), metallic=1.0,
                          roughness=float(np.clip(roughness, 0.0, 1.0)), specular_ior_level=0.0,
                          base_color_texture=color_texture, roughness_texture=roughness_texture,
                          multiscatter=multiscatter)
        self.anisotropy(node, closure, "Anisotropy", "Rotation", -0.99, 0.99)
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    def _transmissive(self, node, weight, kind):
        color, color_texture = self.value(node, "Color", np.ones(3), texture=True, slot="base_color")
        if "base_color" in self.pending:  # the colour tints both lobes
            self.pending["specular_tint"] = self.pending["base_color"]
        roughness, roughness_texture = self.value(node, "Roughness", 0.0, texture=True, slot="roughness")
        ior = max(self.value(node, "IOR", 1.5, slot="ior")[0], 1e-3)
        # Cycles compensates the Glass BSDF's Multiscatter GGX; the Refraction BSDF has no such distribution
        multiscatter = self.check_distribution(node) and kind == "glass"
        color = tuple(np.maximum(color, 0.0))
        closure = Closure(kind=kind, base_color=color, specular_tint=color, metallic=0.0,
                          roughness=float(np.clip(roughness, 0.0, 1.0)), ior=ior, specular_ior_level=0.5,
                          transmission=1.0, base_color_texture=color_texture, roughness_texture=roughness_texture,
                          multiscatter=multiscatter)
        if kind == "glass":  # the Refraction BSDF has no Thin Film inputs
            self.thin_film(node, closure)
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    def anisotropy(self, node, closure, amount, rotation, low, high):
        """Anisotropic GGX (a linked amount or rotation compiles into the program: SVM_INPUT_ANISOTROPIC(_ROTATION))
        and its Tangent input: unlinked, Cycles' default radial tangent about the object's Z; from a Tangent node,
        its radial axis or its UV map (the triangles' dp/du of the UV map CLRT exports); any other link is named and
        the default used."""
        if amount not in node.inputs:
            return
        closure.anisotropy = float(np.clip(self.value(node, amount, 0.0, slot="anisotropic")[0], low, high))
        closure.anisotropic_rotation = float(self.value(node, rotation, 0.0, slot="anisotropic_rotation")[0])
        socket = node.inputs.get("Tangent")
        found = linked_node(socket) if socket is not None else None
        if found is None or (closure.anisotropy == 0.0 and "anisotropic" not in self.pending):
            return
        source = found[0]
        if source.bl_idname != "ShaderNodeTangent":
            self.unsupported_link(source, f"{node.name} Tangent")
        elif source.direction_type == "UV_MAP":
            closure.tangent = "uv_map"
        else:
            closure.tangent = "radial_" + source.axis.lower()

    def thin_film(self, node, closure):
        """Thin Film Thickness (nm) and IOR (Principled and Glass BSDF): the film over the closure's Fresnel."""
        if "Thin Film Thickness" not in node.inputs:
            return
        closure.thin_film_thickness = float(self.value(node, "Thin Film Thickness", 0.0, slot="thin_film_thickness")[0])
        closure.thin_film_ior = float(self.value(node, "Thin Film IOR", 1.33, slot="thin_film_ior")[0])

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

    def subsurface_method(self, node, attribute):
        method = getattr(node, attribute, "RANDOM_WALK")
        if method == "BURLEY":
            self.note(f"{node.name}: Christensen-Burley subsurface is not supported (rendered as Random Walk "
                      f"(Skin))")
        return _SUBSURFACE_METHODS.get(method, "random_walk")

    def subsurface(self, node, closure, p):
        """The Principled BSDF's Subsurface inputs (kernels/subsurface.cl)."""
        if "Subsurface Weight" not in node.inputs:
            return
        closure.subsurface_weight = float(np.clip(p("Subsurface Weight", 0.0, "subsurface_weight"), 0.0, 1.0))
        if closure.subsurface_weight <= 0.0 and "subsurface_weight" not in self.pending:
            return
        closure.subsurface_radius = tuple(float(v) for v in np.maximum(
            np.broadcast_to(p("Subsurface Radius", np.array([1.0, 0.2, 0.1]), "subsurface_radius"), 3), 0.0))
        closure.subsurface_scale = max(float(p("Subsurface Scale", 0.05, "subsurface_scale")), 0.0)
        closure.subsurface_ior = float(p("Subsurface IOR", 1.4, "subsurface_ior"))
        closure.subsurface_anisotropy = float(p("Subsurface Anisotropy", 0.0, "subsurface_anisotropy"))
        closure.subsurface_method = self.subsurface_method(node, "subsurface_method")
        self.check_subsurface_radius(node, closure)

    def check_subsurface_radius(self, node, closure):
        """A channel of Radius x Scale below Cycles' cutoff scatters as the diffuse base in Cycles; CLRT's walk
        then leaves every channel to the diffuse base (kernels/shade.cl subsurface_choose): named."""
        if (closure.subsurface_weight > 0 and "subsurface_radius" not in self.pending
                and "subsurface_scale" not in self.pending
                and min(closure.subsurface_radius) * closure.subsurface_scale < 1e-8):
            self.note(f"{node.name}: a Subsurface Radius channel of 0 is not supported (the subsurface share "
                      f"renders as the diffuse base in every channel)")

    @_handles("ShaderNodeSubsurfaceScattering")
    def subsurface_scattering(self, node, weight):
        """The Subsurface Scattering node: a walk of Color with no specular layer over it (Cycles' BSSRDF closure
        alone), entering through IOR and Roughness (GGX alpha = Roughness, as Cycles: the closure's roughness is
        its square root)."""
        color, color_texture = self.value(node, "Color", np.full(3, 0.8), texture=True, slot="base_color")
        p = lambda name, default, slot: self.value(node, name, default, slot=slot)[0]
        ior = max(float(p("IOR", 1.4, "subsurface_ior")), 1e-3)
        closure = Closure(base_color=tuple(np.maximum(color, 0.0)), base_color_texture=color_texture,
                          specular_ior_level=0.0, ior=ior,
                          roughness=float(np.sqrt(np.clip(p("Roughness", 1.0, None), 0.0, 1.0))),
                          subsurface_weight=1.0, subsurface_ior=ior,
                          subsurface_radius=tuple(float(v) for v in np.maximum(np.broadcast_to(
                              p("Radius", np.array([1.0, 0.2, 0.1]), "subsurface_radius"), 3), 0.0)),
                          subsurface_scale=max(float(p("Scale", 0.05, "subsurface_scale")), 0.0),
                          subsurface_anisotropy=float(p("Anisotropy", 0.0, "subsurface_anisotropy")),
                          subsurface_method=self.subsurface_method(node, "falloff"))
        self.check_subsurface_radius(node, closure)
        self.normal_map(node, closure)
        self.add_closure(closure, weight)

    @_handles("ShaderNodeHoldout")
    def holdout(self, node, weight):
        # Cycles' Holdout: its weight (a Mix Shader's share) is held out of the pixel's alpha where the camera
        # sees it, and adds no light (the node's Weight input is hidden in Blender's UI; Cycles reads no value
        # from it either)
        self.add_closure(Closure(kind="holdout", base_color=(0.0, 0.0, 0.0)), weight)

    @_handles("ShaderNodeBsdfPrincipled")
    def principled(self, node, weight):
        base, base_texture = self.value(node, "Base Color", np.full(3, 0.8), texture=True, slot="base_color")
        metallic, metallic_texture = self.value(node, "Metallic", 0.0, texture=True, slot="metallic")
        roughness, roughness_texture = self.value(node, "Roughness", 0.5, texture=True, slot="roughness")
        alpha, alpha_texture = self.value(node, "Alpha", 1.0, texture=True)
        p = lambda name, default, slot: self.value(node, name, default, slot=slot)[0]
        closure = Closure(
            base_color=tuple(np.maximum(base, 0.0)), metallic=float(np.clip(metallic, 0.0, 1.0)),
            roughness=float(np.clip(roughness, 0.0, 1.0)), ior=max(p("IOR", 1.5, "ior"), 1e-3),
            specular_ior_level=max(p("Specular IOR Level", 0.5, "specular_level"), 0.0),
            specular_tint=tuple(np.maximum(p("Specular Tint", np.ones(3), "specular_tint"), 0.0)),
            transmission=float(np.clip(p("Transmission Weight", 0.0, "transmission"), 0.0, 1.0)),
            coat_weight=float(np.clip(p("Coat Weight", 0.0, "coat_weight"), 0.0, 1.0)),
            coat_roughness=float(np.clip(p("Coat Roughness", 0.03, "coat_roughness"), 0.0, 1.0)),
            coat_ior=max(p("Coat IOR", 1.5, "coat_ior"), 1e-3),
            coat_tint=tuple(np.maximum(p("Coat Tint", np.ones(3), "coat_tint"), 0.0)),
            diffuse_roughness=float(np.clip(p("Diffuse Roughness", 0.0, "diffuse_roughness"), 0.0, 1.0)),
            sheen_weight=max(float(p("Sheen Weight", 0.0, "sheen_weight")), 0.0),
            sheen_roughness=float(np.clip(p("Sheen Roughness", 0.5, "sheen_roughness"), 0.0, 1.0)),
            sheen_tint=tuple(np.maximum(p("Sheen Tint", np.ones(3), "sheen_tint"), 0.0)),
            base_color_texture=base_texture, metallic_texture=metallic_texture,
            roughness_texture=roughness_texture)
        self.normal_map(node, closure)
        self.thin_film(node, closure)
        self.anisotropy(node, closure, "Anisotropic", "Anisotropic Rotation", 0.0, 1.0)
        self.subsurface(node, closure, p)
        for name, neutral in _PRINCIPLED_IGNORED:
            if name in node.inputs and self.constant(node, name, neutral) != neutral:
                self.note(f"{node.name}: {name} is not supported yet (ignored)")
        coat_normal = node.inputs.get("Coat Normal")
        if coat_normal is not None and coat_normal.is_linked:  # Normal Map, Bump, ...: the program's coat normal
            value = self.graph.input(coat_normal, "vector")
            if value is not None:
                self.pending["coat_normal"] = value
        if (closure.metallic > 0 or metallic_texture is not None or closure.specular_ior_level > 0
                or closure.transmission > 0 or closure.coat_weight > 0
                or self.pending.keys() & {"metallic", "specular_level", "transmission", "coat_weight"}):
            closure.multiscatter = self.check_distribution(node)
        # Cycles scales the Principled emission by the closure weight and alpha as well.
        emission_color = self.value(node, "Emission Color", np.ones(3), slot="emission_color")[0]
        emission_strength = self.value(node, "Emission Strength", 0.0, slot="emission_strength")[0]
        procedural_emission = self.procedural_emission(emission_color, emission_strength)

        # Cycles scales the Principled emission by what its sheen and coat let through (emission_through_layers)
        layered = (closure.coat_weight > 0.0 or closure.sheen_weight > 0.0
                   or bool(self.pending.keys() & {"coat_weight", "sheen_weight"}))
        alpha = float(np.clip(alpha, 0.0, 1.0))
        transparent_weight, surface_weight, textured = self.split(
            weight, alpha, alpha_texture, node, "a textured Alpha under a textured factor", "Alpha")
        added = textured or surface_weight.value > 0.0
        if added:
            self.add_closure(closure, surface_weight)
        if textured or alpha < 1.0:
            self.add_closure(Closure(kind="transparent"), transparent_weight)
        self.add_emission(emission_color * emission_strength, surface_weight, node, procedural_emission,
                          layers=closure if layered and added else None)

    # --- the material ----------------------------------------------------------------------------------------
    def run(self):
        material, result = self.material, self.result
        if not uses_nodes(material):
            result.closures.append(lambertian(np.asarray(material.diffuse_color[:3], np.float64)))
            result.albedo = np.asarray(material.diffuse_color[:3], np.float64)
            return result
        out = active_output(material.node_tree, "ShaderNodeOutputMaterial")
        surface_linked = out is not None and linked_node(out.inputs["Surface"]) is not None
        volume_in = out.inputs.get("Volume") if out is not None else None
        if volume_in is not None and linked_node(volume_in) is not None:
            if surface_linked:
                self.note("a Volume under a connected Surface is not supported yet (the Volume is ignored; "
                          "a volume-only material renders its volume)")
            else:
                problems = []
                result.volume = volume_records.volume_record(volume_in, problems, boundary=True)
                for problem in problems:
                    self.note(problem)
        if surface_linked:
            self.shader(out.inputs["Surface"], Weight())
        elif result.volume is None:
            self.note("no shader is connected to the Material Output (black)")
        if out is not None and "Displacement" in out.inputs and linked_node(out.inputs["Displacement"]) is not None:
            self.note("the Material Output's Displacement is not supported (ignored)")
        self.aov_outputs(material.node_tree)
        self.cover_emission()
        shaded = [c for c in result.closures if c.kind not in ("transparent", "holdout")]
        total = sum(c.weight for c in shaded)
        result.albedo = (sum(np.asarray(c.base_color) * c.weight for c in shaded) / total if total > 0
                         else np.zeros(3))
        if not result.closures:
            # Emission only (or nothing): a closure of zero weight scatters nothing and keeps the record valid.
            result.closures.append(Closure(weight=0.0, base_color=(0.0, 0.0, 0.0)))
        self.finish_program()
        return result

    def aov_outputs(self, tree):
        """The tree's AOV Output nodes (every one not muted, as Cycles compiles them; in the top-level tree) that
        name one of the view layer's AOVs: the Color input for a Color AOV, the Value input for a Value AOV, into
        the program (bound to the AOV's slot). A name the view layer lacks writes nothing, as in Cycles."""
        b = self.graph.b
        for node in tree.nodes:
            if node.bl_idname != "ShaderNodeOutputAOV" or node.mute:
                continue
            found = self.aovs.get(getattr(node, "aov_name", ""))
            if found is None:
                continue
            slot, kind = found
            socket = node.inputs["Value" if kind == "VALUE" else "Color"]
            value = None
            if socket.is_linked:
                value = self.graph.input(socket, "float" if kind == "VALUE" else "color")
            if value is None:  # unlinked, or a graph the compiler refused (named): the input's own value
                own = socket_value(socket)
                value = b.const(float(own) if kind == "VALUE" else np.asarray(own, np.float64)[:3])
            b.bind_aov(slot, value)

    def cover_emission(self):
        """Mark the Principled closure whose coat and sheen the material's emission is seen through. The kernels
        attenuate a material's emission as one: where it also has other emission (an Emission shader, another
        Principled BSDF), its coat and sheen leave the emission unattenuated, with a warning."""
        sources = self.emission_sources
        if len(sources) == 1 and sources[0] is not None:
            sources[0].emits_under_layers = True
        elif any(s is not None for s in sources):
            self.note("the emission of a Principled BSDF with a coat or sheen is not attenuated by them where the "
                      "material has other emission too (Cycles attenuates it)")

    def finish_program(self):
        """Encode the material's program, if any input is procedural; the constant emission then joins the
        program's (a procedurally emitting material is left out of light sampling: rays find it)."""
        b, result = self.graph.b, self.result
        if self.emission_terms:
            total = b.const(np.asarray(result.emission, np.float64))
            for term in self.emission_terms:
                total = b.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS["ADD"], (total, term))
            b.bind_emission(total)
        if b.empty:
            return
        try:
            result.program = b.finish()
        except svm.ProgramError as e:
            self.note(f"the node graph is too large for a shader program ({e}); its inputs use their own values")
            return
        if self.emission_terms:
            result.emission = np.zeros(3)


def surface_of(material, textures=None, attributes=None, aovs=None):
    """MaterialSurface of one material (textures: export.textures.TextureTable, or None for no textures;
    attributes: the export.attributes.AttributeChannels its Attribute nodes add their names to)."""
    return _TreeWalk(material, textures, attributes, aovs).run()


class MaterialTable:
    """Global material table; index 0 is the default surface. Each material is converted (and warned about) once."""

    def __init__(self, warn, textures=None, attributes=None, aovs=None):
        self.warn = warn
        self.aovs = aovs  # the view layer's Shader AOVs: name -> (slot, type); None: none
        self.textures = textures  # export.textures.TextureTable: Image Texture nodes become references into it
        self.attributes = attributes  # export.attributes.AttributeChannels: the names Attribute nodes read
        self.surfaces = [MaterialSurface(closures=[lambertian(np.asarray(DEFAULT_ALBEDO))])]
        self._index = {}
        self._names = ["(default)"]
        self._pass_index = [0]  # each material's pass_index (Material Index pass)

    def index(self, material):
        if material is None:
            return 0
        key = material.original.name_full if hasattr(material, "original") else material.name_full
        found = self._index.get(key)
        if found is None:
            surface = surface_of(material, self.textures, self.attributes, self.aovs)
            if surface.problems:
                self.warn(f"Material {material.name!r}: " + "; ".join(surface.problems))
            found = len(self.surfaces)
            self.surfaces.append(surface)
            self._names.append(material.name)
            self._pass_index.append(int(material.pass_index))
            self._index[key] = found
        return found

    def program_bytes(self):
        """{material name: device bytes of its shader program} of the materials that have one (render stats)."""
        return {name: int(s.program.records.nbytes) for name, s in zip(self._names, self.surfaces)
                if s.program is not None}

    def slot_table(self, obj):
        """Global material index for each of an object's material slots (at least one entry)."""
        ids = [self.index(slot.material) for slot in obj.material_slots]
        return np.asarray(ids or [0], np.int32)

    def arrays(self):
        """(albedo (M, 3) in [0, 1], emission (M, 3)) float32; emission keeps its sign: a negative Strength
        subtracts light, as in Cycles."""
        return (np.clip(np.asarray([s.albedo for s in self.surfaces], np.float32), 0.0, 1.0),
                np.asarray([s.emission for s in self.surfaces], np.float32))

    def closures(self):
        """Per material, its list of core Closures."""
        return [list(s.closures) for s in self.surfaces]

    def scene_arrays(self):
        """Every material array as SceneArrays keyword arguments: material_albedo, material_emission, closures,
        programs (None when no material has a shader program), material_pass_index."""
        albedo, emission = self.arrays()
        programs = [s.program for s in self.surfaces]
        volumes = [s.volume for s in self.surfaces]
        material_volume = (np.stack([np.zeros((3, 4), np.float32) if v is None else v for v in volumes])
                           if any(v is not None for v in volumes) else None)
        return {"material_albedo": albedo, "material_emission": emission, "closures": self.closures(),
                "material_volume": material_volume,
                "material_pass_index": np.asarray(self._pass_index, np.int32),
                # Cryptomatte Material: the materials' names; the default material (no material) has no ID
                "material_names": [None] + list(self._names[1:]),
                "programs": programs if any(p is not None for p in programs) else None}
