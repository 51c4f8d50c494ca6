"""Property-based export tests (hypothesis, in bpy): random meshes with degenerate faces and NaN/inf vertices,
under random transforms, exported from a real depsgraph.

Invariants: the exported triangles (moved into world space by their instances) are each object's evaluated triangles
moved by its matrix (float64 reference), triangles with a non-finite corner are skipped and counted, an object whose
matrix is singular (a zero scale) is skipped with a warning, everything exported is finite, shading normals are unit
length, material ids index the material table, the scene normalises, and its BVH keeps every invariant."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from . import scenes

pytestmark = pytest.mark.blender

coords = st.floats(-100, 100, allow_nan=False, width=32)
special = st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1e30, -1e-30])


@st.composite
def meshes(draw):
    nv = draw(st.integers(3, 12))
    verts = [list(draw(st.tuples(coords, coords, coords))) for _ in range(nv)]
    for _ in range(draw(st.integers(0, 2))):  # a few vertices with NaN, inf or extreme coordinates
        verts[draw(st.integers(0, nv - 1))][draw(st.integers(0, 2))] = draw(special)
    for _ in range(draw(st.integers(0, 2))):  # duplicated positions: zero-area faces
        verts[draw(st.integers(0, nv - 1))] = list(verts[draw(st.integers(0, nv - 1))])
    faces = []
    for _ in range(draw(st.integers(1, 8))):
        size = draw(st.integers(3, min(5, nv)))
        face = draw(st.lists(st.integers(0, nv - 1), min_size=size, max_size=size, unique=True))
        faces.append(tuple(face))
    return verts, faces


transforms = st.tuples(st.tuples(coords, coords, coords),
                       st.tuples(*[st.floats(-3.0, 3.0, width=32)] * 3),
                       st.tuples(*[st.sampled_from([1.0, -1.0, 0.5, 3.0, 0.0, 1e-4])] * 3))


def assert_same_triangles(got, want, rtol=1e-5, atol=1e-4):
    """got and want hold the same triangles within tolerance, in any order and with their corners in any cyclic
    rotation (the export's canonical order: addon/export/canonical.py), but each with its winding."""
    assert got.shape == want.shape, (got.shape, want.shape)
    left = list(range(len(want)))
    for tri in got:
        best = None
        for k in left:
            for r in range(3):
                cand = np.roll(want[k], -r, axis=0)
                err = np.max(np.abs(tri - cand) / (atol + rtol * np.abs(cand)))
                if best is None or err < best[0]:
                    best = (err, k)
        assert best is not None and best[0] <= 1.0, (tri, best)
        left.remove(best[1])


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.lists(st.tuples(meshes(), transforms), min_size=1, max_size=3), st.booleans())
def test_export_of_random_meshes_keeps_every_invariant(fresh, bpy_clrt, objects, with_material):
    bpy = bpy_clrt
    from addon import export
    from addon.core import build_bvh
    from tests.core.test_bvh import check_invariants
    for datablocks in (bpy.data.objects, bpy.data.meshes):
        for d in list(datablocks):
            datablocks.remove(d)
    scenes.add_camera((0, -10, 5), (0, 0, 0))
    expected, skipped, singular = [], 0, []
    mat = scenes.material("M", (0.5, 0.2, 0.1)) if with_material else None
    for i, ((verts, faces), (loc, rot, scale)) in enumerate(objects):
        obj = scenes.mesh_object(f"Obj{i}", verts, faces, mat=mat, location=loc)
        obj.rotation_euler, obj.scale = rot, scale
    depsgraph = bpy.context.evaluated_depsgraph_get()
    for i in range(len(objects)):
        obj = bpy.data.objects[f"Obj{i}"]
        mesh = obj.data
        mesh.calc_loop_triangles()
        co = np.array([v.co for v in mesh.vertices], np.float64).reshape(-1, 3)
        corners = np.array([t.vertices[:] for t in mesh.loop_triangles], np.int64).reshape(-1, 3)
        m = np.array(obj.evaluated_get(depsgraph).matrix_world, np.float64)
        local_finite = np.isfinite(co[corners]).all(axis=(1, 2))
        skipped += int(np.count_nonzero(~local_finite))  # counted once per mesh, placed or not
        if not local_finite.any():
            continue
        if abs(np.linalg.det(m[:3, :3])) == 0:
            singular.append(obj.name)
            continue
        with np.errstate(all="ignore"):
            world = (co[corners] @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
        expected.append(world[local_finite])
    arrays, stats = export.export_scene(depsgraph)
    for name in singular:
        assert any(repr(name) in w and "singular" in w for w in stats.warnings), stats.warnings
    arrays = arrays.flattened()
    event("some triangles skipped" if skipped else "nothing skipped")
    want = np.concatenate(expected) if expected else np.zeros((0, 3, 3), np.float32)

    assert stats.skipped_triangles == skipped
    assert arrays.triangle_count == len(want)
    assert_same_triangles(arrays.triangles, want)
    for name in ("triangles", "normals", "uvs"):
        assert np.isfinite(getattr(arrays, name)).all() if arrays.triangle_count else True, name
    if arrays.triangle_count:
        lengths = np.linalg.norm(arrays.normals, axis=2)
        np.testing.assert_allclose(lengths[lengths > 0], 1.0, atol=1e-3)
        assert arrays.material_ids.min() >= 0 and arrays.material_ids.max() < arrays.material_count
    if skipped:
        assert any("NaN or infinite" in w for w in stats.warnings), stats.warnings
    scene = arrays.normalized()  # what the renderer does next: no SceneError
    if scene.triangle_count:
        check_invariants(scene.triangles, build_bvh(scene.triangles))
