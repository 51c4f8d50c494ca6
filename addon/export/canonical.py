"""The same geometry exports the same bytes, whatever order Blender built it in.

Two processes that build the same mesh with an operator (bpy.ops.mesh.primitive_uv_sphere_add, for one) can get
its faces and corners in different orders, and Blender's smooth normals, summed in that order in float32, then
differ in their last bit. The BVH (and every float path through it) follows the triangle order, so the same
scene and seed rendered in two processes differed in about 100 of 3,072 pixels. Here the order is made a function
of the triangles themselves and the normals are recomputed in float64 from the positions, so that rounding to
float32 gives the same value in every process (it could still differ only where a float64 sum lies within about
1e-16 of a float32 rounding boundary).
"""

import numpy as np

# A recomputed normal replaces Blender's only this close to it (unit vectors): a corner whose normal Blender
# derived otherwise (custom normals, a fan cut by sharp edges) keeps Blender's value.
SAME_NORMAL = 1e-4


def _corner_less(a, b):
    """a < b per row, lexicographic over the last axis (a, b: (N, K))."""
    less = np.zeros(a.shape[0], bool)
    decided = np.zeros(a.shape[0], bool)
    for k in range(a.shape[1]):
        lt, gt = a[:, k] < b[:, k], a[:, k] > b[:, k]
        less |= ~decided & lt
        decided |= lt | gt
    return less


def _row_hash(rows):
    """A 64-bit hash of each row's bytes ((N, K) 4-byte values): a tie-break that depends only on the values."""
    words = np.ascontiguousarray(rows).view(np.uint32).astype(np.uint64)
    h = np.full(words.shape[0], 0xCBF29CE484222325, np.uint64)
    with np.errstate(over="ignore"):
        for k in range(words.shape[1]):
            h = (h ^ words[:, k]) * np.uint64(0x100000001B3)
            h ^= h >> np.uint64(29)
    return h


def canonical_order(positions, normals, uvs, slots):
    """(positions, normals, uvs, slots) with each triangle's corners rotated so that the lexicographically
    smallest corner comes first (the winding, hence the facing, is kept) and the triangles sorted by that corner
    and then by all their values. uvs may be None."""
    n = positions.shape[0]
    if n == 0:
        return positions, normals, uvs, slots
    parts = [positions, normals] + ([uvs] if uvs is not None else [])
    corner_keys = np.concatenate(parts, axis=2)  # (N, 3, K): a corner's position first, then its shading
    first = np.zeros(n, np.int64)
    for c in (1, 2):
        first = np.where(_corner_less(corner_keys[:, c], corner_keys[np.arange(n), first]), c, first)
    idx = (first[:, None] + np.arange(3)[None, :]) % 3
    rotate = (lambda a: np.take_along_axis(a, idx[..., None], axis=1))
    positions, normals = rotate(positions), rotate(normals)
    uvs = rotate(uvs) if uvs is not None else None
    flat = [positions.reshape(n, -1), normals.reshape(n, -1), slots.reshape(n, 1).astype(np.int32).view(np.float32)]
    if uvs is not None:
        flat.append(uvs.reshape(n, -1))
    tie = _row_hash(np.concatenate([f.astype(np.float32, copy=False) for f in flat], axis=1))
    order = np.lexsort((tie, positions[:, 0, 2], positions[:, 0, 1], positions[:, 0, 0]))
    return positions[order], normals[order], (uvs[order] if uvs is not None else None), slots[order]


def _unit(v):
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    return np.where(length[:, None] > 0, v / np.where(length > 0, length, 1.0)[:, None], 0.0)


def polygon_and_vertex_normals(co, loop_vert, loop_start, loop_total):
    """float64 (face normals (P, 3), vertex normals (V, 3), loop -> polygon (L,)) from float32 vertex
    positions and the polygons' corner lists, as Blender defines them: a face's normal by Newell's method, a
    vertex's as the sum of its faces' normals weighted by the corner angle there, normalised."""
    co = np.asarray(co, np.float64)
    loops = loop_vert.shape[0]
    loop_poly = np.repeat(np.arange(loop_start.shape[0]), loop_total)
    order = np.arange(loops) - loop_start[loop_poly]  # position of each loop inside its polygon
    nxt = loop_start[loop_poly] + (order + 1) % loop_total[loop_poly]
    prv = loop_start[loop_poly] + (order - 1) % loop_total[loop_poly]
    p, pn, pp = co[loop_vert], co[loop_vert[nxt]], co[loop_vert[prv]]
    origin = co[loop_vert[loop_start]][loop_poly]  # relative to a corner of the face: fewer cancelled digits
    cross = np.cross(p - origin, pn - origin)
    face = np.zeros((loop_start.shape[0], 3))
    for k in range(3):
        face[:, k] = np.bincount(loop_poly, cross[:, k], minlength=loop_start.shape[0])
    face = _unit(face)
    e1, e2 = _unit(pn - p), _unit(pp - p)
    angle = np.arccos(np.clip(np.einsum("ij,ij->i", e1, e2), -1.0, 1.0))
    weighted = face[loop_poly] * angle[:, None]
    vert = np.zeros((co.shape[0], 3))
    for k in range(3):
        vert[:, k] = np.bincount(loop_vert, weighted[:, k], minlength=co.shape[0])
    return face, _unit(vert), loop_poly


def canonical_corner_normals(blender_normals, co, loop_vert, loop_start, loop_total, smooth):
    """(L, 3) float32 corner normals: Blender's, each replaced by the float64 face normal (flat faces) or vertex
    normal (smooth faces) rounded to float32 where that is within SAME_NORMAL of Blender's value. `smooth`: (P,)
    bool per polygon."""
    if loop_vert.shape[0] == 0:
        return blender_normals
    face, vert, loop_poly = polygon_and_vertex_normals(co, loop_vert, loop_start, loop_total)
    candidate = np.where(np.asarray(smooth, bool)[loop_poly][:, None], vert[loop_vert], face[loop_poly])
    candidate = candidate.astype(np.float32)
    close = np.abs(candidate - blender_normals).max(axis=1) < SAME_NORMAL
    return np.where(close[:, None], candidate, blender_normals).astype(np.float32)
