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

DEPTH_BACKGROUND = 1e10  # what Cycles' Depth pass holds where nothing was hit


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


@dataclass(frozen=True)
class FilmBuffer:
    """One per-pixel sum on the device, a Film attribute of this name (kernels/film.cl: accumulate_samples'
    `film` for combined, `film_<name>` for the others)."""
    name: str
    floats: int  # float32s per pixel: a float4, float2 or float on the device
    doc: str = ""  # what it sums (the comment of its kernel parameter in kernels/kernel_interface.h)
    first_hit: Optional[FirstHit] = None  # a sum of the first hit's values: its per-slot buffer

    @property
    def kernel_param(self):
        """accumulate_samples' parameter for it (core/kernel_interface.py's film rows)."""
        return "film" if self.name == "combined" else f"film_{self.name}"

    @property
    def first_hit_param(self):
        """The per-slot buffer's parameter (shade writes it, accumulate_samples reads it); None without one."""
        return f"first_hit_{self.name}" if self.first_hit is not None else None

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
    # the samples each pixel took (1 per sample added to the film): adaptive sampling's converged pixels stop
    # taking them (core/adaptive.py), so every pass divides by its pixel's own count where the film holds this
    FilmBuffer("sample_count", 1, "samples taken per pixel"),
)


FIRST_HIT_FILM_BUFFERS = tuple(b for b in FILM_BUFFERS if b.first_hit is not None)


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
    wanted = {COMBINED.buffer} | {by_name(name).buffer for name in passes}
    if adaptive:
        wanted.add(SAMPLE_COUNT_BUFFER)
    return tuple(b for b in FILM_BUFFERS if b.name in wanted)


def first_hit_mask(buffers):
    """RenderParams.first_hit_passes of a render holding `buffers` (FilmBuffers)."""
    return sum(first_hit_bit(b) for b in buffers if b.first_hit is not None)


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
    # defined by properties.py from own_toggles()); None: always written.
    toggle: Optional[str] = None
    description: str = ""  # CLRT's own toggle's tooltip
    # True: `normalise` gets the render's sample limit (the samples it was asked for), not the pixels' counts
    per_render: bool = False

    @property
    def channels(self):
        return len(self.chan_id)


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


def _mist(sums, samples, partial_pixels):
    return np.clip(1.0 - combined_image(sums, samples, partial_pixels), 0.0, 1.0)  # a miss: 1, as Cycles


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
    RenderPass("Debug Sample Count", "X", "VALUE", "sample_count", _sample_count,
               toggle="clrt.pass_debug_sample_count", per_render=True,
               description="Number of samples per pixel taken, divided by the maximum number of samples. To "
                           "analyze adaptive sampling"),
)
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


def is_enabled(render_pass, view_layer):
    if render_pass.toggle is None:
        return True
    owner, attribute = toggle_owner(view_layer, render_pass.toggle)
    return bool(getattr(owner, attribute))


def enabled_passes(view_layer):
    """The passes a view layer asks for, in PASSES order (Combined first, always)."""
    return [p for p in PASSES if is_enabled(p, view_layer)]


def own_toggles(group="clrt"):
    """{property name: RenderPass} of the toggles CLRT defines itself in the view layer's `group` settings."""
    return {p.toggle.split(".", 1)[1]: p for p in PASSES if p.toggle and p.toggle.startswith(group + ".")}
