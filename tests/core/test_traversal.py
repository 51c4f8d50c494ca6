"""Closest-hit and any-hit traversal on the device against a float64 brute force over every triangle."""

import zlib

import numpy as np
import pytest

from addon.core import Tracer, build_bvh
from tests.core.reference import (brute_force_closest, edge_distance, grazed_in_range, plane_cosine,
                                  ray_triangle_t)

# Every test here runs once with each BVH builder (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("bvh_builder")

T_RTOL = 1e-4  # the bound on t, relative
# Single precision limits what any float32 tracer can promise, and the references below are float64:
# - a hit this close to an edge (world units, times the sine of the grazing angle; coordinates here are ~10 with
#   float32 spacing ~1e-6) may go to the neighbour, or miss;
# - t is ill-conditioned for grazing rays: dot(normal, dir) carries ~1e-7 absolute error, so t's relative error
#   grows like 1e-7 / |cos|. The tolerance adds that term (a few times over), which is < 1e-4 for |cos| > 1e-2.
EDGE_EPS = 1e-4
GRAZING_RTOL = 1e-6

def random_soup(rng, n, size=0.3, spread=10.0):
    centres = rng.uniform(-spread, spread, (n, 1, 3))
    return (centres + rng.normal(0, size, (n, 3, 3))).astype(np.float32)


def long_thin(rng, n):
    """Slivers: one long edge (length ~10) and a tiny height (~1e-3)."""
    a = rng.uniform(-5, 5, (n, 3))
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    side = np.cross(axis, rng.normal(size=(n, 3)))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    b = a + 10 * axis
    c = a + 5 * axis + 1e-3 * side
    return np.stack([a, b, c], axis=1).astype(np.float32)


def with_degenerates(rng, n):
    tris = random_soup(rng, n)
    k = n // 4
    tris[:k, 2] = tris[:k, 0]  # zero-area: two equal vertices
    tris[k:2 * k, 2] = 0.5 * (tris[k:2 * k, 0] + tris[k:2 * k, 1])  # zero-area: collinear
    tris[2 * k:2 * k + 5] = tris[2 * k + 5]  # a point: all three vertices equal
    return tris


def random_rays(rng, n, spread=12.0, inside=False, aim_at=None):
    """Rays from outside the scene (or inside it), half of them aimed at random points of random triangles of
    `aim_at` so that thin scenes are hit often, and near edges too."""
    if inside:  # start inside the scene, so inside many boxes
        o = rng.uniform(-spread * 0.8, spread * 0.8, (n, 3))
    else:
        o = rng.normal(size=(n, 3))
        o = o / np.linalg.norm(o, axis=1, keepdims=True) * spread * 2
    target = rng.uniform(-spread, spread, (n, 3))
    if aim_at is not None:
        k = n // 2
        tri = aim_at[rng.integers(0, len(aim_at), k)].astype(np.float64)
        b = rng.dirichlet((1, 1, 1), k)
        target[:k] = np.einsum("ij,ijk->ik", b, tri)
    d = target - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return o.astype(np.float32), d.astype(np.float32)


def axis_parallel_rays(rng, n, spread=12.0):
    o = rng.uniform(-spread, spread, (n, 3)).astype(np.float32)
    d = np.zeros((n, 3), np.float32)
    axis = rng.integers(0, 3, n)
    d[np.arange(n), axis] = rng.choice([-1.0, 1.0], n)
    return o, d


def check_closest(tracer, tris, o, d, tmin=0.0, tmax=np.inf):
    t_dev, prim_dev, _, _ = tracer.closest(o, d, tmin, tmax)
    t_ref, prim_ref = brute_force_closest(tris, o, d, tmin, tmax)
    hit_dev, hit_ref = prim_dev >= 0, prim_ref >= 0
    # Where only one side hits, the triangle it hit must be grazed at an edge (or at the tmin/tmax bounds).
    one_sided = np.flatnonzero(hit_dev != hit_ref)
    which = np.where(hit_dev, prim_dev, prim_ref)[one_sided]
    near_edge = np.abs(edge_distance(tris, which, o[one_sided], d[one_sided])) < EDGE_EPS
    t_one = ray_triangle_t(tris, which, o[one_sided], d[one_sided])
    at_bound = (np.isclose(t_one, np.broadcast_to(tmin, len(o))[one_sided], rtol=T_RTOL)
                | np.isclose(t_one, np.broadcast_to(tmax, len(o))[one_sided], rtol=T_RTOL))
    bad = one_sided[~(near_edge | at_bound)]
    assert bad.size == 0, f"{bad.size} rays hit on one side only, first {bad[:5]}"
    # Where both hit, t agrees; another triangle is only allowed at the same t (a tie) or at an edge.
    both = np.flatnonzero(hit_dev & hit_ref)
    cos = plane_cosine(tris, prim_ref[both], d[both])
    tol = T_RTOL * np.abs(t_ref[both]) + GRAZING_RTOL * np.abs(t_ref[both]) / np.maximum(cos, 1e-12)
    same_t = np.abs(t_dev[both] - t_ref[both]) <= tol + 1e-6
    other = prim_dev[both] != prim_ref[both]
    edge_tie = np.zeros(both.size, bool)
    if other.any():
        ob = both[other]
        edge_tie[other] = ((np.abs(edge_distance(tris, prim_dev[ob], o[ob], d[ob])) < EDGE_EPS)
                           | (np.abs(edge_distance(tris, prim_ref[ob], o[ob], d[ob])) < EDGE_EPS))
    bad = both[~(same_t | edge_tie)]
    assert bad.size == 0, (f"{bad.size} rays disagree on t, first {bad[:5]}: device {t_dev[bad[:5]]}, "
                           f"reference {t_ref[bad[:5]]}")
    assert both.size > 0.2 * len(o), "the test scene should be hit by a good share of rays"
    return t_ref, prim_ref


def check_occlusion(tracer, tris, o, d, t_ref, prim_ref, tmax):
    occ = tracer.occluded(o, d, 0.0, tmax)
    expect = np.isfinite(t_ref) & (t_ref < tmax)
    hit = prim_ref >= 0
    uncertain = np.zeros(len(o), bool)
    uncertain[hit] = np.abs(edge_distance(tris, prim_ref[hit], o[hit], d[hit])) < EDGE_EPS
    mismatch = np.flatnonzero((occ != expect) & ~uncertain)
    # A ray the reference calls unoccluded may still be blocked by some triangle grazed at an edge.
    bad = [i for i in mismatch if not grazed_in_range(tris, o[i], d[i], 0.0, tmax[i], EDGE_EPS)]
    assert not bad, f"occlusion disagrees for rays {bad[:5]}"


@pytest.mark.parametrize("scene", ["soup", "long_thin", "degenerate"])
@pytest.mark.parametrize("inside", [False, True])
def test_closest_and_any_hit_match_brute_force(device, scene, inside):
    rng = np.random.default_rng([zlib.crc32(scene.encode()), int(inside)])
    make = {"soup": random_soup, "long_thin": long_thin, "degenerate": with_degenerates}[scene]
    tris = make(rng, 3000)
    tracer = Tracer(tris, device)
    o, d = random_rays(rng, 3000, inside=inside, aim_at=tris)
    t_ref, prim_ref = check_closest(tracer, tris, o, d)
    # Occlusion with a finite tmax half-way to the closest hit (must say no) and beyond it (must say yes).
    tmax = np.where(np.isfinite(t_ref), t_ref * rng.choice([0.5, 1.5], len(o)), 5.0).astype(np.float32)
    check_occlusion(tracer, tris, o, d, t_ref, prim_ref, tmax)


def test_axis_parallel_rays(device):
    rng = np.random.default_rng(7)
    tris = random_soup(rng, 4000, size=0.6)
    tracer = Tracer(tris, device)
    o, d = axis_parallel_rays(rng, 4000)
    check_closest(tracer, tris, o, d)


def test_grazing_rays_over_a_grid(device):
    """A triangulated plane z = 0 and rays skimming it at shallow angles, starting just above it."""
    g = np.linspace(-5, 5, 41)
    x0, y0 = np.meshgrid(g[:-1], g[:-1])
    x1, y1 = x0 + (g[1] - g[0]), y0 + (g[1] - g[0])
    z = np.zeros_like(x0)
    a, b = np.stack([x0, y0, z], -1), np.stack([x1, y0, z], -1)
    c, e = np.stack([x1, y1, z], -1), np.stack([x0, y1, z], -1)
    tris = np.concatenate([np.stack([a, b, c], 2).reshape(-1, 3, 3), np.stack([a, c, e], 2).reshape(-1, 3, 3)])
    tris = tris.astype(np.float32)
    rng = np.random.default_rng(3)
    n = 3000
    o = np.stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n), rng.uniform(1e-3, 0.05, n)], -1).astype(np.float32)
    ang = rng.uniform(0, 2 * np.pi, n)
    slope = rng.uniform(1e-3, 0.05, n)
    d = np.stack([np.cos(ang), np.sin(ang), -slope], -1)
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    tracer = Tracer(tris, device)
    check_closest(tracer, tris, o, d)


def test_tmin_tmax_window(device):
    rng = np.random.default_rng(11)
    tris = random_soup(rng, 2000)
    tracer = Tracer(tris, device)
    o, d = random_rays(rng, 2000, aim_at=tris)
    tmin = rng.uniform(0, 15, len(o)).astype(np.float32)
    tmax = (tmin + rng.uniform(0, 25, len(o))).astype(np.float32)
    check_closest(tracer, tris, o, d, tmin, tmax)


def test_empty_and_single_triangle_scenes(device):
    o = np.array([[0.2, 0.2, 1.0], [5, 5, 1]], np.float32)
    d = np.array([[0, 0, -1], [0, 0, -1]], np.float32)
    t, prim, _, _ = Tracer(np.zeros((0, 3, 3), np.float32), device).closest(o, d)
    assert (prim == -1).all() and np.isinf(t).all()
    one = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], np.float32)
    t, prim, _, _ = Tracer(one, device).closest(o, d)
    assert prim.tolist() == [0, -1]
    assert t[0] == pytest.approx(1.0, rel=1e-6)


def test_bvh_reuse_across_tracers(device):
    """A BVH built once can serve several tracers (the render and the tests share the builder's output)."""
    rng = np.random.default_rng(5)
    tris = random_soup(rng, 500)
    bvh = build_bvh(tris)
    o, d = random_rays(rng, 500)
    a = Tracer(bvh, device).closest(o, d)
    b = Tracer(tris, device).closest(o, d)
    assert np.array_equal(a[1], b[1])
