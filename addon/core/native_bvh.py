"""The compiled BVH builder (native/bvh_build.c), loaded through ctypes.

The library is plain C without Python's C-API, so one build serves every Python version, and ctypes releases the
GIL during each call: Python threads build the root's two subtrees, and independent meshes, on separate cores.
It is found at $CLRT_BVH_LIBRARY, else in the `clrt_bvh_builder` wheel (scripts/build_native.py builds it,
scripts/setup.sh installs it, scripts/build_extension.py bundles it). Where neither exists (a platform no wheel
was built for) `library()` is None and core.bvh uses its numpy builder.
"""

import ctypes
import os
import threading

import numpy as np

from . import gpu_types as gt

ABI_VERSION = 3
STATUS_OK, STATUS_CANCELLED, STATUS_NO_MEMORY = 0, 1, 2

# native/bvh_build.c Prim: a triangle's (or an instance's) box and its index, partitioned in place by the build.
PRIM = np.dtype([("lo", np.float32, 3), ("id", np.uint32), ("hi", np.float32, 3), ("pad", np.float32)])
PROGRESS = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_int32, ctypes.c_int64)

_lock = threading.Lock()
_loaded = {}


def library_path():
    """Where the library is looked for: $CLRT_BVH_LIBRARY, else the installed wheel's copy; None if neither."""
    path = os.environ.get("CLRT_BVH_LIBRARY")
    if path:
        return path
    try:
        import clrt_bvh_builder
    except ImportError:
        return None
    return clrt_bvh_builder.LIBRARY


def library():
    """The loaded library, or None where it is not installed. A library that exists but cannot be loaded, or of
    another ABI version, raises: a broken install should be seen, not silently replaced by the slower builder."""
    path = library_path()
    if path is None:
        return None
    with _lock:
        if path not in _loaded:
            _loaded[path] = _load(path)
        return _loaded[path]


def _load(path):
    try:
        lib = ctypes.CDLL(os.fspath(path))
    except OSError as exc:
        raise RuntimeError(f"the compiled BVH builder at {path} cannot be loaded ({exc}); rebuild it with "
                           "scripts/build_native.py, or set CLRT_BVH_BUILDER=numpy") from exc
    lib.clrt_bvh_abi_version.restype = ctypes.c_int
    version = lib.clrt_bvh_abi_version()
    if version != ABI_VERSION:
        raise RuntimeError(f"{path}: BVH builder ABI version {version}, this add-on needs {ABI_VERSION} "
                           "(rebuild it with scripts/build_native.py)")
    p, i64 = ctypes.c_void_p, ctypes.c_int64
    lib.clrt_bvh_record_sizes.argtypes = [p]
    lib.clrt_bvh_record_sizes.restype = None
    sizes = np.zeros(2, np.int64)
    lib.clrt_bvh_record_sizes(sizes.ctypes.data)
    if tuple(sizes) != (PRIM.itemsize, gt.BVH_NODE.itemsize):
        raise RuntimeError(f"{path}: record sizes {tuple(sizes)} differ from this add-on's "
                           f"{(PRIM.itemsize, gt.BVH_NODE.itemsize)} (rebuild it with scripts/build_native.py)")
    lib.clrt_triangle_prims.argtypes = [p, i64, p, p, i64]
    lib.clrt_triangle_prims.restype = i64
    lib.clrt_split_root.argtypes = [p, i64, p]
    lib.clrt_split_root.restype = i64
    lib.clrt_build.argtypes = [p, i64, p, i64, i64, p, p, PROGRESS, p]
    lib.clrt_build.restype = ctypes.c_int
    lib.clrt_move_nodes.argtypes = [p, i64, i64, i64]
    lib.clrt_move_nodes.restype = None
    lib.clrt_prim_order.argtypes = [p, i64, p]
    lib.clrt_prim_order.restype = None
    lib.clrt_pack_triangles.argtypes = [p, p, i64, p]
    lib.clrt_pack_triangles.restype = None
    return lib


def address(array, offset=0):
    """The address of element `offset` of a C-contiguous array (ctypes passes it as a void pointer)."""
    assert array.flags.c_contiguous
    return array.ctypes.data + offset * array.strides[0]
