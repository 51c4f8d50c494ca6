"""Independent references for the core tests: brute-force ray/triangle intersection in float64 numpy."""

import numpy as np


def _barycentric(v0, e1, e2, o, d):
    """Moller-Trumbore in float64 with broadcasting: (det, u, v, t)."""
    p = np.cross(d, e2)
    det = np.sum(p * e1, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = o - v0
        u = np.sum(s * p, axis=-1) * inv
        q = np.cross(s, e1)
        v = np.sum(d * q, axis=-1) * inv
        t = np.sum(q * e2, axis=-1) * inv
    return det, u, v, t


def brute_force_closest(tris, origins, directions, tmin=0.0, tmax=np.inf, chunk=128):
    """For each ray, the closest triangle hit in (tmin, tmax) over ALL triangles, in float64.
    Returns (t, prim): t = inf and prim = -1 on a miss."""
    tris = np.asarray(tris, np.float64)
    o_all = np.asarray(origins, np.float64)
    d_all = np.asarray(directions, np.float64)
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    n = o_all.shape[0]
    t_out = np.full(n, np.inf)
    prim_out = np.full(n, -1, np.int64)
    tmin = np.broadcast_to(np.asarray(tmin, np.float64), n)
    tmax = np.broadcast_to(np.asarray(tmax, np.float64), n)
    for s in range(0, n, chunk):
        o, d = o_all[s:s + chunk, None, :], d_all[s:s + chunk, None, :]
        det, u, v, t = _barycentric(v0[None], e1[None], e2[None], o, d)
        with np.errstate(invalid="ignore"):
            ok = (det != 0) & (u >= 0) & (v >= 0) & (u + v <= 1)
            ok &= (t > tmin[s:s + chunk, None]) & (t < tmax[s:s + chunk, None])
        t = np.where(ok, t, np.inf)
        best = np.argmin(t, axis=1)
        tb = t[np.arange(best.size), best]
        t_out[s:s + chunk] = tb
        prim_out[s:s + chunk] = np.where(np.isfinite(tb), best, -1)
    return t_out, prim_out


def edge_distance(tris, prim, origins, directions):
    """How robustly ray i hits (or misses) triangle prim[i]: the distance from the point where the ray meets the
    triangle's plane to the nearest edge (negative outside), times the sine of the ray's angle to the plane.

    Single precision moves a grazing ray's hit point along the plane by (rounding / sine), so this is the
    quantity to compare with float32 rounding when deciding that a disagreement is a near-edge tie."""
    tris = np.asarray(tris, np.float64)[prim]
    o, d = np.asarray(origins, np.float64), np.asarray(directions, np.float64)
    v0, v1, v2 = tris[:, 0], tris[:, 1], tris[:, 2]
    det, u, v, _ = _barycentric(v0, v1 - v0, v2 - v0, o, d)
    normal = np.cross(v1 - v0, v2 - v0)
    twice_area = np.linalg.norm(normal, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        heights = [twice_area / np.linalg.norm(b - a, axis=1) for a, b in ((v1, v2), (v2, v0), (v0, v1))]
        dist = np.minimum(np.minimum((1 - u - v) * heights[0], u * heights[1]), v * heights[2])
        sine = np.abs(np.sum(normal * d, axis=1)) / (twice_area * np.linalg.norm(d, axis=1))
    return np.where(np.isfinite(dist), dist * sine, 0.0)


def plane_cosine(tris, prim, directions):
    """|cos| of the angle between each ray and the normal of triangle prim[i] (0 for degenerate triangles)."""
    tris = np.asarray(tris, np.float64)[prim]
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    d = np.asarray(directions, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.abs(np.sum(n * d, axis=1)) / (np.linalg.norm(n, axis=1) * np.linalg.norm(d, axis=1))
    return np.nan_to_num(c)


def ray_triangle_t(tris, prim, origins, directions):
    """t (float64) at which each ray meets the plane of triangle prim[i]."""
    tris = np.asarray(tris, np.float64)[prim]
    _, _, _, t = _barycentric(tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0],
                              np.asarray(origins, np.float64), np.asarray(directions, np.float64))
    return t


def grazed_in_range(tris, origin, direction, tmin, tmax, eps):
    """Whether the ray passes within `eps` (edge_distance's measure) of some triangle's edge at t in
    (tmin, tmax): a hit there is a float32 coin toss."""
    n = len(tris)
    o = np.broadcast_to(np.asarray(origin, np.float64), (n, 3))
    d = np.broadcast_to(np.asarray(direction, np.float64), (n, 3))
    prim = np.arange(n)
    t = ray_triangle_t(tris, prim, o, d)
    with np.errstate(invalid="ignore"):
        in_range = (t > tmin * (1 - 1e-4)) & (t < tmax * (1 + 1e-4))
    return bool((in_range & (np.abs(edge_distance(tris, prim, o, d)) < eps)).any())
