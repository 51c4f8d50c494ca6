"""The CLRT RenderEngine: export the depsgraph, render with the core, write the passes progressively."""

import os
import sys
import time
import traceback

import bpy
import numpy as np

from . import export
from .core import DeviceError, KernelBuildError, Renderer, RenderSettings, SceneError, get_device
from .core.device import DEVICE_ENV

ADDON_NAME = __package__  # "bl_ext.<repository>.clrt" when installed as an extension, "addon" in the repo tests
DEVICE_ARG = "--clrt-device"
RESULT_INTERVAL = 1.0  # seconds between progressive result updates (each copies every pass)
DEPTH_BACKGROUND = 1e10  # what Cycles' Depth pass holds where nothing was hit


def device_from_argv(argv=None):
    """`--clrt-device X` (or `--clrt-device=X`) among the arguments after `--` on Blender's command line."""
    argv = sys.argv if argv is None else argv
    if "--" not in argv:
        return None
    args = argv[argv.index("--") + 1:]
    for i, arg in enumerate(args):
        if arg == DEVICE_ARG and i + 1 < len(args):
            return args[i + 1]
        if arg.startswith(DEVICE_ARG + "="):
            return arg.split("=", 1)[1]
    return None


def device_spec(context=None):
    """Which OpenCL device to use: the command line, then $CLRT_DEVICE (render farms), then the add-on
    preferences; None means the core's default (the first GPU, else the first device)."""
    spec = device_from_argv() or os.environ.get(DEVICE_ENV)
    if spec:
        return spec
    prefs = (context or bpy.context).preferences.addons.get(ADDON_NAME)
    choice = getattr(getattr(prefs, "preferences", None), "device", "AUTO")
    return None if choice in ("", "AUTO") else choice


def render_settings(scene, width, height, region):
    s = scene.clrt
    r = scene.render
    seed = s.seed + (scene.frame_current if s.use_animated_seed else 0)
    return RenderSettings(width=width, height=height, samples=s.samples, seed=max(seed, 0) & 0x7FFFFFFF,
                          max_bounces=s.max_bounces, filter_width=s.filter_width, clamp=s.clamp,
                          transparent_film=r.film_transparent, pixel_aspect=(r.pixel_aspect_x, r.pixel_aspect_y),
                          time_limit=s.time_limit, region=region)


class CLRTRenderEngine(bpy.types.RenderEngine):
    bl_idname = "CLRT"
    bl_label = "CLRT"
    bl_use_preview = False
    bl_use_shading_nodes_custom = False  # Blender's own material, world and light node panels show
    bl_use_postprocess = True
    bl_use_eevee_viewport = True  # no interactive CLRT viewport yet: Material Preview uses EEVEE
    last_export = None  # (SceneArrays, ExportStats) of the latest render, for tests and debugging

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", 'COLOR')
        if renderlayer.use_pass_z:
            self.register_pass(scene, renderlayer, "Depth", 1, "Z", 'VALUE')
        if renderlayer.use_pass_normal:
            self.register_pass(scene, renderlayer, "Normal", 3, "XYZ", 'VECTOR')
        if renderlayer.clrt.use_pass_albedo:
            self.register_pass(scene, renderlayer, "Denoising Albedo", 3, "RGB", 'COLOR')

    def render(self, depsgraph):
        try:
            self._render(depsgraph)
        except (DeviceError, KernelBuildError, SceneError, ValueError, MemoryError) as exc:
            self._fail(str(exc))
        except Exception as exc:  # keep Blender alive, but say what broke and where
            traceback.print_exc()
            self._fail(f"CLRT failed: {type(exc).__name__}: {exc}")

    def cancel_requested(self):
        """Esc in the UI (RenderEngine.test_break); a Python method, so tests can stand in for the key press."""
        return self.test_break()

    def _fail(self, message):
        # An ERROR report ends the render; a command-line render (`blender -b ... -f 1`) then writes no image
        # and exits with code 1 (checked by tests/cli), so a farm sees the failed frame.
        self.report({'ERROR'}, message)
        print(f"CLRT error: {message}", file=sys.stderr, flush=True)

    def _render(self, depsgraph):
        scene = depsgraph.scene
        view_layer = depsgraph.view_layer
        from .export.camera import border_region, frame_size
        width, height = frame_size(scene.render)
        region = border_region(scene.render, width, height)
        settings = render_settings(scene, width, height, region)
        x0, y0, x1, y1 = settings.window()
        rw, rh = x1 - x0, y1 - y0

        self.update_stats("", "Exporting scene")
        start = time.perf_counter()
        arrays, stats = export.export_scene(depsgraph, self.camera_override)
        CLRTRenderEngine.last_export = (arrays, stats)
        for message in stats.warnings:
            self.report({'WARNING'}, message)
        if self.test_break():
            return
        self.update_stats("", "Building BVH and kernels")
        device = get_device(device_spec())
        renderer = Renderer(arrays, device)
        export_s = time.perf_counter() - start

        # The result is the window being rendered; with a border and no crop Blender places it in the frame.
        result = self.begin_result(0, 0, rw, rh, layer=view_layer.name)
        layer = result.layers[0]
        wanted = {p.name for p in layer.passes}
        last_update = [time.perf_counter()]
        render_start = time.perf_counter()
        mib = renderer.device_bytes(settings) / 2 ** 20

        def on_sample(done, total, film):
            now = time.perf_counter()
            elapsed = now - render_start
            self.update_stats("", f"Sample {done}/{total} | {elapsed:.1f} s | {device.name} | "
                                  f"{arrays.triangle_count} triangles | device memory {mib:.1f} MiB")
            self.update_progress(done / max(total, 1))
            stop = self.cancel_requested()
            if not stop and done < total and now - last_update[0] >= RESULT_INTERVAL:
                self._write(layer, film, {"Combined"})
                self.update_result(result)
                last_update[0] = now
            return not stop

        try:
            film = renderer.render(settings, on_sample)
            self._write(layer, film, wanted)
        finally:
            self.end_result(result)
        total = time.perf_counter() - start
        print(f"CLRT: {film.samples} samples of {rw}x{rh} on {device.name} in {total:.2f} s "
              f"(export + BVH + kernels {export_s:.2f} s, {stats.triangles} triangles, {stats.meshes_read} meshes "
              f"read for {stats.objects} objects, {stats.lights} lights)", flush=True)

    @staticmethod
    def _write(layer, film, wanted):
        def put(name, image):
            if name in wanted:
                rp = layer.passes[name]
                # Blender's rows start at the bottom of the image, the film's at the top.
                rp.rect.foreach_set(np.ascontiguousarray(image[::-1], np.float32).ravel())
        put("Combined", film.read_combined())
        if "Depth" in wanted:
            put("Depth", film.read_depth(DEPTH_BACKGROUND)[..., None])
        if "Normal" in wanted:
            put("Normal", film.read_normal())
        if "Denoising Albedo" in wanted:
            put("Denoising Albedo", film.read_albedo())


def register():
    bpy.utils.register_class(CLRTRenderEngine)


def unregister():
    bpy.utils.unregister_class(CLRTRenderEngine)
