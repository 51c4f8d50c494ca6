"""The interactive viewport's render session, without Blender.

A ViewportSession owns one Renderer and renders in a background thread: it starts at a reduced resolution (one
sample per level, doubling the resolution until the pixel size is reached, as Cycles' Start Pixels and Pixel
Size) and then accumulates samples up to Viewport Samples, publishing an image after every sample. Any change
restarts that from the coarsest level. What a change costs is decided from plain update records (what the
Blender layer makes of `depsgraph.updates`):

    VIEW      the view or camera moved: restart only, nothing is exported or uploaded
    SHADING   a material, light or world edit: new shading buffers, no BVH build, no kernel compile
    GEOMETRY  an object moved or a mesh edited: the top-level BVH is built again over the session's cached mesh
              BVHs (an edited mesh builds its own), and the scene uploaded again; the program is rebuilt only if
              the BVH's stack depth changed

`stop()` ends the thread at the next bounce and drops every device buffer the session holds; the Device goes
back to its pool for the next session.
"""

import threading
import time
import traceback
from dataclasses import dataclass, replace

import numpy as np

from .blas_cache import BLASCache
from .camera import Camera
from .device import Device, choose_device
from .errors import DeviceError, KernelBuildError, RenderCancelled, SceneError
from .integrator import Renderer, RenderSettings
from . import denoise
from .passes import COMBINED, by_name
from .scene_bvh import build_scene_bvh

# What an update needs, cheapest first; a batch of updates needs the most expensive of its records.
NONE, VIEW, SHADING, GEOMETRY = range(4)
ACTION_NAMES = ("none", "view", "shading", "geometry")

CPU_SLOTS, GPU_SLOTS = 1 << 17, 1 << 21  # path slots per launch in the viewport (see ViewportSession._slots)

# ID types (bpy's ID.id_type) whose edits change only shading buffers, and those that never change the image.
SHADING_IDS = {"MATERIAL", "LIGHT", "WORLD", "NODETREE", "IMAGE", "TEXTURE"}
IGNORED_IDS = {"SCREEN", "WINDOWMANAGER", "WORKSPACE", "TEXT", "BRUSH", "PALETTE", "PAINTCURVE", "LINESTYLE",
               "SOUND", "SPEAKER", "MOVIECLIP", "MASK", "CACHEFILE", "LIGHT_PROBE", "ACTION", "SCENE"}
# SCENE is listed with nearly every edit; the settings it holds are compared on their own (set_settings).


@dataclass(frozen=True)
class UpdateRecord:
    """One depsgraph update, as plain data: the ID's type (bpy's ID.id_type), for objects the object type, and
    which of Blender's is_updated_* flags were set."""
    id_type: str
    name: str = ""
    object_type: str = ""
    transform: bool = False
    geometry: bool = False
    shading: bool = False


def update_action(record):
    """What one update needs (NONE, VIEW, SHADING or GEOMETRY)."""
    kind = record.id_type
    if kind == "OBJECT":
        if record.object_type == "LIGHT":  # lights are a table, not in the BVH
            return SHADING if (record.transform or record.geometry or record.shading) else NONE
        if record.object_type == "CAMERA":  # the camera view's framing or depth of field
            return VIEW if (record.transform or record.geometry or record.shading) else NONE
        if record.transform or record.geometry:
            return GEOMETRY
        return SHADING if record.shading else NONE  # e.g. a material slot's link; a selection change: nothing
    if kind == "CAMERA":
        return VIEW
    if kind in SHADING_IDS:
        return SHADING
    if kind in IGNORED_IDS:
        return NONE
    # Meshes, curves, collections (visibility, instancing) and anything unknown: rebuild, to be safe.
    if record.geometry or record.transform or not record.shading:
        return GEOMETRY
    return SHADING


def plan_updates(records):
    """What a batch of updates needs: the most expensive of its records (NONE for an empty batch)."""
    return max((update_action(r) for r in records), default=NONE)


def camera_from_view(view_matrix, window_matrix, aperture_radius=0.0, focus_distance=10.0):
    """The core Camera that sees what an OpenGL-style view (world-to-view) and projection (window) matrix show,
    as Blender's RegionView3D.view_matrix and window_matrix: free perspective, orthographic and camera views
    alike (the camera view's zoom, offset and lens shift are all in the projection's off-centre terms).

    Perspective: the plane at distance 1 spans 2/P00 by 2/P11 and is centred at (P02/P00, P12/P11); near and far
    come from P22 and P23. Orthographic: the view volume spans 2/P00 by 2/P11, centred at (-P03/P00, -P13/P11);
    Blender's orthographic views clip from a negative near distance, so the ray origins move back to it."""
    v = np.asarray(view_matrix, np.float64).reshape(4, 4)
    p = np.asarray(window_matrix, np.float64).reshape(4, 4)
    to_world = np.linalg.inv(v)
    width = 2.0 / p[0, 0]  # the plane's full width: at distance 1 (perspective) or in world units (orthographic)
    if p[3, 3] == 0.0:  # perspective: w = -z
        near, far = p[2, 3] / (p[2, 2] - 1.0), p[2, 3] / (p[2, 2] + 1.0)
        centre_x, centre_y = p[0, 2] / p[0, 0], p[1, 2] / p[1, 1]
        return Camera(kind="PERSP", matrix_world=to_world, lens=1.0, sensor_width=width,
                      sensor_height=2.0 / p[1, 1], sensor_fit="HORIZONTAL", shift_x=centre_x / width,
                      shift_y=centre_y / width, clip_start=max(near, 0.0), clip_end=far,
                      aperture_radius=float(aperture_radius), focus_distance=float(focus_distance))
    near, far = (p[2, 3] + 1.0) / p[2, 2], (p[2, 3] - 1.0) / p[2, 2]
    centre_x, centre_y = -p[0, 3] / p[0, 0], -p[1, 3] / p[1, 1]
    if near < 0.0:
        back = to_world[:3, 2] / np.linalg.norm(to_world[:3, 2])  # local +Z: away from the view direction
        to_world = to_world.copy()
        to_world[:3, 3] += back * -near
        near, far = 0.0, far - near
    return Camera(kind="ORTHO", matrix_world=to_world, ortho_scale=width, sensor_fit="HORIZONTAL",
                  shift_x=centre_x / width, shift_y=centre_y / width, clip_start=near, clip_end=far)


def refinement_divisors(width, height, pixel_size=1, start_resolution=64):
    """Region pixels per image pixel at each refinement level, coarsest first, ending at `pixel_size`: the first
    level has at most start_resolution^2 pixels (Cycles' Start Pixels), each next one twice the resolution.
    start_resolution 0 starts at the pixel size."""
    pixel_size = max(int(pixel_size), 1)
    divisors = [pixel_size]
    if start_resolution > 0:
        while (width // divisors[-1]) * (height // divisors[-1]) > start_resolution ** 2 and \
                min(width, height) // (divisors[-1] * 2) >= 1:
            divisors.append(divisors[-1] * 2)
    return divisors[::-1]


def level_size(width, height, divisor):
    """The image size of a level: the region over the divisor, rounded up, at least 1x1."""
    return max(-(-width // divisor), 1), max(-(-height // divisor), 1)


@dataclass
class ViewportSettings:
    """How the viewport renders: `render` carries samples (Viewport Samples), seed, bounces, clamping and filter
    (its width, height and region are set per level); pixel size and start resolution as Cycles'. `denoising`
    (core/denoise.py DenoiseSettings; None: off) denoises the full-resolution image from `denoise_start_sample`
    samples on, as Cycles' viewport denoising (use_preview_denoising, preview_denoising_start_sample)."""
    render: RenderSettings
    pixel_size: int = 1
    start_resolution: int = 64
    denoising: object = None
    denoise_start_sample: int = 1

    def same_as(self, other):
        return other is not None and self == other


@dataclass(frozen=True)
class View:
    """What the viewport looks through: a core Camera, the region's size in pixels, and the render region (Blender's
    render border: (x0, y0, x1, y1) region pixels, top-left origin, end excluded) or None for the whole region."""
    camera: Camera
    width: int
    height: int
    window: tuple = None

    def rendered_window(self):
        """The window clamped to the region; the whole region when there is none or it is empty."""
        if self.window is None:
            return (0, 0, self.width, self.height)
        x0, y0, x1, y1 = (int(v) for v in self.window)
        x0, x1 = min(max(x0, 0), self.width), min(max(x1, 0), self.width)
        y0, y1 = min(max(y0, 0), self.height), min(max(y1, 0), self.height)
        return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else (0, 0, self.width, self.height)

    def same_as(self, other):
        if other is None or (self.width, self.height) != (other.width, other.height) or \
                self.rendered_window() != other.rendered_window():
            return False
        a, b = self.camera, other.camera
        return all(np.array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)))
                   for f in a.__dataclass_fields__)


@dataclass(frozen=True)
class DisplayImage:
    """The latest accumulated image: (h, w, 4) float32 scene-linear RGBA, row 0 at the top, covering `placement`
    of the region (each image pixel spans about `divisor` region pixels)."""
    pixels: np.ndarray
    samples: int
    target_samples: int
    divisor: int
    final_level: bool
    generation: int  # the session's update counter the image reflects
    # (left, top, right, bottom) as fractions of the region's width and height, top-left origin: where to draw it.
    placement: tuple = (0.0, 0.0, 1.0, 1.0)
    denoised: bool = False  # the pixels are the denoiser's output (viewport denoising)

    @property
    def done(self):
        return self.final_level and self.samples >= self.target_samples


class DevicePool:
    """Viewport devices, one OpenCL context each, lent to one session at a time and reused: a viewport's kernels
    never share kernel objects (and their arguments) with a final render or another viewport, and entering
    Rendered mode again costs no context creation or program load."""

    def __init__(self):
        self._lock = threading.Lock()
        self._free = {}  # device key -> [Device]

    def borrow(self, spec=None):
        info = choose_device(spec)
        with self._lock:
            free = self._free.get(info.key)
            if free:
                return free.pop()
        return Device(info)

    def give_back(self, device):
        with self._lock:
            self._free.setdefault(device.info.key, []).append(device)

    def clear(self):
        with self._lock:
            self._free.clear()


POOL = DevicePool()


class ViewportSession:
    """Progressive rendering of one viewport in a background thread; every method is called from the UI
    thread and returns at once (stop waits for the current bounce).

    `device` is a Device, or a callable returning one (called in the worker thread, so that a missing driver
    shows as the session's error rather than failing the caller); with `give_back` the device is handed back to
    it when the session ends. `on_image()` runs in the worker thread after every published image (the Blender
    layer asks for a redraw there)."""

    def __init__(self, device, settings, on_image=None, give_back=None, name="clrt-viewport"):
        self._device_source = device
        self._give_back = give_back
        self._on_image = on_image
        self._cond = threading.Condition()
        self._stopping = False
        self._generation = 0  # counts updates; a render of an older generation stops at its next bounce
        self._geometry_generation = 0  # counts geometry updates; a BVH build of an older one stops
        self._pending_geometry = None  # SceneArrays waiting for a BVH build
        self._pending_shading = None  # SceneArrays waiting for a shading upload
        self._view = None
        self._settings = settings
        self._dirty = False
        self._image = None
        self._new_image = False
        self.device = None
        self.renderer = None
        self.error = None  # the message of the last failure, shown in the viewport; cleared by the next update
        self.phase = "waiting"
        # What the session did (tests, benchmarks); device_bytes: what the render under way holds on the device.
        # bvh_builds counts mesh BVHs built, tlas_builds scene BVHs assembled (a move builds only the latter).
        self.stats = {"bvh_builds": 0, "tlas_builds": 0, "shading_uploads": 0, "renders": 0, "images": 0,
                      "geometry_fallbacks": 0, "device_bytes": 0, "denoised_images": 0}
        self.denoise_note = None  # why viewport denoising is not done (no OIDN library), shown in the status
        self._denoise_library = None
        self._blas = BLASCache()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    # --- the UI thread's side ----------------------------------------------------------------------------------
    def update(self, action, scene=None):
        """Tell the session what changed: VIEW restarts; SHADING and GEOMETRY need the newly exported
        SceneArrays. Returns the generation whose images will show the change."""
        with self._cond:
            if action == NONE:
                return self._generation
            if action in (SHADING, GEOMETRY):
                if scene is None:
                    raise ValueError(f"a {ACTION_NAMES[action]} update needs the exported scene")
                if action == GEOMETRY or self._pending_geometry is not None or self.renderer is None:
                    # The newest export holds everything: it replaces whatever was waiting.
                    self._pending_geometry, self._pending_shading = scene, None
                    self._geometry_generation += 1
                else:
                    self._pending_shading = scene
            return self._touch()

    def set_view(self, view):
        """The view the viewport shows now; a view equal to the current one changes nothing."""
        with self._cond:
            if view.same_as(self._view):
                return self._generation
            self._view = view
            return self._touch()

    def set_settings(self, settings):
        with self._cond:
            if settings.same_as(self._settings):
                return self._generation
            self._settings = settings
            return self._touch()

    def _touch(self):
        self._generation += 1
        self._dirty = True
        self.error = None
        self._cond.notify_all()
        return self._generation

    def latest_image(self):
        """The newest DisplayImage (None before the first one)."""
        with self._cond:
            self._new_image = False
            return self._image

    @property
    def has_new_image(self):
        return self._new_image

    @property
    def generation(self):
        return self._generation

    @property
    def running(self):
        return self._thread.is_alive()

    def status(self):
        """A line for the viewport's status text."""
        if self.error:
            return f"CLRT error: {self.error.splitlines()[0]}"
        image = self._image
        note = ""
        if image is not None:
            note = " | Denoised" if image.denoised else (" | Not denoised: OpenImageDenoise not found"
                                                         if self.denoise_note else "")
        if self.phase == "sampling" and image is not None:
            name = self.device.name if self.device is not None else ""
            return f"Sample {image.samples}/{image.target_samples} | {name}{note}"
        if self.phase == "done":
            return "Done" + note
        since = getattr(self.device, "compiling_since", None) if self.device is not None else None
        if since is not None:  # a compile from source (the first view of these features on the device): counting
            return f"Compiling kernels for {self.device.name}: {int(time.perf_counter() - since)} s"
        return {"waiting": "Waiting for the scene", "device": "Opening the OpenCL device",
                "bvh": "Building BVH", "upload": "Uploading the scene", "done": "Done",
                "sampling": "Rendering"}.get(self.phase, self.phase)

    def wait_for(self, predicate, timeout):
        """Wait (tests, benchmarks) until predicate(session) holds; False on timeout."""
        end = time.monotonic() + timeout
        while not predicate(self):
            if time.monotonic() >= end:
                return False
            time.sleep(0.002)
        return True

    def stop(self, timeout=10.0):
        """Stop at once: the render ends after its current bounce, a BVH build at its next level, and the device
        buffers go. True when the thread has ended within `timeout` seconds."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)
        return not self._thread.is_alive()

    # --- the worker thread ---------------------------------------------------------------------------------------
    def _run(self):
        try:
            while True:
                with self._cond:
                    while not self._stopping and not self._dirty:
                        self._cond.wait()
                    if self._stopping:
                        return
                    self._dirty = False
                    job = (self._generation, self._geometry_generation, self._pending_geometry,
                           self._pending_shading, self._view, self._settings)
                    self._pending_geometry = self._pending_shading = None
                try:
                    self._work(*job)
                except RenderCancelled:
                    pass
                except (DeviceError, KernelBuildError, SceneError, ValueError, MemoryError) as exc:
                    self._fail(str(exc) or type(exc).__name__)  # shown in the viewport; the next update retries
                except Exception as exc:  # a bug: keep Blender up and say what broke
                    traceback.print_exc()
                    self._fail(f"CLRT failed: {type(exc).__name__}: {exc}")
        finally:
            self.renderer = None  # every device buffer of the scene (the film and path slots were locals)
            device, self.device = self.device, None
            if device is not None and self._give_back is not None:
                self._give_back(device)
            self.phase = "stopped"

    def _fail(self, message):
        self.error = message
        self.phase = "error"
        self._notify()

    def _interrupted(self, generation):
        return self._stopping or self._generation != generation

    def _work(self, generation, geometry_generation, geometry, shading, view, settings):
        if self.device is None:
            self.phase = "device"
            source = self._device_source
            self.device = source() if callable(source) else source
        if geometry is not None:
            self._build(geometry, geometry_generation)
        elif shading is not None:
            self.phase = "upload"
            try:
                self.renderer.on_device.update_shading(shading)
                self.stats["shading_uploads"] += 1
            except ValueError:  # the triangles changed after all: the update was not shading only
                self.stats["geometry_fallbacks"] += 1
                self._build(shading, geometry_generation)
        if self.renderer is None or view is None or self._interrupted(generation):
            self.phase = "waiting" if not self._interrupted(generation) else self.phase
            return
        self._progressive(generation, view, settings)

    def _build(self, scene, geometry_generation):
        self.phase = "bvh"

        def progress(level, active):
            if self._stopping or self._geometry_generation != geometry_generation:
                raise RenderCancelled("viewport BVH build")

        scene = scene.normalized()
        # Each mesh's BVH stays in the session's cache: an object moved rebuilds only the top level, a mesh
        # edited only its own BVH (the others are found by content).
        self._blas.begin()
        bvh = build_scene_bvh(scene, blas_for=self._blas.source(progress))
        self._blas.finish()
        self.stats["bvh_builds"] += self._blas.built
        self.stats["tlas_builds"] += 1
        self.phase = "upload"
        self.renderer = None  # the old scene's buffers go before the new ones are allocated
        self.renderer = Renderer(scene, self.device, bvh=bvh)

    def _progressive(self, generation, view, settings):
        self.phase = "sampling"
        renderer = self.renderer
        # The view's camera replaces the exported one (the scene camera) in the uploaded scene's copy.
        renderer.on_device.scene.camera = view.camera
        wx0, wy0, wx1, wy1 = view.rendered_window()
        divisors = refinement_divisors(wx1 - wx0, wy1 - wy0, settings.pixel_size, settings.start_resolution)
        base = settings.render
        denoising = settings.denoising
        for level, divisor in enumerate(divisors):
            final = level == len(divisors) - 1
            # The denoiser's guides (albedo, normal of the first hit) come with the full-resolution level only.
            guides = tuple(denoising.guide_passes) if final and denoising is not None else ()
            width, height = level_size(view.width, view.height, divisor)
            # The render region in this level's pixels (rounded outwards), and where it lies in the region.
            # Integer arithmetic: a window covering the whole region must come out as the whole level exactly.
            window = (wx0 * width // view.width, wy0 * height // view.height,
                      min(-(-wx1 * width // view.width), width), min(-(-wy1 * height // view.height), height))
            placement = (window[0] / width, window[1] / height, window[2] / width, window[3] / height)
            whole = window == (0, 0, width, height)
            # Coarse levels take one sample with their own seed; the last accumulates with the render's seed, so
            # the finished viewport is the image a render of that view with these settings gives.
            level_settings = replace(base, width=width, height=height, region=None if whole else window,
                                     time_limit=0.0,
                                     max_slots=min(base.max_slots, self._slots()),
                                     max_wave_samples=1,  # every sample shows (core/sample_waves.py)
                                     passes=guides,  # the view shows Combined (and its denoiser's guides)
                                     samples=base.samples if final else 1,
                                     seed=base.seed if final else (base.seed + 7919 * (level + 1)) & 0x7FFFFFFF)

            def on_sample(done, total, film, divisor=divisor, final=final, placement=placement):
                if self._interrupted(generation):
                    return False
                pixels = film.read(COMBINED)
                clean = None
                if final and denoising is not None and done >= max(settings.denoise_start_sample, 1):
                    clean = self._denoise(pixels, film, denoising, generation)
                    if self._interrupted(generation):
                        return False
                self._publish(DisplayImage(pixels if clean is None else clean, done, base.samples if final else 1,
                                           divisor, final, generation, placement, denoised=clean is not None))
                return not self._interrupted(generation)

            self.stats["renders"] += 1
            self.stats["device_bytes"] = renderer.device_bytes(level_settings)
            renderer.render(level_settings, on_sample, should_stop=lambda: self._interrupted(generation))
            renderer.last_film = None
            if self._interrupted(generation):
                return
        self.phase = "done"

    def _denoise(self, pixels, film, denoising, generation):
        """The denoised image of one sample's film (OIDN, core/denoise.py), or None: no library (said once in
        the status), or an edit came meanwhile (the filter stops at its next tile)."""
        if self._denoise_library is None:
            if self.denoise_note is not None:
                return None
            try:
                self._denoise_library = denoise.find_library(denoising.library_folders)
            except denoise.DenoiseUnavailable as exc:
                self.denoise_note = str(exc)
                return None
        guides = {name: film.read(by_name(name)) for name in denoising.guide_passes}
        clean = denoise.denoise(pixels, guides.get(denoise.ALBEDO_PASS), guides.get(denoise.NORMAL_PASS), denoising,
                                library=self._denoise_library, cancelled=lambda: self._interrupted(generation))
        if clean is not None:
            self.stats["denoised_images"] += 1
        return clean

    def _slots(self):
        """Path slots per launch: an edit waits for the bounce under way, which on a CPU device takes about a
        second for a whole 1280x720 frame at once; CPU_SLOTS paths keep that wait near 0.1 s."""
        return CPU_SLOTS if getattr(self.device.info, "kind", "GPU") == "CPU" else GPU_SLOTS

    def _publish(self, image):
        with self._cond:
            self._image = image
            self._new_image = True
            self.stats["images"] += 1
        self._notify()

    def _notify(self):
        if self._on_image is not None:
            try:
                self._on_image()
            except Exception:  # a redraw request must never end the session
                pass
