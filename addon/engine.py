"""The CLRT RenderEngine: export the depsgraph, render with the core, write the passes progressively."""

import dataclasses
import os
import sys
import threading
import time
import traceback

import bpy
import numpy as np

from . import export, viewport
from .core import (DeviceError, DeviceMemoryError, KernelBuildError, Renderer, RenderSettings, SceneError, build_bvh,
                   fallback_order, get_device, list_devices)
from .core import gpu_types as gt
from .core.device import DEVICE_ENV
from .core.film import Film
from .core.integrator import SLOT_BYTES, RenderCancelled

ADDON_NAME = __package__  # "bl_ext.<repository>.clrt" when installed as an extension, "addon" in the repo tests
DEVICE_ARG = "--clrt-device"
RESULT_INTERVAL = 1.0  # seconds between progressive result updates (each copies every pass)
DEPTH_BACKGROUND = 1e10  # what Cycles' Depth pass holds where nothing was hit
POLL_SECONDS = 0.05  # how often Esc and the time limit are looked at (BVH, kernel build, sampling)
SLOW_SAMPLE = 0.25  # seconds: samples this slow keep a copy of every pass, so a stop need not wait for the next
STOP_WAIT = 0.25  # seconds a stop waits for the sample under way before returning the last finished one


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


def fall_back_on_memory(context=None):
    """The add-on preference: render on another device when the chosen one lacks memory (default on)."""
    prefs = (context or bpy.context).preferences.addons.get(ADDON_NAME)
    return bool(getattr(getattr(prefs, "preferences", None), "fall_back_on_memory", True))


def device_that_fits(device, check, fall_back):
    """(device, note): `device` when check(device) passes, else with fall_back the first other device (see
    core.fallback_order) that passes, with a note for the report. A DeviceMemoryError when none fits, saying
    so."""
    try:
        check(device)
        return device, None
    except DeviceMemoryError as exc:
        if not fall_back:
            raise
        first = exc
    others = fallback_order(list_devices(), device.info)
    for info in others:
        try:
            other = get_device(info)
            check(other)
        except DeviceError:  # too small as well, or it cannot be opened: try the next one
            continue
        return other, f"{first} Rendering on {other.name} instead."
    raise DeviceMemoryError(f"{first} " + ("No other OpenCL device has room for it either." if others else
                                            "There is no other OpenCL device to fall back to."))


def render_settings(scene, width, height, region):
    s = scene.clrt
    r = scene.render
    seed = s.seed + (scene.frame_current if s.use_animated_seed else 0)
    return RenderSettings(width=width, height=height, samples=s.samples, seed=max(seed, 0) & 0x7FFFFFFF,
                          max_bounces=s.max_bounces, max_diffuse_bounces=s.diffuse_bounces,
                          max_glossy_bounces=s.glossy_bounces, max_transmission_bounces=s.transmission_bounces,
                          clamp_direct=s.sample_clamp_direct, clamp_indirect=s.sample_clamp_indirect,
                          filter_width=s.filter_width,
                          transparent_film=r.film_transparent, pixel_aspect=(r.pixel_aspect_x, r.pixel_aspect_y),
                          time_limit=s.time_limit, region=region)


def tile_windows(window, tile_size):
    """The window (x0, y0, x1, y1) cut into tiles of at most tile_size x tile_size, row by row from the top;
    the whole window when tile_size is 0 or the window fits one tile."""
    x0, y0, x1, y1 = window
    if tile_size <= 0 or (x1 - x0 <= tile_size and y1 - y0 <= tile_size):
        return [window]
    return [(x, y, min(x + tile_size, x1), min(y + tile_size, y1))
            for y in range(y0, y1, tile_size) for x in range(x0, x1, tile_size)]


def tile_seed(seed, index):
    """The seed of tile `index`: the render's own seed for the first, decorrelated ones for the others (every
    tile seeds its path slots afresh, so equal seeds would repeat one noise pattern in every tile)."""
    return seed if index == 0 else (seed * 1_000_003 + index * 0x9E3779B1) & 0x7FFFFFFF


def largest_buffer(settings):
    """The largest single device buffer of a render's path slots and film."""
    x0, y0, x1, y1 = settings.window()
    pixels = (x1 - x0) * (y1 - y0)
    slots = min(pixels, int(settings.max_slots))
    return max(pixels * 16, slots * max(gt.RAY.itemsize, gt.PATH_STATE.itemsize))


def estimate_device_bytes(triangles, settings):
    """(total, largest buffer) device bytes before anything is built, an upper bound of Renderer.device_bytes:
    the scene's per-triangle records, path slots and film."""
    x0, y0, x1, y1 = settings.window()
    pixels = (x1 - x0) * (y1 - y0)
    # Per triangle: packed BVH triangle, shading record, at most one node, and (if every triangle emits) an
    # emitter record and its CDF entry.
    emitter = getattr(gt, "EMITTER", None)
    per_tri = (gt.PACKED_TRIANGLE.itemsize, gt.TRIANGLE_SHADING.itemsize, gt.BVH_NODE.itemsize,
               (emitter.itemsize + 4) if emitter is not None else 0)
    scene = triangles * sum(per_tri)
    total = scene + min(pixels, int(settings.max_slots)) * SLOT_BYTES + pixels * Film.BYTES_PER_PIXEL
    return total, max(triangles * max(per_tri), largest_buffer(settings))


def host_bytes(settings, passes):
    """Host bytes a tile needs beside the device: the film read back (a copy, its normalised copy and the
    row-flipped copy of each pass) and Blender's result of the tile, 16 bytes per pixel and pass at most."""
    x0, y0, x1, y1 = settings.window()
    return (x1 - x0) * (y1 - y0) * 16 * (3 + max(passes, 1))


_last_bvh = {}  # {geometry_key: BVH} of the latest render: a frame whose triangles did not change reuses it


def geometry_key(triangles):
    """A digest of the exported world-space triangles: equal keys mean the BVH can be reused as it is."""
    import hashlib
    tris = np.ascontiguousarray(triangles, np.float32)
    return (tris.shape, hashlib.blake2b(tris.reshape(-1).view(np.uint8), digest_size=16).hexdigest())


def _scene_buffers(renderer):
    """Every device buffer the uploaded scene holds."""
    cl = renderer.device.cl
    return [v for v in vars(renderer.on_device).values() if isinstance(v, cl.MemoryObjectHolder)]


class CLRTRenderEngine(bpy.types.RenderEngine):
    bl_idname = "CLRT"
    bl_label = "CLRT"
    bl_use_preview = False
    bl_use_shading_nodes_custom = False  # Blender's own material, world and light node panels show
    bl_use_postprocess = True
    # Material Preview stays EEVEE's; Rendered shading is CLRT's own (view_update/view_draw: addon/viewport.py).
    bl_use_eevee_viewport = True
    last_export = None  # (SceneArrays, ExportStats) of the latest render, for tests and debugging

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", 'COLOR')
        if renderlayer.use_pass_z:
            self.register_pass(scene, renderlayer, "Depth", 1, "Z", 'VALUE')
        if renderlayer.use_pass_normal:
            self.register_pass(scene, renderlayer, "Normal", 3, "XYZ", 'VECTOR')
        if renderlayer.clrt.use_pass_albedo:
            self.register_pass(scene, renderlayer, "Denoising Albedo", 3, "RGB", 'COLOR')

    def view_update(self, context, depsgraph):
        viewport.view_update(self, context, depsgraph)

    def view_draw(self, context, depsgraph):
        viewport.view_draw(self, context, depsgraph)

    def __del__(self):
        viewport.free(self)  # Rendered mode left, the area closed or another file loaded: the session stops
        parent = getattr(super(), "__del__", None)  # none in Blender 4.3 and 5.0; later versions may add one
        if parent is not None:
            parent()

    def render(self, depsgraph):
        self.phase = "starting"
        self.samples_done = 0  # samples of the current tile finished (for the status line and tests)
        self.result_started = False
        self.bvh_reused = False
        try:
            self._render(depsgraph)
        except (DeviceError, KernelBuildError, SceneError, ValueError, MemoryError) as exc:
            self._fail(str(exc))
        except Exception as exc:  # keep Blender alive, but say what broke and where
            traceback.print_exc()
            self._fail(f"CLRT failed: {type(exc).__name__}: {exc}")

    @staticmethod
    def pass_names(depsgraph):
        vl = depsgraph.view_layer
        return ["Combined"] + [name for name, on in (("Depth", vl.use_pass_z), ("Normal", vl.use_pass_normal),
                                                     ("Denoising Albedo", vl.clrt.use_pass_albedo)) if on]

    def _empty_result(self, depsgraph):
        """Begin and end a (black) result: Blender 5.0 crashes writing a still after a render that made none."""
        if self.result_started:
            return
        from .export.camera import border_region, frame_size
        render = depsgraph.scene.render
        width, height = frame_size(render)
        x0, y0, x1, y1 = border_region(render, width, height) or (0, 0, width, height)
        self.end_result(self.begin_result(0, 0, x1 - x0, y1 - y0, layer=depsgraph.view_layer.name))
        self.result_started = True

    def cancel_requested(self):
        """Esc in the UI (RenderEngine.test_break); a Python method, so tests can stand in for the key press."""
        return self.test_break()

    def _fail(self, message):
        # An ERROR report ends the render; a command-line render (`blender -b ... -f 1`) then writes no image
        # and exits with code 1 (checked by tests/cli), so a farm sees the failed frame.
        # Blender prints the report itself; the log line repeats only its first line, so a compiler log shows once.
        self.report({'ERROR'}, message)
        print(f"CLRT error: {message.splitlines()[0] if message else ''}", file=sys.stderr, flush=True)

    def _render(self, depsgraph):
        scene = depsgraph.scene
        view_layer = depsgraph.view_layer
        from .export.camera import border_region, frame_size
        width, height = frame_size(scene.render)
        region = border_region(scene.render, width, height)
        settings = render_settings(scene, width, height, region)
        settings.validate()
        x0, y0, x1, y1 = settings.window()
        rw, rh = x1 - x0, y1 - y0
        tiles = tile_windows(settings.window(), scene.clrt.tile_size if scene.clrt.use_tiling else 0)

        self.update_stats("", "Exporting scene")
        self.phase = "export"
        start = time.perf_counter()
        try:
            arrays, stats = export.export_scene(depsgraph, self.camera_override, cancelled=self.cancel_requested)
        except RenderCancelled:
            print("CLRT: cancelled during export", flush=True)
            return self._empty_result(depsgraph)
        export_only_s = time.perf_counter() - start
        CLRTRenderEngine.last_export = (arrays, stats)
        for message in stats.warnings:
            self.report({'WARNING'}, message)
        if self.cancel_requested():
            return self._empty_result(depsgraph)
        largest_tile = max(tiles, key=lambda t: (t[2] - t[0]) * (t[3] - t[1]))
        tile_settings = dataclasses.replace(settings, region=largest_tile)
        what = f"Rendering {rw}x{rh}" + (f" in {len(tiles)} tiles" if len(tiles) > 1 else "") + \
            f" ({arrays.triangle_count} triangles)"
        host_extra = host_bytes(tile_settings, len(self.pass_names(depsgraph)))
        estimate = estimate_device_bytes(arrays.triangle_count, tile_settings)
        device, note = device_that_fits(get_device(device_spec()),
                                        lambda d: d.check_memory(what, *estimate, host_extra), fall_back_on_memory())
        if note:
            self.report({'WARNING'}, note)
        renderer = self._prepare(arrays, device)
        if renderer is None:
            return self._empty_result(depsgraph)
        device.check_memory(what, renderer.device_bytes(tile_settings),
                            max([b.size for b in _scene_buffers(renderer)] + [largest_buffer(tile_settings)]),
                            host=False)
        export_s = time.perf_counter() - start
        mib = renderer.device_bytes(tile_settings) / 2 ** 20
        samples_done = self._sample_tiles(renderer, settings, tiles, (x0, y0, rw, rh), view_layer, mib, arrays)
        total = time.perf_counter() - start
        tile_note = f", {len(tiles)} tiles" if len(tiles) > 1 else ""
        print(f"CLRT: {samples_done} samples of {rw}x{rh} on {device.name} in {total:.2f} s "
              f"(export {export_only_s:.2f} s, BVH + kernels {export_s - export_only_s:.2f} s, "
              f"BVH {'reused' if self.bvh_reused else 'built'}, kernels from {device.last_build_source}, "
              f"{stats.triangles} triangles, {stats.meshes_read} meshes read for {stats.objects} objects, "
              f"{stats.lights} lights{tile_note})", flush=True)

    def _prepare(self, arrays, device):
        """BVH build, kernel build and upload in a worker thread while this thread watches Esc: a cancel returns
        None within POLL_SECONDS; a BVH build then stops at its next level, a kernel build runs to its end in the
        background (and is kept for the next render), and nothing is rendered."""
        stop = threading.Event()
        phase = ["Building BVH"]
        out = {}

        def bvh_progress(level, active):
            if stop.is_set():
                raise RenderCancelled("BVH build")

        self.phase = "bvh"

        def work():
            try:
                scene = arrays.normalized()
                key = geometry_key(scene.triangles)
                bvh = _last_bvh.get(key)
                out["bvh_reused"] = bvh is not None
                if bvh is None:
                    _last_bvh.clear()  # one BVH at a time: memory stays flat over an animation
                    bvh = build_bvh(scene.triangles, progress=bvh_progress)
                    _last_bvh[key] = bvh
                phase[0] = "Building kernels and uploading the scene"
                out["renderer"] = Renderer(scene, device, bvh=bvh)
            except BaseException as exc:  # handed to the render thread
                out["error"] = exc

        worker = threading.Thread(target=work, name="clrt-prepare", daemon=True)
        worker.start()
        shown = None
        while True:
            worker.join(POLL_SECONDS)
            if not worker.is_alive():
                break
            if phase[0] != shown:  # bpy is only touched from this thread
                shown = phase[0]
                self.phase = "bvh" if shown == "Building BVH" else "kernels"
                self.update_stats("", shown)
            if self.cancel_requested():
                stop.set()
                print(f"CLRT: cancelled while {phase[0][0].lower()}{phase[0][1:]}", flush=True)
                return None
        if "error" in out:
            if isinstance(out["error"], RenderCancelled):
                return None
            raise out["error"]
        self.bvh_reused = out.get("bvh_reused", False)
        return out["renderer"]

    def _sample_tiles(self, renderer, settings, tiles, window, view_layer, mib, arrays):
        """Render each tile (the whole window when untiled) and write it into Blender's result; returns the
        samples of the last tile rendered.

        Samples run in a worker thread while this thread (the only one touching bpy) watches Esc and the time
        limit every POLL_SECONDS and shows progress. A stop ends the render after the current sample; when that
        sample is slow (a big tile on a CPU device takes seconds), the render returns within STOP_WAIT with the
        passes as they were after the last finished sample, and the sample finishes in the background (the next
        render on the device waits for it). The remaining tiles are skipped."""
        x0, y0, rw, rh = window
        device = renderer.device
        render_start = time.perf_counter()
        limit = settings.time_limit
        done_samples = 0
        self.phase = "sampling"
        stop = threading.Event()
        for index, (tx0, ty0, tx1, ty1) in enumerate(tiles):
            # Between tiles as well: on a fast device a whole tile can finish between two polls.
            if stop.is_set() or (index and (self.cancel_requested() or
                                            (limit > 0 and time.perf_counter() - render_start >= limit))):
                break
            tw, th = tx1 - tx0, ty1 - ty0
            tile = dataclasses.replace(settings, region=(tx0, ty0, tx1, ty1), time_limit=0.0,
                                       seed=tile_seed(settings.seed, index))
            # Blender's result rows count from the bottom of the rendered window, the film's from the top.
            result = self.begin_result(tx0 - x0, rh - (ty1 - y0), tw, th, layer=view_layer.name)
            self.result_started = True
            layer = result.layers[0]
            wanted = {p.name for p in layer.passes}
            where = f"Tile {index + 1}/{len(tiles)} | " if len(tiles) > 1 else ""
            state = {"done": 0, "total": tile.samples, "snapshot": None, "fresh": False}
            last_snapshot = [time.perf_counter()]
            last_sample = [time.perf_counter()]

            def on_sample(done, total, film):  # worker thread: no bpy here
                now = time.perf_counter()
                slow = now - last_sample[0] >= SLOW_SAMPLE
                last_sample[0] = now
                state["done"] = done
                if not stop.is_set() and done < total and (slow or now - last_snapshot[0] >= RESULT_INTERVAL):
                    # Passes after this sample: shown as progress, and kept if Esc comes during a slow sample.
                    state["snapshot"] = (done, read_passes(film, wanted if slow else {"Combined"}))
                    state["fresh"] = True
                    last_snapshot[0] = now
                return not stop.is_set()

            out = {}

            def work():
                try:
                    with render_lock(device):  # behind a previous render's background sample, if any
                        if not stop.is_set():  # Esc while waiting: start nothing
                            out["film"] = renderer.render(tile, on_sample, should_stop=stop.is_set)
                except BaseException as exc:  # handed to this thread
                    out["error"] = exc

            worker = threading.Thread(target=work, name="clrt-sample", daemon=True)
            worker.start()
            stopped_at = None
            try:
                while worker.is_alive():
                    worker.join(POLL_SECONDS)
                    elapsed = time.perf_counter() - render_start
                    done, total = state["done"], state["total"]
                    self.samples_done = done
                    self.update_stats("", f"{where}Sample {done}/{total} | {elapsed:.1f} s | {device.name} | "
                                          f"{arrays.triangle_count} triangles | device memory {mib:.1f} MiB")
                    self.update_progress((index * total + done) / max(len(tiles) * total, 1))
                    if state["fresh"]:
                        state["fresh"] = False
                        self._write(layer, state["snapshot"][1])
                        self.update_result(result)
                    if stopped_at is None and (self.cancel_requested() or (limit > 0 and elapsed >= limit)):
                        stop.set()
                        stopped_at = time.perf_counter()
                    if stopped_at is not None and time.perf_counter() - stopped_at >= STOP_WAIT:
                        break  # the sample under way is slow: keep what the last finished one left
                if "error" in out:
                    raise out["error"]
                if "film" in out:
                    self._write(layer, read_passes(out["film"], wanted))
                    done_samples = out["film"].samples
                else:
                    snap = state["snapshot"]
                    if snap is not None:
                        self._write(layer, snap[1])
                    done_samples = snap[0] if snap is not None else 0
                    print(f"CLRT: stopped during a slow sample; kept the {done_samples} finished samples, the "
                          f"sample under way finishes in the background", flush=True)
            finally:
                self.end_result(result)
                renderer.last_film = None  # let the tile's device buffers go before the next tile
        return done_samples

    @staticmethod
    def _write(layer, passes):
        for name, image in passes.items():
            if name in layer.passes:
                # Blender's rows start at the bottom of the image, the film's at the top.
                layer.passes[name].rect.foreach_set(np.ascontiguousarray(image[::-1], np.float32).ravel())


def read_passes(film, wanted):
    """{pass name: (H, W, C) float32} of the passes Blender asked for, read back from the film."""
    out = {"Combined": film.read_combined()}
    if "Depth" in wanted:
        out["Depth"] = film.read_depth(DEPTH_BACKGROUND)[..., None]
    if "Normal" in wanted:
        out["Normal"] = film.read_normal()
    if "Denoising Albedo" in wanted:
        out["Denoising Albedo"] = film.read_albedo()
    return out


_render_locks = {}


def render_lock(device):
    """One render at a time per device: a sample left running in the background after a stop finishes before
    the next render's kernels (which share kernel objects and arguments) are launched."""
    return _render_locks.setdefault(id(device), threading.Lock())


def register():
    bpy.utils.register_class(CLRTRenderEngine)


def unregister():
    bpy.utils.unregister_class(CLRTRenderEngine)
    _last_bvh.clear()  # the last render's BVH (host memory) goes with the add-on
