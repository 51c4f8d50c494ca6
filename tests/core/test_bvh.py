"""BVH structure invariants, quality against a median split, and input validation."""

import numpy as np
import pytest

from addon.core import SceneError, build_bvh
from addon.core import gpu_types as gt
from addon.core.bvh import INTERSECTION_COST, TRAVERSAL_COST

# Every test here runs once with each BVH builder (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("bvh_builder")


def walk(bvh):
    """Every (ref, box_lo, box_hi, depth) of the tree, from the root's two slots down."""
    nodes = bvh.nodes
    raw = nodes.view(np.float32).reshape(-1, 16)
    bits = raw.view(np.uint32)
    out = []
    stack = [(0, 1)]
    while stack:
        node, depth = stack.pop()
        for lo_col, ref_col in ((0, 3), (8, 11)):
            ref = int(bits[node, ref_col])
            lo, hi = raw[node, lo_col:lo_col + 3], raw[node, lo_col + 4:lo_col + 7]
            out.append((ref, lo, hi, depth))
            if not ref & gt.LEAF_FLAG:
                stack.append((ref, depth + 1))
    return out


def leaf_range(ref):
    first = (ref & ~gt.LEAF_FLAG) >> gt.LEAF_COUNT_BITS
    return first, (ref & 7) + 1


def check_invariants(tris, bvh):
    seen = np.zeros(len(tris), np.int64)
    raw = bvh.nodes.view(np.float32).reshape(-1, 16)
    max_depth = 0
    for ref, lo, hi, depth in walk(bvh):
        if ref & gt.LEAF_FLAG:
            first, count = leaf_range(ref)
            assert count <= gt.MAX_LEAF_SIZE
            idx = bvh.triangle_order[first:first + count]
            seen[idx] += 1
            box = tris[idx]
            assert (box.min(axis=(0, 1)) >= lo).all() and (box.max(axis=(0, 1)) <= hi).all()
            max_depth = max(max_depth, depth)
        else:
            # A parent's box for this child contains both of the child's own child boxes.
            child = raw[ref]
            for c in (0, 8):
                assert (child[c:c + 3] >= lo).all() and (child[c + 4:c + 7] <= hi).all()
    # Each triangle in exactly one leaf (a 1-triangle scene puts its leaf in both root slots).
    assert (seen == (2 if len(tris) == 1 else 1)).all()
    assert max_depth == bvh.depth
    # The packed triangles are the originals in BVH order.
    packed = bvh.triangles.view(np.float32).reshape(-1, 16)
    np.testing.assert_array_equal(packed[:, 0:3], tris[bvh.triangle_order, 0])
    np.testing.assert_array_equal(packed.view(np.int32)[:, 3], bvh.triangle_order)


def clustered(rng, n):
    """Uneven scenes are where SAH beats a median split: dense clusters in a large empty box."""
    centres = rng.uniform(-50, 50, (8, 3))
    c = centres[rng.integers(0, 8, n)] + rng.normal(0, 1.0, (n, 3))
    c[: n // 10] = rng.uniform(-50, 50, (n // 10, 3))
    return (c[:, None, :] + rng.normal(0, 0.2, (n, 3, 3))).astype(np.float32)


@pytest.mark.parametrize("n", [1, 2, 3, 9, 100, 5000])
def test_invariants_random(n):
    rng = np.random.default_rng(n)
    tris = clustered(rng, n) if n >= 8 else rng.random((n, 3, 3)).astype(np.float32)
    bvh = build_bvh(tris)
    check_invariants(tris, bvh)
    assert bvh.node_count <= max(n - 1, 1)


def test_invariants_with_identical_and_degenerate_triangles():
    """All-equal centroids cannot be binned; the builder falls back to median splits and still terminates."""
    one = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    tris = np.concatenate([np.repeat(one[None], 500, 0), np.zeros((100, 3, 3), np.float32)])
    bvh = build_bvh(tris)
    check_invariants(tris, bvh)
    assert bvh.depth <= 12


def median_split_sah(tris, leaf=4):
    """SAH cost of an object-median tree (longest centroid axis), the baseline binned SAH should beat."""
    lo, hi = tris.min(axis=1), tris.max(axis=1)
    cen = 0.5 * (lo + hi)

    def area(idx):
        d = hi[idx].max(0) - lo[idx].min(0)
        return d[0] * d[1] + d[1] * d[2] + d[2] * d[0]

    root = area(np.arange(len(tris)))
    total = 0.0
    stack = [np.arange(len(tris))]
    while stack:
        idx = stack.pop()
        if len(idx) <= leaf:
            total += INTERSECTION_COST * area(idx) * len(idx)
            continue
        total += TRAVERSAL_COST * area(idx)
        ext = cen[idx].max(0) - cen[idx].min(0)
        order = idx[np.argsort(cen[idx, np.argmax(ext)], kind="stable")]
        stack += [order[: len(idx) // 2], order[len(idx) // 2:]]
    return total / root


def test_sah_beats_median_split_on_clustered_scene():
    tris = clustered(np.random.default_rng(0), 20000)
    bvh = build_bvh(tris)
    median = median_split_sah(tris)
    assert bvh.sah_cost < 0.85 * median, (bvh.sah_cost, median)


def test_reported_sah_cost_matches_the_tree():
    """Recompute the SAH cost from the node arrays and compare with what the builder reports."""
    tris = clustered(np.random.default_rng(1), 3000)
    bvh = build_bvh(tris)

    def half_area(lo, hi):
        d = np.maximum(hi - lo, 0)
        return d[0] * d[1] + d[1] * d[2] + d[2] * d[0]

    root = half_area(bvh.bounds[0], bvh.bounds[1])
    total = TRAVERSAL_COST * 1.0  # the root node itself
    for ref, lo, hi, _ in walk(bvh):
        a = half_area(lo, hi) / root
        total += a * (INTERSECTION_COST * leaf_range(ref)[1] if ref & gt.LEAF_FLAG else TRAVERSAL_COST)
    assert bvh.sah_cost == pytest.approx(total, rel=1e-4)


def test_nan_and_inf_coordinates_are_named():
    tris = np.random.default_rng(2).random((10, 3, 3)).astype(np.float32)
    tris[3, 1, 2] = np.nan
    tris[7, 0, 0] = np.inf
    with pytest.raises(SceneError, match=r"2 triangle\(s\).*triangle 3, 7"):
        build_bvh(tris)


def test_bad_shape_is_rejected():
    with pytest.raises(ValueError, match="shape"):
        build_bvh(np.zeros((5, 3), np.float32))


def test_progress_callback_can_cancel():
    class Stop(Exception):
        pass

    levels = []

    def progress(level, active):
        levels.append((level, active))
        if level == 2:
            raise Stop

    with pytest.raises(Stop):
        build_bvh(clustered(np.random.default_rng(3), 2000), progress=progress)
    assert levels[0] == (0, 2000)
