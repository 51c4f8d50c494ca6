"""Binned-SAH BVH builders: the compiled one (native/bvh_build.c through core/native_bvh.py, depth first; where its
library is installed) and this module's numpy one, which `chosen_builder` falls back to. Both make the tree
described here, under the same leaf rules, cost model and output layout.

The numpy builder builds the tree top-down one level at a time: every segment (a run of triangles that will
become a node or a leaf) of a level is binned and split in the same few numpy operations, so the Python loop runs
once per level, not once per node. Splits follow Wald's binned SAH (centroids binned along the axis of largest
centroid extent; the compiled builder bins all three); a segment that binning cannot split (all centroids in one
bin) and that is too large for a leaf is split at its median position instead, so the build always terminates
with leaves of at most MAX_LEAF_SIZE triangles.

Output layout (see kernels/types.h): flat node records holding both children's boxes and references; a reference
is a node index, or, with LEAF_FLAG set, `first << 3 | (count - 1)` into the BVH's triangle order.
"""

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import gpu_types as gt
from . import native_bvh
from .native_bvh import address
from .scene import check_finite_triangles

BIN_COUNT = 16
TRAVERSAL_COST = 1.0  # cost of visiting a node, relative to one triangle test
INTERSECTION_COST = 1.0
MAX_TRIANGLES = 1 << (31 - gt.LEAF_COUNT_BITS)  # what a leaf reference can address
# Segments this small become leaves without a split: splitting two triangles saves a fraction of a triangle
# test per ray at best (SAH cost +3% on a 1M soup), while it removes the deepest, widest level of the build and
# 40% of the nodes.
SMALL_LEAF = 2
BUILDERS = ("compiled", "numpy")
# Below this many triangles both root subtrees are built in the calling thread: a thread pool's start costs more
# than it saves, and independent small meshes already build side by side (core.scene_bvh).
PARALLEL_MIN_TRIANGLES = 20_000


@dataclass
class BVH:
    nodes: np.ndarray  # (M,) gpu_types.BVH_NODE
    triangles: np.ndarray  # (N,) gpu_types.PACKED_TRIANGLE, in BVH order
    triangle_order: np.ndarray  # (N,) int32: original index of each BVH-order triangle
    depth: int  # inner-node levels on the longest root-to-leaf path (the traversal stack needs this many)
    leaf_count: int
    sah_cost: float  # expected cost of a ray through the root box, in triangle tests
    bounds: np.ndarray  # (2, 3) scene box

    @property
    def node_count(self):
        return int(self.nodes.shape[0])

    @property
    def stack_size(self):
        return max(self.depth, 1) + 1

    def stats(self):
        return {"triangles": int(self.triangles.shape[0]), "nodes": self.node_count, "leaves": self.leaf_count,
                "depth": self.depth, "sah_cost": self.sah_cost}


def _half_area(lo, hi):
    """Half the surface area of boxes given as (..., 3) corners; empty boxes (lo > hi) give 0."""
    d = np.maximum(hi - lo, 0.0)
    return d[..., 0] * d[..., 1] + d[..., 1] * d[..., 2] + d[..., 2] * d[..., 0]


def _half_area_rows(lo, hi):
    """_half_area for boxes stored with the axis first: (3, ...) arrays."""
    dx, dy, dz = hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]
    return dx * dy + dy * dz + dz * dx


def _leaf_ref(first, count):
    return (np.uint32(gt.LEAF_FLAG) | (first.astype(np.uint32) << np.uint32(gt.LEAF_COUNT_BITS))
            | (count.astype(np.uint32) - np.uint32(1)))


class _NodeStore:
    """Growable node arrays: both child boxes and both child references of every inner node."""

    def __init__(self, capacity):
        self.lo = np.zeros((capacity, 2, 3), np.float32)
        self.hi = np.zeros((capacity, 2, 3), np.float32)
        self.ref = np.zeros((capacity, 2), np.uint32)
        self.count = 0

    def allocate(self, n):
        first = self.count
        self.count += n
        return np.arange(first, first + n, dtype=np.int64)


def chosen_builder(builder=None):
    """The builder a build uses: `builder`, else $CLRT_BVH_BUILDER ("compiled", "numpy" or "auto"), where auto
    (the default) is the compiled builder where its library is installed and numpy elsewhere."""
    name = builder or os.environ.get("CLRT_BVH_BUILDER") or "auto"
    if name == "auto":
        return "compiled" if native_bvh.library() is not None else "numpy"
    if name not in BUILDERS:
        raise ValueError(f"unknown BVH builder {name!r}: choose one of {', '.join(BUILDERS)} or auto")
    if name == "compiled" and native_bvh.library() is None:
        raise RuntimeError("the compiled BVH builder is not installed (scripts/build_native.py builds it; "
                           "$CLRT_BVH_LIBRARY may name the library)")
    return name


def build_bvh(triangles, progress=None, builder=None):
    """Build a BVH over (N, 3, 3) float32 triangles, with the compiled builder or the numpy one (chosen_builder).

    The root is split first; its two subtrees are then built in two threads (the compiled builder releases the
    GIL, numpy inside its loops, so they run on two cores) and joined under the root. `progress(level,
    active_triangles)` is called from those threads, once per level of each subtree by the numpy builder, and
    at each new depth and every 65,536 triangles placed in leaves by the compiled one; it may raise to cancel the
    build."""
    tris = np.ascontiguousarray(triangles, dtype=np.float32)
    if tris.ndim != 3 or tris.shape[1:] != (3, 3):
        raise ValueError(f"triangles must have shape (N, 3, 3), not {tris.shape}")
    n = tris.shape[0]
    if n >= MAX_TRIANGLES:
        raise ValueError(f"{n} triangles exceed the BVH's limit of {MAX_TRIANGLES - 1}")
    if chosen_builder(builder) == "compiled":
        return _build_compiled(tris, progress)
    check_finite_triangles(tris)

    # (3, N), structure of arrays: each row is contiguous for reductions. Elementwise over the three vertices:
    # several times faster than reducing over the middle axis.
    box_lo = np.ascontiguousarray(np.minimum(np.minimum(tris[:, 0], tris[:, 1]), tris[:, 2]).T)
    box_hi = np.ascontiguousarray(np.maximum(np.maximum(tris[:, 0], tris[:, 1]), tris[:, 2]).T)
    if n == 0:
        return _trivial_bvh(tris, np.zeros((2, 3), np.float32))
    scene_lo, scene_hi = box_lo.min(axis=1), box_hi.max(axis=1)
    bounds = np.stack([scene_lo, scene_hi])
    root_area = max(float(_half_area(scene_lo, scene_hi)), 1e-30)
    if n == 1:
        return _trivial_bvh(tris, bounds)

    if progress is not None:
        progress(0, n)
    _, side, _, _ = _plan_splits(box_lo, box_hi, np.zeros(n, np.int32), np.zeros(1, np.int64), np.array([n]),
                                 scene_lo[None], scene_hi[None], force=True)
    halves = [np.flatnonzero(side == k).astype(np.int32) for k in (0, 1)]
    cancelled = threading.Event()

    def build_half(prim):
        def level_done(level, active):
            if cancelled.is_set():
                raise _Cancelled
            if progress is not None:
                try:
                    progress(level + 1, active)
                except BaseException:
                    cancelled.set()
                    raise
        sub = _build_subtree(np.take(box_lo, prim, axis=1), np.take(box_hi, prim, axis=1), prim, level_done)
        return sub, pack_triangles(tris, sub.order)  # packing in the thread too: it is a tenth of the build

    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = [pool.submit(build_half, prim) for prim in halves]
        try:
            (left, left_packed), (right, right_packed) = [f.result() for f in futures]
        except _Cancelled:  # the other half raised the user's exception; report that one
            for f in futures:
                if f.exception() is not None and not isinstance(f.exception(), _Cancelled):
                    raise f.exception() from None
            raise

    # Join: node 0 is the root; the left subtree's nodes follow it, then the right's.
    n_left = halves[0].size
    count = 1 + left.store.count + right.store.count
    joined = _NodeStore(count)
    joined.allocate(count)
    for k, (sub, prim) in enumerate(((left, halves[0]), (right, halves[1]))):
        node_offset = 1 + (0 if k == 0 else left.store.count)
        first_offset = 0 if k == 0 else n_left
        joined.lo[0, k], joined.hi[0, k] = box_lo[:, prim].min(axis=1), box_hi[:, prim].max(axis=1)
        joined.ref[0, k] = _offset_refs(np.array([sub.root_ref], np.uint32), node_offset, first_offset)[0]
        span = slice(node_offset, node_offset + sub.store.count)
        joined.lo[span], joined.hi[span] = sub.store.lo[:sub.store.count], sub.store.hi[:sub.store.count]
        joined.ref[span] = _offset_refs(sub.store.ref[:sub.store.count], node_offset, first_offset)
    order = np.concatenate([left.order, right.order])
    sah = (TRAVERSAL_COST * root_area + left.cost + right.cost) / root_area
    return _finish(tris, joined, order, depth=1 + max(left.depth, right.depth), leaves=left.leaves + right.leaves,
                   sah=sah, bounds=bounds, packed=np.concatenate([left_packed, right_packed]))


def _trivial_bvh(tris, bounds):
    """The BVH of zero or one triangle: one root node whose two slots hold the same leaf. An empty scene keeps
    leaf (0, 1) in both slots (the kernels test tri_count == 0 before traversing); one triangle sits in both, so
    no slot needs an empty box (a slab test cannot reject an inverted one)."""
    n = tris.shape[0]
    store = _NodeStore(1)
    store.allocate(1)
    store.ref[0] = _leaf_ref(np.zeros(2, np.int64), np.ones(2, np.int64))
    if n == 0:
        return _finish(tris, store, np.zeros(0, np.int32), depth=1, leaves=0, sah=0.0, bounds=bounds)
    store.lo[0], store.hi[0] = bounds[0], bounds[1]
    return _finish(tris, store, np.zeros(1, np.int32), depth=1, leaves=1, sah=TRAVERSAL_COST + INTERSECTION_COST,
                   bounds=bounds)


def _build_compiled(tris, progress):
    """build_bvh by native/bvh_build.c: the prims (boxes), the root split, then both subtrees in two threads,
    then the packed triangles in two threads, joined under the root into one node array."""
    n = tris.shape[0]
    if n >= PARALLEL_MIN_TRIANGLES:
        with ThreadPoolExecutor(max_workers=2) as pool:
            return _build_compiled_with(tris, progress, lambda f, args: list(pool.map(lambda a: f(*a), args)))
    return _build_compiled_with(tris, progress, lambda f, args: [f(*a) for a in args])


def _build_compiled_with(tris, progress, run_both):
    lib = native_bvh.library()
    n = tris.shape[0]
    # The prims live in the first half of the packed triangles' buffer: they are done with before the triangles
    # are packed, and fresh memory is expensive here (the kernel zeroes every page on its first touch).
    packed = np.empty((n, 16), np.float32)
    prims = packed.reshape(-1).view(native_bvh.PRIM)[:n]
    halves = [(0, n // 2), (n // 2, n - n // 2)]
    part_bounds = np.empty((2, 2, 3), np.float32)

    def make_prims(k, first, count):
        return lib.clrt_triangle_prims(address(tris, first), count, address(prims, first),
                                       address(part_bounds[k]), first)

    if sum(run_both(make_prims, [(k, *h) for k, h in enumerate(halves)])):
        check_finite_triangles(tris)  # raises, naming the triangles
    bounds = np.stack([part_bounds[:, 0].min(axis=0), part_bounds[:, 1].max(axis=0)])
    if n <= 1:
        return _trivial_bvh(tris, bounds if n else np.zeros((2, 3), np.float32))
    if progress is not None:
        progress(0, n)
    child_boxes = np.empty((2, 2, 3), np.float32)  # (side, lo/hi, axis)
    n_left = lib.clrt_split_root(address(prims), n, address(child_boxes))
    if n_left < 0:
        raise MemoryError("the compiled BVH builder ran out of memory")
    order = np.empty(n, np.int32)
    cancelled = threading.Event()
    errors = []

    def report(context, depth, remaining):
        if cancelled.is_set():
            return 1
        if progress is not None:
            try:
                progress(depth + 1, remaining)
            except BaseException as exc:  # Esc: the user's exception goes to the caller, both halves stop
                errors.append(exc)
                cancelled.set()
                return 1
        return 0

    callback = native_bvh.PROGRESS(report)
    # One node array for the whole tree: the root, then room for each subtree's at most count - 1 nodes.
    nodes = np.zeros(n - 1, gt.BVH_NODE)
    regions = [(0, n_left, 1), (n_left, n - n_left, n_left)]  # (first triangle, count, first node)

    def build_half(first, count, node_first):
        stats = np.zeros(4, np.int64)
        cost = np.zeros(1, np.float64)
        status = lib.clrt_build(address(prims, first), count, address(nodes, node_first), node_first, first,
                                address(stats), address(cost), callback, None)
        if status == native_bvh.STATUS_NO_MEMORY:
            raise MemoryError("the compiled BVH builder ran out of memory")
        if status != native_bvh.STATUS_OK:
            cancelled.set()
            return None
        lib.clrt_prim_order(address(prims, first), count, address(order, first))
        return stats, float(cost[0])

    subs = run_both(build_half, regions)
    if errors:
        raise errors[0]
    if cancelled.is_set():
        raise _Cancelled
    del prims  # overwritten from here on

    def pack(*parts):
        for first, count in parts:
            lib.clrt_pack_triangles(address(tris), address(order, first), count, address(packed, first))

    # Rows [0, n/2) lie where the prims were, rows [n/2, n) on pages not touched yet, which cost far more: each
    # thread packs a quarter of both.
    q = [0, n // 4, n // 2, n // 2 + (n - n // 2) // 2, n]
    run_both(pack, [((q[0], q[1] - q[0]), (q[2], q[3] - q[2])), ((q[1], q[2] - q[1]), (q[3], q[4] - q[3]))])
    (left, left_cost), (right, right_cost) = subs
    left_nodes, right_nodes = int(left[0]), int(right[0])
    lib.clrt_move_nodes(address(nodes), n_left, right_nodes, 1 + left_nodes)
    right_root = int(right[1])
    if not right_root & gt.LEAF_FLAG:
        right_root -= n_left - 1 - left_nodes
    raw = nodes.view(np.float32).reshape(-1, 16)
    bits = nodes.view(np.uint32).reshape(-1, 16)
    for k, ref in enumerate((int(left[1]), right_root)):
        raw[0, 8 * k:8 * k + 3], raw[0, 8 * k + 4:8 * k + 7] = child_boxes[k, 0], child_boxes[k, 1]
        bits[0, 8 * k + 3] = ref
    del raw, bits
    nodes.resize(1 + left_nodes + right_nodes, refcheck=False)  # realloc: the unused tail goes back
    root_area = max(float(_half_area(bounds[0], bounds[1])), 1e-30)
    sah = (TRAVERSAL_COST * root_area + left_cost + right_cost) / root_area
    return BVH(nodes=nodes, triangles=packed.view(gt.PACKED_TRIANGLE).reshape(n), triangle_order=order,
               depth=1 + max(int(left[2]), int(right[2])), leaf_count=int(left[3] + right[3]), sah_cost=float(sah),
               bounds=bounds)


class _Cancelled(Exception):
    """Stops the second half of a build when the first half's progress callback raised."""


@dataclass
class _Subtree:
    store: _NodeStore  # nodes with local indices; leaf references count triangles from the subtree's first
    root_ref: int  # node 0, or a leaf when the whole subtree is one leaf
    order: np.ndarray  # the subtree's triangle ids (as given) in BVH order
    depth: int  # inner-node levels (0 for a single leaf)
    leaves: int
    cost: float  # SAH sum, not yet divided by the root's area


def _offset_refs(refs, node_offset, first_offset):
    """Move references into a joined tree: node indices by node_offset, leaf ranges by first_offset."""
    refs = refs.astype(np.uint32)
    leaf = (refs & np.uint32(gt.LEAF_FLAG)) != 0
    return np.where(leaf, refs + np.uint32(first_offset << gt.LEAF_COUNT_BITS), refs + np.uint32(node_offset))


def _build_subtree(box_lo, box_hi, prim, level_done):
    """Build a tree over one set of triangles (boxes as (3, T) rows, ids `prim`), a level at a time."""
    n = prim.size
    store = _NodeStore(max(n, 1))  # a binary tree whose leaves hold >= 1 triangle has < n inner nodes
    order = np.zeros(n, np.int32)
    root_ref = None
    # The working set: triangles of the segments still to be processed, contiguous per segment.
    seg_start = np.zeros(1, np.int64)  # start of each segment in the working arrays
    seg_count = np.array([n], np.int64)
    seg_global = np.zeros(1, np.int64)  # where its triangles go in the subtree's order
    seg_parent = np.array([-1], np.int64)  # node and side whose reference this segment fills (-1: the root)
    seg_side = np.zeros(1, np.int64)
    seg_lo, seg_hi = _segment_boxes(box_lo, box_hi, seg_start)
    cost = 0.0
    leaves = 0
    level = 0
    while seg_count.size:
        level_done(level, int(seg_count.sum()))
        nseg = seg_count.size
        sid = np.repeat(np.arange(nseg, dtype=np.int32), seg_count)
        split, side, child_lo, child_hi = _plan_splits(box_lo, box_hi, sid, seg_start, seg_count, seg_lo, seg_hi,
                                                       force=False)
        is_leaf = ~split
        local = np.arange(sid.size) - np.take(seg_start, sid)  # position of each triangle in its segment

        # Leaves: write their references and their triangles' final positions.
        if is_leaf.any():
            leaf_seg = np.flatnonzero(is_leaf)
            refs = _leaf_ref(seg_global[leaf_seg], seg_count[leaf_seg])
            if level == 0:
                root_ref = int(refs[0])
            else:
                store.ref[seg_parent[leaf_seg], seg_side[leaf_seg]] = refs
            in_leaf = np.take(is_leaf, sid)
            order[(np.take(seg_global, sid) + local)[in_leaf]] = prim[in_leaf]
            areas = _half_area(seg_lo[leaf_seg], seg_hi[leaf_seg])
            cost += float((areas * seg_count[leaf_seg]).sum()) * INTERSECTION_COST
            leaves += leaf_seg.size

        split_seg = np.flatnonzero(split)
        if split_seg.size == 0:
            break
        # Inner nodes: allocate, link from the parent, store both child boxes.
        node = store.allocate(split_seg.size)
        if level == 0:
            root_ref = int(node[0])
        else:
            store.ref[seg_parent[split_seg], seg_side[split_seg]] = node.astype(np.uint32)
        cost += float(_half_area(seg_lo[split_seg], seg_hi[split_seg]).sum()) * TRAVERSAL_COST

        # Partition the triangles of split segments into their two children, keeping each side's order.
        keep = np.take(split, sid)
        rank_of_split = np.cumsum(split) - 1
        child = 2 * np.take(rank_of_split, sid) + side  # child segment of each triangle (for kept ones)
        right_before = np.cumsum(side) - side  # exclusive prefix count of right-side triangles
        rank_right = right_before - np.take(right_before[seg_start], sid)
        rank_in_child = np.where(side == 1, rank_right, local - rank_right)
        child_count = np.bincount(child[keep], minlength=2 * split_seg.size)
        child_start = np.cumsum(child_count) - child_count
        new_pos = child_start[child[keep]] + rank_in_child[keep]
        gather = np.empty(new_pos.size, np.int64)
        gather[new_pos] = np.flatnonzero(keep)
        # np.take: a few times faster than fancy indexing for these gathers
        prim = np.take(prim, gather)
        box_lo = np.take(box_lo, gather, axis=1)
        box_hi = np.take(box_hi, gather, axis=1)

        left_count = child_count[0::2]
        seg_start = child_start
        seg_count = child_count
        seg_global = np.stack([seg_global[split_seg], seg_global[split_seg] + left_count], axis=1).ravel()
        seg_parent = np.repeat(node, 2)
        seg_side = np.tile(np.array([0, 1], np.int64), split_seg.size)
        store.lo[node], store.hi[node] = child_lo, child_hi
        seg_lo, seg_hi = child_lo.reshape(-1, 3), child_hi.reshape(-1, 3)
        level += 1
    return _Subtree(store=store, root_ref=root_ref, order=order, depth=level, leaves=leaves, cost=cost)


def _sweep(bins, op):
    """Running op over the bins (3, B, S) from the first bin and from the last: (prefix[:, :-1], suffix[:, 1:]),
    i.e. for each split after bin j the left and the right side. One contiguous vector operation per bin, over
    all segments (ufunc.accumulate along the middle axis strides through memory instead)."""
    prefix = np.empty_like(bins)
    suffix = np.empty_like(bins)
    prefix[:, 0] = bins[:, 0]
    suffix[:, -1] = bins[:, -1]
    nbins = bins.shape[1]
    for j in range(1, nbins):
        op(prefix[:, j - 1], bins[:, j], out=prefix[:, j])
        op(suffix[:, nbins - j], bins[:, nbins - j - 1], out=suffix[:, nbins - j - 1])
    return prefix[:, :-1], suffix[:, 1:]


def _level_bin_count(seg_count):
    """Bins for a level: BIN_COUNT, but no more than the 90th-percentile segment size (rounded up to a power of
    two): deep levels hold hundreds of thousands of segments of a few triangles, for which more bins than
    triangles buy nothing, while the bin arrays grow as bins x segments."""
    typical = int(np.percentile(seg_count, 90)) if seg_count.size > 64 else int(seg_count.max())
    return int(min(BIN_COUNT, max(2, 1 << max(typical - 1, 1).bit_length())))


def _plan_splits(box_lo, box_hi, sid, seg_start, seg_count, seg_lo, seg_hi, force):
    """For every segment of a level: split it or not, and each triangle's side (0 left, 1 right)."""
    nseg = seg_count.size
    cen = box_lo + box_hi  # (3, T): twice the centroids; binning only needs them up to scale
    cmin = np.stack([np.minimum.reduceat(cen[k], seg_start) for k in range(3)], axis=1)  # (S, 3)
    cmax = np.stack([np.maximum.reduceat(cen[k], seg_start) for k in range(3)], axis=1)
    extent = cmax - cmin
    axis = np.argmax(extent, axis=1)
    ext = extent[np.arange(nseg), axis]
    origin = cmin[np.arange(nseg), axis]
    # One bin count for the level, at most the largest segment's size: deep levels, where every segment is
    # small, then sweep few bins. Bin arrays are bin-major (3, bins, segments), so every sweep step is one
    # contiguous vector operation over all segments of the level.
    nbins = _level_bin_count(seg_count)
    scale = np.where(ext > 0, nbins / np.where(ext > 0, ext, 1), 0).astype(np.float32)
    axis_t = np.take(axis, sid)
    along = np.where(axis_t == 0, cen[0], np.where(axis_t == 1, cen[1], cen[2]))
    along -= np.take(origin, sid)
    along *= np.take(scale, sid)
    bins = along.astype(np.int32)
    np.minimum(bins, nbins - 1, out=bins)  # the far end lands on nbins exactly
    key = bins * nseg + sid

    counts = np.bincount(key, minlength=nbins * nseg).reshape(nbins, nseg).astype(np.float32)  # exact < 2^24
    bin_lo = np.full((3, nbins * nseg), np.inf, np.float32)
    bin_hi = np.full((3, nbins * nseg), -np.inf, np.float32)
    for k in range(3):
        np.minimum.at(bin_lo[k], key, box_lo[k])
        np.maximum.at(bin_hi[k], key, box_hi[k])
    bin_lo = bin_lo.reshape(3, nbins, nseg)
    bin_hi = bin_hi.reshape(3, nbins, nseg)

    # Sweep the bins from both ends: candidate j splits after bin j.
    if nbins >= 2:
        left_lo, right_lo = _sweep(bin_lo, np.minimum)
        left_hi, right_hi = _sweep(bin_hi, np.maximum)
        left_n = np.cumsum(counts, axis=0)[:-1]
        right_n = seg_count[None, :].astype(np.float32) - left_n
        with np.errstate(invalid="ignore", over="ignore"):  # empty sides give inf - inf: masked out below
            cost = _half_area_rows(left_lo, left_hi) * left_n + _half_area_rows(right_lo, right_hi) * right_n
        cost = np.where((left_n > 0) & (right_n > 0), cost, np.inf)
        best_bin = np.argmin(cost, axis=0).astype(np.int32)  # split after this bin
        best_cost = cost[best_bin, np.arange(nseg)]
    else:
        best_bin = np.zeros(nseg, np.int32)
        best_cost = np.full(nseg, np.inf)

    parent_area = np.maximum(_half_area(seg_lo, seg_hi), 1e-30)
    split_cost = TRAVERSAL_COST + INTERSECTION_COST * best_cost / parent_area
    leaf_cost = INTERSECTION_COST * seg_count
    binned_ok = np.isfinite(best_cost)
    too_big = seg_count > gt.MAX_LEAF_SIZE
    split = binned_ok & ((split_cost < leaf_cost) | too_big | force) & ((seg_count > SMALL_LEAF) | force)
    median = ~binned_ok & (too_big | (force & (seg_count > 1)))
    split |= median

    side = (bins > np.take(best_bin, sid)).astype(np.int32)
    # The children's boxes come with the sweep: the union of a side's bins is exactly the box of its triangles.
    s = np.flatnonzero(split)
    child_lo = np.empty((s.size, 2, 3), np.float32)
    child_hi = np.empty((s.size, 2, 3), np.float32)
    if nbins >= 2:
        b = np.minimum(best_bin[s], nbins - 2)
        child_lo[:, 0], child_hi[:, 0] = left_lo[:, b, s].T, left_hi[:, b, s].T
        child_lo[:, 1], child_hi[:, 1] = right_lo[:, b, s].T, right_hi[:, b, s].T
    med_t = np.take(median, sid)
    if med_t.any():  # rare: no binned split exists, so halve by position and measure both halves
        local = np.arange(sid.size) - np.take(seg_start, sid)
        side[med_t] = (local[med_t] >= (np.take(seg_count, sid) // 2)[med_t])
        ms = np.flatnonzero(median[s])
        m = s[ms]
        starts = np.stack([seg_start[m], seg_start[m] + seg_count[m] // 2, seg_start[m] + seg_count[m]], 1).ravel()
        for k in range(3):  # reduceat over [start, mid), [mid, end), [end, ...): padding makes `end` valid
            lo = np.minimum.reduceat(np.append(box_lo[k], np.float32(0)), starts).reshape(-1, 3)
            hi = np.maximum.reduceat(np.append(box_hi[k], np.float32(0)), starts).reshape(-1, 3)
            child_lo[ms, :, k], child_hi[ms, :, k] = lo[:, :2], hi[:, :2]
    return split, side, child_lo, child_hi


def _segment_boxes(box_lo, box_hi, starts):
    """Exact boxes of contiguous runs beginning at `starts` (each ends where the next begins)."""
    lo = np.stack([np.minimum.reduceat(box_lo[k], starts) for k in range(3)], axis=1)
    hi = np.stack([np.maximum.reduceat(box_hi[k], starts) for k in range(3)], axis=1)
    return lo, hi


def _pack_nodes(store):
    m = store.count
    raw = np.zeros((m, 16), np.float32)
    raw[:, 0:3], raw[:, 4:7] = store.lo[:m, 0], store.hi[:m, 0]
    raw[:, 8:11], raw[:, 12:15] = store.lo[:m, 1], store.hi[:m, 1]
    bits = raw.view(np.uint32)
    bits[:, 3], bits[:, 11] = store.ref[:m, 0], store.ref[:m, 1]
    return raw.view(gt.BVH_NODE).reshape(m)


@dataclass
class BoxTree:
    """A BVH over boxes (the top level over instances): the same node format; leaves reference `order`."""
    nodes: np.ndarray  # (M,) gpu_types.BVH_NODE; may be empty when the root is a leaf
    root: int  # the root reference: node 0, or a leaf (LEAF_FLAG set) when all boxes fit one leaf
    order: np.ndarray  # (N,) int32: the box index of each leaf position
    depth: int  # inner-node levels on the longest path (0 when the root is a leaf)

    @property
    def stack_size(self):
        return max(self.depth, 1) + 1


def build_box_tree(lo, hi, builder=None):
    """A binned-SAH tree over (N, 3) boxes, by the same builder as the triangles' BVH (chosen_builder)."""
    lo, hi = np.asarray(lo, np.float32), np.asarray(hi, np.float32)
    n = lo.shape[0]
    if n == 0:
        return BoxTree(np.zeros(0, gt.BVH_NODE), int(gt.LEAF_FLAG), np.zeros(0, np.int32), 0)
    if n >= MAX_TRIANGLES:
        raise ValueError(f"{n} boxes exceed the BVH's limit of {MAX_TRIANGLES - 1}")
    if chosen_builder(builder) == "compiled":
        lib = native_bvh.library()
        prims = np.zeros(n, native_bvh.PRIM)
        prims["lo"], prims["hi"], prims["id"] = lo, hi, np.arange(n, dtype=np.uint32)
        nodes = np.zeros(max(n - 1, 1), gt.BVH_NODE)
        stats = np.zeros(4, np.int64)
        cost = np.zeros(1, np.float64)
        status = lib.clrt_build(address(prims), n, address(nodes), 0, 0, address(stats), address(cost),
                                native_bvh.PROGRESS(), None)
        if status != native_bvh.STATUS_OK:
            raise MemoryError("the compiled BVH builder ran out of memory")
        nodes.resize(int(stats[0]), refcheck=False)
        return BoxTree(nodes, int(stats[1]), prims["id"].astype(np.int32), int(stats[2]))
    lo, hi = np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T)
    sub = _build_subtree(lo, hi, np.arange(n, dtype=np.int32), lambda level, active: None)
    return BoxTree(_pack_nodes(sub.store), int(sub.root_ref), sub.order, sub.depth)


def _finish(tris, store, order, depth, leaves, sah, bounds, packed=None):
    nodes = _pack_nodes(store)
    if packed is None:
        packed = pack_triangles(tris, order)
    return BVH(nodes=nodes, triangles=packed.view(gt.PACKED_TRIANGLE).reshape(order.size), triangle_order=order,
               depth=int(depth), leaf_count=int(leaves), sah_cost=float(sah), bounds=bounds.astype(np.float32))


def pack_triangles(tris, order):
    """(len(order), 16) float32 PackedTriangle rows: vertex 0, both edges, and the plane in double precision
    from the exact float32 vertices (float32 edges lose digits on slivers)."""
    ordered = np.take(tris, order, axis=0)
    packed = np.zeros((order.size, 16), np.float32)
    packed[:, 0:3] = ordered[:, 0]
    packed[:, 4:7] = ordered[:, 1] - ordered[:, 0]
    packed[:, 8:11] = ordered[:, 2] - ordered[:, 0]
    packed.view(np.int32)[:, 3] = order
    a = ordered[:, 1].astype(np.float64) - ordered[:, 0]
    b = ordered[:, 2].astype(np.float64) - ordered[:, 0]
    normal = np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                       a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)
    length = np.sqrt(np.einsum("ij,ij->i", normal, normal))[:, None]
    normal /= np.where(length > 0, length, np.inf)  # degenerate triangles get a zero normal: never hit
    packed[:, 12:15] = normal
    packed[:, 15] = np.einsum("ij,ij->i", normal, ordered[:, 0].astype(np.float64))
    return packed
