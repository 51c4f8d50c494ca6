"""Ray queries against a scene's BVH on a device: closest hit and occlusion for arrays of rays (tests, tools)."""

import numpy as np

from . import gpu_types as gt
from .bvh import BVH, build_bvh
from .device import get_device
from .kernel_interface import SCENE_PARAMS, KernelArgs
from .kernel_launch import enqueue, program_for
from .scene_bvh import BVHOnDevice, SceneBVH, single_instance_bvh


class Tracer:
    """Traces against triangles (world space), a flat BVH, or a two-level SceneBVH (core.scene_bvh)."""

    def __init__(self, triangles_or_bvh, device=None):
        self.device = device if device is not None and not isinstance(device, str) else get_device(device)
        source = triangles_or_bvh
        if isinstance(source, SceneBVH):
            self.scene_bvh = source
        else:
            self.bvh = source if isinstance(source, BVH) else build_bvh(source)
            self.scene_bvh = single_instance_bvh(self.bvh)
        # Rays only, no shading: the build without the shader interpreter.
        self.kernels = self.device.kernels(program_for(self.device, self.scene_bvh, shader_programs=False))
        self.on_device = BVHOnDevice(self.device, self.scene_bvh)
        # Every triangle is opaque here (has_transparency 0): the scene's shading buffers are placeholders the
        # intersect kernels never read, and so is wave_samples.
        placeholder = self.device.upload(np.zeros(16, np.float32))
        self.args = {p.name: placeholder if p.is_buffer else 0 for p in SCENE_PARAMS}
        self.args.update(self.on_device.scene_args)
        self.args.update(wave_samples=placeholder, alpha_seed=0, sample_slots=1)

    def _times(self, n, times):
        """The rays' times in the shutter (motion blur), [0, 1]; None: all 0.5."""
        t = np.broadcast_to(np.asarray(0.5 if times is None else times, np.float32), (max(n, 1),))
        return self.device.upload(np.ascontiguousarray(t))

    def _rays(self, origins, directions, tmin, tmax):
        o = np.asarray(origins, np.float32).reshape(-1, 3)
        d = np.asarray(directions, np.float32).reshape(-1, 3)
        if o.shape != d.shape:
            raise ValueError("origins and directions must have the same shape")
        n = o.shape[0]
        rays = np.zeros(n, gt.RAY)
        rays["origin"][:, :3], rays["direction"][:, :3] = o, d
        rays["origin"][:, 3] = np.broadcast_to(np.asarray(tmin, np.float32), n)
        rays["direction"][:, 3] = np.broadcast_to(np.minimum(np.asarray(tmax, np.float64), 1e30), n)
        return n, self.device.upload(rays)

    def _run(self, name, n, rays, **results):
        """Run an intersect kernel over all n rays: its work list (kernels/work_list.cl) is every index in order."""
        # Held in locals until the launch is queued: a kernel argument does not keep its buffer alive.
        every_ray = self.device.upload(np.arange(max(n, 1), dtype=np.int32))
        count = self.device.upload(np.int32([n]))
        args = KernelArgs(self.kernels[name], name).set_from(self.args)
        args.set(rays=rays, work_list=every_ray, work_count=count, **results)
        enqueue(self.device, args.check(), n)

    def _closest_hits(self, origins, directions, tmin, tmax, ray_mask, times=None):
        n, rays = self._rays(origins, directions, tmin, tmax)
        hits_buf = self.device.empty(max(n, 1) * gt.HIT.itemsize)
        ray_time = self._times(n, times)
        self._run("intersect_closest", n, rays, hits=hits_buf, ray_mask=ray_mask, ray_time=ray_time)
        hits = np.empty(n, gt.HIT)
        if n:
            self.device.cl.enqueue_copy(self.device.queue, hits, hits_buf)
        return hits

    def closest(self, origins, directions, tmin=0.0, tmax=np.inf, ray_mask=gt.INSTANCE_VISIBLE_CAMERA):
        """(t, prim, u, v) of the closest hit of each ray in (tmin, tmax); t = inf and prim = -1 on a miss.
        `prim` indexes the triangles as given, not the BVH's order."""
        hits = self._closest_hits(origins, directions, tmin, tmax, ray_mask)
        t = np.where(hits["prim"] >= 0, hits["t"], np.inf).astype(np.float32)
        return t, hits["prim"].copy(), hits["u"].copy(), hits["v"].copy()

    def closest_instance(self, origins, directions, tmin=0.0, tmax=np.inf, ray_mask=gt.INSTANCE_VISIBLE_CAMERA,
                         times=None):
        """(t, prim, instance, u, v): as closest, with the scene instance hit (-1 on a miss); `times`: each ray's
        time in the shutter, [0, 1] (motion blur; None: 0.5)."""
        hits = self._closest_hits(origins, directions, tmin, tmax, ray_mask, times)
        hit = hits["prim"] >= 0
        t = np.where(hit, hits["t"], np.inf).astype(np.float32)
        instance = np.where(hit, self.scene_bvh.instance_order[np.maximum(hits["instance"], 0)]
                            if self.scene_bvh.instance_count else -1, -1)
        return t, hits["prim"].copy(), instance.astype(np.int64), hits["u"].copy(), hits["v"].copy()

    def occluded(self, origins, directions, tmin=0.0, tmax=np.inf):
        """True for each ray that meets any shadow-casting triangle in (tmin, tmax)."""
        n, rays = self._rays(origins, directions, tmin, tmax)
        out_buf = self.device.empty(max(n, 1) * 4)
        ray_time = self._times(n, None)
        self._run("intersect_any", n, rays, occluded=out_buf, ray_time=ray_time)
        out = np.empty(n, np.int32)
        if n:
            self.device.cl.enqueue_copy(self.device.queue, out, out_buf)
        return out.astype(bool)
