"""A final render of one frame, without bpy: device choice with out-of-memory fallback, memory checks, the BVH
(reused while the triangles stay the same), kernel build, tiles and their seeds, and the worker threads that let
the caller watch Esc and the time limit while the device works.

The Blender engine (addon/engine.py) exports the scene and hands this module a `FrameHost`: the few callbacks
through which the session talks to Blender (Esc, the status line, result tiles). The session calls them only from
the thread that called `render_frame`, so the engine may touch bpy inside them; the worker threads never do.
"""

import dataclasses
import threading
import time
from dataclasses import dataclass

import numpy as np

from . import background, denoise
from .blas_cache import BLASCache
from .device import fallback_order, get_device, list_devices
from .errors import DeviceError, DeviceMemoryError, KernelBuildError, RenderCancelled
from . import multi_device
from .integrator import Renderer, estimate_device_bytes, largest_frame_buffer
from .passes import PASSES, by_name
from .scene_bvh import build_scene_bvh

POLL_SECONDS = 0.05  # how often Esc and the time limit are looked at (BVH, kernel build, sampling)
RESULT_INTERVAL = 1.0  # seconds between progressive result updates (each copies every pass)
SLOW_SAMPLE = 0.25  # seconds: samples this slow keep a copy of every pass, so a stop need not wait for the next
STOP_WAIT = 0.25  # seconds a stop waits for the sample under way before returning the last finished one


class FrameHost:
    """What a frame render asks of its caller. The defaults do nothing; the Blender engine overrides them."""

    def cancelled(self):
        """True once the user asked to stop (Esc)."""
        return False

    def phase(self, name):
        """The render entered a phase: "bvh", "kernels" or "sampling"."""

    def status(self, text):
        """A line for the status bar."""

    def progress(self, fraction, samples_done):
        """Share of the frame done, and samples of the current tile finished."""

    def warning(self, message):
        """Something the user should read (a device fallback, say)."""

    def begin_tile(self, tile, window):
        """A result for tile (x0, y0, x1, y1) of the rendered window (x0, y0, x1, y1); returns a handle."""

    def write_tile(self, handle, passes, final):
        """Show or store {pass name: (h, w, c) float32 image, row 0 at the top} in the tile's result."""

    def end_tile(self, handle):
        """The tile is done (or was stopped): hand its result to the caller's image."""

    def film_done(self, tile, film):
        """The film (Film or FilmSums: raw sums, .samples, .partial_pixels) of tile (x0, y0, x1, y1) after its
        last sample, before its passes are written; not called for a tile stopped during a slow sample (its
        film is still being rendered) or skipped by a stop. A render farm's sample parts read the sums here
        (core/film_parts.py)."""


@dataclass
class FrameReport:
    """What a frame render did, for the log line and tests."""
    samples: int = 0  # samples of the last tile rendered
    device: object = None  # the first device it rendered on
    devices: list = None  # every device it rendered on
    shares: dict = None  # several devices: samples of the last tile each rendered, by device name
    bvh_reused: bool = False
    prepared: bool = False  # the BVH and kernels were ready (False: cancelled before sampling)
    prepare_seconds: float = 0.0  # BVH + kernels + upload
    blas_counts: tuple = (0, 0)  # mesh BVHs (built, reused from the cache)
    tiles: int = 1
    device_mib: float = 0.0
    denoise_seconds: float = 0.0  # OIDN's time over every tile
    denoiser: str = ""  # "OpenImageDenoise 2.3.3" where the image was denoised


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


def host_bytes(settings, passes):
    """Host bytes a tile needs beside the device: the film read back (a copy, its normalised copy and the
    row-flipped copy of each pass) and the caller's result of the tile, 16 bytes per pixel and pass at most."""
    x0, y0, x1, y1 = settings.window()
    return (x1 - x0) * (y1 - y0) * 16 * (3 + max(passes, 1))


def device_that_fits(device, check, fall_back, devices=None, open_device=get_device):
    """(device, note): `device` when check(device) passes, else with fall_back the first other device (see
    fallback_order; `devices` defaults to every OpenCL device) that passes, with a note for the report. A
    DeviceMemoryError when none fits, saying so."""
    try:
        check(device)
        return device, None
    except DeviceMemoryError as exc:
        if not fall_back:
            raise
        first = exc
    others = fallback_order(list_devices() if devices is None else devices, device.info)
    for info in others:
        try:
            other = open_device(info)
            check(other)
        except DeviceError:  # too small as well, or it cannot be opened: try the next one
            continue
        return other, f"{first} Rendering on {other.name} instead."
    raise DeviceMemoryError(f"{first} " + ("No other OpenCL device has room for it either." if others else
                                            "There is no other OpenCL device to fall back to."))


BLAS_CACHE = BLASCache()  # each mesh's BVH of the latest render: a frame that only moves objects reuses them

_render_locks = {}


def render_lock(device):
    """One render at a time per device: a sample left running in the background after a stop finishes before
    the next render's kernels (which share kernel objects and arguments) are launched."""
    return _render_locks.setdefault(id(device), threading.Lock())


def read_passes(film, wanted):
    """{pass name: (H, W, C) float32} of the passes asked for (Blender's names) and those always written
    (Combined), read back from the film as the pass registry (core/passes.py) says."""
    return {p.name: film.read(p) for p in PASSES
            if (p.toggle is None and p.aov is None and p.lightgroup is None) or p.name in wanted}


def render_frame(scene, settings, tiles, passes, device, host, fall_back=True, what="Rendering", denoising=None):
    """Render `scene` (SceneArrays) with `settings` tile by tile on `device` — one Device, or a list whose devices
    share each tile's samples (core/multi_device.py) — writing each tile through `host`. A device that lacks the
    memory is left out with a warning; when that leaves none (or for one device) and fall_back is on, another
    device with room renders instead. `denoising` (core/denoise.py DenoiseSettings; None: off) denoises each
    tile's final Combined, also writing the noisy one as the "Noisy Image" pass. Returns a FrameReport."""
    for name in passes:
        by_name(name)  # a pass the registry does not know: a clear error before any work
    finisher = _Finisher(host, passes, denoising)
    passes = finisher.film_passes
    # the film and path slots hold only the buffers of the passes asked for (and Combined's)
    settings = dataclasses.replace(settings, passes=tuple(passes))
    devices = list(device) if isinstance(device, (list, tuple)) else [device]
    largest_tile = max(tiles, key=lambda t: (t[2] - t[0]) * (t[3] - t[1]))
    tile_settings = dataclasses.replace(settings, region=largest_tile)
    host_extra = host_bytes(tile_settings, len(passes))
    estimate = estimate_device_bytes(scene, tile_settings)
    check = lambda d: d.check_memory(what, *estimate, host_extra)  # noqa: E731
    fitting = []
    for d in devices:
        try:
            check(d)
            fitting.append(d)
        except DeviceMemoryError as exc:
            if len(devices) > 1:
                host.warning(f"{exc} Leaving {d.name} out of this render.")
    if not fitting:
        found, note = device_that_fits(devices[0], check, fall_back)
        fitting = [found]
        if note:
            host.warning(note)
    report = FrameReport(device=fitting[0], devices=fitting, tiles=len(tiles))
    start = time.perf_counter()
    renderers = _prepare(scene, fitting, host, report)
    report.prepare_seconds = time.perf_counter() - start
    if renderers is None:
        return report
    report.prepared = True
    for renderer in renderers:
        need = renderer.device_bytes(tile_settings)
        renderer.device.check_memory(what, need, max([b.size for b in renderer.on_device.buffers()] +
                                                     [largest_frame_buffer(tile_settings)]), host=False)
    report.device_mib = renderers[0].device_bytes(tile_settings) / 2 ** 20
    report.samples = _sample_tiles(renderers, settings, tiles, passes, finisher, report)
    report.denoise_seconds, report.denoiser = finisher.seconds, finisher.library_note
    return report


class _Finisher:
    """Writes a tile's final passes: as read back, or denoised (core/denoise.py) with the noisy Combined kept as
    the Noisy Image pass. Esc before or during the denoise writes the noisy image; a missing OIDN library warns
    once and writes it too."""

    def __init__(self, host, passes, denoising):
        self.host, self.asked, self.denoising = host, tuple(passes), denoising
        self.film_passes = self.asked
        self.seconds, self.library_note, self.library, self.missing = 0.0, "", None, False
        if denoising is not None:
            denoising.validate()
            self.film_passes = self.asked + tuple(g for g in denoising.guide_passes if g not in self.asked)

    def _library(self):
        if self.library is None and not self.missing:
            try:
                self.library = denoise.find_library(self.denoising.library_folders)
                self.library_note = f"OpenImageDenoise {self.library.version()}"
            except denoise.DenoiseUnavailable as exc:
                self.missing = True
                self.host.warning(str(exc))
        return self.library

    def write(self, handle, images):
        """images: read_passes of the film (the asked passes and the guides)."""
        if self.denoising is not None:
            noisy = images["Combined"]
            images = dict(images, **{denoise.NOISY_PASS: noisy})
            guided = all(g in images for g in self.denoising.guide_passes)  # not in a fast sample's snapshot
            library = None if self.host.cancelled() or not guided else self._library()
            if library is not None:
                self.host.phase("denoising")
                self.host.status(f"Denoising {noisy.shape[1]}x{noisy.shape[0]}")
                start = time.perf_counter()
                clean = denoise.denoise(noisy, images.get(denoise.ALBEDO_PASS), images.get(denoise.NORMAL_PASS),
                                        self.denoising, library=library, cancelled=self.host.cancelled,
                                        progress=lambda f: self.host.status(f"Denoising {100 * f:.0f}%"))
                seconds = time.perf_counter() - start
                self.seconds += seconds
                if clean is None:
                    print("CLRT: denoising cancelled; the noisy image is kept", flush=True)
                else:
                    images["Combined"] = clean
                    print(f"CLRT: denoised {noisy.shape[1]}x{noisy.shape[0]} with {self.library_note} "
                          f"({denoise.describe(self.denoising)}) in {seconds:.2f} s", flush=True)
            images = {k: v for k, v in images.items() if k in self.asked or k in ("Combined", denoise.NOISY_PASS)}
        self.host.write_tile(handle, images, final=True)


def _prepare(scene, devices, host, report):
    """BVH build, then kernel build and upload for each device, in a worker thread while this thread watches
    Esc: a cancel returns None within POLL_SECONDS; a BVH build then stops at its next level, a kernel build runs
    to its end in the background (and is kept for the next render), and nothing is rendered. Returns a Renderer
    per device."""
    stop = threading.Event()
    phase = ["Building BVH"]
    out = {}

    def bvh_progress(level, active):
        if stop.is_set():
            raise RenderCancelled("BVH build")

    host.phase("bvh")

    def work():
        try:
            normalized = scene.normalized()
            BLAS_CACHE.begin()
            bvh = build_scene_bvh(normalized, blas_for=BLAS_CACHE.source(bvh_progress))
            BLAS_CACHE.finish()  # only this frame's meshes stay: memory stays flat over an animation
            out["bvh_reused"] = BLAS_CACHE.built == 0
            out["blas_counts"] = (BLAS_CACHE.built, BLAS_CACHE.reused)
            phase[0] = "Building kernels and uploading the scene"
            out["renderers"], out["failed"] = [], []
            for d in devices:  # one device that cannot build or take the scene is left out, if others can
                try:
                    out["renderers"].append(Renderer(normalized, d, bvh=bvh))
                except (KernelBuildError, DeviceError) as exc:
                    if len(devices) == 1:
                        raise
                    out["failed"].append((d, exc))
            if not out["renderers"]:
                raise out["failed"][0][1]
        except BaseException as exc:  # handed to the calling thread
            out["error"] = exc

    worker = background.start(work, "clrt-prepare")  # the process waits for it at exit (core/background.py)
    shown = None
    while True:
        worker.join(POLL_SECONDS)
        if not worker.is_alive():
            break
        text = _compile_status(devices) or phase[0]
        if text != shown:
            if (shown == "Building BVH") != (text == "Building BVH") or shown is None:
                host.phase("bvh" if text == "Building BVH" else "kernels")
            if text.startswith("Compiling") and not (shown or "").startswith("Compiling"):
                what = text.split(":")[0]  # "Compiling kernels for <device>", once per build for the farm's log
                print(f"CLRT: {what[0].lower()}{what[1:]} (first render with these features on this device; "
                      f"cached afterwards)", flush=True)
            shown = text
            host.status(shown)
        if host.cancelled():
            stop.set()
            print(f"CLRT: cancelled while {phase[0][0].lower()}{phase[0][1:]}", flush=True)
            return None
    if "error" in out:
        if isinstance(out["error"], RenderCancelled):
            return None
        raise out["error"]
    report.bvh_reused = out.get("bvh_reused", False)
    report.blas_counts = out.get("blas_counts", (0, 0))
    for d, exc in out["failed"]:
        host.warning(f"{d.name} was left out of this render: {str(exc).splitlines()[0]}")
    for r in out["renderers"]:  # what a device's build leaves out (core/constant_tables.py)
        for note in getattr(r.on_device, "notes", []):
            host.warning(f"{r.device.name}: {note}")
    report.devices = [r.device for r in out["renderers"]]
    return out["renderers"]


def _compile_status(devices):
    """The status line while a device compiles CLRT's kernels from source (the first render with a scene's features
    on a device: NVIDIA's compiler may take tens of seconds), with the seconds so far, so that it counts up instead
    of standing still; None while none compiles."""
    now = time.perf_counter()
    for d in devices:
        since = getattr(d, "compiling_since", None)
        if since is not None:
            return (f"Compiling kernels for {d.name}: {int(now - since)} s (first render with these features on "
                    f"this device; cached afterwards)")
    return None


def _sample_tiles(renderers, settings, tiles, passes, finisher, report):
    """Render each tile (the whole window when untiled) and write it through the host; returns the samples of
    the last tile rendered. The remaining tiles are skipped after a stop (Esc or the time limit)."""
    host = finisher.host
    render_start = time.perf_counter()
    limit = settings.time_limit
    done_samples = 0
    host.phase("sampling")
    stop = threading.Event()
    if len(renderers) > 1 and settings.adaptive() is not None:
        # Adaptive sampling decides per pixel from all of its samples in one film, so one device renders it
        host.warning(f"adaptive sampling renders on one device ({renderers[0].device.name}); turn Noise "
                     f"Threshold off to share the samples among {len(renderers)} devices")
        renderers = renderers[:1]

    def should_stop():  # this thread, between polls
        return host.cancelled() or (limit > 0 and time.perf_counter() - render_start >= limit)

    for index, tile_window in enumerate(tiles):
        # Between tiles as well: on a fast device a whole tile can finish between two polls.
        if stop.is_set() or (index and should_stop()):
            break
        tile = dataclasses.replace(settings, region=tile_window, time_limit=0.0, seed=tile_seed(settings.seed, index))
        handle = host.begin_tile(tile_window, settings.window())
        where = f"Tile {index + 1}/{len(tiles)} | " if len(tiles) > 1 else ""
        progress = dict(host=host, finisher=finisher, where=where, index=index, tiles=len(tiles), start=render_start, report=report)
        progress["geometry"], progress["per"] = _geometry_line(renderers[0])
        try:
            if len(renderers) == 1:
                done_samples = _sample_tile(renderers[0], tile, set(passes), handle, stop, should_stop, progress)
            else:
                done_samples = _sample_tile_shared(renderers, tile, set(passes), handle, stop, should_stop,
                                                   progress)
        finally:
            host.end_tile(handle)
    return done_samples


def _show_progress(p, done, total, device_names):
    elapsed = time.perf_counter() - p["start"]
    p["host"].status(f"{p['where']}Sample {done}/{total} | {elapsed:.1f} s | {device_names} | "
                     f"{p['geometry']} | device memory {p['report'].device_mib:.1f} MiB ({p['per']})")
    p["host"].progress((p["index"] * total + done) / max(p["tiles"] * total, 1), done)


def _geometry_line(renderer):
    """The status line's geometry and device bytes per triangle and per instance."""
    memory = renderer.on_device.memory()
    geometry = (f"{memory['triangles']} triangles" if memory["instances"] <= 1 else
                f"{memory['triangles']} triangles in {memory['instances']} instances "
                f"({memory['instanced_triangles']} instanced)")
    return geometry, f"{memory['bytes_per_triangle']:.0f} B/triangle, {memory['bytes_per_instance']:.0f} B/instance"


def _sample_tile(renderer, tile, wanted, handle, stop, should_stop, progress):
    """One device: samples run in a worker thread while this thread watches Esc and the time limit every
    POLL_SECONDS and shows progress. A stop ends the render after the current sample; when that sample is slow
    (a big tile on a CPU device takes seconds), the render returns within STOP_WAIT with the passes as they were
    after the last finished sample, and the sample finishes in the background (the next render on the device
    waits for it). Returns the samples written."""
    host, device = progress["host"], renderer.device
    state = {"done": 0, "total": tile.samples, "snapshot": None, "fresh": False}
    last_snapshot = [time.perf_counter()]
    last_sample = [time.perf_counter()]

    def on_sample(done, total, film):  # worker thread: nothing of the host's here
        now = time.perf_counter()
        slow = now - last_sample[0] >= SLOW_SAMPLE
        last_sample[0] = now
        state["done"] = done
        if not stop.is_set() and done < total and (slow or now - last_snapshot[0] >= RESULT_INTERVAL):
            # Passes after this sample: shown as progress (only the passes always written: () asks for no other),
            # and every pass asked for when the sample was slow, kept if Esc comes during the next.
            state["snapshot"] = (done, read_passes(film, wanted if slow else ()))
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

    worker = background.start(work, "clrt-sample")
    stopped_at = None
    try:
        while worker.is_alive():
            worker.join(POLL_SECONDS)
            _show_progress(progress, state["done"], state["total"], device.name)
            if state["fresh"]:
                state["fresh"] = False
                host.write_tile(handle, state["snapshot"][1], final=False)
            if stopped_at is None and should_stop():
                stop.set()
                stopped_at = time.perf_counter()
            if stopped_at is not None and time.perf_counter() - stopped_at >= STOP_WAIT:
                break  # the sample under way is slow: keep what the last finished one left
        if "error" in out:
            raise out["error"]
        if "film" in out:
            host.film_done(tile.window(), out["film"])
            progress["finisher"].write(handle, read_passes(out["film"], wanted))
            return out["film"].samples
        snap = state["snapshot"]
        if snap is not None:
            progress["finisher"].write(handle, snap[1])
        done = snap[0] if snap is not None else 0
        print(f"CLRT: stopped during a slow sample; kept the {done} finished samples, the sample under way "
              f"finishes in the background", flush=True)
        return done
    finally:
        renderer.last_film = None  # let the tile's device buffers go before the next tile


def _sample_tile_shared(renderers, tile, wanted, handle, stop, should_stop, progress):
    """Several devices share the tile's samples (core/multi_device.py); this thread watches Esc and the time
    limit, shows the sum of the devices' latest films as progress, drops a device that fails (with a warning)
    and fails the render only when every device did. A stop lets each device finish its sample under way (no
    partial samples are added up). Returns the samples written."""
    host = progress["host"]
    locks = [render_lock(r.device) for r in renderers]
    for lock in locks:  # behind a previous render's background sample, if any
        lock.acquire()
    try:
        shares, threads, queue = multi_device.render_shared(renderers, tile, stop)
        last_shown, warned = time.perf_counter(), set()
        names = " + ".join(r.device.name for r in renderers)
        while any(t.is_alive() for t in threads):
            for t in threads:
                t.join(POLL_SECONDS / len(threads))
            _show_progress(progress, sum(len(s.samples) for s in shares), tile.samples, names)
            for i, share in enumerate(shares):
                if share.error is not None and i not in warned:
                    warned.add(i)
                    host.warning(f"{share.name} failed during the render and was left out; its samples are "
                                 f"rendered on the other devices ({type(share.error).__name__}: {share.error})")
            if time.perf_counter() - last_shown >= RESULT_INTERVAL:
                partial = multi_device.combined(shares, final=False)
                if partial is not None:
                    host.write_tile(handle, read_passes(partial, ()), final=False)
                last_shown = time.perf_counter()
            if not stop.is_set() and should_stop():
                stop.set()
                queue.stop()
        failed = [s for s in shares if s.error is not None]
        if len(failed) == len(shares):
            raise DeviceError("Every device failed: " + "; ".join(
                f"{s.name}: {type(s.error).__name__}: {s.error}" for s in failed))
        film = multi_device.combined(shares, final=True)
        progress["report"].shares = {s.name: len(s.samples) for s in shares}
        if film is None:
            return 0
        host.film_done(tile.window(), film)
        progress["finisher"].write(handle, read_passes(film, wanted))
        return film.samples
    finally:
        for lock in locks:
            lock.release()
