"""Ray queries against a BVH on a device: closest hit and occlusion for arrays of rays (tests, tools)."""

import numpy as np

from . import gpu_types as gt
from .bvh import BVH, build_bvh
from .device import get_device
from .kernel_launch import launch, program_for


class Tracer:
    def __init__(self, triangles_or_bvh, device=None):
        self.device = device if device is not None and not isinstance(device, str) else get_device(device)
        self.bvh = triangles_or_bvh if isinstance(triangles_or_bvh, BVH) else build_bvh(triangles_or_bvh)
        self.kernels = self.device.kernels(program_for(self.device, self.bvh))
        self.nodes = self.device.upload(self.bvh.nodes)
        self.triangles = self.device.upload(self.bvh.triangles)
        self.count = np.int32(self.bvh.triangles.shape[0])
        # Every triangle is opaque here: the alpha-test buffers are placeholders the kernels never read.
        placeholder = self.device.upload(np.zeros(16, np.float32))
        self.alpha_args = (placeholder,) * 5 + (np.int32(0), np.uint32(0))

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
        return n, self.device.upload(rays), self.device.upload(np.ones(n, np.int32))

    def _run(self, kernel, n, rays, active, out):
        launch(self.device, kernel, n, self.nodes, self.triangles, self.count, rays, active, out, np.int32(n),
               *self.alpha_args)

    def closest(self, origins, directions, tmin=0.0, tmax=np.inf):
        """(t, prim, u, v) of the closest hit of each ray in (tmin, tmax); t = inf and prim = -1 on a miss.
        `prim` indexes the triangles as given, not the BVH's order."""
        n, rays, active = self._rays(origins, directions, tmin, tmax)
        hits_buf = self.device.empty(max(n, 1) * gt.HIT.itemsize)
        self._run(self.kernels["intersect_closest"], n, rays, active, hits_buf)
        hits = np.empty(n, gt.HIT)
        if n:
            self.device.cl.enqueue_copy(self.device.queue, hits, hits_buf)
        t = np.where(hits["prim"] >= 0, hits["t"], np.inf).astype(np.float32)
        return t, hits["prim"].copy(), hits["u"].copy(), hits["v"].copy()

    def occluded(self, origins, directions, tmin=0.0, tmax=np.inf):
        """True for each ray that meets any triangle in (tmin, tmax)."""
        n, rays, active = self._rays(origins, directions, tmin, tmax)
        out_buf = self.device.empty(max(n, 1) * 4)
        self._run(self.kernels["intersect_any"], n, rays, active, out_buf)
        out = np.empty(n, np.int32)
        if n:
            self.device.cl.enqueue_copy(self.device.queue, out, out_buf)
        return out.astype(bool)
