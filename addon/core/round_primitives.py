"""Round primitives: spheres (point clouds) and round cone segments (curves, hair), a BLAS primitive kind of their
own beside triangles.

A mesh of kind MESH_ROUND holds, per primitive, one row of `SceneArrays.round_primitives`: (a.xyz, ra, b.xyz, rb),
the round cone that is the union of the sphere (a, ra), the sphere (b, rb) and the cone tangent to both; a sphere
is the segment with a == b and ra == rb. Its triangle rows are stand-ins (`proxy_triangles`): the degenerate
triangle (lo, hi, hi) of the primitive's box, so that everything built per triangle keeps working unchanged: the
BVH builders bin exactly the primitive's box, the shading records give it its material slot (normals zero, UV 0),
and its area is 0, so the light distribution never lists it (an emissive point is found by bounces only, with
MIS weight 1: unbiased). After the build, the BLAS's packed triangles are replaced by the primitives' records
(`pack_round`), and its instances carry INSTANCE_ROUND, which makes the traversal intersect them as round
segments (kernels/round.cl, compiled only with CLRT_FEATURE_ROUND).

Curves are tessellated here into round cone segments (`tessellate_curves`): a Catmull-Rom curve through the control
points (ends repeated, as Cycles takes hair keys) with `segments` straight pieces per span.
"""

import numpy as np

from . import gpu_types as gt

MESH_TRIANGLES = 0
MESH_ROUND = 1
MESH_KINDS = (MESH_TRIANGLES, MESH_ROUND)
ROUND_FLOATS = 8  # a.xyz, ra, b.xyz, rb
# Straight round-cone pieces per Catmull-Rom span. A span that turns by an angle phi leaves a chord error of about
# R (1 - cos(phi / 2 / SEGMENTS)) for its radius of curvature R: 0.5 % of R for a span turning 90 degrees.
CURVE_SEGMENTS_PER_SPAN = 8


def round_bounds(prims):
    """(lo, hi), each (N, 3) float32: the boxes of (N, 8) round primitives, computed in float64 and rounded
    outwards, so that the float32 box holds the exact primitive."""
    p = np.asarray(prims, np.float64).reshape(-1, ROUND_FLOATS)
    a, ra, b, rb = p[:, 0:3], p[:, 3:4], p[:, 4:7], p[:, 7:8]
    lo = np.minimum(a - ra, b - rb)
    hi = np.maximum(a + ra, b + rb)
    return (np.nextafter(lo.astype(np.float32), np.float32(-np.inf)),
            np.nextafter(hi.astype(np.float32), np.float32(np.inf)))


def proxy_triangles(prims):
    """(N, 3, 3) float32 stand-in triangles (lo, hi, hi) of round primitives: their box, zero area."""
    lo, hi = round_bounds(prims)
    return np.stack([lo, hi, hi], axis=1)


def check_round_primitives(prims):
    """Raise ValueError unless `prims` is (N, 8), finite, with non-negative radii."""
    if prims.ndim != 2 or prims.shape[1] != ROUND_FLOATS:
        raise ValueError(f"round primitives must have shape (N, {ROUND_FLOATS}), not {prims.shape}")
    if not np.isfinite(prims).all():
        raise ValueError("round primitives contain NaN or infinite values")
    if (prims[:, [3, 7]] < 0).any():
        raise ValueError("round primitives have a negative radius")


def pack_round(prims, order):
    """gpu_types.PACKED_TRIANGLE records of round primitives in BVH order (`order`: the BVH's triangle_order, local
    to the mesh): v0 = (a, local index as int bits, as pack_triangles stores it), e1 = (b, ra), e2.x = rb."""
    ordered = np.asarray(prims, np.float32)[order]
    packed = np.zeros((order.size, 16), np.float32)
    packed[:, 0:3] = ordered[:, 0:3]
    packed.view(np.int32)[:, 3] = order
    packed[:, 4:7] = ordered[:, 4:7]
    packed[:, 7] = ordered[:, 3]
    packed[:, 8] = ordered[:, 7]
    return packed.view(gt.PACKED_TRIANGLE).reshape(order.size)


def info_uvs(first, second):
    """(N, 3, 2) float32 uvs rows of round primitives: no UV map (corner 0 is zero, so what reads the UV at a round
    hit, barycentrics (0, 0), reads 0), corner 1 `first` and corner 2 `second`, each (N, 2), which the device
    reads as the Point Info and Hair Info outputs (kernels/shade.cl shading_point): a point's (radius, radius)
    and (0, 0); a curve piece's (intercept at a, intercept at b) and (0, 1: Is Strand)."""
    first = np.asarray(first, np.float32).reshape(-1, 2)
    uvs = np.zeros((first.shape[0], 3, 2), np.float32)
    uvs[:, 1] = first
    uvs[:, 2] = np.asarray(second, np.float32).reshape(-1, 2)
    return uvs


def sphere_info(radii):
    """info_uvs of points of these radii."""
    r = np.asarray(radii, np.float32).reshape(-1)
    return info_uvs(np.stack([r, r], axis=1), np.zeros((r.size, 2)))


def curve_info(along):
    """info_uvs of curve pieces whose intercepts at their ends are `along` (M, 2) (tessellate_curves)."""
    along = np.asarray(along, np.float32).reshape(-1, 2)
    return info_uvs(along, np.tile(np.float32([0.0, 1.0]), (along.shape[0], 1)))


def spheres(centers, radii):
    """(N, 8) round primitives of spheres."""
    c = np.asarray(centers, np.float32).reshape(-1, 3)
    r = np.broadcast_to(np.asarray(radii, np.float32).reshape(-1), (c.shape[0],))
    return np.concatenate([c, r[:, None], c, r[:, None]], axis=1).astype(np.float32)


def _catmull_rom(p0, p1, p2, p3, t):
    """Uniform Catmull-Rom between p1 and p2 at parameters t (S,), for (K, D) control rows: (K, S, D)."""
    t = t[None, :, None]
    p0, p1, p2, p3 = (p[:, None, :] for p in (p0, p1, p2, p3))
    return 0.5 * (2 * p1 + (p2 - p0) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t * t
                  + (3 * p1 - p0 - 3 * p2 + p3) * t * t * t)


def tessellate_curves(points, radii, offsets, segments=CURVE_SEGMENTS_PER_SPAN, linear=False):
    """(round primitives (M, 8) float32, curve index of each (M,) int32, parameter along its curve at the piece's
    start and end (M, 2) float32) of curves whose control points are points[offsets[i]:offsets[i+1]] (P, 3) with
    radii (P,). Each span between two control points becomes `segments` round cone pieces of a Catmull-Rom curve
    through the points (its first and last point repeated; position and radius alike), or (`linear`) one straight
    piece. A curve of one point is a sphere."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    rad = np.maximum(np.asarray(radii, np.float64).reshape(-1), 0.0)
    offsets = np.asarray(offsets, np.int64).reshape(-1)
    prims, owners, params = [], [], []
    for c in range(offsets.size - 1):
        first, last = int(offsets[c]), int(offsets[c + 1])
        n = last - first
        if n <= 0:
            continue
        rows = np.concatenate([pts[first:last], rad[first:last, None]], axis=1)  # (n, 4)
        if n == 1:
            samples = rows
        elif linear:
            samples = rows
        else:
            padded = np.concatenate([rows[:1], rows, rows[-1:]])
            t = np.arange(segments, dtype=np.float64) / segments
            body = _catmull_rom(padded[:-3], padded[1:-2], padded[2:-1], padded[3:], t).reshape(-1, 4)
            samples = np.concatenate([body, rows[-1:]])
        samples[:, 3] = np.maximum(samples[:, 3], 0.0)
        if samples.shape[0] == 1:
            pieces = np.concatenate([samples, samples], axis=1)
        else:
            pieces = np.concatenate([samples[:-1], samples[1:]], axis=1)
        k = pieces.shape[0]
        prims.append(pieces)
        owners.append(np.full(k, c, np.int32))
        along = np.linspace(0.0, 1.0, k + 1)
        params.append(np.stack([along[:-1], along[1:]], axis=1))
    if not prims:
        return np.zeros((0, ROUND_FLOATS), np.float32), np.zeros(0, np.int32), np.zeros((0, 2), np.float32)
    return (np.concatenate(prims).astype(np.float32), np.concatenate(owners),
            np.concatenate(params).astype(np.float32))
