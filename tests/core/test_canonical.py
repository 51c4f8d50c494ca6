"""addon/export/canonical.py: the same geometry gives the same bytes whatever the order of its faces and corners,
and the recomputed normals are Blender's definition (checked against a float64 loop written here)."""

import numpy as np

from addon.export import canonical


def bumpy_grid(n=9, seed=0):
    """Vertices of an n x n height field and its triangles (two per cell) as (T, 3) vertex indices."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    co = np.stack([x.ravel(), y.ravel(), 0.2 * rng.standard_normal(n * n)], axis=1).astype(np.float32)
    tris = []
    for j in range(n - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
            tris += [(a, b, c), (a, c, d)]
    return co, np.array(tris)


def export_like(co, tris, rng, blender_noise=True):
    """What meshes.read_mesh does, for faces given in a shuffled order with rotated corners: returns
    canonical_order(...) of the triangles with canonical corner normals. Blender's order-dependent float32
    rounding is imitated by a random last-bit change of each corner normal."""
    order = rng.permutation(len(tris))
    faces = tris[order]
    faces = np.array([np.roll(f, -rng.integers(3)) for f in faces])
    loop_vert = faces.ravel().astype(np.int32)
    loop_start = np.arange(0, loop_vert.size, 3)
    loop_total = np.full(len(faces), 3)
    _, vert, _ = canonical.polygon_and_vertex_normals(co, loop_vert, loop_start, loop_total)
    blender = vert[loop_vert].astype(np.float32)
    if blender_noise:
        blender = np.nextafter(blender, np.where(rng.random(blender.shape) < 0.5, -2, 2).astype(np.float32))
    normals = canonical.canonical_corner_normals(blender, co, loop_vert, loop_start, loop_total,
                                                 np.ones(len(faces), bool))
    positions = co[loop_vert].reshape(-1, 3, 3)
    uvs = positions[..., :2].copy()
    slots = (order % 2).astype(np.int32)  # a material slot per face, travelling with it
    colors = np.concatenate([positions, np.ones(positions.shape[:2] + (1,))], -1).astype(np.float32)
    return canonical.canonical_order(positions, normals.reshape(-1, 3, 3), uvs, slots, colors)


def test_shuffled_faces_and_rotated_corners_export_the_same_bytes():
    co, tris = bumpy_grid()
    a = export_like(co, tris, np.random.default_rng(1))
    b = export_like(co, tris, np.random.default_rng(2))
    for x, y, name in zip(a, b, ("positions", "normals", "uvs", "slots", "colors")):
        assert x.tobytes() == y.tobytes(), name
    np.testing.assert_array_equal(a[4][..., :3], a[0])  # corner colours travel with their corners
    # nothing lost or flipped: the same set of triangles, each with its winding (facing) kept
    def cyclic(tri):
        return tuple(int(v) for v in np.roll(tri, -int(np.argmin(tri))))
    index = {tuple(p): i for i, p in enumerate(co.tolist())}
    exported = {cyclic([index[tuple(p)] for p in tri.tolist()]) for tri in a[0]}
    assert exported == {cyclic(t) for t in tris}


def test_vertex_normals_are_angle_weighted_face_normals():
    """Blender's smooth normal: each face's normal weighted by the angle of its corner at the vertex, summed and
    normalised; written here as a float64 loop over faces."""
    co, tris = bumpy_grid(6, seed=3)
    loop_vert = tris.ravel()
    _, vert, _ = canonical.polygon_and_vertex_normals(co, loop_vert, np.arange(0, loop_vert.size, 3),
                                                      np.full(len(tris), 3))
    truth = np.zeros((len(co), 3))
    p64 = co.astype(np.float64)
    for t in tris:
        n = np.cross(p64[t[1]] - p64[t[0]], p64[t[2]] - p64[t[0]])
        n /= np.linalg.norm(n)
        for k in range(3):
            e1, e2 = p64[t[(k + 1) % 3]] - p64[t[k]], p64[t[(k + 2) % 3]] - p64[t[k]]
            angle = np.arccos(np.dot(e1, e2) / np.linalg.norm(e1) / np.linalg.norm(e2))
            truth[t[k]] += angle * n
    truth /= np.linalg.norm(truth, axis=1, keepdims=True)
    np.testing.assert_allclose(vert, truth, atol=1e-6)  # per-corner terms are float32 (canonical.py says why)


def test_flat_faces_get_newell_normals_and_custom_normals_are_kept():
    """A planar quad (flat): its Newell normal; a corner whose normal Blender derived otherwise (a custom
    normal, far from both candidates) keeps Blender's value."""
    co = np.array([(0, 0, 0), (2, 0, 0), (2, 1, 1), (0, 1, 1)], np.float32)  # in the plane y = z
    loop_vert = np.arange(4)
    blender = np.tile(np.float32([0, -np.sqrt(0.5), np.sqrt(0.5)]), (4, 1))
    blender[2] = (1, 0, 0)  # custom
    out = canonical.canonical_corner_normals(blender, co, loop_vert, np.array([0]), np.array([4]),
                                             np.array([False]))
    expected = np.float32([0, -np.sqrt(0.5), np.sqrt(0.5)])
    np.testing.assert_array_equal(out[[0, 1, 3]], np.tile(expected, (3, 1)))
    np.testing.assert_array_equal(out[2], [1, 0, 0])
