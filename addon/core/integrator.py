"""The wavefront path tracer's host loop.

Fixed-size arrays hold one path per slot (one slot per pixel, up to `max_slots`; larger images render in
chunks of pixels). For every sample: generate camera rays, then per bounce intersect (closest hit) -> shade
(emission, one shadow ray, the next ray or the end of the path) -> occlusion of the shadow rays -> add the
unoccluded light; finally add each path's radiance to the film. The same intersect kernel serves camera and
bounce rays; validity flags mark the live slots.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from . import gpu_types as gt
from .bvh import build_bvh
from .device import get_device
from .film import Film
from .light_sampling import build_emitters, cumulative
from .materials import pack_materials
from .textures import pack_textures, triangle_tangents
from .pixel_filter import filter_table
from .rng import seed_states

LOCAL_SIZE = 64
# Device bytes per path slot: rays, hits, validity flags, path states, shadow rays, their flags, contributions
# and results, and the random state.
SLOT_BYTES = (2 * gt.RAY.itemsize + gt.HIT.itemsize + gt.PATH_STATE.itemsize + gt.SHADOW_SAMPLE.itemsize
              + 3 * 4 + 8)
STACK_ROUNDING = 8  # stack sizes are rounded up so that scenes of similar depth share one compiled program


class RenderCancelled(Exception):
    """Raised by a progress callback to stop a build; rendering stops through on_sample returning False."""


@dataclass
class RenderSettings:
    width: int = 640
    height: int = 480
    samples: int = 16
    seed: int = 0
    max_bounces: int = 8  # Blender's Max Bounces (Light Paths' Total): 0 is direct light only
    # Light Paths' per-kind limits, counted like max_bounces; None: only the total limits them.
    max_diffuse_bounces: int = None
    max_glossy_bounces: int = None
    max_transmission_bounces: int = None
    rr_start_bounce: int = 3
    filter_width: float = 1.5  # pixels (Blackman-Harris), Cycles' default
    # Light Paths' Clamping (Blender's per-channel values; a contribution is scaled down when its component sum
    # exceeds 3x the limit, as Cycles): light found at the first hit, and after one or more bounces. 0 = off.
    clamp_direct: float = 0.0
    clamp_indirect: float = 0.0
    transparent_film: bool = False
    pixel_aspect: tuple = (1.0, 1.0)
    time_limit: float = 0.0  # seconds, 0 = none
    max_slots: int = 1 << 21  # path slots on the device (SLOT_BYTES each)
    region: tuple = None  # (x0, y0, x1, y1): render only this window of the frame (top-left origin, end excluded)

    def validate(self):
        if self.width < 1 or self.height < 1:
            raise ValueError(f"image size must be at least 1x1, not {self.width}x{self.height}")
        if self.samples < 1:
            raise ValueError(f"samples must be at least 1, not {self.samples} (a film of no samples is black)")
        if self.max_bounces < 0 or min(self.lobe_bounce_limits()) < 0:
            raise ValueError("bounce limits must not be negative")
        if self.clamp_direct < 0 or self.clamp_indirect < 0:
            raise ValueError("clamp values must not be negative (0 turns clamping off)")
        x0, y0, x1, y1 = self.window()
        if not (0 <= x0 < x1 <= self.width and 0 <= y0 < y1 <= self.height):
            raise ValueError(f"render region {self.region} must be a non-empty window of {self.width}x{self.height}")

    def lobe_bounce_limits(self):
        """(diffuse, glossy, transmission) bounce limits; an unset one is the total."""
        return tuple(self.max_bounces if v is None else int(v) for v in
                     (self.max_diffuse_bounces, self.max_glossy_bounces, self.max_transmission_bounces))

    def window(self):
        """(x0, y0, x1, y1) of the rendered window: the region, or the whole frame."""
        return tuple(int(v) for v in self.region) if self.region is not None else (0, 0, self.width, self.height)


@dataclass
class RayStats:
    """Ray counts and kernel seconds per ray kind, filled only when the device profiles (benchmarks)."""
    rays: dict = field(default_factory=lambda: {"primary": 0, "diffuse": 0, "shadow": 0})
    seconds: dict = field(default_factory=lambda: {"primary": 0.0, "diffuse": 0.0, "shadow": 0.0})


def round_up(n, multiple):
    return ((int(n) + multiple - 1) // multiple) * multiple


def stack_size_for(bvh):
    return round_up(bvh.stack_size, STACK_ROUNDING)


def shading_records(scene, light_pick):
    """Per-triangle shading data (original order) for the shade kernel; `light_pick` is each triangle's chance
    of being picked by light sampling."""
    n = scene.triangle_count
    rec = np.zeros((n, 24), np.float32)
    rec[:, 0:3], rec[:, 4:7], rec[:, 8:11] = scene.normals[:, 0], scene.normals[:, 1], scene.normals[:, 2]
    rec.view(np.int32)[:, 3] = scene.material_ids
    t = scene.triangles
    ng = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    length = np.linalg.norm(ng, axis=1, keepdims=True)
    rec[:, 12:15] = np.where(length > 0, ng / np.where(length > 0, length, 1), 0)
    rec[:, 7] = 0.5 * length[:, 0]
    rec[:, 11] = light_pick
    rec[:, 16:20] = scene.uvs[:, :2].reshape(n, 4)
    rec[:, 20:22] = scene.uvs[:, 2]
    tangents = triangle_tangents(t, scene.uvs)  # the normal map's frame (kernels/material.cl, mapped_normal)
    rec[:, 22:24], rec[:, 15] = tangents[:, :2], tangents[:, 2]
    return rec.view(gt.TRIANGLE_SHADING).reshape(n)


def material_records(scene):
    """(Material records, Closure records) of a normalized scene (kernels/types.h); plain data, so editing a
    value rebuilds nothing."""
    return pack_materials(scene.material_closures(), scene.material_emission)


def world_distribution(scene):
    """(The environment's luminance importance-sampling table for kernels/environment.cl, (width, height)); for a
    constant world one unused float and (0, 0), so the kernel always gets a buffer and samples cosine-weighted."""
    if scene.world_texture < 0:
        return np.zeros(1, np.float32), (0, 0)
    from .environment import build_table
    return build_table(scene.textures[scene.world_texture], scene.world_color)


class SceneOnDevice:
    """A scene's BVH and shading data uploaded to one device, and the program built for its BVH depth."""

    def __init__(self, device, scene, bvh=None):
        self.device = device
        self.scene = scene.normalized()
        self.bvh = bvh if bvh is not None else build_bvh(self.scene.triangles)
        self.program = device.program({"BVH_STACK_SIZE": stack_size_for(self.bvh)})
        self.kernels = device.kernels(self.program)
        self.nodes = device.upload(self.bvh.nodes)
        self.triangles = device.upload(self.bvh.triangles)
        self._upload_shading()
        self.triangle_count = np.int32(self.bvh.triangles.shape[0])

    def update_shading(self, scene):
        """Replace everything but the geometry: materials, closures, textures, lights, world, per-triangle
        shading records (normals, UVs, material ids) and the light distribution, from a scene with the same
        triangles. Neither the BVH nor the program is rebuilt (an interactive material, light or world edit)."""
        scene = scene.normalized()
        if not np.array_equal(scene.triangles, self.scene.triangles):
            raise ValueError("update_shading needs the same triangles; build a new SceneOnDevice for new geometry")
        self.scene = scene
        self._upload_shading()

    def _upload_shading(self):
        device = self.device
        emitters, triangle_pick, self.world_pick = build_emitters(self.scene)
        self.emitter_count = emitters.shape[0]
        # The per-triangle records (normals, UVs, tangents, material ids, light pick) cost most of an upload on
        # big meshes; a material colour edit leaves them as they were, so they are only rebuilt when they change.
        inputs = (self.scene.normals, self.scene.uvs, self.scene.material_ids, triangle_pick)
        previous = getattr(self, "_shading_inputs", None)
        if previous is None or not all(np.array_equal(a, b) for a, b in zip(inputs, previous)):
            self.shading = device.upload(shading_records(self.scene, triangle_pick))
        self._shading_inputs = inputs
        materials, closures = material_records(self.scene)
        self.materials = device.upload(materials)
        self.closures = device.upload(closures)
        self.has_transparency = np.int32(bool((materials["closures"][:, 2] & gt.MATERIAL_MAY_BE_TRANSPARENT).any()))
        texture_info, texels = pack_textures(self.scene.textures)
        self.textures = device.upload(texture_info)
        self.texels = device.upload(texels)
        world_cdf, self.world_cdf_size = world_distribution(self.scene)
        self.world_cdf = device.upload(world_cdf)
        self.lights = device.upload(self.scene.lights)
        self.emitters = device.upload(emitters)
        self.emitter_cdf = device.upload(cumulative(emitters))

    @property
    def nbytes(self):
        return sum(b.size for b in self.buffers())

    def buffers(self):
        return (self.nodes, self.triangles, self.shading, self.materials, self.closures, self.textures, self.texels,
                self.lights, self.emitters, self.emitter_cdf, self.world_cdf)

    def alpha_args(self, seed):
        """The intersect kernels' trailing arguments: what stochastic transparency reads, and its seed."""
        return (self.shading, self.materials, self.closures, self.textures, self.texels, self.has_transparency,
                np.uint32(seed & 0xFFFFFFFF))


def _launch(device, kernel, count, *args):
    global_size = (round_up(max(count, 1), LOCAL_SIZE),)
    return kernel(device.queue, global_size, (LOCAL_SIZE,), *args)


class Renderer:
    """Renders one scene on one device; `render` may be called again with other settings."""

    def __init__(self, scene, device=None, bvh=None):
        self.device = device if device is not None and not isinstance(device, str) else get_device(device)
        self.on_device = scene if isinstance(scene, SceneOnDevice) else SceneOnDevice(self.device, scene, bvh)
        self.stats = RayStats()
        self.last_film = None

    def device_bytes(self, settings):
        """Device memory a render with these settings holds: scene, path slots and film."""
        x0, y0, x1, y1 = settings.window()
        pixels = (x1 - x0) * (y1 - y0)
        return self.on_device.nbytes + min(pixels, int(settings.max_slots)) * SLOT_BYTES + pixels * Film.BYTES_PER_PIXEL

    def render(self, settings, on_sample=None, should_stop=None):
        """Render and return the Film. `on_sample(done, total, film)` runs after each sample; returning False
        stops the render after that sample (the film keeps what was rendered). `should_stop()`, when given, is
        asked after every bounce (each check waits for the device), so a slow sample stops within one kernel
        launch; the film then keeps the finished samples plus the chunks of the interrupted one that were
        complete (Film.partial_pixels)."""
        settings.validate()
        dev, cl, sod = self.device, self.device.cl, self.on_device
        scene = sod.scene
        w, h = int(settings.width), int(settings.height)
        x0, y0, x1, y1 = settings.window()
        pixels = (x1 - x0) * (y1 - y0)
        slots = min(pixels, int(settings.max_slots))
        film = Film(dev, x1 - x0, y1 - y0)
        self.last_film = film

        params = np.zeros((), gt.RENDER_PARAMS)
        params["world"][:3] = scene.world_color
        params["world"][3] = sod.world_pick
        rotation = scene.world_rotation
        params["world_x"][:3], params["world_y"][:3], params["world_z"][:3] = rotation[0], rotation[1], rotation[2]
        params["world_map"] = (scene.world_texture, *sod.world_cdf_size, 0)
        params["max_lobe_bounces"][:3] = settings.lobe_bounce_limits()
        params["light_count"] = sod.emitter_count
        params["analytic_light_count"] = len(scene.lights)
        params["max_bounces"] = settings.max_bounces
        params["rr_start_bounce"] = settings.rr_start_bounce
        params["transparent_film"] = int(bool(settings.transparent_film))
        params["image_width"], params["image_height"] = w, h
        params["slot_count"] = slots
        params["region_x"], params["region_y"] = x0, y0
        params["region_width"], params["region_height"] = x1 - x0, y1 - y0
        params["filter_width"] = settings.filter_width
        params["clamp_direct"] = settings.clamp_direct
        params["clamp_indirect"] = settings.clamp_indirect
        params_buf = dev.empty(gt.RENDER_PARAMS.itemsize)
        camera = dev.upload(scene.camera.to_device(w, h, settings.pixel_aspect))
        filt = dev.upload(filter_table(settings.filter_width))
        rng = dev.upload(seed_states(slots, settings.seed), writable=True)
        rays = dev.empty(slots * gt.RAY.itemsize)
        hits = dev.empty(slots * gt.HIT.itemsize)
        active = dev.empty(slots * 4)
        paths = dev.empty(slots * gt.PATH_STATE.itemsize)
        shadow_rays = dev.empty(slots * gt.RAY.itemsize)
        shadow_active = dev.empty(slots * 4)
        shadow_samples = dev.empty(slots * gt.SHADOW_SAMPLE.itemsize)
        occluded = dev.empty(slots * 4)

        k = sod.kernels
        k_camera, k_closest, k_any = k["generate_camera_rays"], k["intersect_closest"], k["intersect_any"]
        k_shade, k_shadow, k_film = k["shade"], k["add_unoccluded_light"], k["accumulate_samples"]
        n_slots = np.int32(slots)
        start = time.perf_counter()
        for sample in range(settings.samples):
            for offset in range(0, pixels, slots):
                params["pixel_offset"] = offset
                cl.enqueue_copy(dev.queue, params_buf, params)
                _launch(dev, k_camera, slots, params_buf, camera, filt, rng, rays, active, paths)
                # Bounces 0 .. B shade and sample lights; one more ray per path looks for emission only.
                interrupted = False
                for bounce in range(settings.max_bounces + 2):
                    # Stochastic transparency draws fresh numbers for every launch (see traverse.cl).
                    alpha_seed = settings.seed * 0x9E3779B1 + ((sample * 4096 + offset // slots) * 64 + bounce) * 2
                    ev = _launch(dev, k_closest, slots, sod.nodes, sod.triangles, sod.triangle_count, rays, active,
                                 hits, n_slots, *sod.alpha_args(alpha_seed))
                    self._count(ev, active, "primary" if bounce == 0 else "diffuse", slots)
                    _launch(dev, k_shade, slots, params_buf, camera, rays, hits, sod.shading, sod.materials,
                            sod.closures, sod.textures, sod.texels, sod.lights, sod.emitters, sod.emitter_cdf,
                            sod.world_cdf, paths, active, rng, shadow_rays, shadow_active, shadow_samples,
                            film.albedo, film.normal, film.depth)
                    if bounce > settings.max_bounces:
                        break  # that last shade wrote no shadow rays
                    ev = _launch(dev, k_any, slots, sod.nodes, sod.triangles, sod.triangle_count, shadow_rays,
                                 shadow_active, occluded, n_slots, *sod.alpha_args(alpha_seed + 1))
                    self._count(ev, shadow_active, "shadow", slots)
                    _launch(dev, k_shadow, slots, params_buf, shadow_active, occluded, shadow_samples, paths)
                    if should_stop is not None:
                        dev.queue.finish()
                        if should_stop():
                            interrupted = True
                            break
                if interrupted:
                    film.partial_pixels = offset  # the chunks before this one hold one more sample
                    dev.queue.finish()
                    return film
                _launch(dev, k_film, slots, params_buf, paths, film.combined)
            film.samples = sample + 1
            keep_going = True
            if on_sample is not None:
                dev.queue.finish()
                keep_going = on_sample(sample + 1, settings.samples, film) is not False
            if settings.time_limit > 0 and time.perf_counter() - start >= settings.time_limit:
                keep_going = False
            if not keep_going:
                break
        dev.queue.finish()
        return film

    def _count(self, event, flags, kind, slots):
        """With a profiling queue, count the rays a kernel traced and the seconds it took."""
        if not self.device.profiling:
            return
        event.wait()
        self.stats.seconds[kind] += (event.profile.end - event.profile.start) * 1e-9
        live = np.empty(slots, np.int32)
        self.device.cl.enqueue_copy(self.device.queue, live, flags)
        self.stats.rays[kind] += int(np.count_nonzero(live))


def render(scene, width, height, samples, seed=0, device=None, on_sample=None, **settings):
    """Render a SceneArrays to an (H, W, 4) float32 scene-linear RGBA image (row 0 at the top)."""
    opts = RenderSettings(width=width, height=height, samples=samples, seed=seed, **settings)
    film = Renderer(scene, device).render(opts, on_sample)
    return film.read_combined()
