"""What next-event estimation draws lights from: every analytic light, every emissive triangle and the world.

Emitters fall in two groups, as in Cycles:
- distant ones (suns and an environment-map world), picked among themselves with probability proportional to the
  irradiance they deliver (luminance-weighted): a sun its irradiance E, the world pi L (L: the map's solid-angle
  mean radiance x the strength); a constant world is not light-sampled at all (bounces find it, as in Cycles);
- local ones (point, spot and area lights, emissive triangles), the leaves of a light tree (kernels/lights.cl,
  after Conty Estevez and Kulla 2018): every node bounds its emitters' positions (a box), the directions they
  emit in (a cone of normals, theta_o, plus how far past the normal emission reaches, theta_e) and their energy
  (luminance of the intensity at normal incidence: I for point and spot lights, L A for area lights and
  triangles), so that at a shading point p with normal n a node's importance energy x cos(max(0, theta -
  theta_o - theta_u)) x cos(max(0, theta_i - theta_u)) / distance^2 estimates the irradiance it sends to p
  (theta_i: from n to the node; both sides for a refracting surface). Next-event estimation walks the tree from
  the root, choosing a child in proportion to its importance; the path keeps n, so that a bounce that finds a
  light can weigh it against light sampling (MIS) with the same probabilities.
At p, the local group is chosen with probability I_root(p) / (I_root(p) + I_distant(p)), both irradiances; when
the distant group has only suns, I_distant(p) is their irradiance times the receiver's cosine bound to a cone
holding their directions (distant_cone, as a tree node's theta_i'), so that a surface facing away from the suns
spends no samples on them; a world comes from every direction and keeps I_distant constant.

Where a scene has emitters of both groups, next-event estimation instead takes one light sample from each group
at every vertex (split_groups; the kernels then pick within a group as above, with the group's probability 1):
the choice between a sun and a nearby lamp, whose contributions are often alike and whose shadows differ, was the
largest part of the direct light's variance (sun + point light over a floor: 10x the two lights' own variances
together, measured in docs/benchmarks.md), for one more shadow ray. $CLRT_LIGHT_GROUPS=mixed keeps one sample
from either group (A/B measurements).

The tree splits the emitters' Morton order (codes on a cube around their centres) where the codes' highest
differing bit changes, i.e. along octree planes, so that each node is a compact part of the scene (halving a
range where the codes agree or a spatial split would make the tree deeper than the 32 levels trails hold); one
emitter per leaf. Each local emitter keeps its trail (bit d: right child at depth d), so that a bounce that
finds it can recompute the probability of picking it (for MIS) by walking the same path.

Emissive triangles are listed per instance (a mesh's emissive triangles with each instance's world vertices and
its material): instance i's entry for its mesh's emissive triangle of rank r is emitters[first_emitter[i] + r],
which the shade kernel finds from a hit (hit_shading) to weigh emission against light sampling.
"""

import os
from dataclasses import dataclass

import numpy as np

from . import gpu_types as gt
from .environment import mean_color
from .lightgroups import NO_GROUP, group_bits, instance_groups, light_groups
from .lights import DISTANT_TYPES, TREE_KINDS
from .materials import emission_under_layers

MAX_TREE_DEPTH = 31  # trails are 32-bit
LIGHT_GROUPS_ENV = "CLRT_LIGHT_GROUPS"  # "mixed": one light sample from either group even where both exist


def _luminance(rgb):
    return np.maximum(np.asarray(rgb, np.float64) @ gt.LUMINANCE, 0.0)


def _importance(rgb):
    """What a light's colour (or an emissive material's emission) weighs in the light distribution: the luminance of its magnitude. A light
    of negative strength subtracts light (its radiance keeps the sign in the kernels) and must be sampled as
    often as its positive twin, as Cycles' light tree takes the absolute value of a light's energy; clamping it
    to 0 left it unsampled, so it subtracted nothing."""
    return np.abs(np.asarray(rgb, np.float64)) @ gt.LUMINANCE


@dataclass
class LightSampling:
    emitters: np.ndarray         # (K,) gpu_types.EMITTER: analytic lights, emissive triangles, the world
    distant_cdf: np.ndarray      # (K + 1,) float32: CDF over the distant emitters (local ones have no width)
    distant_importance: float    # irradiance estimate of all distant emitters together
    world_share: float           # probability of the world within the distant group
    distant_cone: np.ndarray     # (4,) float32: axis towards the suns (xyz), cos of the half-angle holding them
    tree: np.ndarray             # (M,) gpu_types.LIGHT_TREE_NODE, M = 2 x local emitters - 1 (0 when none)
    emissive_rank: np.ndarray    # (N,) int32: each mesh triangle's rank among its mesh's emissive ones, -1: none
    first_emitter: np.ndarray    # (I,) int32: each instance's first emissive-triangle entry, -1: it emits nothing

    @property
    def split_groups(self):
        """Whether next-event estimation samples both groups at every vertex: the scene has local and distant
        emitters (and $CLRT_LIGHT_GROUPS is not 'mixed')."""
        return (len(self.tree) > 0 and self.distant_importance > 0
                and os.environ.get(LIGHT_GROUPS_ENV, "split") != "mixed")


def world_mean_radiance(scene):
    radiance = np.asarray(scene.world_color, np.float64)
    if scene.world_texture >= 0:  # an environment map: its solid-angle mean radiance x the multiplier
        radiance = radiance * mean_color(scene.textures[scene.world_texture])
    return radiance


def _local_light_bounds(lights):
    """(lo, hi, axis, theta_o, theta_e, energy) of analytic local lights (point, spot, area): a point with an
    omnidirectional cone and its luminance, to which each kind of the tree adds its own (core/lights/<kind>.py
    tree_bounds)."""
    n = len(lights)
    kind = lights["position"][:, 3].view(np.int32) & gt.LIGHT_TYPE_MASK
    pos = lights["position"][:, :3].astype(np.float64)
    direction = lights["direction"][:, :3].astype(np.float64)
    lum = _importance(lights["color"][:, :3])
    lo, hi = pos.copy(), pos.copy()
    axis = np.tile([0.0, 0.0, 1.0], (n, 1))
    theta_o = np.full(n, np.pi)
    theta_e = np.full(n, np.pi / 2)
    energy = lum.copy()
    for light_kind in TREE_KINDS:
        light_kind.tree_bounds(lights, kind, direction, lo, hi, axis, theta_o, theta_e, energy)
    return lo, hi, axis, theta_o, theta_e, energy


def _merge_cones(axis_a, theta_a, axis_b, theta_b, weight_a, weight_b):
    """A cone holding both cones (conservative): about their weighted mean axis, wide enough for both."""
    mean = axis_a * weight_a[:, None] + axis_b * weight_b[:, None]
    norm = np.linalg.norm(mean, axis=1)
    ok = (norm > 1e-6) & (theta_a < np.pi) & (theta_b < np.pi)
    axis = np.where(ok[:, None], mean / np.where(norm > 0, norm, 1)[:, None], np.array([0.0, 0.0, 1.0]))

    def spread(a, t):
        return np.arccos(np.clip(np.sum(axis * a, axis=1), -1, 1)) + t

    theta = np.where(ok, np.maximum(spread(axis_a, theta_a), spread(axis_b, theta_b)), np.pi)
    return axis, np.minimum(theta, np.pi)


def _morton(centres):
    """30-bit Morton codes of the centres, quantized on a cube (the same step on every axis): scaling each axis to
    its own extent would weigh a flat group's thin axis like its long ones, so that a grid of lights at a few
    heights would split by height first, every node spanning the whole grid."""
    lo = centres.min(axis=0)
    extent = float((centres.max(axis=0) - lo).max())
    q = np.minimum((centres - lo) / max(extent, 1e-30) * 1024, 1023).astype(np.uint64)
    code = np.zeros(len(centres), np.uint64)
    for bit in range(10):
        for a in range(3):
            code |= ((q[:, a] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + a)
    return code


def _ceil_log2(n):
    return np.ceil(np.log2(np.maximum(n, 1))).astype(np.int64)


def _split_points(codes, a, b, depth):
    """Where the inner nodes [a, b) of sorted Morton codes split: at the highest bit in which their codes differ
    (the octree plane through the node's cell, so that each child is a compact cell of the scene), halving where
    every code is the same or where the spatial split would leave a child too many emitters for the trails' 32
    levels (halving always fits: a node that fits needs one level fewer for each half)."""
    mid = (a + b) // 2
    first, last = codes[a], codes[b - 1]
    differ = first ^ last
    top = np.zeros(len(a), np.uint64)
    for bit in range(30):
        top = np.where((differ >> np.uint64(bit)) & np.uint64(1), np.uint64(bit), top)
    boundary = ((first >> top) | np.uint64(1)) << top
    spatial = np.searchsorted(codes, boundary)
    budget = MAX_TREE_DEPTH - (depth + 1)
    fits = np.maximum(_ceil_log2(spatial - a), _ceil_log2(b - spatial)) <= budget
    return np.where((differ > 0) & fits, spatial, mid)


def build_light_tree(lo, hi, axis, theta_o, theta_e, energy):
    """(nodes (M,) LIGHT_TREE_NODE, trails (n,) uint32 per emitter in input order) of a binary tree over the
    emitters' Morton order, split spatially (_split_points), one emitter per leaf; node 0 is the root and every
    inner node's children are consecutive."""
    n = len(energy)
    if n == 0:
        return np.zeros(0, gt.LIGHT_TREE_NODE), np.zeros(0, np.uint32)
    codes = _morton(0.5 * (lo + hi))
    order = np.argsort(codes, kind="stable")
    codes = codes[order]
    # Levels top-down: ranges [a, b) of the sorted emitters; the children of an inner node are the next two
    # entries of the next level, in the order the inner nodes appear.
    levels = []
    a, b = np.array([0]), np.array([n])
    trail, depth = np.array([0], np.uint64), 0
    while True:
        levels.append((a, b, trail))
        inner = (b - a) > 1
        if not inner.any():
            break
        if depth >= MAX_TREE_DEPTH:
            raise ValueError("light tree too deep")
        mid = _split_points(codes, a[inner], b[inner], depth)
        na = np.stack([a[inner], mid], axis=1).ravel()
        nb = np.stack([mid, b[inner]], axis=1).ravel()
        t = trail[inner]
        trail = np.stack([t, t | (np.uint64(1) << np.uint64(depth))], axis=1).ravel()
        a, b, depth = na, nb, depth + 1
    offsets = np.cumsum([0] + [len(lv[0]) for lv in levels])
    m = int(offsets[-1])
    nodes = np.zeros(m, gt.LIGHT_TREE_NODE)
    box_lo = np.zeros((m, 3))
    box_hi = np.zeros((m, 3))
    cone = np.zeros((m, 3))
    t_o = np.zeros(m)
    t_e = np.zeros(m)
    e = np.zeros(m)
    child = np.zeros(m, np.int64)
    trails = np.zeros(n, np.uint32)
    for level in range(len(levels) - 1, -1, -1):
        a, b, trail = levels[level]
        idx = offsets[level] + np.arange(len(a))
        leaf = (b - a) == 1
        li = idx[leaf]
        em = order[a[leaf]]
        box_lo[li], box_hi[li], cone[li] = lo[em], hi[em], axis[em]
        t_o[li], t_e[li], e[li] = theta_o[em], theta_e[em], energy[em]
        child[li] = -em - 1
        trails[em] = trail[leaf].astype(np.uint32)
        ii = idx[~leaf]
        if len(ii):
            first = offsets[level + 1] + 2 * np.arange(len(ii))
            left, right = first, first + 1
            child[ii] = first
            box_lo[ii] = np.minimum(box_lo[left], box_lo[right])
            box_hi[ii] = np.maximum(box_hi[left], box_hi[right])
            e[ii] = e[left] + e[right]
            cone[ii], t_o[ii] = _merge_cones(cone[left], t_o[left], cone[right], t_o[right],
                                            np.maximum(e[left], 1e-30), np.maximum(e[right], 1e-30))
            t_e[ii] = np.maximum(t_e[left], t_e[right])
    nodes["bounds_min"][:, :3] = box_lo
    nodes["bounds_min"][:, 3] = e
    nodes["bounds_max"][:, :3] = box_hi
    nodes["bounds_max"][:, 3] = gt.int_bits_as_float(child)
    nodes["cone"][:, :3] = cone
    nodes["cone"][:, 3] = t_o
    nodes["spread"][:, 0] = t_e
    nodes["spread"][:, 1] = np.cos(t_o)
    nodes["spread"][:, 2] = np.sin(t_o)
    nodes["spread"][:, 3] = np.cos(t_e)
    return nodes, trails


def instance_emissive_triangles(scene, first_entry):
    """(world vertices (E, 3, 3), power 2 pi L A (E,), material (E,), each mesh triangle's rank among its mesh's
    emissive triangles (N,) int32 (-1: none), each instance's first entry (I,) int32 (-1: none)) of a normalized
    scene's emissive triangles, one entry per instance and triangle, numbered from `first_entry`. A mesh triangle
    is in its mesh's emissive list when any instance gives it an emitting material and it has an area; in an
    instance that does not make it emit, its entry has power 0."""
    tris = scene.triangles
    n = tris.shape[0]
    table, slots, meshes = scene.instances, scene.material_slots, scene.meshes
    emits = _importance(scene.material_emission) > 0  # negative emission subtracts: sampled by its magnitude
    if scene.closures is not None:  # emission seen through a coat or sheen depends on the view: found by rays only
        emits &= ~emission_under_layers(scene.closures)
    rank = np.full(n, -1, np.int32)
    first = np.full(table.shape[0], -1, np.int32)
    candidates = {}
    for m in np.unique(table["mesh"]):
        mesh_first, count = int(meshes[m, 0]), int(meshes[m, 1])
        users = table[table["mesh"] == m]
        slot_emits = np.zeros(int(users["slot_count"].max()) if users.size else 0, bool)
        for off, cnt in np.unique(np.stack([users["slot_offset"], users["slot_count"]], 1), axis=0):
            slot_emits[:cnt] |= emits[slots[off:off + cnt]]
        if count == 0 or not slot_emits.any():
            continue
        t = tris[mesh_first:mesh_first + count]
        area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
        local = np.flatnonzero(slot_emits[scene.material_ids[mesh_first:mesh_first + count]] & (area > 0))
        if local.size:
            candidates[m] = mesh_first + local
            rank[mesh_first + local] = np.arange(local.size, dtype=np.int32)

    parts_v, parts_power, parts_material, parts_group = [], [], [], []
    offset = first_entry
    for i, row in enumerate(table):
        tri_index = candidates.get(int(row["mesh"]))
        if tri_index is None:
            continue
        own = slots[row["slot_offset"]:row["slot_offset"] + row["slot_count"]]
        if not emits[own].any():
            continue
        t = tris[tri_index]
        matrix = row["matrix"]
        if not (matrix == np.eye(4)).all():
            t = (t.reshape(-1, 3).astype(np.float64) @ matrix[:3, :3].T + matrix[:3, 3]).astype(np.float32)
            t = t.reshape(-1, 3, 3)
        material = own[scene.material_ids[tri_index]]
        area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
        parts_v.append(t)
        # a triangle whose material here does not emit (or emits through a coat or sheen) is never picked
        parts_power.append(np.where(emits[material], 2 * np.pi * _importance(scene.material_emission[material]) * area,
                                    0.0))
        parts_material.append(material)
        parts_group.append(np.full(tri_index.size, instance_groups(row["visibility"]), np.int32))
        first[i] = offset
        offset += tri_index.size
    tri_v = np.concatenate(parts_v) if parts_v else np.zeros((0, 3, 3), np.float32)
    tri_power = np.concatenate(parts_power) if parts_power else np.zeros(0)
    tri_material = np.concatenate(parts_material) if parts_material else np.zeros(0, np.int32)
    tri_group = np.concatenate(parts_group) if parts_group else np.zeros(0, np.int32)
    return tri_v, tri_power, tri_material, tri_group, rank, first


def build_light_sampling(scene):
    """The LightSampling of a normalized scene."""
    lights = scene.lights
    nl = len(lights)
    kind = (lights["position"][:, 3].view(np.int32) & gt.LIGHT_TYPE_MASK) if nl else np.zeros(0, np.int32)
    sun = np.isin(kind, DISTANT_TYPES)  # the distant kinds (suns; core/lights: GROUP = DISTANT)

    world_tris, tri_power, tri_material, tri_group, rank, first = instance_emissive_triangles(scene, nl)
    tri_energy = tri_power / (2 * np.pi)  # the tree's energy: L A (luminance)
    ne = len(world_tris)
    world_irradiance = np.pi * float(_luminance(world_mean_radiance(scene)))
    # A constant world is left to the bounces, as Cycles disables background MIS for a world that does not vary:
    # light samples drawn by the cosine would only repeat what a diffuse bounce already finds (and take light
    # samples away from the suns and lamps); an environment map keeps its table.
    has_world = world_irradiance > 0 and scene.world_texture >= 0
    k = nl + ne + int(has_world)

    emitters = np.zeros(k, gt.EMITTER)
    raw = emitters.view(np.float32).reshape(k, 12)
    kinds = np.concatenate([np.where(sun, gt.EMITTER_SUN, gt.EMITTER_LIGHT), np.full(ne, gt.EMITTER_TRIANGLE),
                            np.full(int(has_world), gt.EMITTER_WORLD)]).astype(np.int32)
    # each entry's Light Group (core/lightgroups.py) beside its kind
    groups = np.concatenate([light_groups(lights) if nl else np.zeros(0, np.int32), tri_group,
                             np.full(int(has_world), getattr(scene, "world_lightgroup", NO_GROUP))])
    raw.view(np.int32)[:, 3] = kinds | group_bits(groups, gt.EMITTER_LIGHTGROUP_SHIFT)
    raw.view(np.int32)[:, 7] = np.concatenate([np.arange(nl), tri_material, np.zeros(int(has_world), np.int64)])
    if ne:
        t = world_tris
        raw[nl:nl + ne, 0:3] = t[:, 0]
        raw[nl:nl + ne, 4:7] = t[:, 1] - t[:, 0]
        raw[nl:nl + ne, 8:11] = t[:, 2] - t[:, 0]

    # Distant group: suns by irradiance, the world by pi x its mean radiance.
    distant = np.zeros(k)
    distant[:nl][sun] = _importance(lights["color"][sun, :3]) if nl else 0.0
    if has_world:
        distant[-1] = world_irradiance
    distant_total = float(distant.sum())
    prob = distant / distant_total if distant_total > 0 else distant
    cdf = np.concatenate([[0.0], np.cumsum(prob)])
    if distant_total > 0:
        cdf[-1] = 1.0
    raw[:, 11] = np.where(kinds == gt.EMITTER_SUN, prob, raw[:, 11])
    raw[:, 11] = np.where(kinds == gt.EMITTER_WORLD, prob, raw[:, 11])

    # Local group: the light tree.
    local = np.flatnonzero((kinds == gt.EMITTER_LIGHT) | (kinds == gt.EMITTER_TRIANGLE))
    parts = []
    if nl:
        parts.append([x[~sun] for x in _local_light_bounds(lights)])
    if ne:
        t = world_tris.astype(np.float64)
        parts.append((t.min(axis=1), t.max(axis=1), np.tile([0.0, 0.0, 1.0], (ne, 1)), np.full(ne, np.pi),
                      np.full(ne, np.pi / 2), tri_energy))
    if parts:
        lo, hi, axis, theta_o, theta_e, energy = (np.concatenate(c) for c in zip(*parts))
    else:
        lo = hi = axis = np.zeros((0, 3))
        theta_o = theta_e = energy = np.zeros(0)
    tree, trails = build_light_tree(lo, hi, axis, theta_o, theta_e, energy)
    raw.view(np.uint32)[local, 11] = trails
    refs = tree["bounds_max"][:, 3].view(np.int32)
    leaf = refs < 0
    refs[leaf] = -local[-refs[leaf] - 1] - 1  # leaves name emitters, not positions among the local ones

    return LightSampling(emitters=emitters, distant_cdf=cdf.astype(np.float32), distant_importance=distant_total,
                         distant_cone=_distant_cone(lights[sun] if nl else lights, has_world),
                         world_share=float(prob[-1]) if has_world else 0.0, tree=tree, emissive_rank=rank,
                         first_emitter=first)


def _distant_cone(suns, has_world):
    """(4,) float32: a cone holding the directions towards every sun and its disk (xyz the unit axis, w the
    cosine of its half-angle), merged as the tree merges its nodes' cones; zeros (no bound) with a world, without
    suns, or when the cone is a hemisphere or wider."""
    cone = np.zeros(4, np.float32)
    if has_world or len(suns) == 0:
        return cone
    towards = -suns["direction"][:, :3].astype(np.float64)
    towards /= np.linalg.norm(towards, axis=1, keepdims=True)
    half = suns["direction"][:, 3].astype(np.float64)
    weight = np.maximum(_importance(suns["color"][:, :3]), 1e-30)
    axis, theta, w = towards[:1], half[:1], weight[:1]
    for i in range(1, len(suns)):
        axis, theta = _merge_cones(axis, theta, towards[i:i + 1], half[i:i + 1], w, weight[i:i + 1])
        w = w + weight[i:i + 1]
    if theta[0] >= np.pi / 2:  # the suns span a hemisphere or more: no receiver can be below all of them
        return cone
    cone[:3], cone[3] = axis[0], np.cos(theta[0])
    return cone


def world_bounds(scene):
    """The (2, 3) world box of a normalized scene's instances, as core.scene_bvh computes it (without building)."""
    from .scene_bvh import _instance_boxes
    keep = [i for i, m in enumerate(scene.instances["mesh"]) if scene.meshes[m, 1] > 0]
    if not keep:
        return np.zeros((2, 3), np.float32)
    boxes = []
    for m in scene.instances["mesh"][keep]:
        first, count = scene.meshes[m]
        t = scene.triangles[first:first + count].reshape(-1, 3)
        boxes.append(np.stack([t.min(axis=0), t.max(axis=0)]))
    matrices = scene.instances["matrix"][keep]
    lo, hi = _instance_boxes(boxes, matrices, (matrices == np.eye(4)).all(axis=(1, 2)))
    return np.stack([lo.min(axis=0), hi.max(axis=0)]).astype(np.float32)
