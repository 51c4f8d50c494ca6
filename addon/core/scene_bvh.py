"""The two-level BVH of a scene: one bottom-level BVH (BLAS) per mesh in the mesh's own space, and a top-level BVH
(TLAS) over the instances in world space.

Every BLAS is an ordinary core.bvh.BVH; on the device they sit one after another in one node array and one
triangle array (references shifted, see `_concatenate`), so a mesh shared by a thousand instances is stored once.
The TLAS uses the same node format; its leaves reference runs of Instance records (kernels/types.h), which are
stored in TLAS order. A scene without instances is one identity instance of one mesh: its BLAS is exactly the flat
BVH of the scene and the TLAS is a single leaf, so traversal does the same arithmetic as a one-level BVH.
"""

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from . import gpu_types as gt
from . import motion
from . import round_primitives as rp
from .bvh import BVH, build_box_tree, build_bvh, _offset_refs
from .lightgroups import INSTANCE_GROUP_MASK

# A transformed instance's world box is widened by this much of its largest coordinate: the ray moved into object
# space carries float32 rounding, so a hit on the mesh's boundary can lie a few ulps outside the exact box.
BOX_MARGIN = 4e-6


@dataclass
class SceneBVH:
    blas: list  # per mesh of the scene: its BVH, or None for a mesh no instance uses (or an empty one)
    nodes: np.ndarray  # every BLAS's nodes, concatenated (gpu_types.BVH_NODE)
    triangles: np.ndarray  # every BLAS's packed triangles, concatenated; v0.w is the scene's triangle index
    blas_root: np.ndarray  # (K,) int64 node index of each mesh's BLAS root (-1: no BLAS)
    tlas: object  # core.bvh.BoxTree over the instances' world boxes
    instance_order: np.ndarray  # (J,) scene instance index of each Instance record, TLAS order
    instances: np.ndarray  # (J,) gpu_types.INSTANCE records, TLAS order (info.w filled by the light sampler)
    bounds: np.ndarray  # (2, 3) world box of every instance
    blas_depth: int
    # (M * 8, 4) float32: the moving instances' motion records (core/motion.py; Instance.scale.y points in), one
    # placeholder row where nothing moves
    motion: np.ndarray = None
    # whether an instance holds round primitives (INSTANCE_ROUND: the kernels build with CLRT_FEATURE_ROUND)
    has_round: bool = False

    @property
    def blas_stack_size(self):
        return max(self.blas_depth, 1) + 1

    @property
    def tlas_stack_size(self):
        return self.tlas.stack_size

    @property
    def instance_count(self):
        return int(self.instances.shape[0])

    def stats(self):
        return {"meshes": sum(b is not None for b in self.blas), "instances": self.instance_count,
                "blas_triangles": int(self.triangles.shape[0]), "blas_nodes": int(self.nodes.shape[0]),
                "tlas_nodes": int(self.tlas.nodes.shape[0]), "blas_depth": self.blas_depth,
                "tlas_depth": self.tlas.depth}


def build_scene_bvh(scene, blas_for=None, progress=None):
    """The SceneBVH of a normalized SceneArrays. `blas_for(mesh_index, triangles)` supplies a mesh's BVH (a cache,
    core.blas_cache); by default each used mesh is built here."""
    if blas_for is None:
        def blas_for(k, tris):
            return build_bvh(tris, progress=progress)
    meshes, table = scene.meshes, scene.instances
    used = np.zeros(meshes.shape[0], bool)
    used[table["mesh"]] = True
    blas = [None] * meshes.shape[0]
    todo = [int(k) for k in np.flatnonzero(used & (meshes[:, 1] > 0))]
    kinds = getattr(scene, "mesh_kinds", None)
    round_mesh = np.zeros(meshes.shape[0], bool) if kinds is None else np.asarray(kinds) == rp.MESH_ROUND

    def one(k):
        first, count = int(meshes[k, 0]), int(meshes[k, 1])
        bvh = blas_for(k, None if scene.triangles is None else scene.triangles[first:first + count])
        if round_mesh[k]:  # built over the primitives' box stand-ins; the leaves get the primitives themselves
            bvh = replace(bvh, triangles=rp.pack_round(scene.round_primitives[first:first + count],
                                                       bvh.triangle_order))
        return bvh

    if len(todo) <= 1:
        for k in todo:
            blas[k] = one(k)
    else:  # independent meshes build side by side (both builders release the GIL: ctypes calls, numpy loops)
        with ThreadPoolExecutor(max_workers=min(len(todo), os.cpu_count() or 1)) as pool:
            for k, b in zip(todo, pool.map(one, todo)):
                blas[k] = b
    nodes, packed, roots = _concatenate(blas, meshes[:, 0])

    keep = np.flatnonzero(np.array([blas[m] is not None for m in table["mesh"]], bool))
    matrices = table["matrix"][keep]
    identity = (matrices == np.eye(4)).all(axis=(1, 2))
    lo, hi = _instance_boxes([blas[m].bounds for m in table["mesh"][keep]], matrices, identity)
    steps = getattr(scene, "instance_motion", None)
    moving = np.zeros(keep.size, bool)
    if steps is not None:
        steps = np.asarray(steps, np.float64)[keep]
        moving = np.array([motion.moves(a, b) for a, b in steps], bool)
        for j in np.flatnonzero(moving):
            lo[j], hi[j] = _motion_box(blas[table["mesh"][keep[j]]].bounds, steps[j])
        identity &= ~moving
    tlas = build_box_tree(lo, hi)
    order = keep[tlas.order]
    records = _instance_records(table[order], identity[tlas.order], roots, round_mesh)
    motion_records = np.zeros((1, 4), np.float32)  # a placeholder where nothing moves
    moved = np.flatnonzero(moving[tlas.order])
    if moved.size:
        motion_records = np.concatenate([motion.motion_record(*steps[tlas.order[j]]) for j in moved])
        records["info"][moved, 2] |= gt.INSTANCE_MOTION
        records["scale"][moved, 1] = gt.int_bits_as_float(np.arange(moved.size) * motion.MOTION_RECORD_FLOAT4)
    bounds = np.stack([lo.min(axis=0), hi.max(axis=0)]) if keep.size else np.zeros((2, 3), np.float32)
    depth = max((b.depth for b in blas if b is not None), default=1)
    return SceneBVH(blas=blas, nodes=nodes, triangles=packed, blas_root=roots, tlas=tlas, instance_order=order,
                    instances=records, bounds=bounds.astype(np.float32), blas_depth=depth, motion=motion_records,
                    has_round=bool(round_mesh[table["mesh"][keep]].any()) if keep.size else False)


def _concatenate(blas, mesh_first):
    """(nodes, triangles, root node per mesh): every BLAS after the previous one, its node references moved by
    its node offset, its leaf ranges by its triangle offset and its triangles' indices by its mesh's first."""
    built = [(k, b) for k, b in enumerate(blas) if b is not None]
    roots = np.full(len(blas), -1, np.int64)
    if len(built) == 1 and built[0][0] == 0 and mesh_first[0] == 0:  # the common case: nothing moves
        roots[0] = 0
        return built[0][1].nodes, built[0][1].triangles, roots
    if not built:
        return np.zeros(0, gt.BVH_NODE), np.zeros(0, gt.PACKED_TRIANGLE), roots
    # Written once into arrays of the final size (not copied per BLAS and then concatenated): fresh memory is the
    # cost here, a 1.4M-triangle scene of 16 meshes spent more time joining than building its BLASes.
    nodes = np.empty(sum(b.nodes.shape[0] for _, b in built), gt.BVH_NODE)
    packed = np.empty(sum(b.triangles.shape[0] for _, b in built), gt.PACKED_TRIANGLE)
    node_offset = tri_offset = 0
    for k, b in built:
        roots[k] = node_offset
        m, t = b.nodes.shape[0], b.triangles.shape[0]
        nodes[node_offset:node_offset + m] = b.nodes
        bits = nodes[node_offset:node_offset + m].view(np.uint32).reshape(-1, 16)
        bits[:, 3] = _offset_refs(bits[:, 3], node_offset, tri_offset)
        bits[:, 11] = _offset_refs(bits[:, 11], node_offset, tri_offset)
        packed[tri_offset:tri_offset + t] = b.triangles
        packed[tri_offset:tri_offset + t].view(np.int32).reshape(-1, 16)[:, 3] += np.int32(mesh_first[k])
        node_offset += m
        tri_offset += t
    return nodes, packed, roots


def _instance_boxes(mesh_bounds, matrices, identity):
    """World boxes (lo, hi), each (J, 3) float32, of the instances: a mesh box's eight corners transformed (in
    float64, rounded outwards and widened by BOX_MARGIN); an identity instance keeps its mesh's box exactly."""
    j = matrices.shape[0]
    if j == 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32)
    b = np.asarray(mesh_bounds, np.float64)  # (J, 2, 3)
    pick = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)])  # corner c takes lo or hi per axis
    corners = b[:, pick, np.arange(3)]  # (J, 8, 3)
    world = np.einsum("jab,jcb->jca", matrices[:, :3, :3], corners) + matrices[:, None, :3, 3]
    lo, hi = world.min(axis=1), world.max(axis=1)
    margin = BOX_MARGIN * np.maximum(np.abs(lo), np.abs(hi)).max(axis=1, keepdims=True)
    lo32 = np.nextafter((lo - margin).astype(np.float32), np.float32(-np.inf))
    hi32 = np.nextafter((hi + margin).astype(np.float32), np.float32(np.inf))
    exact = b.astype(np.float32)
    lo32[identity], hi32[identity] = exact[identity, 0], exact[identity, 1]
    return lo32, hi32


def _motion_box(mesh_bounds, steps):
    """The float32 world box of a moving instance over the whole shutter (core/motion.py motion_bounds), rounded
    outwards and widened by BOX_MARGIN as a still instance's."""
    lo, hi = motion.motion_bounds(mesh_bounds, steps[0], steps[1])
    margin = BOX_MARGIN * max(np.abs(lo).max(), np.abs(hi).max())
    return (np.nextafter((lo - margin).astype(np.float32), np.float32(-np.inf)),
            np.nextafter((hi + margin).astype(np.float32), np.float32(np.inf)))


def _instance_records(rows, identity, roots, round_mesh=None):
    """gpu_types.INSTANCE records for INSTANCE_INPUT rows; `round_mesh` (K,) says which meshes hold round
    primitives (INSTANCE_ROUND)."""
    rec = np.zeros(rows.shape[0], gt.INSTANCE)
    m = rows["matrix"]
    inv = np.linalg.inv(m[:, :3, :3]) if rows.size else np.zeros((0, 3, 3))
    inv_t = -np.einsum("jab,jb->ja", inv, m[:, :3, 3])
    for axis, name in enumerate("xyz"):
        rec["to_world_" + name][:, :3] = m[:, axis, :3]
        rec["to_world_" + name][:, 3] = m[:, axis, 3]
        rec["to_object_" + name][:, :3] = inv[:, axis]
        rec["to_object_" + name][:, 3] = inv_t[:, axis]
    det = np.linalg.det(m[:, :3, :3]) if rows.size else np.zeros(0)
    flags = rows["visibility"] & (gt.INSTANCE_VISIBLE_ALL | gt.INSTANCE_HOLDOUT | INSTANCE_GROUP_MASK)
    flags = flags | np.where(identity, gt.INSTANCE_IDENTITY, 0) | np.where(det < 0, gt.INSTANCE_MIRRORED, 0)
    if round_mesh is not None and rows.size:
        flags = flags | np.where(round_mesh[rows["mesh"]], gt.INSTANCE_ROUND, 0)
    rec["info"][:, 0] = roots[rows["mesh"]]
    rec["info"][:, 1] = rows["slot_offset"]
    rec["info"][:, 2] = flags
    rec["info"][:, 3] = -1
    rec["scale"][:, 0] = np.abs(det)
    return rec


def single_instance_bvh(bvh):
    """The SceneBVH of one identity instance of one mesh whose BVH is `bvh` (a flat scene)."""
    from types import SimpleNamespace
    from .scene import instance_table
    n = int(bvh.triangles.shape[0])
    scene = SimpleNamespace(meshes=np.array([[0, n]], np.int64), instances=instance_table(0, np.eye(4), 0, 1),
                            triangles=None)
    return build_scene_bvh(scene, blas_for=lambda k, tris: bvh)


def flat_scene_bvh(scene, bvh):
    """A SceneBVH around an already built flat BVH of a scene without instances (the engine's cached BVH)."""
    if not isinstance(bvh, BVH):
        raise TypeError("bvh must be a core.bvh.BVH")
    if scene.meshes.shape[0] != 1 or scene.instances.shape[0] != 1 or \
            not (scene.instances["matrix"][0] == np.eye(4)).all():
        raise ValueError("a flat BVH serves only a scene of one identity instance")
    return build_scene_bvh(scene, blas_for=lambda k, tris: bvh)


class BVHOnDevice:
    """A SceneBVH's buffers on a device; `scene_args` names them as the kernels do (core/kernel_interface.py)."""

    def __init__(self, device, scene_bvh, instances=None):
        self.scene_bvh = scene_bvh
        placeholder = np.zeros(1, gt.BVH_NODE)
        self.tlas = device.upload(scene_bvh.tlas.nodes if scene_bvh.tlas.nodes.size else placeholder)
        self.instances = device.upload(instances if instances is not None else scene_bvh.instances) \
            if scene_bvh.instance_count else device.upload(np.zeros(1, gt.INSTANCE))
        self.nodes = device.upload(scene_bvh.nodes if scene_bvh.nodes.size else placeholder)
        self.triangles = device.upload(scene_bvh.triangles if scene_bvh.triangles.size
                                       else np.zeros(1, gt.PACKED_TRIANGLE))
        self.motion = device.upload(scene_bvh.motion if scene_bvh.motion is not None else np.zeros((1, 4), np.float32))
        self._set_args()

    def set_instances(self, device, instances):
        """Upload new Instance records (the same instances, other light-sampling entries) and keep the rest."""
        if self.scene_bvh.instance_count:
            self.instances = device.upload(instances)
            self._set_args()

    def _set_args(self):
        self.scene_args = {"tlas": self.tlas, "tlas_root": np.uint32(self.scene_bvh.tlas.root).view(np.int32),
                           "instances": self.instances, "instance_count": self.scene_bvh.instance_count,
                           "nodes": self.nodes, "tris": self.triangles, "motion": self.motion}

    def buffers(self):
        return (self.tlas, self.instances, self.nodes, self.triangles, self.motion)
