"""Materials as closures: what a material node tree becomes, and the device records (kernels/types.h) it packs to.

A material is its emission plus one or more closures. A closure is a Principled-style surface (base colour,
metallic, roughness, IOR, Specular IOR Level, transmission, coat, specular tint, optional textures), a
Transparent one or a Holdout (never shaded: its weight is the coverage a camera ray's hit takes from the alpha),
with a mixing weight: a Mix Shader multiplies its two sides' weights by (1 - factor) and factor,
an Add Shader keeps both. The kernels pick one closure per shading point with probability proportional to its
weight and scale the path by the weights' sum over that probability, so the expected value is the weighted sum.
"""

import json
from dataclasses import dataclass, field, fields

import numpy as np

from . import gpu_types as gt

# The closure kinds by name ("bsdf", "glossy", ...): every CLOSURE_<NAME> kind that kernels/types.h defines (gpu_types
# reads them there), so a new BSDF kind is its define and its kernel code, nothing to list here.
KINDS = {name[len("CLOSURE_"):].lower(): value for name, value in vars(gt).items()
         if name.startswith("CLOSURE_") and isinstance(value, int)}


@dataclass(frozen=True)
class TextureRef:
    """One input read from a texture of the scene's texture list: its colour, or its alpha channel."""
    index: int
    alpha: bool = False

    def encoded(self):
        return (int(self.index) << 1) | (gt.TEXREF_ALPHA if self.alpha else 0)


def encode_ref(ref):
    return gt.TEXREF_NONE if ref is None else ref.encoded()


# Closure.tangent's names -> the TANGENT_* sources of kernels/types.h (Closure.aniso.z).
TANGENTS = {name[len("TANGENT_"):].lower(): value for name, value in vars(gt).items()
            if name.startswith("TANGENT_") and isinstance(value, int)}


# Closure.subsurface_method's names -> the SUBSURFACE_* methods of kernels/types.h (Closure.subsurface_radius.w).
SUBSURFACE_METHODS = {name[len("SUBSURFACE_"):].lower(): value for name, value in vars(gt).items()
                      if name.startswith("SUBSURFACE_") and name != "SUBSURFACE_MAX_STEPS"
                      and isinstance(value, int)}


@dataclass
class Closure:
    """One closure. The defaults are Blender's Principled BSDF defaults except Specular IOR Level, which is 0 (no
    dielectric reflection), so that a bare Closure(base_color=...) is the pure Lambertian surface core tests use."""
    kind: str = "bsdf"
    weight: float = 1.0
    weight_texture: TextureRef = None  # the weight becomes weight * texture (or * (1 - texture) when inverted)
    weight_invert: bool = False
    base_color: tuple = (0.8, 0.8, 0.8)
    metallic: float = 0.0
    roughness: float = 0.5
    ior: float = 1.5
    specular_ior_level: float = 0.0
    specular_tint: tuple = (1.0, 1.0, 1.0)
    transmission: float = 0.0
    coat_weight: float = 0.0
    coat_roughness: float = 0.03
    coat_ior: float = 1.5
    coat_tint: tuple = (1.0, 1.0, 1.0)  # what crossing the coat at normal incidence leaves of each colour
    diffuse_roughness: float = 0.0  # the diffuse base's Oren-Nayar sigma (kernels/oren_nayar.cl); 0: Lambertian
    thin_film_thickness: float = 0.0  # nm over the metal, glass and specular layer (kernels/fresnel.cl); 0: none
    thin_film_ior: float = 1.33
    # Anisotropic GGX of the metal and specular layer (Principled Anisotropic in [0, 1], Cycles' alpha_x = r^2 /
    # sqrt(1 - 0.9 a), alpha_y = r^2 sqrt(1 - 0.9 a)) or of the Glossy BSDF (Anisotropy in [-0.99, 0.99], Cycles'
    # alpha_x = r^2 (1 - a), alpha_y = r^2 / (1 - a)); 0: isotropic. Rotation in turns about the normal; the tangent
    # from tangent ("radial_z", the default of an unlinked Tangent input, "radial_x", "radial_y" or "uv_map").
    anisotropy: float = 0.0
    anisotropic_rotation: float = 0.0
    tangent: str = "radial_z"
    normal_strength: float = 1.0
    # Subsurface scattering (kernels/subsurface.cl): Subsurface Weight, the share of the diffuse base that walks
    # inside the mesh; Radius (per channel) x Scale is its mean free path; Subsurface IOR (the Skin method's entry)
    # and Anisotropy; the method ("random_walk" or "random_walk_skin", SUBSURFACE_METHODS). Blender's defaults.
    subsurface_weight: float = 0.0
    subsurface_radius: tuple = (1.0, 0.2, 0.1)
    subsurface_scale: float = 0.05
    subsurface_ior: float = 1.4
    subsurface_anisotropy: float = 0.0
    subsurface_method: str = "random_walk"
    # The sheen lobe (kernels/sheen.cl, Cycles' Microfiber): Principled Sheen Weight / Roughness / Tint, the top
    # layer, over the coat (as Cycles); the Sheen BSDF (kind "sheen") is the lobe alone, of base_color and sheen_roughness.
    sheen_weight: float = 0.0
    sheen_roughness: float = 0.5
    sheen_tint: tuple = (1.0, 1.0, 1.0)
    base_color_texture: TextureRef = None
    roughness_texture: TextureRef = None
    metallic_texture: TextureRef = None
    normal_texture: TextureRef = None  # tangent-space normal map (Normal Map node)
    # Multiscatter GGX (Blender's default distribution): the microfacet lobes get Cycles' energy compensation
    # (kernels/multiscatter.cl), so rough metals and glass keep the energy single scattering loses. Record: weight.w = 1.
    multiscatter: bool = False
    # The material's whole emission is this Principled closure's own, seen through its coat and sheen: as Cycles,
    # the kernels scale it by what those layers let through towards the viewer (kernels/shade.cl
    # emission_through_layers; Material.info.w). Such an emission is found by rays only (not light-sampled).
    emits_under_layers: bool = False

    def record(self):
        rec = np.zeros((), gt.CLOSURE)
        rec["base"][:3] = np.broadcast_to(np.asarray(self.base_color, np.float32), 3)
        rec["base"][3] = self.metallic
        rec["specular"] = (self.roughness, self.ior, self.specular_ior_level, self.transmission)
        rec["tint"][:3] = np.broadcast_to(np.asarray(self.specular_tint, np.float32), 3)
        rec["tint"].view(np.int32)[3] = KINDS[self.kind]
        rec["coat"] = (self.coat_weight, self.coat_roughness, self.coat_ior, self.normal_strength)
        rec["weight"][0] = self.weight
        rec["weight"].view(np.int32)[1] = encode_ref(self.weight_texture)
        rec["weight"][2] = 1.0 if self.weight_invert else 0.0
        rec["weight"][3] = 1.0 if self.multiscatter else 0.0
        rec["textures"] = [encode_ref(r) for r in (self.base_color_texture, self.roughness_texture,
                                                   self.metallic_texture, self.normal_texture)]
        rec["coat_tint"][:3] = np.broadcast_to(np.asarray(self.coat_tint, np.float32), 3)
        rec["diffuse"][0] = self.diffuse_roughness
        rec["thin_film"][:2] = (self.thin_film_thickness, self.thin_film_ior)
        rec["aniso"][:3] = (self.anisotropy, self.anisotropic_rotation, TANGENTS[self.tangent])
        rec["sheen"][:2] = (self.sheen_weight, self.sheen_roughness)
        rec["sheen_tint"][:3] = np.broadcast_to(np.asarray(self.sheen_tint, np.float32), 3)
        rec["inputs"] = -1  # every byte SVM_UNBOUND: no program input (pack_materials sets them from a Program)
        rec["inputs_hi"] = -1
        rec["subsurface"] = (self.subsurface_weight, self.subsurface_scale, self.subsurface_ior,
                             self.subsurface_anisotropy)
        rec["subsurface_radius"][:3] = np.broadcast_to(np.asarray(self.subsurface_radius, np.float32), 3)
        rec["subsurface_radius"][3] = SUBSURFACE_METHODS[self.subsurface_method]
        return rec


def has_sheen(closure, program=None, index=0):
    """Whether a closure may have a sheen lobe (the kernels are then built with CLRT_FEATURE_SHEEN): a Sheen BSDF,
    a Sheen Weight above 0, or a Sheen Weight its material's program (core.svm.Program) computes."""
    if closure.kind == "sheen" or closure.sheen_weight > 0.0:
        return True
    return program is not None and "sheen_weight" in program.bindings.get(index, {})


def emission_under_layers(closures):
    """(M,) bool: whether each material's emission is seen through a closure's coat and sheen
    (Closure.emits_under_layers), so that it depends on the view and light sampling leaves it out."""
    return np.asarray([any(c.emits_under_layers for c in entries) for entries in closures], bool)


def has_thin_film(closure, program=None, index=0):
    """Whether a closure may have a Thin Film (the kernels are then built with CLRT_FEATURE_THIN_FILM): a Thickness
    above 0 (the kernel's own cutoff, THIN_FILM_CUTOFF, decides the rest), or one its material's program computes."""
    if closure.thin_film_thickness > 0.0:
        return True
    return program is not None and "thin_film_thickness" in program.bindings.get(index, {})


def has_coat_normal(program):
    """Whether a material's program (core.svm.Program or None) computes a Coat Normal for any closure (the kernels
    are then built with CLRT_FEATURE_COAT_NORMAL)."""
    return program is not None and any("coat_normal" in inputs for inputs in program.bindings.values())


def principled_closures(scene):
    """One Principled closure per material from a normalized scene's material_* arrays (scenes built without
    explicit closures)."""
    return [[Closure(base_color=tuple(scene.material_albedo[m]), metallic=float(scene.material_metallic[m]),
                     roughness=float(scene.material_roughness[m]), ior=float(scene.material_ior[m]),
                     specular_ior_level=float(scene.material_specular_ior_level[m]))]
            for m in range(scene.material_count)]


def _plain(value):
    """A closure field as JSON data: numbers as Python floats (exact for float32), colours as lists."""
    if isinstance(value, TextureRef):
        return {"index": value.index, "alpha": value.alpha}
    if isinstance(value, (tuple, list, np.ndarray)):
        return [float(v) for v in np.ravel(value)]
    return value.item() if isinstance(value, np.generic) else value


def closures_to_json(closures):
    """Per-material closure lists as JSON text (the .npz scene format): every field by name."""
    return json.dumps([[{f.name: _plain(getattr(c, f.name)) for f in fields(Closure)} for c in entries]
                       for entries in closures])


def closures_from_json(text):
    refs = {f.name for f in fields(Closure) if f.name.endswith("_texture")}
    return [[Closure(**{k: (TextureRef(**v) if k in refs and v is not None else
                            tuple(v) if isinstance(v, list) else v) for k, v in c.items()}) for c in entries]
            for entries in json.loads(text)]


def validate_closures(closures, material_count, texture_count):
    """Raise ValueError naming the first bad entry of a per-material closure list."""
    if len(closures) != material_count:
        raise ValueError(f"closures must list {material_count} materials, not {len(closures)}")
    for m, entries in enumerate(closures):
        if not entries:
            raise ValueError(f"material {m} has no closures")
        for c in entries:
            if c.kind not in KINDS:
                raise ValueError(f"material {m}: unknown closure kind {c.kind!r}")
            if c.subsurface_method not in SUBSURFACE_METHODS:
                raise ValueError(f"material {m}: unknown subsurface method {c.subsurface_method!r} "
                                 f"(one of {sorted(SUBSURFACE_METHODS)})")
            if c.tangent not in TANGENTS:
                raise ValueError(f"material {m}: unknown tangent {c.tangent!r} (one of {sorted(TANGENTS)})")
            numbers = [c.weight, c.metallic, c.roughness, c.ior, c.specular_ior_level, c.transmission,
                       c.coat_weight, c.coat_roughness, c.coat_ior, c.normal_strength, c.diffuse_roughness,
                       c.thin_film_thickness, c.thin_film_ior, c.anisotropy, c.anisotropic_rotation, c.subsurface_weight,
                       c.subsurface_scale, c.subsurface_ior, c.subsurface_anisotropy, *np.ravel(c.subsurface_radius),
                       c.sheen_weight, c.sheen_roughness, *np.ravel(c.base_color), *np.ravel(c.specular_tint),
                       *np.ravel(c.coat_tint), *np.ravel(c.sheen_tint)]
            if not np.isfinite(numbers).all():
                raise ValueError(f"material {m}: a closure has NaN or infinite values")
            if not c.weight >= 0:
                raise ValueError(f"material {m}: closure weights must not be negative")
            if c.ior <= 0 or c.coat_ior <= 0:
                raise ValueError(f"material {m}: IOR must be positive")
            for ref in (c.weight_texture, c.base_color_texture, c.roughness_texture, c.metallic_texture,
                        c.normal_texture):
                if ref is not None and not 0 <= ref.index < texture_count:
                    raise ValueError(f"material {m} uses texture {ref.index}, but there are {texture_count}")


def pack_materials(closures, emission, programs=None, pass_index=None):
    """(Material records (M,), Closure records (C,), program buffer (K, 4) float32) for per-material closure
    lists, (M, 3) emission and per-material shader programs (core.svm.Program or None; None: no programs). A
    material without a program gets program start -1 and an unbound emission register, so it shades exactly as
    its constant closures say. pass_index (M,): each material's pass index (Material Index pass); None: 0."""
    from .svm import aov_registers, pack_programs
    emission = np.asarray(emission, np.float32)
    programs = list(programs) if programs is not None else [None] * len(closures)
    buffer, starts = pack_programs(programs)
    materials = np.zeros(len(closures), gt.MATERIAL)
    if pass_index is not None:
        materials["info"][:, 0] = pass_index
    records = []
    for m, entries in enumerate(closures):
        materials["emission"][m, :3] = emission[m]
        program = programs[m]
        materials["emission"].view(np.int32)[m, 3] = program.emission if program is not None else -1
        materials["info"][m, 2] = program.aov_registers() if program is not None else aov_registers({})
        flags = (gt.MATERIAL_MAY_BE_TRANSPARENT if any(c.kind == "transparent" for c in entries) else 0) | \
            (gt.MATERIAL_HAS_HOLDOUT if any(c.kind == "holdout" for c in entries) else 0)
        materials["closures"][m] = (len(records), len(entries), flags, starts[m])
        layered = [k for k, c in enumerate(entries) if c.emits_under_layers]
        materials["info"][m, 3] = len(records) + layered[0] if layered else -1
        for k, c in enumerate(entries):
            rec = c.record()
            if program is not None:
                words = program.closure_inputs(k)
                rec["inputs"], rec["inputs_hi"] = words[:4], words[4:]
            records.append(rec)
    return materials, np.asarray(records, gt.CLOSURE).reshape(-1), buffer
