"""BLAS reuse across frames: a frame where only instance transforms change builds only the top level."""

import numpy as np

from addon.core import Tracer
from addon.core.blas_cache import BLASCache
from addon.core.scene import SceneArrays, instance_table
from addon.core.scene_bvh import build_scene_bvh
from tests.core.test_instances import random_matrices
from tests.core.test_traversal import random_soup


def frame(meshes, matrices, which):
    firsts = np.cumsum([0] + [len(m) for m in meshes])[:-1]
    return SceneArrays(triangles=np.concatenate(meshes), meshes=np.stack([firsts, [len(m) for m in meshes]], 1),
                       instances=instance_table(which, matrices)).normalized()


def test_second_frame_with_moved_instances_builds_only_the_tlas(device):
    rng = np.random.default_rng(4)
    meshes = [random_soup(rng, n, size=0.3, spread=1.0) for n in (300, 500)]
    which = rng.integers(0, 2, 20)
    cache = BLASCache()
    cache.begin()
    first = build_scene_bvh(frame(meshes, random_matrices(rng, 20), which), blas_for=cache.source())
    cache.finish()
    assert (cache.built, cache.reused) == (2, 0)
    moved = random_matrices(rng, 20)
    scene2 = frame(meshes, moved, which)
    cache.begin()
    second = build_scene_bvh(scene2, blas_for=cache.source())
    cache.finish()
    assert (cache.built, cache.reused) == (0, 2)
    assert all(a is b for a, b in zip(first.blas, second.blas))  # the very same BLAS objects
    # ... under the new top level: rays aimed at a moved instance's triangle hit that instance
    tracer = Tracer(second, device)
    m = moved[3]
    local = scene2.triangles[scene2.meshes[which[3], 0]:][:50].astype(np.float64)
    target = local.mean(axis=1) @ m[:3, :3].T + m[:3, 3]
    origin = target + np.array([0.0, 0.0, 40.0])
    t, prim, inst, _, _ = tracer.closest_instance(origin, np.tile([0, 0, -1.0], (50, 1)))
    assert (inst >= 0).all()
    # the hit is at or above the aimed point (another instance may lie in between), never behind it
    assert (t <= 40.0 * (1 + 1e-5)).all() and (inst == 3).mean() > 0.5


def test_edited_mesh_is_rebuilt_and_unused_entries_are_dropped():
    rng = np.random.default_rng(6)
    a, b = random_soup(rng, 200), random_soup(rng, 200)
    cache = BLASCache()
    for meshes, expect in (([a, b], (2, 0)), ([a, b + 1.0], (1, 1)), ([a], (0, 1))):
        cache.begin()
        build_scene_bvh(frame(meshes, np.eye(4)[None].repeat(len(meshes), 0), np.arange(len(meshes))),
                        blas_for=cache.source())
        cache.finish()
        assert (cache.built, cache.reused) == expect
    assert len(cache) == 1  # only the last frame's mesh is kept
