"""Blender's settings -> the core's: the render settings of a scene (Render Properties, the film, the seed), the
viewport's, and which OpenCL devices to use (command line, $CLRT_DEVICE, the add-on preferences). The engine
(final renders), the viewport (Rendered shading) and the UI read them here, so neither of the first two borrows
from the other."""

import dataclasses
import os
import sys

import bpy

from .core import RenderSettings, film_parts, get_device
from .core.denoise import DenoiseSettings
from .core import viewport as core_viewport
from .core.device import DEVICE_ENV, choose_devices

ADDON_NAME = __package__  # "bl_ext.<repository>.clrt" when installed as an extension, "addon" in the repo tests
DEVICE_ARG = "--clrt-device"
SAMPLES_ARG = "--clrt-samples"  # START:COUNT or PART/PARTS: render only these sample numbers (docs/farm.md)
SUMS_ARG = "--clrt-sums"  # PART.npz: also write the film's raw sums (core/film_parts.py); # = the frame number


def option_from_argv(name, argv=None):
    """`NAME X` (or `NAME=X`) among the arguments after `--` on Blender's command line."""
    argv = sys.argv if argv is None else argv
    if "--" not in argv:
        return None
    args = argv[argv.index("--") + 1:]
    for i, arg in enumerate(args):
        if arg == name and i + 1 < len(args):
            return args[i + 1]
        if arg.startswith(name + "="):
            return arg.split("=", 1)[1]
    return None


def device_from_argv(argv=None):
    """`--clrt-device X` (or `--clrt-device=X`) among the arguments after `--` on Blender's command line."""
    return option_from_argv(DEVICE_ARG, argv)


def sums_path(frame, argv=None):
    """`--clrt-sums PATH` with a run of # replaced by the frame number, zero-padded to its length (as Blender's
    -o does); None without the option."""
    path = option_from_argv(SUMS_ARG, argv)
    if not path:
        return None
    if "#" in path:
        i = path.index("#")
        j = i
        while j < len(path) and path[j] == "#":
            j += 1
        path = f"{path[:i]}{frame:0{j - i}d}{path[j:]}"
    return os.path.abspath(path)


def device_spec(context=None):
    """Which OpenCL devices to use: the command line, then $CLRT_DEVICE (render farms; a list such as `0,1`,
    `nvidia` or `all`), then the devices ticked in the add-on preferences; None means the core's default (every
    GPU, else the first device)."""
    spec = device_from_argv() or os.environ.get(DEVICE_ENV)
    if spec:
        return spec
    prefs = (context or bpy.context).preferences.addons.get(ADDON_NAME)
    entries = getattr(getattr(prefs, "preferences", None), "devices", None) or []
    ticked = [e.key for e in entries if e.use]
    return ",".join(ticked) if ticked else None


def render_devices(context=None):
    """The Devices to render on (core.choose_devices of device_spec)."""
    return [get_device(info) for info in choose_devices(device_spec(context))]


def fall_back_on_memory(context=None):
    """The add-on preference: render on another device when the chosen one lacks memory (default on)."""
    prefs = (context or bpy.context).preferences.addons.get(ADDON_NAME)
    return bool(getattr(getattr(prefs, "preferences", None), "fall_back_on_memory", True))


def render_settings(scene, width, height, region, argv=None):
    """A final render's RenderSettings from the scene's CLRT and Output settings, for a width x height frame
    and its region (x0, y0, x1, y1) or None; `--clrt-samples` on the command line (final renders only: the
    viewport passes argv=[]) picks the sample numbers."""
    s = scene.clrt
    r = scene.render
    seed = s.seed + (scene.frame_current if s.use_animated_seed else 0)
    settings = RenderSettings(width=width, height=height, samples=s.samples, seed=max(seed, 0) & 0x7FFFFFFF,
                              max_bounces=s.max_bounces, max_diffuse_bounces=s.diffuse_bounces,
                              max_glossy_bounces=s.glossy_bounces, max_transmission_bounces=s.transmission_bounces,
                              max_volume_bounces=s.volume_bounces,
                              clamp_direct=s.sample_clamp_direct, clamp_indirect=s.sample_clamp_indirect,
                              filter_width=s.filter_width, filter_glossy=s.blur_glossy,
                              caustics_reflective=s.caustics_reflective, caustics_refractive=s.caustics_refractive,
                              transparent_film=r.film_transparent, pixel_aspect=(r.pixel_aspect_x, r.pixel_aspect_y),
                              transparent_glass=s.film_transparent_glass,
                              transparent_roughness=s.film_transparent_roughness,
                              time_limit=s.time_limit, region=region,
                              use_adaptive_sampling=s.use_adaptive_sampling, adaptive_threshold=s.adaptive_threshold,
                              adaptive_min_samples=s.adaptive_min_samples)
    picked = option_from_argv(SAMPLES_ARG, argv)
    if picked:
        # A part of the frame's samples takes them all: adaptive sampling decides from every sample of a pixel,
        # which no part holds (docs/farm.md)
        start, count = film_parts.parse_range(picked, s.samples)
        settings = dataclasses.replace(settings, sample_start=start, samples=count, use_adaptive_sampling=False)
    return settings


def blender_library_folders():
    """Where Blender keeps its shared libraries (its OpenImageDenoise among them): lib/ beside the executable
    (Linux), blender.shared/ (Windows), Resources/lib (macOS), lib/ of the bpy package (bpy from PyPI)."""
    folders = []
    binary = bpy.app.binary_path
    if binary:
        here = os.path.dirname(binary)
        folders += [os.path.join(here, "lib"), os.path.join(here, "blender.shared"),
                    os.path.join(here, os.pardir, "Resources", "lib")]
    folders.append(os.path.join(os.path.dirname(bpy.__file__), "lib"))
    return tuple(f for f in folders if os.path.isdir(f))


def denoise_settings(scene, view_layer):
    """The final render's DenoiseSettings (Render Properties > Sampling > Denoise), None where it is off for
    the scene or the view layer (view_layer.clrt.use_denoising, as Cycles')."""
    s = scene.clrt
    if not (s.use_denoising and view_layer.clrt.use_denoising):
        return None
    return DenoiseSettings(input_passes=s.denoising_input_passes, prefilter=s.denoising_prefilter,
                           quality=s.denoising_quality, library_folders=blender_library_folders())


def viewport_settings(engine, scene):
    """Rendered shading's ViewportSettings: the final render's settings with the viewport's sample count and
    Noise Threshold, no time limit and square pixels, the viewport's Pixel Size and Start Pixels."""
    base = render_settings(scene, 1, 1, None, argv=[])
    s = scene.clrt
    base = dataclasses.replace(base, samples=s.viewport_samples, time_limit=0.0, pixel_aspect=(1.0, 1.0),
                               use_adaptive_sampling=s.use_preview_adaptive_sampling,
                               adaptive_threshold=s.preview_adaptive_threshold,
                               adaptive_min_samples=s.preview_adaptive_min_samples)
    denoising = None
    if s.use_preview_denoising:  # Sampling > Viewport > Denoise, Cycles' names (AUTO is OIDN: the only one)
        denoising = DenoiseSettings(input_passes=s.preview_denoising_input_passes,
                                    prefilter=s.preview_denoising_prefilter, quality=s.preview_denoising_quality,
                                    library_folders=blender_library_folders())
    return core_viewport.ViewportSettings(base, engine.get_preview_pixel_size(scene),
                                          scene.clrt.viewport_start_resolution, denoising,
                                          s.preview_denoising_start_sample)
