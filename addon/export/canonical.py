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


_PRIME = np.uint64(0x100000001B3)


def _mix(h, words):
    """Fold (N, K) uint64 words into the (N,) uint64 hashes h (FNV-style multiply, xor-shift)."""
    with np.errstate(over="ignore"):
        for k in range(words.shape[1]):
            h = (h ^ words[:, k]) * _PRIME
            h ^= h >> np.uint64(29)
    return h


def _words(*arrays):
    """(N, K) uint64 of the 4-byte values of (N, ...) float32/int32 arrays, laid side by side (zero-padded)."""
    flat = np.concatenate([np.ascontiguousarray(a).reshape(a.shape[0], -1).view(np.uint32) for a in arrays], axis=1)
    if flat.shape[1] % 2:
        flat = np.concatenate([flat, np.zeros((flat.shape[0], 1), np.uint32)], axis=1)
    return np.ascontiguousarray(flat).view(np.uint64)


def canonical_order(positions, normals, uvs, slots, colors=None, followers=()):
    """(positions, normals, uvs, slots) in an order that is a function of the triangles' values alone: each
    triangle's corners rotated to start at the corner with the smallest hash of its values (the winding, hence the
    facing, is kept), the triangles sorted by a 64-bit hash of all their values. Only identical triangles (whose
    order does not matter) or a hash collision (about N^2 / 2^65) could be ordered by their input order.
    uvs may be None. Corner colours (None or (N, 3, 4)) follow their corners; they are not hashed, so a mesh's
    order does not depend on whether it has them. `followers`: more per-corner arrays ((N, 3) or (N, 3, k)) that
    follow their corners the same way, returned after the colours (the corners' loop indices, which attributes
    read later are gathered by)."""
    n = positions.shape[0]
    if n == 0:
        return (positions, normals, uvs, slots, colors, *followers)
    parts = [positions, normals] + ([uvs] if uvs is not None else [])
    corner_words = _words(*(a.reshape(n * 3, -1) for a in parts))
    corner_hash = _mix(np.full(n * 3, 0xCBF29CE484222325, np.uint64), corner_words).reshape(n, 3)
    first = np.argmin(corner_hash, axis=1)
    rotation = (first[:, None] + np.arange(3)[None, :]) % 3
    rotated_hash = np.take_along_axis(corner_hash, rotation, axis=1)
    row_hash = _mix(rotated_hash[:, 0].copy(), np.concatenate(
        [rotated_hash[:, 1:], _words(slots.reshape(n, 1).astype(np.int32))], axis=1))
    order = np.argsort(row_hash, kind="stable")
    corners = (np.take(rotation, order, axis=0) + 3 * order[:, None]).ravel()  # rotate and sort in one gather

    # np.take, not fancy indexing, for every gather here: several times faster on millions of rows
    def gather(a):
        return np.take(a.reshape(n * 3, -1), corners, axis=0).reshape(a.shape)

    return (gather(positions), gather(normals), (gather(uvs) if uvs is not None else None), np.take(slots, order),
            gather(colors) if colors is not None else None, *(gather(a) for a in followers))


def _unit(x, y, z):
    """(N, 3) float64 of the vectors (x, y, z) normalised (zero stays zero)."""
    length = np.sqrt(x * x + y * y + z * z)
    inv = np.divide(1.0, length, out=np.zeros_like(length), where=length > 0)
    return np.stack([x * inv, y * inv, z * inv], axis=1)


def polygon_and_vertex_normals(co, loop_vert, loop_start, loop_total):
    """float64 (face normals (P, 3), vertex normals (V, 3), loop -> polygon (L,)) from float32 vertex
    positions and the polygons' corner lists, as Blender defines them: a face's normal by Newell's method (for a
    triangle or a quad the same as Blender's cross products), a vertex's as the sum of its faces' normals
    weighted by the corner angle there, normalised. Every per-corner term depends only on that corner and its
    two neighbours, so it is the same in every process and can stay float32; only the sums see the mesh's
    order, and they are taken in float64 (np.bincount)."""
    co = np.asarray(co, np.float32)
    loops, faces, verts = loop_vert.shape[0], loop_start.shape[0], co.shape[0]
    loop_poly = np.repeat(np.arange(faces), loop_total)
    last = loop_start + loop_total - 1
    nxt = np.arange(1, loops + 1)
    nxt[last] = loop_start
    prv = np.arange(-1, loops - 1)
    prv[loop_start] = last
    px, py, pz = (np.take(co[:, k], loop_vert) for k in range(3))
    nx, ny, nz = np.take(px, nxt), np.take(py, nxt), np.take(pz, nxt)
    # Newell: the sum over a face's edges of p x p_next
    face = [np.bincount(loop_poly, a * b - c * d, minlength=faces)
            for a, b, c, d in ((py, nz, pz, ny), (pz, nx, px, nz), (px, ny, py, nx))]
    face = _unit(*face)
    ax, ay, az = nx - px, ny - py, nz - pz
    bx, by, bz = np.take(px, prv) - px, np.take(py, prv) - py, np.take(pz, prv) - pz
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    angle = np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)
    weighted = np.take(face.astype(np.float32), loop_poly, axis=0) * angle[:, None]
    vert = _unit(*(np.bincount(loop_vert, weighted[:, k], minlength=verts) for k in range(3)))
    return face, vert, loop_poly


def canonical_corner_normals(blender_normals, co, loop_vert, loop_start, loop_total, smooth):
    """(L, 3) float32 corner normals: Blender's, each replaced by the float64 face normal (flat faces) or vertex
    normal (smooth faces) rounded to float32 where that is within SAME_NORMAL of Blender's value. `smooth`: (P,)
    bool per polygon."""
    if loop_vert.shape[0] == 0:
        return blender_normals
    with np.errstate(all="ignore"):  # NaN or infinite vertices give NaN candidates: those corners keep Blender's
        face, vert, loop_poly = polygon_and_vertex_normals(co, loop_vert, loop_start, loop_total)
    candidate = np.where(np.take(np.asarray(smooth, bool), loop_poly)[:, None], np.take(vert, loop_vert, axis=0),
                         np.take(face, loop_poly, axis=0))
    candidate = candidate.astype(np.float32)
    with np.errstate(invalid="ignore"):
        close = np.abs(candidate - blender_normals).max(axis=1) < SAME_NORMAL
    return np.where(close[:, None], candidate, blender_normals).astype(np.float32)
