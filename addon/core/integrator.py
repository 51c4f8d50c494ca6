"""The wavefront path tracer's host loop.

Fixed-size arrays hold one path per slot (one slot per pixel, up to `max_slots`; larger images render in
chunks of pixels, smaller ones several samples per wave: core/sample_waves.py). For every wave: generate camera
rays, then per bounce intersect (closest hit) -> shade (emission, one shadow ray, the next ray or the end of the
path) -> the shadow rays, each adding its light to its path when unoccluded (one kernel); finally add each path's
radiance to the film. The same intersect kernel serves camera and bounce rays; validity flags mark the live slots
and the shadow rays. After the camera rays and after each shade the flagged slots are gathered into lists on the
device (kernels/work_list.cl): the intersect, shade and shadow launches serve the listed slots from their first
work items, so lanes without a path are contiguous at the end. A shade's gather looks only at the slots of the
list that shade served. Launches cover every slot, or on a CPU only the listed ones (core/launch_sizes.py).
"""

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from . import gpu_types as gt
from .scene_bvh import BVHOnDevice, SceneBVH, build_scene_bvh, flat_scene_bvh
from .device import get_device
from .adaptive import AdaptiveSampling
from .film import Film
from . import cryptomatte
from .passes import FILM_BUFFERS, held_buffers
from .kernel_interface import KernelArgs, slot_bytes
from .kernel_launch import enqueue, program_for, scene_bvh_moves
from .launch_sizes import LaunchSizes, exact_launch_sizes
from .light_sampling import build_light_sampling
from .materials import pack_materials
from .textures import pack_textures, triangle_tangents
from .pixel_filter import filter_table
from .header_constants import header_constants
from .render_params import ChunkParams, FrameLayout, render_params
from .wave_buffers import WaveBuffers

# Device bytes per path slot: the wave buffers of the interface table (core/kernel_interface.py), each at its
# size rule (rays, hits, path states, shadow rays and their contributions, the validity flags, the work lists, the
# sampler state and the first hit's passes until the film takes them).
SLOT_BYTES = slot_bytes()
# Stochastic transparency's seed per sample number (kernels/types.h): 4096 pixel chunks of 64 bounces, two
# launches (closest hit, shadow rays) each.
ALPHA_SEED_SAMPLE_STRIDE = gt.ALPHA_SEED_SAMPLE_STRIDE
# A scene with both light groups (light_sampling.LightSampling.split_groups) holds a second shadow ray per slot.
SPLIT_LIGHT_SLOT_BYTES = slot_bytes(split_light_groups=True) - SLOT_BYTES


# Sample indices wrap at 2^20 (kernels/sampler.cl: SAMPLER_DIMENSION_BITS of the state's w hold the dimension).
MAX_SAMPLE_NUMBERS = 1 << 20


@dataclass
class RenderSettings:
    width: int = 640
    height: int = 480
    samples: int = 16
    seed: int = 0
    # The first sample number: a render draws sample numbers sample_start .. sample_start + samples - 1, so parts
    # of one frame's samples (a render farm's split: core/film_parts.py) add up to the whole render.
    sample_start: int = 0
    max_bounces: int = 8  # Blender's Max Bounces (Light Paths' Total): 0 is direct light only
    # Light Paths' per-kind limits, counted like max_bounces; None: only the total limits them.
    max_diffuse_bounces: int = None
    max_glossy_bounces: int = None
    max_transmission_bounces: int = None
    # Light Paths > Volume: scatter events in participating media, counted like the per-kind limits (Cycles'
    # default 0: single scattering, the scatter point's light sample and one ray that only looks for emission).
    max_volume_bounces: int = 0
    rr_start_bounce: int = 2  # Russian roulette for rays after this many bounces, as Cycles (kernels/shade.cl)
    filter_width: float = 1.5  # pixels (Blackman-Harris), Cycles' default
    # Light Paths' Clamping (Blender's per-channel values; a contribution is scaled down when its component sum
    # exceeds 3x the limit, as Cycles): light found at the first hit, and after one or more bounces. 0 = off.
    clamp_direct: float = 0.0
    clamp_indirect: float = 0.0
    # Light Paths' Caustics, as Cycles: Filter Glossy blurs glossy lobes after blurry bounces (0 = off; Blender's
    # panel defaults to Cycles' 1.0, the core API to 0 so that a scene renders its exact light unless asked);
    # Reflective / Refractive Caustics off cut glossy reflection / refraction after a diffuse bounce.
    filter_glossy: float = 0.0
    caustics_reflective: bool = True
    caustics_refractive: bool = True
    transparent_film: bool = False
    # Film > Transparent Glass (with transparent_film), as Cycles: the world seen only through refractions with a
    # roughness up to transparent_roughness is transparent (alpha drops by the path's weight) instead of shown
    transparent_glass: bool = False
    transparent_roughness: float = 0.1
    pixel_aspect: tuple = (1.0, 1.0)
    time_limit: float = 0.0  # seconds, 0 = none
    max_slots: int = 1 << 21  # path slots on the device (SLOT_BYTES each)
    # Samples per wave of a small image (core/sample_waves.py): 0 = as many as the wave target fits; N caps them.
    max_wave_samples: int = 0
    region: tuple = None  # (x0, y0, x1, y1): render only this window of the frame (top-left origin, end excluded)
    # The passes the render's film holds (Blender's names; Combined always): the film and path-slot buffers of the
    # others are not allocated (core/passes.py held_buffers). None: every pass.
    passes: tuple = None
    # Adaptive sampling (core/adaptive.py), Cycles' Noise Threshold: off in the core API, so a render takes every
    # sample unless asked (Blender's panel defaults to Cycles' on, 0.01, 0). Threshold 0: automatic from the
    # samples; min samples 0: automatic from the threshold.
    use_adaptive_sampling: bool = False
    adaptive_threshold: float = 0.01
    adaptive_min_samples: int = 0

    def validate(self):
        if self.width < 1 or self.height < 1:
            raise ValueError(f"image size must be at least 1x1, not {self.width}x{self.height}")
        if self.samples < 1:
            raise ValueError(f"samples must be at least 1, not {self.samples} (a film of no samples is black)")
        if not 0 <= self.sample_start or self.sample_start + self.samples > MAX_SAMPLE_NUMBERS:
            raise ValueError(f"sample numbers {self.sample_start} .. {self.sample_start + self.samples - 1} must lie "
                             f"in 0 .. {MAX_SAMPLE_NUMBERS - 1} (the sampler's indices wrap there)")
        if self.max_bounces < 0 or min(self.lobe_bounce_limits()) < 0:
            raise ValueError("bounce limits must not be negative")
        if self.clamp_direct < 0 or self.clamp_indirect < 0:
            raise ValueError("clamp values must not be negative (0 turns clamping off)")
        if not self.filter_glossy >= 0:
            raise ValueError(f"filter_glossy must not be negative (0 turns it off), not {self.filter_glossy}")
        if not self.adaptive_threshold >= 0 or self.adaptive_min_samples < 0:
            raise ValueError("the adaptive threshold and min samples must not be negative (0: automatic)")
        x0, y0, x1, y1 = self.window()
        if not (0 <= x0 < x1 <= self.width and 0 <= y0 < y1 <= self.height):
            raise ValueError(f"render region {self.region} must be a non-empty window of {self.width}x{self.height}")

    def film_buffers(self):
        """The FILM_BUFFERS a render with these settings holds (core/passes.py held_buffers)."""
        return held_buffers(self.passes, self.adaptive() is not None)

    def adaptive(self):
        """The render's AdaptiveSampling (core/adaptive.py), None when it takes every sample."""
        return AdaptiveSampling.of(self)

    def sample_numbers(self):
        """The sample numbers this render draws, in order."""
        return range(self.sample_start, self.sample_start + self.samples)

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


def shading_records(scene, emissive_rank):
    """Per-triangle shading data (original order, object space) for the shade kernel; `emissive_rank` is each
    triangle's rank among its mesh's emissive triangles (-1: none; light_sampling.instance_emissive_triangles),
    which hit_shading (kernels/instance.cl) turns into the instance's entry of the light distribution."""
    n = scene.triangle_count
    rec = np.zeros((n, 24), np.float32)
    rec[:, 0:3], rec[:, 4:7], rec[:, 8:11] = scene.normals[:, 0], scene.normals[:, 1], scene.normals[:, 2]
    rec.view(np.int32)[:, 3] = scene.material_ids
    t = scene.triangles
    ng = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    length = np.linalg.norm(ng, axis=1, keepdims=True)
    rec[:, 12:15] = np.where(length > 0, ng / np.where(length > 0, length, 1), 0)
    rec[:, 7] = 0.5 * length[:, 0]
    rec.view(np.int32)[:, 11] = emissive_rank
    rec[:, 16:20] = scene.uvs[:, :2].reshape(n, 4)
    rec[:, 20:22] = scene.uvs[:, 2]
    tangents = triangle_tangents(t, scene.uvs)  # the normal map's frame (kernels/material.cl, mapped_normal)
    rec[:, 22:24], rec[:, 15] = tangents[:, :2], tangents[:, 2]
    return rec.view(gt.TRIANGLE_SHADING).reshape(n)


def material_records(scene):
    """(Material records, Closure records, shader program buffer) of a normalized scene (kernels/types.h); plain
    data, so editing a value or a node link rebuilds nothing."""
    return pack_materials(scene.material_closures(), scene.material_emission, scene.programs,
                          scene.material_pass_index)


def texture_space(triangles):
    """(centre, 1 / half-extent) of object-space triangles' box, as Blender's automatic texture space (a flat
    or empty axis gets half-extent 1, a tiny one 1e-5): Generated coordinates map the box to [0, 1]."""
    if len(triangles) == 0:
        return np.zeros(3), np.ones(3)
    pts = np.asarray(triangles, np.float64).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = (hi - lo) / 2.0
    half = np.where(half == 0.0, 1.0, np.maximum(half, 1e-5))
    return (lo + hi) / 2.0, 1.0 / half


def object_shading_records(scene, instance_order):
    """ObjectShading records (kernels/types.h) in Instance record order: each instance's mesh texture space
    (Generated coordinates), its Object Info colour and random number, and its object's pass index."""
    spaces = [texture_space(scene.triangles[first:first + count]) for first, count in scene.meshes]
    rec = np.zeros(max(len(instance_order), 1), gt.OBJECT_SHADING)
    for j, i in enumerate(instance_order):
        centre, inv = spaces[scene.instances["mesh"][i]]
        rec["texspace_center"][j, :3] = centre
        rec["texspace_center"][j, 3] = scene.instance_random[i]
        rec["texspace_inv_size"][j, :3] = inv
        rec["texspace_inv_size"][j, 3] = scene.instance_pass_index[i]
        rec["color"][j] = scene.instance_color[i]
    return rec


def cryptomatte_records(scene, instance_order):
    """(Cryptomatte (object id, asset id) float2 per instance in Instance record order, id float per material):
    the hashes of their names (core/cryptomatte.py), 0 where a name is None."""
    objects = cryptomatte.name_ids(scene.object_names)
    assets = cryptomatte.name_ids(scene.asset_names)
    per_instance = np.zeros((max(len(instance_order), 1), 2), np.float32)
    for j, i in enumerate(instance_order):
        per_instance[j] = objects[i], assets[i]
    materials = cryptomatte.name_ids(scene.material_names)
    return per_instance, materials if materials.size else np.zeros(1, np.float32)


def world_distribution(scene):
    """(The environment's luminance importance-sampling table for kernels/environment.cl, (width, height)); for a
    constant world one unused float and (0, 0), so the kernel always gets a buffer and samples cosine-weighted."""
    if scene.world_texture < 0:
        return np.zeros(1, np.float32), (0, 0)
    from .environment import build_table
    return build_table(scene.textures[scene.world_texture], scene.world_color)


def frame_slots(settings, device_kind=None):
    """(pixels, path slots, samples per wave) of a render with these settings on a device of this kind (None: the
    most slots any kind would take)."""
    layout = FrameLayout.of(settings, device_kind)
    return layout.pixels, layout.slots, layout.per_wave


def frame_bytes(settings, split_light_groups=True, device_kind=None):
    """Device bytes of a render's path slots and film (what a render holds beside its scene); a scene whose light
    groups are not split holds one shadow ray per slot (before the scene's lights are known: assume two)."""
    pixels, slots, _ = frame_slots(settings, device_kind)
    held = settings.film_buffers()
    per_slot = slot_bytes(first_hit={b.name for b in held}) + (SPLIT_LIGHT_SLOT_BYTES if split_light_groups else 0)
    adaptive = Film.ADAPTIVE_BYTES_PER_PIXEL if settings.adaptive() is not None else 0
    return slots * per_slot + pixels * (Film.bytes_per_pixel(held) + adaptive)


def largest_frame_buffer(settings, device_kind=None):
    """The largest single device buffer of a render's path slots and film."""
    pixels, slots, _ = frame_slots(settings, device_kind)
    return max(pixels * 16, slots * max(gt.RAY.itemsize, gt.PATH_STATE.itemsize))


def estimate_device_bytes(scene, settings):
    """(total, largest buffer) device bytes of a SceneArrays before anything is built: an upper bound of
    Renderer.device_bytes. Per triangle: packed BVH triangle, shading record, at most one BVH node, and (if every
    triangle emits) an emitter record and its CDF entry; then the textures (and a world map's importance table),
    materials, closures and lights, each buffer at least the 16 bytes OpenCL is given for an empty one. (Emitter
    entries count a CDF entry and two light-tree nodes each.)"""
    n = len(scene.triangles)
    per_tri = (gt.PACKED_TRIANGLE.itemsize, gt.TRIANGLE_SHADING.itemsize, gt.BVH_NODE.itemsize,
               gt.EMITTER.itemsize + 4 + 2 * gt.LIGHT_TREE_NODE.itemsize)
    corner_colors = 0 if getattr(scene, "corner_colors", None) is None else 48 * n  # three float4 per triangle
    channels = getattr(scene, "corner_attributes", None)
    attributes = 0 if channels is None else 48 * n * int(np.shape(channels)[0])  # the same, per named channel
    per_object = getattr(scene, "instance_attributes", None)
    attributes += 0 if per_object is None else 16 * int(np.prod(np.shape(per_object)[:2]))  # float4 per channel
    textures = scene.textures or []
    texels = sum(t.pixels.shape[0] * t.pixels.shape[1] for t in textures) * 16
    world_table = 0
    if scene.world_texture >= 0:
        from .environment import table_size
        w, h = table_size(textures[scene.world_texture])
        world_table = ((w + 1) * h + h + 1) * 4
    m = len(np.atleast_2d(np.asarray(scene.material_albedo)))  # the scene may not be normalized yet
    closures = m if scene.closures is None else sum(len(c) for c in scene.closures)
    # shader programs: their records and the buffer's leading SVM_END
    program_bytes = 16 * (1 + sum(p.records.shape[0] for p in [*(scene.programs or []), scene.world_program]
                                  if p is not None))
    small = program_bytes + (len(textures) + 1) * gt.TEXTURE_INFO.itemsize + m * gt.MATERIAL.itemsize + \
        closures * gt.CLOSURE.itemsize + len(scene.lights) * (gt.LIGHT.itemsize + gt.EMITTER.itemsize + 4 +
                                                             2 * gt.LIGHT_TREE_NODE.itemsize) + \
        gt.EMITTER.itemsize + 4 + 23 * 16  # the world's emitter entry; 23 buffers of at least 16 bytes
    # Per instance (a scene without instances is one): its record, at most two top-level nodes, its material
    # slots. An emissive mesh in many instances adds an emitter entry per instance and triangle; the exact check
    # after the upload counts those.
    instances = 1 if getattr(scene, "instances", None) is None else max(len(scene.instances), 1)
    slots = len(getattr(scene, "material_slots", None) if getattr(scene, "material_slots", None) is not None
                else ()) * 4
    per_instance = gt.INSTANCE.itemsize + 2 * gt.BVH_NODE.itemsize + gt.OBJECT_SHADING.itemsize
    if getattr(scene, "instance_motion", None) is not None:  # a moving instance's motion record (core/motion.py)
        per_instance += 8 * 16
    largest = max(n * max(per_tri), corner_colors, attributes, texels, world_table, instances * per_instance,
                  largest_frame_buffer(settings))
    return (n * sum(per_tri) + corner_colors + attributes + texels + world_table + small +
            instances * per_instance + slots + frame_bytes(settings), largest)


class SceneOnDevice:
    """A scene's two-level BVH and shading data uploaded to one device, and the program built for its BVH depths.
    `bvh` may be a prebuilt SceneBVH, or a flat BVH of a scene without instances; `blas_for` a BLAS source (a
    core.blas_cache.BLASCache's `get`)."""

    def __init__(self, device, scene, bvh=None, blas_for=None):
        self.device = device
        self.scene = scene.normalized()
        if isinstance(bvh, SceneBVH):
            self.scene_bvh = bvh
        elif bvh is not None:
            self.scene_bvh = flat_scene_bvh(self.scene, bvh)
        else:
            self.scene_bvh = build_scene_bvh(self.scene, blas_for=blas_for)
        self.bvh = BVHOnDevice(device, self.scene_bvh)
        self.kernel_program = None
        self._upload_shading()

    @property
    def moves(self):
        """Whether anything moves over the shutter (motion blur, core/motion.py): an instance or the camera."""
        cam = self.scene.camera.motion
        from .motion import moves
        return scene_bvh_moves(self.scene_bvh) or (cam is not None and moves(cam[0], cam[1]))

    def update_shading(self, scene):
        """Replace everything but the geometry: materials, closures, textures, lights, world, per-triangle
        shading records (normals, UVs, material ids), the instances' material slots and the light distribution,
        from a scene with the same meshes and instances. Neither a BVH nor the program is rebuilt (an interactive
        material, light or world edit)."""
        scene = scene.normalized()
        if not (np.array_equal(scene.triangles, self.scene.triangles) and
                np.array_equal(scene.meshes, self.scene.meshes) and
                np.array_equal(scene.instances["mesh"], self.scene.instances["mesh"]) and
                np.array_equal(scene.instances["matrix"], self.scene.instances["matrix"])):
            raise ValueError("update_shading needs the same meshes and instances; build a new SceneOnDevice for "
                             "new geometry")
        self.scene = scene
        self._upload_shading()  # a shader program added or removed switches the kernel program (_choose_program)

    def _choose_program(self):
        """The kernel program for this scene: with the shader interpreter only where a material or the world has
        a shader program (kernels/types.h CLRT_FEATURE_SVM), built or taken from the caches by Device.program."""
        programs = self.scene.programs
        uses = self.scene.world_program is not None or (programs is not None and any(p is not None for p in programs))
        self.has_volumes = self.scene.has_volumes
        self.notes = []  # what the device leaves out of this scene's build (the render report's warnings)
        self.kernel_program = program_for(self.device, self.scene_bvh, shader_programs=uses, motion=self.moves,
                                          volumes=self.has_volumes, subsurface=self.scene.has_subsurface,
                                          sheen=self.scene.has_sheen, coat_normal=self.scene.has_coat_normal,
                                          thin_film=self.scene.has_thin_film, notes=self.notes)
        self.kernels = self.device.kernels(self.kernel_program)

    def _upload_shading(self):
        device = self.device
        self._choose_program()
        sampling = build_light_sampling(self.scene)
        emitters = sampling.emitters
        records = self.scene_bvh.instances.copy()
        records["info"][:, 3] = sampling.first_emitter[self.scene_bvh.instance_order]
        self.bvh.set_instances(device, records)
        self.emitter_count = emitters.shape[0]
        cdf = sampling.distant_cdf
        # The world's probability within the distant group, as the kernel reads it off the CDF (float32).
        self.world_pick = float(cdf[-1] - cdf[-2]) if sampling.world_share > 0 else 0.0
        self.distant_importance = sampling.distant_importance
        self.distant_cone = sampling.distant_cone
        self.light_tree_nodes = sampling.tree.shape[0]
        self.split_light_groups = sampling.split_groups
        # The per-triangle records (normals, UVs, tangents, material ids, emissive ranks) cost most of an upload on
        # big meshes; a material colour edit leaves them as they were, so they are only rebuilt when they change.
        inputs = (self.scene.normals, self.scene.uvs, self.scene.material_ids, sampling.emissive_rank)
        previous = getattr(self, "_shading_inputs", None)
        if previous is None or not all(np.array_equal(a, b) for a, b in zip(inputs, previous)):
            self.shading = device.upload(shading_records(self.scene, sampling.emissive_rank))
        self._shading_inputs = inputs
        # Color Attribute's corner colours (kernels/shade.cl): one float4 per triangle corner, or a placeholder
        # record the kernel never reads (corner_color_triangles 0)
        colors = self.scene.corner_colors
        self.corner_color_triangles = 0 if colors is None else int(colors.shape[0])
        self.corner_colors = device.upload(np.zeros((1, 4), np.float32) if not self.corner_color_triangles else
                                           np.ascontiguousarray(colors.reshape(-1, 4), np.float32))
        # Named attribute channels (kernels/svm.cl svm_attribute): channel after channel, three float4 per triangle;
        # without any, a placeholder the kernel never reads (attribute_triangles 0)
        channels = self.scene.corner_attributes
        self.attribute_triangles = 0 if channels is None or not channels.shape[0] else int(channels.shape[1])
        self.corner_attributes = device.upload(np.zeros((1, 4), np.float32) if not self.attribute_triangles else
                                               np.ascontiguousarray(channels.reshape(-1, 4), np.float32))
        # Object and Instancer attributes: per instance, in Instance record order as ObjectShading, its channels
        per_object = self.scene.instance_attributes
        self.instance_attribute_channels = 0 if per_object is None else int(per_object.shape[1])
        rows = np.zeros((0, 4), np.float32) if not self.instance_attribute_channels else \
            np.ascontiguousarray(per_object[self.scene_bvh.instance_order].reshape(-1, 4), np.float32)
        self.instance_attributes = device.upload(rows if rows.size else np.zeros((1, 4), np.float32))
        self.material_slots = device.upload(self.scene.material_slots if self.scene.material_slots.size
                                            else np.zeros(1, np.int32))
        materials, closures, program = material_records(self.scene)
        materials["info"][:, 1] = self.scene.material_volume_flags()  # MATERIAL_VOLUME* (kernels/types.h)
        self.world_program = (-1, -1)  # (first record, radiance register) of the world's program
        if self.scene.world_program is not None:
            self.world_program = (program.shape[0], self.scene.world_program.emission)
            program = np.concatenate([program, self.scene.world_program.records])
        self.materials = device.upload(materials)
        self.closures = device.upload(closures)
        self.program = device.upload(program)  # shader programs (kernels/svm_run.cl): data, never a rebuild
        self.program_records = int(program.shape[0])
        self.object_shading = device.upload(object_shading_records(self.scene, self.scene_bvh.instance_order))
        ids = cryptomatte_records(self.scene, self.scene_bvh.instance_order)
        self.cryptomatte_instance, self.cryptomatte_material = device.upload(ids[0]), device.upload(ids[1])
        self.has_transparency = np.int32(bool((materials["closures"][:, 2] & gt.MATERIAL_MAY_BE_TRANSPARENT).any()))
        texture_info, texels = pack_textures(self.scene.textures)
        self.textures = device.upload(texture_info)
        self.texels = device.upload(texels)
        world_cdf, self.world_cdf_size = world_distribution(self.scene)
        self.world_cdf = device.upload(world_cdf)
        self.lights = device.upload(self.scene.lights)
        self.emitters = device.upload(emitters)
        self.emitter_cdf = device.upload(cdf)
        # The homogeneous media (kernels/volume.cl): the world's, then one per material (zeros where none).
        self.volumes = device.upload(np.ascontiguousarray(self.scene.volume_records().reshape(-1, 4), np.float32))
        # A buffer even when there are no local emitters (kernels need one; light_tree_nodes 0 keeps it unread).
        self.light_tree = device.upload(sampling.tree if self.light_tree_nodes else np.zeros(1, gt.LIGHT_TREE_NODE))

    @property
    def nbytes(self):
        return sum(b.size for b in self.buffers())

    def buffers(self):
        return (*self.bvh.buffers(), self.shading, self.material_slots, self.materials, self.closures,
                self.program, self.object_shading, self.textures, self.texels, self.corner_colors,
                self.corner_attributes, self.instance_attributes, self.lights, self.emitters, self.emitter_cdf,
                self.light_tree, self.world_cdf, self.cryptomatte_instance, self.cryptomatte_material, self.volumes)

    def memory(self):
        """Device bytes of the geometry, split the way it scales: per unique triangle (BLAS nodes, packed
        triangles, shading records) and per instance (TLAS nodes, Instance records, emitter entries); the
        attribute buffers (attribute_bytes) apart, as they depend on what the materials read."""
        sb = self.scene_bvh
        per_triangle_bytes = self.bvh.nodes.size + self.bvh.triangles.size + self.shading.size
        per_instance_bytes = self.bvh.tlas.size + self.bvh.instances.size
        triangles = max(int(sb.triangles.shape[0]), 1)
        instances = max(sb.instance_count, 1)
        return {"triangles": int(sb.triangles.shape[0]), "instances": sb.instance_count,
                "instanced_triangles": int(sum(int(self.scene.meshes[m, 1]) for m in
                                               self.scene.instances["mesh"][sb.instance_order])),
                "bytes_per_triangle": per_triangle_bytes / triangles, "bytes_per_instance": per_instance_bytes /
                instances, "geometry_bytes": per_triangle_bytes + per_instance_bytes,
                "attribute_bytes": self.attribute_bytes, "total_bytes": self.nbytes}

    @property
    def attribute_bytes(self):
        """Device bytes of the corner colours and the named attribute channels (per corner and per instance); the
        placeholders of a scene without them count 0."""
        return sum(buf.size for buf, used in ((self.corner_colors, self.corner_color_triangles),
                                              (self.corner_attributes, self.attribute_triangles),
                                              (self.instance_attributes, self.instance_attribute_channels)) if used)

    def scene_args(self):
        """The scene group's arguments by name (core/kernel_interface.py SCENE_PARAMS)."""
        return {**self.bvh.scene_args, "shading": self.shading, "material_slots": self.material_slots,
                "materials": self.materials, "closures": self.closures, "programs": self.program,
                "objects": self.object_shading, "textures": self.textures, "texels": self.texels,
                "corner_colors": self.corner_colors, "corner_attributes": self.corner_attributes,
                "instance_attributes": self.instance_attributes, "lights": self.lights, "emitters": self.emitters,
                "emitter_cdf": self.emitter_cdf, "light_tree": self.light_tree, "world_cdf": self.world_cdf,
                "volumes": self.volumes, "has_transparency": self.has_transparency,
                "cryptomatte_instance": self.cryptomatte_instance, "cryptomatte_material": self.cryptomatte_material}


class Renderer:
    """Renders one scene on one device; `render` may be called again with other settings."""

    def __init__(self, scene, device=None, bvh=None, blas_for=None):
        self.device = device if device is not None and not isinstance(device, str) else get_device(device)
        self.on_device = scene if isinstance(scene, SceneOnDevice) else \
            SceneOnDevice(self.device, scene, bvh, blas_for=blas_for)
        self.stats = RayStats()
        self.last_film = None

    def device_bytes(self, settings):
        """Device memory a render with these settings holds: scene, path slots and film."""
        return self.on_device.nbytes + frame_bytes(settings, self.on_device.split_light_groups,
                                                   self.device.info.kind)

    def render(self, settings, on_sample=None, should_stop=None, samples=None):
        """Render and return the Film. `on_sample(done, total, film)` runs after each wave (one sample, or several
        of a small image: core/sample_waves.py); returning False stops the render there (the film keeps what was
        rendered). `should_stop()`, when given, is asked after every bounce (each check waits for the bounce
        before to finish, while the current one stays queued), so a slow sample stops within about two bounces;
        the film then keeps the finished samples plus the chunks of the interrupted one that were complete
        (Film.partial_pixels).

        `samples`: which sample numbers of the frame to render (any iterable, read a wave's worth at a time;
        default settings.sample_numbers(): sample_start .. sample_start + samples - 1). A sample's noise depends only on the seed, its number and the pixel, so
        devices that render disjoint sample numbers of one frame add up to the image one device makes."""
        settings.validate()
        layout = FrameLayout.of(settings, self.device.info.kind)
        adaptive = settings.adaptive()
        film = self.last_film = Film(self.device, layout.width, layout.height, settings.film_buffers(),
                                     adaptive is not None)
        film.sample_limit = settings.samples if adaptive is not None else None
        front = Wavefront(self, settings, layout, film)
        start = time.perf_counter()
        done = 0
        # With adaptive sampling a wave ends where a convergence check comes (core/adaptive.py)
        next_stop = None if adaptive is None else adaptive.next_check
        for wave in sample_waves(settings.sample_numbers() if samples is None else samples, layout.per_wave,
                                 next_stop):
            front.begin_wave(wave)
            for offset in layout.chunks():
                front.begin_chunk(offset, wave)
                front.camera_rays()
                stop = StopCheck(should_stop)
                # Bounces 0 .. B shade and sample lights; one more ray per path looks for emission only.
                # A scene with volumes adds rounds for the volume boundaries rays pass (they are no bounce).
                extra = min(header_constants()["VOLUME_MAX_CROSSINGS"], 62 - settings.max_bounces) if self.on_device.has_volumes else 0
                for bounce in range(settings.max_bounces + 2 + extra):
                    live_paths = front.begin_bounce(bounce)
                    if live_paths == 0:
                        break  # every path of this chunk has ended: the bounces left would find no work
                    front.intersect(bounce, live_paths)
                    front.shade(bounce, live_paths)
                    if bounce > settings.max_bounces + extra:
                        break  # that last shade wrote no shadow rays
                    front.gather_after_shade(live_paths)  # this bounce's shadow rays, the paths that go on
                    if stop.after(front.trace_shadow_rays(bounce, live_paths)):
                        film.partial_pixels = offset  # the chunks before this one hold one more sample
                        self.device.queue.finish()
                        return film
                front.accumulate()
            done += len(wave)
            film.samples = done
            converged = adaptive is not None and adaptive.checks_after(done) and front.converge() == 0
            if not self._keep_going(on_sample, done, settings, film, front, start) or converged:
                break  # stopped, or adaptive sampling: every pixel has converged
        self.device.queue.finish()
        return film

    def _keep_going(self, on_sample, done, settings, film, front, start):
        """After a wave: whether to render the next (on_sample's answer, the time limit)."""
        keep_going = True
        if on_sample is not None:
            self.device.queue.finish()
            front.uploads.clear()
            keep_going = on_sample(done, settings.samples, film) is not False
        if settings.time_limit > 0 and time.perf_counter() - start >= settings.time_limit:
            keep_going = False
        return keep_going

    def _count(self, event, count, kind):
        """With a profiling queue, count the rays a kernel traced (the length of its work list, read before any
        later launch is queued) and the seconds it took."""
        if not self.device.profiling:
            return
        event.wait()
        self.stats.seconds[kind] += (event.profile.end - event.profile.start) * 1e-9
        rays = np.empty(1, np.int32)
        self.device.cl.enqueue_copy(self.device.queue, rays, count)
        self.stats.rays[kind] += int(rays[0])


def sample_waves(numbers, per_wave, next_stop=None):
    """The sample numbers in waves: the first wave one sample, each next one twice as many, up to per_wave
    (core/sample_waves.py). `next_stop(done)`, when given, is the sample count after `done` at which a wave must
    end (adaptive sampling's next convergence check)."""
    numbers = iter(numbers)
    length, done = 1, 0
    while True:
        take = length if next_stop is None else max(1, min(length, next_stop(done) - done))
        wave = list(itertools.islice(numbers, take))
        if not wave:
            return
        yield wave
        done += len(wave)
        length = min(per_wave, 2 * length)


class StopCheck:
    """should_stop, asked after each bounce once the bounce before has finished (so the current one stays queued
    and the device does not idle while the host looks at the stop flag)."""

    def __init__(self, should_stop):
        self.should_stop, self.previous = should_stop, None

    def after(self, event):
        if self.should_stop is None:
            return False
        if self.previous is not None:
            self.previous.wait()
        self.previous = event
        return bool(self.should_stop())


class Wavefront:
    """One render's stages (the kernels of the wavefront, bound by name to the scene's, the path slots' and the
    film's buffers) and what they share between launches: the live list served last and the launch sizes.

    Each kernel's buffers are set at every wave and what varies per chunk at every chunk (by name, from
    core/kernel_interface.py's table); a bounce changes only the intersect kernels' alpha seeds, the work lists
    and, after the camera rays, the closest-hit kernel's ray mask (setting all 130 arguments costs about 1.2 ms of
    host time on PoCL, ~8 us each)."""

    KERNELS = ("generate_camera_rays", "gather_work_lists", "intersect_closest", "shade", "trace_shadow_rays",
               "trace_ao_rays", "accumulate_samples", "adaptive_check", "adaptive_filter")

    def __init__(self, renderer, settings, layout, film):
        dev, sod = renderer.device, renderer.on_device
        self.device, self.layout, self.count, self.film = dev, layout, renderer._count, film
        self.params = ChunkParams(dev, render_params(settings, sod, layout))
        self.buffers = WaveBuffers(dev, layout.slots, layout.per_wave, sod.split_light_groups,
                                   {b.name for b in film.held})
        self.seed = settings.seed
        # rays carry a time in the shutter where anything moves (motion blur: core/motion.py)
        self.camera = dev.upload(sod.scene.camera.to_device(int(settings.width), int(settings.height),
                                                            settings.pixel_aspect, ray_times=sod.moves))
        self.filter_table = dev.upload(sod.scene.camera.frame_tables(filter_table(settings.filter_width)))
        self.args = {**sod.scene_args(), **self.buffers.args, "camera": self.camera,
                     "filter_table": self.filter_table, "slot_count": layout.slots,
                     **{b.kernel_param: getattr(film, b.name) for b in FILM_BUFFERS},
                     "adaptive_aux": film.adaptive_aux, "adaptive_mask": film.adaptive_mask,
                     "unconverged_count": film.unconverged_count,
                     "sample_slots": layout.sample_slots,
                     # the sampler's seed (kernels/sampler.cl): the camera kernel begins every sample with it
                     "sampler_seed": (settings.seed * 0x9E3779B1 + 0x7F4A7C15) & 0xFFFFFFFF}
        self.kernels = {name: KernelArgs(sod.kernels[name], name) for name in self.KERNELS}
        # the Ambient Occlusion pass's rays: traced after the shade that makes them (first hits), which is the
        # camera rays' shade, or in a scene with volumes any round's (a boundary pass is no bounce)
        self.traces_ao = any(b.name == "ao" for b in film.held)
        self.ao_every_round = sod.has_volumes
        self.uploads = []  # the waves' sample-number copies, kept until the queue has run them

    def begin_wave(self, wave):
        """The wave's sample numbers into wave_samples (kernels/camera.cl, traverse.cl alpha_test), and every
        kernel's buffers by name: set again at each wave, since kernels are shared by the renders of one program
        and on_sample, between waves, may render something else."""
        self.wave = wave
        numbers = np.asarray([n & 0xFFFFFFFF for n in wave], np.uint32)
        self.uploads.append(self.device.cl.enqueue_copy(self.device.queue, self.buffers.wave_samples, numbers,
                                                        is_blocking=False))
        for kernel in self.kernels.values():
            kernel.set_from(self.args)

    def begin_chunk(self, offset, wave):
        """What changes per chunk of pixels (from `offset`): the parameter record of this chunk and wave length,
        the camera rays' ray mask and work lists, and the chunk's stochastic-transparency seed."""
        k, live = self.kernels, self.buffers.live
        self.alpha_seed_base = (self.seed * 0x9E3779B1 + wave[0] * ALPHA_SEED_SAMPLE_STRIDE
                                + (offset // self.layout.slots) * 64 * 2)
        params = self.params.buffer(offset, self.layout.sample_slots * len(wave))
        for kernel in k.values():
            kernel.set_from({"params": params})  # the kernels that take it (core/kernel_interface.py)
        k["intersect_closest"].set(work_list=live[0], work_count=self.buffers.live_count[0],
                                   ray_mask=gt.INSTANCE_VISIBLE_CAMERA, alpha_seed=self.alpha_seed_base)
        k["shade"].set(work_list=live[0], work_count=self.buffers.live_count[0])
        k["trace_ao_rays"].set(work_list=live[0], work_count=self.buffers.live_count[0],
                               alpha_seed=self.alpha_seed_base + 1)
        k["trace_shadow_rays"].set(work_list=self.buffers.shadow_list, work_count=self.buffers.shadow_count,
                                   alpha_seed=self.alpha_seed_base + 1)
        k["gather_work_lists"].set(from_list=0, served=live[1], served_count=self.buffers.live_count[1],
                                   live=live[0], live_count=self.buffers.live_count[0])
        for kernel in k.values():
            kernel.check()

    def camera_rays(self):
        """A camera ray per slot, then the first live list; the launch sizes follow it (core/launch_sizes.py)."""
        enqueue(self.device, self.kernels["generate_camera_rays"].kernel, self.layout.slots)
        self.served = self.gather_work_lists()
        # Every slot (the lists' lengths stay on the device), or on a CPU the lists' lengths
        self.sizes = LaunchSizes(self.device, self.buffers.live_count, self.layout.slots,
                                 exact_launch_sizes(self.device), self.served)

    def begin_bounce(self, bounce):
        """The bounce's work lists and seeds; returns how many work items its launches get (0: no path left)."""
        k, served = self.kernels, self.served
        if bounce > 0:
            k["intersect_closest"].set(alpha_seed=self.alpha_seed_base + bounce * 2)
            for name in ("intersect_closest", "shade", "trace_ao_rays"):
                k[name].set(work_list=self.buffers.live[served], work_count=self.buffers.live_count[served])
            k["trace_ao_rays"].set(alpha_seed=self.alpha_seed_base + bounce * 2 + 1)
        if bounce == 1:
            k["intersect_closest"].set(ray_mask=gt.INSTANCE_VISIBLE_BOUNCE)
        return self.sizes.live()

    def intersect(self, bounce, live_paths):
        ev = enqueue(self.device, self.kernels["intersect_closest"].kernel, live_paths)
        self.count(ev, self.buffers.live_count[self.served], "primary" if bounce == 0 else "diffuse")

    def shade(self, bounce, live_paths):
        enqueue(self.device, self.kernels["shade"].kernel, live_paths)
        if self.traces_ao and (bounce == 0 or self.ao_every_round):  # the AO rays of the first hits just shaded
            enqueue(self.device, self.kernels["trace_ao_rays"].kernel, live_paths)

    def gather_after_shade(self, live_paths):
        """The shadow rays and the paths that go on, from the slots the shade served."""
        self.served = self.gather_work_lists(self.served, live_paths)
        self.sizes.listed(self.served)

    def trace_shadow_rays(self, bounce, live_paths):
        """The bounce's shadow rays, each adding its light where unoccluded; returns the launch's event."""
        k = self.kernels["trace_shadow_rays"]
        if bounce > 0:
            k.set(alpha_seed=self.alpha_seed_base + bounce * 2 + 1)
        ev = enqueue(self.device, k.kernel, live_paths)  # at most one list entry per path shaded
        self.count(ev, self.buffers.shadow_count, "shadow")
        return ev

    def accumulate(self):
        enqueue(self.device, self.kernels["accumulate_samples"].kernel, self.layout.sample_slots)

    def converge(self):
        """Adaptive sampling's convergence check over the film (kernels/film.cl adaptive_check, adaptive_filter:
        core/adaptive.py); returns how many pixels still take samples (one blocking read per check)."""
        dev, film = self.device, self.film
        pixels = self.layout.pixels
        dev.cl.enqueue_fill_buffer(dev.queue, film.unconverged_count, np.int32(0), 0, 4)
        for name in ("adaptive_check", "adaptive_filter"):
            enqueue(dev, self.kernels[name].kernel, pixels)
        left = np.empty(1, np.int32)
        dev.cl.enqueue_copy(dev.queue, left, film.unconverged_count)
        return int(left[0])

    def gather_work_lists(self, served=None, served_paths=None):
        """List the flagged slots into a live list: the live paths for the next intersect and shade, the shadow
        rays for the next shadow launch. After the camera rays (`served` None) every slot is looked at and list 0
        written; after a shade only the slots of live list `served` (its launches had `served_paths` work
        items), and the other list written. The counts are zeroed on the device: the host never waits for them.
        Returns the index of the list written."""
        b, dev = self.buffers, self.device
        written = 0 if served is None else 1 - served
        for count in (b.live_count[written], b.shadow_count):
            dev.cl.enqueue_fill_buffer(dev.queue, count, np.int32(0), 0, 4)
        gather = self.kernels["gather_work_lists"]
        gather.set(from_list=served is not None, served=b.live[1 - written], served_count=b.live_count[1 - written],
                   live=b.live[written], live_count=b.live_count[written])
        enqueue(dev, gather.kernel, self.layout.slots if served is None else served_paths)
        return written


def render(scene, width, height, samples, seed=0, device=None, on_sample=None, **settings):
    """Render a SceneArrays to an (H, W, 4) float32 scene-linear RGBA image (row 0 at the top)."""
    opts = RenderSettings(width=width, height=height, samples=samples, seed=seed, **settings)
    film = Renderer(scene, device).render(opts, on_sample)
    return film.read_combined()
