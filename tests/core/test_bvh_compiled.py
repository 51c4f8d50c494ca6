"""The compiled BVH builder (native/bvh_build.c) against the numpy builder and against the trees' own truth.

The shared structural checks (every triangle in exactly one leaf, boxes that contain their children, true depth
and leaf counts, packed triangles in BVH order) and the device traversal against a float64 brute force run for
both builders in test_bvh.py, test_bvh_properties.py and test_traversal.py. Here: the compiled tree's quality on
real meshes against the numpy builder's, its box tree, its portable (non-SSE) path, cancellation from both build
threads, and how a builder is chosen.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from addon.core import bvh as bvh_module
from addon.core import gpu_types as gt
from addon.core import native_bvh
from addon.core.bvh import build_box_tree, build_bvh, chosen_builder
from addon.core.errors import RenderCancelled
from addon.core.procedural import load_obj

from .test_bvh import check_invariants, clustered

ROOT = Path(__file__).resolve().parents[2]
MESHES = Path(os.environ.get("CLRT_MESHES", ROOT.parent / "shared" / "meshes"))
# SAH cost of the compiled tree over the numpy builder's: it must be no worse (the target). Measured
# 0.949-0.970 on the four shared meshes, 0.968 on the 1M bunny grid and 0.981 on the 1M random soup: it bins all
# three axes with up to 16 bins at every node, where the numpy builder bins only the longest axis, with fewer bins
# on deep levels.
SAH_RATIO_BOUND = 1.0


@pytest.fixture(scope="module")
def lib():
    lib = native_bvh.library()
    if lib is None:
        if os.environ.get("CLRT_REQUIRE_COMPILED_BVH"):
            pytest.fail("the compiled BVH builder is not installed (scripts/build_native.py)")
        pytest.skip("the compiled BVH builder is not installed (scripts/build_native.py)")
    return lib


def soup(rng, n):
    centres = rng.random((n, 1, 3), dtype=np.float32)
    return (centres + (rng.random((n, 3, 3), dtype=np.float32) - 0.5) * 0.01).astype(np.float32)


def mesh_cases():
    names = sorted(p.stem for p in MESHES.glob("*.obj")) if MESHES.is_dir() else []
    return names or [pytest.param(None, marks=pytest.mark.skip(reason=f"no meshes in {MESHES} (CLRT_MESHES)"))]


@pytest.mark.parametrize("name", mesh_cases())
def test_real_mesh_tree_is_valid_and_no_costlier_than_numpy(lib, name):
    tris = load_obj(MESHES / f"{name}.obj")
    compiled = build_bvh(tris, builder="compiled")
    check_invariants(tris, compiled)
    reference = build_bvh(tris, builder="numpy")
    assert compiled.sah_cost <= SAH_RATIO_BOUND * reference.sah_cost, (compiled.sah_cost, reference.sah_cost)
    assert compiled.leaf_count == sum(1 for ref, *_ in _leaf_refs(compiled))


def _leaf_refs(bvh):
    bits = bvh.nodes.view(np.uint32).reshape(-1, 16)
    for col in (3, 11):
        for ref in bits[:, col]:
            if ref & gt.LEAF_FLAG:
                yield (int(ref),)


def test_random_soup_is_valid_and_no_costlier_than_numpy(lib):
    tris = soup(np.random.default_rng(5), 100_000)  # above PARALLEL_MIN_TRIANGLES: both halves in threads
    compiled = build_bvh(tris, builder="compiled")
    check_invariants(tris, compiled)
    assert compiled.sah_cost <= SAH_RATIO_BOUND * build_bvh(tris, builder="numpy").sah_cost


@pytest.mark.parametrize("builder", ["compiled", "numpy"])
def test_box_tree_holds_every_box_once_inside_its_parents(builder, request):
    """The top level's tree over instance boxes (core.scene_bvh), by either builder."""
    if builder == "compiled":
        request.getfixturevalue("lib")
    rng = np.random.default_rng(7)
    for n in (1, 2, 9, 1000):
        lo = rng.uniform(-10, 10, (n, 3)).astype(np.float32)
        hi = lo + rng.uniform(0, 2, (n, 3)).astype(np.float32)
        tree = build_box_tree(lo, hi, builder=builder)
        raw = tree.nodes.view(np.float32).reshape(-1, 16)
        bits = tree.nodes.view(np.uint32).reshape(-1, 16)
        seen = np.zeros(n, int)
        stack = [(tree.root, lo.min(0), hi.max(0), 0)]
        depth = 0
        while stack:
            ref, box_lo, box_hi, d = stack.pop()
            if ref & gt.LEAF_FLAG:
                first, count = (ref & ~gt.LEAF_FLAG) >> gt.LEAF_COUNT_BITS, (ref & 7) + 1
                idx = tree.order[first:first + count]
                seen[idx] += 1
                assert (lo[idx] >= box_lo).all() and (hi[idx] <= box_hi).all()
                depth = max(depth, d)
                continue
            for c in (0, 8):
                child_lo, child_hi = raw[ref, c:c + 3], raw[ref, c + 4:c + 7]
                assert (child_lo >= box_lo).all() and (child_hi <= box_hi).all()
                stack.append((int(bits[ref, c + 3]), child_lo, child_hi, d + 1))
        assert (seen == 1).all() and depth == tree.depth
        assert tree.nodes.shape[0] <= max(n - 1, 0)


def test_portable_path_builds_the_same_tree(lib, tmp_path, monkeypatch):
    """The library's scalar path (for platforms without SSE) must build exactly what the SSE path builds."""
    if not any(shutil.which(c) for c in ("cc", "gcc", "clang")):
        pytest.skip("no C compiler to build the portable path")
    scalar = tmp_path / "libclrt_bvh_scalar.so"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "build_native.py"), "--library-only", str(scalar),
                    "--scalar"], check=True, capture_output=True)
    tris = clustered(np.random.default_rng(11), 30_000)
    tris[:200] = tris[0]  # identical centroids: the middle-split fallback
    simd = build_bvh(tris, builder="compiled")
    monkeypatch.setenv("CLRT_BVH_LIBRARY", str(scalar))
    portable = build_bvh(tris, builder="compiled")
    assert native_bvh.library_path() == str(scalar)
    np.testing.assert_array_equal(portable.nodes.view(np.uint32), simd.nodes.view(np.uint32))
    np.testing.assert_array_equal(portable.triangles.view(np.uint32), simd.triangles.view(np.uint32))
    np.testing.assert_array_equal(portable.triangle_order, simd.triangle_order)


@pytest.mark.parametrize("stop_after", [0, 1, 5])
def test_a_raising_progress_callback_cancels_both_threads(lib, stop_after):
    """Esc during a render raises from the progress callback: the exception comes out of build_bvh, the other
    build thread stops at its next report (it never calls the callback after the cancel), and the library is
    left usable."""
    tris = soup(np.random.default_rng(3), 300_000)
    calls = []

    def progress(level, active):
        calls.append((level, active))
        if len(calls) > stop_after:
            raise RenderCancelled("test")

    with pytest.raises(RenderCancelled):
        build_bvh(tris, progress=progress, builder="compiled")
    assert calls[0] == (0, len(tris))
    assert stop_after + 1 <= len(calls) <= stop_after + 2, calls
    check_invariants(tris[:5000], build_bvh(tris[:5000], builder="compiled"))


def test_progress_reports_every_level_and_the_remaining_triangles(lib):
    tris = soup(np.random.default_rng(4), 200_000)
    calls = []
    bvh = build_bvh(tris, progress=lambda level, active: calls.append((level, active)), builder="compiled")
    assert calls[0] == (0, len(tris))
    assert sorted({level for level, _ in calls}) == list(range(bvh.depth + 1))
    assert all(0 < active <= len(tris) for _, active in calls)


def test_builder_choice(monkeypatch, lib):
    monkeypatch.delenv("CLRT_BVH_BUILDER", raising=False)
    assert chosen_builder() == "compiled"  # auto, where the library is installed
    monkeypatch.setenv("CLRT_BVH_BUILDER", "numpy")
    assert chosen_builder() == "numpy" and chosen_builder("compiled") == "compiled"
    monkeypatch.setenv("CLRT_BVH_BUILDER", "fast")
    with pytest.raises(ValueError, match="unknown BVH builder 'fast'"):
        build_bvh(np.zeros((1, 3, 3), np.float32))
    monkeypatch.setattr(native_bvh, "library", lambda: None)  # a platform without the wheel
    monkeypatch.setenv("CLRT_BVH_BUILDER", "auto")
    assert chosen_builder() == "numpy"
    with pytest.raises(RuntimeError, match="not installed"):
        build_bvh(np.zeros((3, 3, 3), np.float32), builder="compiled")


def test_a_library_of_another_abi_is_refused(lib, monkeypatch):
    monkeypatch.setattr(native_bvh, "ABI_VERSION", native_bvh.ABI_VERSION + 1)
    with pytest.raises(RuntimeError, match="ABI version"):
        native_bvh._load(native_bvh.library_path())


def test_a_library_that_cannot_be_loaded_says_so(tmp_path, monkeypatch):
    broken = tmp_path / "libclrt_bvh.so"
    broken.write_bytes(b"not a shared library")
    monkeypatch.setenv("CLRT_BVH_LIBRARY", str(broken))
    monkeypatch.delenv("CLRT_BVH_BUILDER", raising=False)
    with pytest.raises(RuntimeError, match="cannot be loaded.*CLRT_BVH_BUILDER=numpy"):
        build_bvh(np.zeros((4, 3, 3), np.float32))


def test_a_library_whose_records_differ_is_refused(lib, monkeypatch):
    monkeypatch.setattr(native_bvh, "PRIM", np.dtype([("lo", np.float32, 3), ("id", np.uint32)]))
    with pytest.raises(RuntimeError, match="record sizes"):
        native_bvh._load(native_bvh.library_path())


def test_parallel_threshold_does_not_change_the_tree(lib, monkeypatch):
    """Both halves built in two threads or one after the other: the same tree, bit for bit."""
    tris = clustered(np.random.default_rng(2), 40_000)
    threaded = build_bvh(tris, builder="compiled")
    monkeypatch.setattr(bvh_module, "PARALLEL_MIN_TRIANGLES", 10 ** 9)
    serial = build_bvh(tris, builder="compiled")
    np.testing.assert_array_equal(threaded.nodes.view(np.uint32), serial.nodes.view(np.uint32))
    np.testing.assert_array_equal(threaded.triangle_order, serial.triangle_order)
