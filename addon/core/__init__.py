"""CLRT's renderer core: scene arrays, BVH, OpenCL device, integrator. Nothing here imports bpy.

The public API that tests, benchmarks and the Blender layer use:

    build_bvh(triangles)                         -> BVH (binned SAH; .stats() gives depth, nodes, SAH cost)
    trace_closest(tris_or_bvh, o, d, tmin, tmax) -> (t, triangle index)   (inf, -1 on a miss)
    trace_occluded(tris_or_bvh, o, d, tmin, tmax)-> bool array
    render(scene, width, height, samples, seed)  -> (H, W, 4) float32 scene-linear RGBA
"""

from .bvh import BVH, build_bvh
from .camera import Camera, look_at
from .device import Device, choose_device, fallback_order, get_device, list_devices
from .errors import DeviceError, DeviceMemoryError, KernelBuildError, RenderCancelled, SceneError
from .integrator import Renderer, RenderSettings, render
from .lights import area_light, light_table, point_light, spot_light, sun_light, visible_to_camera
from .scene import SceneArrays
from .tracer import Tracer


def trace_closest(triangles_or_bvh, origins, directions, tmin=0.0, tmax=float("inf"), device=None):
    """Closest hit of each ray: (t (float32, inf on a miss), triangle index (int32, -1 on a miss))."""
    t, prim, _, _ = Tracer(triangles_or_bvh, device).closest(origins, directions, tmin, tmax)
    return t, prim


def trace_occluded(triangles_or_bvh, origins, directions, tmin=0.0, tmax=float("inf"), device=None):
    """For each ray, whether any triangle lies in (tmin, tmax)."""
    return Tracer(triangles_or_bvh, device).occluded(origins, directions, tmin, tmax)


__all__ = ["BVH", "Camera", "Device", "DeviceError", "DeviceMemoryError", "fallback_order", "KernelBuildError", "RenderCancelled", "Renderer", "RenderSettings", "SceneArrays",
           "SceneError", "Tracer", "area_light", "build_bvh", "choose_device", "get_device", "light_table",
           "list_devices", "look_at", "point_light", "render", "spot_light", "sun_light", "trace_closest",
           "trace_occluded", "visible_to_camera"]
