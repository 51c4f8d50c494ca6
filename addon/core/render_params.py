"""What the kernels read of a render's settings and its scene: the frame's layout in path slots and the
RenderParams record (kernels/types.h), built in one place from RenderSettings and a SceneOnDevice."""

from dataclasses import dataclass

import numpy as np

from . import gpu_types as gt
from .passes import MAX_AOVS, SAMPLE_COUNT_BUFFER, cryptomatte_slots, first_hit_mask, light_mask
from .sample_waves import wave_shape


@dataclass(frozen=True)
class FrameLayout:
    """The rendered window and how it maps onto path slots (core/sample_waves.py): one sample per wave renders
    chunks of `slots` pixels; several render the whole window at once, `sample_slots` (its pixels) per sample."""
    x0: int
    y0: int
    x1: int
    y1: int
    slots: int
    per_wave: int

    @classmethod
    def of(cls, settings, device_kind=None):
        x0, y0, x1, y1 = settings.window()
        slots, per_wave = wave_shape((x1 - x0) * (y1 - y0), settings.samples, settings.max_slots, device_kind,
                                     settings.max_wave_samples)
        return cls(x0, y0, x1, y1, slots, per_wave)

    @property
    def width(self):
        return self.x1 - self.x0

    @property
    def height(self):
        return self.y1 - self.y0

    @property
    def pixels(self):
        return self.width * self.height

    @property
    def sample_slots(self):
        return self.slots // self.per_wave

    def chunks(self):
        """The first pixel of each chunk of a wave (one chunk when a wave holds several samples)."""
        return range(0, self.pixels, self.slots)


def filter_glossy_constant(filter_glossy):
    """The kernel's Filter Glossy constant, as Cycles computes it (scene/integrator.cpp): 1 / value in float32, and
    0 (Cycles: FLT_MAX) for off."""
    value = np.float32(filter_glossy)
    return np.float32(1.0) / value if value > 0 else np.float32(0.0)


def render_params(settings, on_device, layout):
    """The RenderParams record of a render, but for the fields each chunk sets (pixel_offset, wave_slots:
    ChunkParams)."""
    scene = on_device.scene
    params = np.zeros((), gt.RENDER_PARAMS)
    # the world and the light distribution (SceneOnDevice)
    params["world"][:3] = scene.world_color
    params["world"][3] = on_device.world_pick
    rotation = scene.world_rotation
    params["world_x"][:3], params["world_y"][:3], params["world_z"][:3] = rotation[0], rotation[1], rotation[2]
    params["world_map"] = (scene.world_texture, *on_device.world_cdf_size, 0)
    params["world_program"][:2] = on_device.world_program
    params["emitter_count"] = on_device.emitter_count
    params["analytic_light_count"] = len(scene.lights)
    params["distant_importance"] = on_device.distant_importance
    params["distant_cone"] = on_device.distant_cone
    params["light_tree_nodes"] = on_device.light_tree_nodes
    params["split_light_groups"] = int(on_device.split_light_groups)
    # the first-hit buffers the render holds (the passes asked for: settings.passes)
    held = settings.film_buffers()
    params["first_hit_passes"] = first_hit_mask(held)
    params["light_passes"] = light_mask(held)  # and the light passes' (the same way)
    (params["cryptomatte_object_slots"], params["cryptomatte_material_slots"],
     params["cryptomatte_asset_slots"]) = cryptomatte_slots(held)  # the Cryptomatte tables' sizes
    # adaptive sampling (core/adaptive.py): the scaled threshold (0: off), and whether the film counts samples
    adaptive = settings.adaptive()
    params["adaptive_threshold"] = adaptive.threshold if adaptive is not None else 0.0
    params["count_samples"] = int(any(b.name == SAMPLE_COUNT_BUFFER for b in held))
    # World > Mist Pass (kernels/shade.cl mist_at)
    start, depth, falloff = scene.mist
    params["mist_start"], params["mist_falloff"] = start, falloff
    params["mist_inv_depth"] = 1.0 / depth if depth > 0 else 0.0
    params["ao_distance"] = scene.ao_distance  # World > Ambient Occlusion (the AO pass's rays, kernels/shade.cl)
    # Light Groups (core/lightgroups.py): how many group passes the render holds (0: shade splits nothing by
    # group), and the world's group
    params["lightgroups"] = sum(b.name.startswith("lightgroup_") for b in held)
    params["world_lightgroup"] = int(getattr(scene, "world_lightgroup", -1))
    params["aov_mask"] = sum(1 << k for k in range(MAX_AOVS) if any(b.name == f"aov_{k}" for b in held))
    # what the shader programs' attribute reads may index
    params["corner_color_triangles"] = on_device.corner_color_triangles
    params["attribute_triangles"] = on_device.attribute_triangles
    params["instance_attribute_channels"] = on_device.instance_attribute_channels
    # Light Paths
    params["max_lobe_bounces"][:3] = settings.lobe_bounce_limits()
    params["max_volume_bounces"] = int(getattr(settings, "max_volume_bounces", 0))
    params["max_bounces"] = settings.max_bounces
    params["rr_start_bounce"] = settings.rr_start_bounce
    params["clamp_direct"] = settings.clamp_direct
    params["clamp_indirect"] = settings.clamp_indirect
    params["filter_glossy"] = filter_glossy_constant(settings.filter_glossy)
    params["caustics_off"] = ((0 if settings.caustics_reflective else gt.CAUSTICS_REFLECTIVE)
                              | (0 if settings.caustics_refractive else gt.CAUSTICS_REFRACTIVE))
    # the film and the frame's layout in path slots
    params["transparent_film"] = int(bool(settings.transparent_film))
    # Cycles keeps the background transparent through a refraction whose roughness is at most the threshold
    # (measured: a roughness 0.4 glass turns transparent between thresholds 0.3 and 0.45), i.e. a GGX alpha
    # (roughness^2) at most the threshold squared
    glass = bool(settings.transparent_film and getattr(settings, "transparent_glass", False))
    params["transparent_glass"] = float(settings.transparent_roughness) ** 2 if glass else -1.0
    params["filter_width"] = settings.filter_width
    params["image_width"], params["image_height"] = int(settings.width), int(settings.height)
    params["slot_count"] = layout.slots
    params["sample_slots"] = layout.sample_slots
    params["region_x"], params["region_y"] = layout.x0, layout.y0
    params["region_width"], params["region_height"] = layout.width, layout.height
    return params


class ChunkParams:
    """The record's device copies, one per chunk of pixels and wave length, each uploaded once: nothing blocks
    the host inside the samples."""

    def __init__(self, device, record):
        self.device, self.record, self._uploaded = device, record, {}

    def buffer(self, pixel_offset, wave_slots):
        key = (pixel_offset, wave_slots)
        if key not in self._uploaded:
            self.record["pixel_offset"], self.record["wave_slots"] = pixel_offset, wave_slots
            self._uploaded[key] = self.device.upload(self.record.copy())
        return self._uploaded[key]
