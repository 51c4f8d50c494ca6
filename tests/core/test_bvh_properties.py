"""Property-based BVH tests (hypothesis): random and degenerate triangle soups under random affine transforms.

Every build must keep the structural invariants of tests/core/test_bvh.py (each triangle in exactly one leaf,
leaf boxes contain their triangles, parent boxes contain their children, the stored depth is the real one, the
packed triangles are the inputs in BVH order), and NaN or infinite input must be refused with a SceneError
that names a bad triangle. Example counts are small to keep CI fast."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from addon.core import SceneError, build_bvh
from addon.core.errors import RenderCancelled

from .test_bvh import check_invariants

# Every test here runs once with each BVH builder (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("bvh_builder")

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def soups(draw, max_triangles=300):
    """(N, 3, 3) float32 triangles: random ones mixed with zero-area faces (a repeated corner, three collinear
    corners, a single point), exact duplicates and huge or tiny scales, under a random affine transform."""
    n = draw(st.integers(0, max_triangles))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    tris = rng.uniform(-1, 1, (n, 3, 3))
    if n:
        kinds = rng.integers(0, 6, n)  # 0-2 ordinary, 3 repeated corner, 4 collinear, 5 one point
        tris[kinds == 3, 2] = tris[kinds == 3, 0]
        t = rng.uniform(0, 1, (int(np.sum(kinds == 4)), 1))
        tris[kinds == 4, 2] = tris[kinds == 4, 0] + t * (tris[kinds == 4, 1] - tris[kinds == 4, 0])
        tris[kinds == 5] = tris[kinds == 5, :1]
        if draw(st.booleans()):  # exact duplicates: many identical centroids defeat binning
            dup = rng.integers(0, n, n // 2)
            tris[rng.integers(0, n, n // 2)] = tris[dup]
        if draw(st.booleans()):  # a thin slab: one axis flat
            tris[..., rng.integers(0, 3)] = 0.0
    scale = draw(st.sampled_from([1e-6, 1e-2, 1.0, 1e3, 1e6]))
    matrix = rng.normal(size=(3, 3)) * scale
    if draw(st.booleans()):
        matrix[:, rng.integers(0, 3)] = 0.0  # a zero-scale axis flattens every triangle
    offset = rng.uniform(-1, 1, 3) * draw(st.sampled_from([0.0, 1.0, 1e4]))
    return (tris @ matrix.T + offset).astype(np.float32)


@SETTINGS
@given(soups())
def test_random_and_degenerate_soups_keep_every_invariant(tris):
    bvh = build_bvh(tris)
    stats = bvh.stats()
    if len(tris) == 0:  # one root whose two slots hold an empty leaf (the kernels test the count first)
        assert stats["triangles"] == 0 and bvh.node_count == 1
        return
    check_invariants(tris, bvh)
    assert stats["triangles"] == len(tris)
    assert np.isfinite(stats["sah_cost"]) and stats["sah_cost"] >= 0
    np.testing.assert_array_equal(bvh.bounds[0], tris.min(axis=(0, 1)))
    np.testing.assert_array_equal(bvh.bounds[1], tris.max(axis=(0, 1)))


@settings(max_examples=40, deadline=None)
@given(soups(max_triangles=60), st.data())
def test_nan_or_infinite_vertices_are_refused_naming_the_triangle(tris, data):
    if len(tris) == 0:
        tris = np.zeros((1, 3, 3), np.float32)
    bad = data.draw(st.integers(0, len(tris) - 1))
    corner, axis = data.draw(st.integers(0, 2)), data.draw(st.integers(0, 2))
    tris = tris.copy()
    tris[bad, corner, axis] = data.draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    with pytest.raises(SceneError, match=rf"triangle .*\b{bad}\b"):
        build_bvh(tris)


@settings(max_examples=10, deadline=None)
@given(st.integers(2, 4000), st.integers(0, 30))
def test_a_progress_callback_that_raises_cancels_the_build(n, stop_at):
    """The engine cancels a BVH build by raising from its progress callback; the exception comes out of
    build_bvh (from whichever of the two build threads saw it first) and the other thread stops at its next
    level: at most one more progress call (a thread already inside the callback). A build with fewer levels
    reports every one: level 0 with all triangles, then each subtree level up to the BVH's depth."""
    rng = np.random.default_rng(n)
    tris = rng.uniform(-1, 1, (n, 3, 3)).astype(np.float32)
    calls = []

    def progress(level, active):
        calls.append((level, active))
        if len(calls) > stop_at:
            raise RenderCancelled("test")

    try:
        bvh = build_bvh(tris, progress=progress)
    except RenderCancelled:
        assert stop_at + 1 <= len(calls) <= stop_at + 2, (stop_at, calls)
    else:  # the build had fewer levels than stop_at: it must then be complete and valid
        check_invariants(tris, bvh)
        assert calls[0] == (0, n) and max(level for level, _ in calls) == bvh.stats()["depth"], calls
