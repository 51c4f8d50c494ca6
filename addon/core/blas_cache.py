"""Bottom-level BVHs kept across renders and animation frames.

A mesh's BVH depends only on its object-space triangles, so it is keyed by a digest of them (and the caller's
name for the mesh, to tell apart meshes that happen to be equal only for statistics): an animation in which only
transforms change finds every BLAS here and rebuilds only the top level. Entries that the latest render did not
use are dropped when it finishes, so host memory stays that of one frame's meshes.
"""

import hashlib
import threading

import numpy as np

from .bvh import build_bvh


def content_key(triangles):
    """A digest of a mesh's float32 object-space triangles: equal digests mean the BVH can be reused as it is."""
    tris = np.ascontiguousarray(triangles, np.float32)
    return tris.shape, hashlib.blake2b(tris.reshape(-1).view(np.uint8), digest_size=16).hexdigest()


class BLASCache:
    def __init__(self):
        self._entries = {}  # content key -> BVH
        self._used = set()
        self._lock = threading.Lock()
        self.built = 0  # BLASes built since begin()
        self.reused = 0  # BLASes found since begin()

    def begin(self):
        """Start a render: count afresh and forget which entries were used."""
        with self._lock:
            self._used = set()
            self.built = self.reused = 0

    def get(self, mesh_index, triangles, progress=None):
        """The BVH of a mesh's triangles: from the cache, or built and kept. (mesh_index is for build_scene_bvh's
        calling convention; the content decides.)"""
        key = content_key(triangles)
        with self._lock:
            bvh = self._entries.get(key)
            self._used.add(key)
            if bvh is not None:
                self.reused += 1
                return bvh
        bvh = build_bvh(triangles, progress=progress)
        with self._lock:
            self._entries[key] = bvh
            self.built += 1
        return bvh

    def source(self, progress=None):
        """A `blas_for(mesh_index, triangles)` for core.scene_bvh.build_scene_bvh."""
        return lambda k, tris: self.get(k, tris, progress)

    def finish(self):
        """End a render: drop what it did not use."""
        with self._lock:
            self._entries = {k: v for k, v in self._entries.items() if k in self._used}

    def clear(self):
        with self._lock:
            self._entries.clear()
            self._used = set()

    def __len__(self):
        return len(self._entries)
