"""The render passes, each described once: the film buffer the device sums it into, how the host turns those sums
into the pass's pixels, and what Blender calls it. The film (core/film.py) allocates FILM_BUFFERS; the session
(core/session.py) and the viewport (core/viewport.py) read passes through `Film.read`; the engine registers
`enabled_passes(view layer)` with Blender, the View Layer panel shows their toggles and properties.py defines
CLRT's own toggles from `own_toggles()`. No bpy here: a view layer is read with getattr only.

Adding a pass: a PASSES entry; if it needs a new sum, a FILM_BUFFERS entry too. A first-hit sum declares its
per-slot buffer there (`first_hit`: its type, doc and how the film adds it): core/kernel_interface.py makes the
wave buffer's row (`first_hit_<name>`, a shade argument) and the film buffer's row (`film_<name>`) from it, and
the generated kernels/kernel_interface.h gives shade.cl a FirstHitPasses struct with one pointer per such buffer
and film.cl the ACCUMULATE_FIRST_HIT_PASSES(slot, pixel) statements that add them. What is left is the line of
shade.cl's write_first_hit_passes that writes the first hit's value (`if (first_hit->name) first_hit->name[slot] =
...`: the pointer is null where the render holds no such buffer), then `scripts/generate_kernel_interface.py`.
core/integrator.py binds every film and wave buffer by name. A render holds only the buffers of the passes it was
asked for (held_buffers; RenderSettings.passes).
"""

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import cryptomatte

DEPTH_BACKGROUND = 1e10  # what Cycles' Depth pass holds where nothing was hit
MAX_AOVS = 4  # Shader AOV slots (kernels/types.h MAX_AOVS; test_passes checks they agree)
MAX_LIGHTGROUPS = 8  # Light Group slots (kernels/types.h MAX_LIGHTGROUPS; test_lightgroups checks they agree)
LIGHTGROUP_PREFIX = "Combined_"  # Cycles names a Light Group's pass "Combined_<group name>" (RGB)


@dataclass(frozen=True)
class FirstHit:
    """A film buffer's per-path-slot buffer of the first hit's value (a wave buffer `first_hit_<name>`): shade.cl's
    write_first_hit_passes writes it where the camera ray hits, accumulate_samples adds `accumulate` of it to the
    film buffer for every sample that hit."""
    ctype: str  # its OpenCL type ("float4", "float2")
    doc: str  # the comment of its kernel parameter in kernels/kernel_interface.h
    # A C expression of `v` (the slot's value) that accumulate_samples adds to film_<name>[pixel]; as is by default.
    # It may read `sample`, the slot's sample number (uint).
    accumulate: str = "v"
    # Instead of adding: a C statement of `v`, `pixel` and the film buffers that accumulate_samples runs (the
    # Cryptomatte tables, kernels/film.cl cryptomatte_add)
    statement: Optional[str] = None
    # kernels besides shade that write the per-slot buffer (Ambient Occlusion's: trace_ao_rays)
    written_by: tuple = ()


@dataclass(frozen=True)
class PathSum:
    """A film buffer's per-path-slot sum of the radiance a path adds to Combined that falls in one light pass (a wave
    buffer `light_<name>`, float4): shade.cl clears it at the camera ray's hit and adds to it where it adds to the
    path's radiance (light_pass_add, by the first bounce's lobe and direct / indirect), trace_shadow_rays adds
    the shadow rays' share, accumulate_samples adds it to the film for every sample, as Combined."""
    doc: str


@dataclass(frozen=True)
class FilmBuffer:
    """One per-pixel sum on the device, a Film attribute of this name (kernels/film.cl: accumulate_samples'
    `film` for combined, `film_<name>` for the others)."""
    name: str
    floats: int  # float32s per pixel: a float4, float2 or float on the device
    doc: str = ""  # what it sums (the comment of its kernel parameter in kernels/kernel_interface.h)
    first_hit: Optional[FirstHit] = None  # a sum of the first hit's values: its per-slot buffer
    light: Optional[PathSum] = None  # a sum of part of the path's radiance (a light pass): its per-slot buffer

    @property
    def kernel_param(self):
        """accumulate_samples' parameter for it (core/kernel_interface.py's film rows)."""
        return "film" if self.name == "combined" else f"film_{self.name}"

    @property
    def first_hit_param(self):
        """The per-slot buffer's parameter (shade writes it, accumulate_samples reads it); None without one."""
        return f"first_hit_{self.name}" if self.first_hit is not None else None

    @property
    def light_param(self):
        """A light pass's per-slot sum (shade and trace_shadow_rays add to it, accumulate_samples reads it)."""
        return f"light_{self.name}" if self.light is not None else None

    @property
    def bytes_per_pixel(self):
        return 4 * self.floats


FILM_BUFFERS = (
    FilmBuffer("combined", 4, "Combined (RGBA) sums"),  # radiance rgb and alpha summed over the samples
    # the first hit's diffuse albedo rgb summed over the samples that hit, and their count (w 1 per sample)
    FilmBuffer("albedo", 4, "Albedo sums", FirstHit("float4", "the first hit's albedo until the film takes it")),
    FilmBuffer("normal", 4, "Normal sums",  # the first hit's world-space shading normal, the same way
               FirstHit("float4", "the first hit's shading normal")),
    # (sum of the first hit's distance along the view axis, samples that hit): the slot keeps t and the view
    # cosine apart, the film multiplies them where it adds them (as a GPU compiler may fuse)
    FilmBuffer("depth", 2, "Depth (sum, hits)",
               FirstHit("float2", "the first hit's (t, view cosine)", accumulate="(float2)(v.x * v.y, 1.0f)")),
    # the first hit's world-space position summed over the samples that hit, and their count
    FilmBuffer("position", 4, "Position sums", FirstHit("float4", "the first hit's world-space position")),
    # the first hit's active-render UV map (u, v, 1; 0 0 0 without one) summed over the samples that hit: the
    # host divides by every sample, so misses count as 0, as Cycles' UV pass averages
    FilmBuffer("uv", 4, "UV sums (u, v, has UVs)", FirstHit("float4", "the first hit's (u, v, has UVs)")),
    # (object pass index, material pass index) of the first hit of the pixel's sample 0 only (`sample`, the
    # slot's sample number in accumulate_samples): indices are not averaged, 0 where sample 0 missed, as Cycles
    FilmBuffer("index", 2, "(Object, Material) pass index of sample 0",
               FirstHit("float2", "the first hit's (object, material) pass index",
                        accumulate="(sample == 0u ? v : (float2)(0.0f))")),
    # 1 - the first hit's mist (World > Mist Pass: start, depth, falloff) summed over the samples that hit; the
    # host takes 1 - sum / every sample, so a miss counts as mist 1, as Cycles' Mist pass
    FilmBuffer("mist", 1, "Mist sums (1 - mist)", FirstHit("float", "1 - the first hit's mist")),
    # The light passes' colours: the first hit's albedo of its diffuse, glossy and transmission lobes (as Cycles'
    # Color passes, the closure's weight times its Fresnel at the view angle; kernels/bsdf.cl surface_pass_colors)
    # times the path's weight there, summed over every sample (a miss adds 0); w unused
    FilmBuffer("diffuse_color", 4, "Diffuse Color sums",
               FirstHit("float4", "the first hit's diffuse albedo times its weight")),
    FilmBuffer("glossy_color", 4, "Glossy Color sums",
               FirstHit("float4", "the first hit's glossy albedo times its weight")),
    FilmBuffer("transmission_color", 4, "Transmission Color sums",
               FirstHit("float4", "the first hit's transmission albedo times its weight")),
    # The light passes: the path's radiance (as Combined adds it, clamped) split by the first bounce's lobes and
    # by direct (light reaching the first hit: its light sample, or what the first bounce's ray finds) and
    # indirect (the rest); Emission and Environment what the camera ray itself finds; summed over every sample,
    # w unused. Diffuse + Glossy + Transmission Direct and Indirect + Emission + Environment = Combined's rgb.
    *(FilmBuffer(f"{lobe}_{kind}", 4, f"{lobe.title()} {kind.title()} sums",
                 light=PathSum(f"this sample's {lobe} {kind} light so far"))
      for lobe in ("diffuse", "glossy", "transmission") for kind in ("direct", "indirect")),
    # Volume Direct / Indirect (Cycles' volume light passes): the light of a path whose first vertex scattered
    # in a medium, direct where it reached that vertex (its light sample, or what its bounce's ray found), else
    # indirect; not divided by a colour (there is no Volume Color pass, as in Cycles)
    FilmBuffer("volume_direct", 4, "Volume Direct sums", light=PathSum("this sample's volume direct light so far")),
    FilmBuffer("volume_indirect", 4, "Volume Indirect sums",
               light=PathSum("this sample's volume indirect light so far")),
    FilmBuffer("emission", 4, "Emission sums", light=PathSum("what the camera ray found emitting")),
    FilmBuffer("environment", 4, "Environment sums", light=PathSum("the world the camera ray found")),
    # Light Groups (the view layer's, the first MAX_LIGHTGROUPS of them, slot k the k-th): the path's radiance (as
    # Combined adds it) from the lights, emitters and world of group k (light_passes.cl lightgroup_add), summed
    # over every sample; light of no group is in none of them
    *(FilmBuffer(f"lightgroup_{k}", 4, f"Light Group slot {k} sums",
                 light=PathSum(f"this sample's light from Light Group slot {k}"))
      for k in range(MAX_LIGHTGROUPS)),
    # Ambient Occlusion: 1 (rgb) where the first hit's AO ray (a cosine-weighted direction about its shading normal,
    # World > Ambient Occlusion's Distance long: the wave's ao_rays, which shade writes) meets no shadow caster,
    # summed over the samples that hit; trace_ao_rays (kernels/film.cl) traces it after the camera rays' shade.
    # The host divides by every sample, so a miss counts 0, as Cycles' AO pass
    FilmBuffer("ao", 4, "Ambient Occlusion sums",
               FirstHit("float4", "the first hit's ambient occlusion (rgb 1: its AO ray got out)",
                        written_by=("trace_ao_rays",))),
    # Shader AOVs (the view layer's AOVs, the first MAX_AOVS of them, slot k the k-th): the value the first hit's
    # material writes through an AOV Output node of that name (rgb, a Value AOV's in x; 0 without one), w 1,
    # summed over the samples that hit; the host divides by every sample (misses count 0, w is the coverage), as
    # Cycles' AOV passes
    *(FilmBuffer(f"aov_{k}", 4, f"Shader AOV slot {k} sums",
                 FirstHit("float4", f"the first hit's AOV slot {k} value (rgb or x), w 1"))
      for k in range(MAX_AOVS)),
    # the samples each pixel took (1 per sample added to the film): adaptive sampling's converged pixels stop
    # taking them (core/adaptive.py), so every pass divides by its pixel's own count where the film holds this
    FilmBuffer("sample_count", 1, "samples taken per pixel"),
    # Cryptomatte (core/cryptomatte.py): per kind (object, material, asset) a table of (id, weight) pairs per pixel,
    # two in each of up to 8 buffers (crypto_<kind>_<k>, float4: id, weight, id, weight; the pass CryptoObject0k
    # reads buffer k). accumulate_samples adds 1 per sample to the weight of the id its camera ray hit (the pixel
    # filter is importance sampled: every sample weighs 1) and keeps the table ranked by weight; an id that finds
    # the table full is dropped, as Cycles' film_write_cryptomatte_slots. The per-slot first-hit id (a float, 0
    # for none) sits on buffer 0 of each kind; the table holds as many pairs as the render holds buffers of the
    # kind (RenderParams.cryptomatte_<kind>_slots).
    *(FilmBuffer(f"crypto_{kind}_{k}", 4, f"Cryptomatte {kind} (id, weight) pairs {2 * k} and {2 * k + 1}",
                 FirstHit("float", f"the first hit's Cryptomatte {kind} id", statement=(
                     f"cryptomatte_add(v, params->cryptomatte_{kind}_slots, pixel, " +
                     ", ".join(f"film_crypto_{kind}_{j}" for j in range(cryptomatte.MAX_PASSES)) + ");"))
                 if k == 0 else None)
      for kind, _ in cryptomatte.KINDS for k in range(cryptomatte.MAX_PASSES)),
)


FIRST_HIT_FILM_BUFFERS = tuple(b for b in FILM_BUFFERS if b.first_hit is not None)
LIGHT_FILM_BUFFERS = tuple(b for b in FILM_BUFFERS if b.light is not None)


def first_hit_bit(buffer):
    """A first-hit buffer's bit in RenderParams.first_hit_passes (set: the render holds it, shade writes it and
    accumulate_samples adds it): 1 << its place among FILM_BUFFERS' first-hit entries."""
    return 1 << next(k for k, b in enumerate(FIRST_HIT_FILM_BUFFERS) if b.name == buffer.name)


def held_buffers(passes=None, adaptive=False):
    """The FILM_BUFFERS a render of these passes (Blender's names; None: every pass) holds: Combined's and those
    the passes read, and with adaptive sampling the per-pixel sample count. The others cost no film and no
    path-slot memory (core/film.py, core/wave_buffers.py)."""
    if passes is None:
        return FILM_BUFFERS
    wanted = {COMBINED.buffer} | {b for name in passes for b in by_name(name).buffers}
    if adaptive:
        wanted.add(SAMPLE_COUNT_BUFFER)
    return tuple(b for b in FILM_BUFFERS if b.name in wanted)


def cryptomatte_slots(buffers):
    """RenderParams.cryptomatte_<kind>_slots of a render holding `buffers`: per kind (object, material, asset) the
    (id, weight) pairs its table holds, two per buffer of the kind held (held_buffers holds them from 0 on)."""
    names = {b.name for b in buffers}
    return tuple(2 * sum(f"crypto_{kind}_{k}" in names for k in range(cryptomatte.MAX_PASSES))
                 for kind, _ in cryptomatte.KINDS)


def first_hit_mask(buffers):
    """RenderParams.first_hit_passes of a render holding `buffers` (FilmBuffers)."""
    return sum(first_hit_bit(b) for b in buffers if b.first_hit is not None)


def light_bit(buffer):
    """A light pass buffer's bit in RenderParams.light_passes: 1 << its place among FILM_BUFFERS' light entries."""
    return 1 << next(k for k, b in enumerate(LIGHT_FILM_BUFFERS) if b.name == buffer.name)


def light_mask(buffers):
    """RenderParams.light_passes of a render holding `buffers` (FilmBuffers); nonzero: shade splits the path's
    radiance into the light passes held (and keeps the first bounce's split, the wave's light_* weights)."""
    return sum(light_bit(b) for b in buffers if b.light is not None)


SAMPLE_COUNT_BUFFER = "sample_count"


def combined_image(sums, samples, partial_pixels=0):
    """Combined sums over their sample counts: `samples` for every pixel (those before `partial_pixels` hold one
    sample more), or an (H, W) array of each pixel's own count (the film's sample_count buffer)."""
    h, w = sums.shape[:2]
    if np.ndim(samples) > 0:  # per-pixel counts: integers, exact in float32 up to 2^24
        counts = np.maximum(np.asarray(samples, sums.dtype).reshape(h, w, 1), 1)
        return (sums / counts).astype(np.float32)
    counts = np.full(w * h, max(samples, 1), sums.dtype)  # float32 sums: the division a device film always had
    counts[:partial_pixels] = samples + 1
    return (sums / counts.reshape(h, w, 1)).astype(np.float32)


def safe_divide_even_color(a, b):
    """a / b per channel, as Cycles divides a light pass by its colour: 0 where b is 0, except that a channel whose
    colour is 0 takes the others' ratio (their mean) where some other channel's is not, so a grey stays grey."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    zero = b == 0
    q = np.where(zero, 0.0, a / np.where(zero, 1.0, b))
    nonzero = (~zero).sum(axis=-1, keepdims=True)
    fill = np.where(nonzero > 0, q.sum(axis=-1, keepdims=True) / np.maximum(nonzero, 1), 0.0)
    return np.where(zero, fill, q)


def first_hit_average(sums):
    """rgb sums over the samples that hit something (w), 0 where none did: edges average the way Cycles' data
    passes do."""
    hits = sums[..., 3:4]
    return np.where(hits > 0, sums[..., :3] / np.maximum(hits, 1), 0.0).astype(np.float32)


def unit_normals(n):
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.maximum(length, 1e-30), 0.0).astype(np.float32)


def depth_image(sums, background):
    """(H, W) depth averaged over the samples that hit; `background` where none did."""
    hits = sums[..., 1]
    return np.where(hits > 0, sums[..., 0] / np.maximum(hits, 1), background).astype(np.float32)


@dataclass(frozen=True)
class RenderPass:
    """A pass as Blender sees it and as the film holds it."""
    name: str  # Blender's pass name (RenderEngine.register_pass, the render result's layer passes)
    chan_id: str  # Blender's channel letters, one per channel
    kind: str  # Blender's pass type: 'COLOR', 'VALUE' or 'VECTOR'
    buffer: str  # the FILM_BUFFERS entry it reads
    # (buffer sums (H, W, floats), samples, partial_pixels) -> (H, W, channels) float32, row 0 at the top
    normalise: Callable
    # The view layer property that turns it on: Blender's ("use_pass_z") or CLRT's own ("clrt.use_pass_albedo",
    # defined by properties.py from own_toggles()); None: always written (but a Shader AOV pass: see `aov`).
    toggle: Optional[str] = None
    description: str = ""  # CLRT's own toggle's tooltip
    # A second FILM_BUFFERS entry whose sums the pass is divided by (read_pass: a light pass by its colour, as
    # Cycles writes Diffuse Direct etc.); the render holds it too.
    divide_by: Optional[str] = None
    # True: `normalise` gets the render's sample limit (the samples it was asked for), not the pixels' counts
    per_render: bool = False
    # A Cryptomatte pass: its number (CryptoObject00: 0); it is written while `level` < the view layer's
    # pass_cryptomatte_depth / 2 (rounded up, at most 8), and the film holds the kind's buffers 0 .. level with it
    level: Optional[int] = None
    # further FILM_BUFFERS entries the render holds with it (not read by `normalise`)
    also_holds: tuple = ()
    # A Shader AOV pass: its slot. Its Blender name is the view layer's AOV's (aov_passes); the view layer's AOV
    # list asks for it, not a toggle (it has none), and enabled_passes leaves it out
    aov: Optional[int] = None
    # A Light Group pass: its slot. Its Blender name is "Combined_" + the view layer's group's (lightgroup_passes);
    # asked for by the view layer's Light Groups list, as a Shader AOV
    lightgroup: Optional[int] = None

    @property
    def channels(self):
        return len(self.chan_id)

    @property
    def buffers(self):
        """The FILM_BUFFERS entries it reads."""
        return (self.buffer,) + ((self.divide_by,) if self.divide_by else ()) + self.also_holds


def read_pass(render_pass, sums, samples, partial_pixels=0):
    """A pass's pixels from a film's sums (`sums(name)`: a FILM_BUFFERS entry's (H, W, floats)): its
    normalisation, or for a pass divided by another buffer the quotient of their sums (Film.read, FilmSums.read)."""
    p = render_pass
    if p.divide_by:
        return safe_divide_even_color(sums(p.buffer)[..., :3], sums(p.divide_by)[..., :3]).astype(np.float32)
    return p.normalise(sums(p.buffer), samples, partial_pixels)


def _depth(sums, samples, partial_pixels):
    return depth_image(sums, DEPTH_BACKGROUND)[..., None]


def _normal(sums, samples, partial_pixels):
    return unit_normals(first_hit_average(sums))


def _albedo(sums, samples, partial_pixels):
    return first_hit_average(sums)


def _position(sums, samples, partial_pixels):
    return first_hit_average(sums)  # 0 where no sample hit, as Cycles leaves its Position pass there


def _uv(sums, samples, partial_pixels):
    return combined_image(sums[..., :3], samples, partial_pixels)  # over every sample: misses dilute, as Cycles


def _object_index(sums, samples, partial_pixels):
    return sums[..., 0:1].copy()  # sample 0's index as is, 0 where it missed


def _material_index(sums, samples, partial_pixels):
    return sums[..., 1:2].copy()


def _rgb(sums, samples, partial_pixels):
    return combined_image(sums[..., :3], samples, partial_pixels)  # over every sample, as Combined


def _mist(sums, samples, partial_pixels):
    return np.clip(1.0 - combined_image(sums, samples, partial_pixels), 0.0, 1.0)  # a miss: 1, as Cycles


def _cryptomatte(sums, samples, partial_pixels):
    # (id, coverage, id, coverage): ids as the film holds them, weights over the pixel's samples, as Cycles
    if np.ndim(samples) == 0 and partial_pixels:
        h, w = sums.shape[:2]
        counts = np.full(h * w, samples, np.float64)
        counts[:partial_pixels] += 1
        samples = counts.reshape(h, w)
    return cryptomatte.coverage(sums, samples)


def _aov_value(sums, samples, partial_pixels):
    return combined_image(sums[..., 0:1], samples, partial_pixels)  # x over every sample: a miss counts 0


def _sample_count(sums, samples, partial_pixels):
    # Cycles' Debug Sample Count: the samples a pixel took over the render's maximum (1 without adaptive sampling)
    return (sums[..., 0:1] / np.float32(max(samples, 1))).astype(np.float32)


PASSES = (
    RenderPass("Combined", "RGBA", "COLOR", "combined", combined_image),
    RenderPass("Depth", "Z", "VALUE", "depth", _depth, toggle="use_pass_z"),
    RenderPass("Normal", "XYZ", "VECTOR", "normal", _normal, toggle="use_pass_normal"),
    RenderPass("Position", "XYZ", "VECTOR", "position", _position, toggle="use_pass_position"),
    RenderPass("UV", "UVA", "VECTOR", "uv", _uv, toggle="use_pass_uv"),
    RenderPass("Object Index", "X", "VALUE", "index", _object_index, toggle="use_pass_object_index"),
    RenderPass("Material Index", "X", "VALUE", "index", _material_index, toggle="use_pass_material_index"),
    RenderPass("Mist", "Z", "VALUE", "mist", _mist, toggle="use_pass_mist"),
    RenderPass("Denoising Albedo", "RGB", "COLOR", "albedo", _albedo, toggle="clrt.use_pass_albedo",
               description="Albedo of the first hit, for the compositor's Denoise node"),
    # The light passes, as Cycles writes them: Direct and Indirect are divided by their Color (so that Direct x
    # Color + Indirect x Color + ... + Emission + Environment = Combined, Cycles' compositing recipe)
    *(RenderPass(f"{lobe.title()} {kind.title()}", "RGB", "COLOR", f"{lobe}_{kind}", _rgb,
                 toggle=f"use_pass_{lobe}_{kind}", divide_by=f"{lobe}_color")
      if kind != "color" else
      RenderPass(f"{lobe.title()} Color", "RGB", "COLOR", f"{lobe}_color", _rgb, toggle=f"use_pass_{lobe}_color")
      for lobe in ("diffuse", "glossy", "transmission") for kind in ("direct", "indirect", "color")),
    RenderPass("Volume Direct", "RGB", "COLOR", "volume_direct", _rgb, toggle="clrt.use_pass_volume_direct",
               description="Deliver direct volumetric scattering pass"),
    RenderPass("Volume Indirect", "RGB", "COLOR", "volume_indirect", _rgb, toggle="clrt.use_pass_volume_indirect",
               description="Deliver indirect volumetric scattering pass"),
    RenderPass("Ambient Occlusion", "RGB", "COLOR", "ao", _rgb, toggle="use_pass_ambient_occlusion"),
    RenderPass("Emission", "RGB", "COLOR", "emission", _rgb, toggle="use_pass_emit"),
    RenderPass("Environment", "RGB", "COLOR", "environment", _rgb, toggle="use_pass_environment"),
    RenderPass("Debug Sample Count", "X", "VALUE", "sample_count", _sample_count,
               toggle="clrt.pass_debug_sample_count", per_render=True,
               description="Number of samples per pixel taken, divided by the maximum number of samples. To "
                           "analyze adaptive sampling"),
    # Cryptomatte, as Cycles writes it (view_layer.use_pass_cryptomatte_object etc. and pass_cryptomatte_depth):
    # CryptoObject00, 01, ... each RGBA = (id, coverage, id, coverage) of ranks 2k and 2k + 1
    *(RenderPass(f"{prefix}{k:02d}", "RGBA", "COLOR", f"crypto_{kind}_{k}", _cryptomatte,
                 toggle=f"use_pass_cryptomatte_{kind}", level=k,
                 also_holds=tuple(f"crypto_{kind}_{j}" for j in range(k)))
      for kind, prefix in cryptomatte.KINDS for k in range(cryptomatte.MAX_PASSES)),
)
# Shader AOVs: per slot a Color pass (RGBA: the value and its coverage, as Cycles writes a Color AOV) and a Value
# pass (X); the engine asks for the one the view layer's AOV type names and writes it under the AOV's name
PASSES += tuple(p for k in range(MAX_AOVS) for p in (
    RenderPass(f"AOV {k} Color", "RGBA", "COLOR", f"aov_{k}", combined_image, aov=k),
    RenderPass(f"AOV {k} Value", "X", "VALUE", f"aov_{k}", _aov_value, aov=k)))
# Light Groups: per slot the Combined light of its group (RGB, as Cycles writes it); the engine writes it as
# "Combined_<group name>"
PASSES += tuple(RenderPass(f"Light Group {k}", "RGB", "COLOR", f"lightgroup_{k}", _rgb, lightgroup=k)
                for k in range(MAX_LIGHTGROUPS))
COMBINED = PASSES[0]
_BY_NAME = {p.name: p for p in PASSES}


def by_name(name):
    """The RenderPass called `name`; a ValueError naming the passes there are for any other name."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"CLRT has no pass {name!r} (it has {', '.join(_BY_NAME)})") from None


def toggle_owner(view_layer, toggle):
    """(object, property name) of a toggle path on a view layer: ("use_pass_z") -> (view_layer, "use_pass_z"),
    ("clrt.use_pass_albedo") -> (view_layer.clrt, "use_pass_albedo")."""
    *path, attribute = toggle.split(".")
    owner = view_layer
    for part in path:
        owner = getattr(owner, part)
    return owner, attribute


def cryptomatte_passes(depth):
    """The Crypto passes of each kind a view layer of this pass_cryptomatte_depth (Levels) writes, as Cycles:
    the levels rounded up to an even number, two per pass, at most 8 passes."""
    return min((min(int(depth), cryptomatte.MAX_LEVELS) + 1) // 2, cryptomatte.MAX_PASSES)


def is_enabled(render_pass, view_layer):
    if render_pass.aov is not None or render_pass.lightgroup is not None:
        return False  # the view layer's AOV / Light Group list asks for it (aov_passes, lightgroup_passes)
    if render_pass.toggle is None:
        return True
    owner, attribute = toggle_owner(view_layer, render_pass.toggle)
    if render_pass.level is not None and render_pass.level >= cryptomatte_passes(
            getattr(view_layer, "pass_cryptomatte_depth", 6)):
        return False
    return bool(getattr(owner, attribute))


def enabled_passes(view_layer):
    """The passes a view layer asks for, in PASSES order (Combined first, always)."""
    return [p for p in PASSES if is_enabled(p, view_layer)]


def own_toggles(group="clrt"):
    """{property name: RenderPass} of the toggles CLRT defines itself in the view layer's `group` settings."""
    return {p.toggle.split(".", 1)[1]: p for p in PASSES if p.toggle and p.toggle.startswith(group + ".")}


def view_layer_aovs(view_layer):
    """The view layer's Shader AOVs CLRT renders, in the list's order: (name, type 'COLOR' or 'VALUE') of the
    first MAX_AOVS valid ones (Blender marks a duplicate or empty name invalid), and the names of those left out."""
    kept, dropped = [], []
    for aov in getattr(view_layer, "aovs", ()):
        if not getattr(aov, "is_valid", True) or not aov.name:
            continue
        (kept if len(kept) < MAX_AOVS else dropped).append((aov.name, aov.type))
    return kept, [name for name, _ in dropped]


def aov_passes(view_layer):
    """[(Blender's pass name, the RenderPass of its slot)] of the view layer's AOVs (view_layer_aovs)."""
    kept, _ = view_layer_aovs(view_layer)
    return [(name, by_name(f"AOV {k} {'Value' if kind == 'VALUE' else 'Color'}")) for k, (name, kind) in
            enumerate(kept)]


def view_layer_lightgroups(view_layer):
    """The view layer's Light Groups CLRT renders, in the list's order: the names of the first MAX_LIGHTGROUPS
    (slot k the k-th; an empty or repeated name is skipped, as Blender keeps names unique) and those left out."""
    names = []
    for group in getattr(view_layer, "lightgroups", ()):
        if group.name and group.name not in names:
            names.append(group.name)
    return names[:MAX_LIGHTGROUPS], names[MAX_LIGHTGROUPS:]


def lightgroup_slots(view_layer):
    """{group name: slot} of the view layer's Light Groups CLRT renders (an object, light or world naming another
    group is in none, as in Cycles)."""
    kept, _ = view_layer_lightgroups(view_layer)
    return {name: k for k, name in enumerate(kept)}


def lightgroup_passes(view_layer):
    """[(Blender's pass name "Combined_<name>", the RenderPass of its slot)] of the view layer's Light Groups."""
    kept, _ = view_layer_lightgroups(view_layer)
    return [(LIGHTGROUP_PREFIX + name, by_name(f"Light Group {k}")) for k, name in enumerate(kept)]
