"""The distribution next-event estimation draws lights from: every analytic light, every emissive triangle and the
world, each picked with probability proportional to an estimate of the power it sends into the scene.

Power estimates (luminance-weighted, only their ratios matter): point and spot 4 pi I; area pi L A (one-sided);
emissive triangle 2 pi L A (two-sided; one entry per instance of an emissive mesh, A its world area); sun E pi R^2
and world 4 pi^2 R^2 L for the scene's bounding sphere of radius R, the flux they send through it (L: an environment
map's solid-angle mean luminance x its strength).
"""

import numpy as np

from . import gpu_types as gt
from .environment import mean_color


def _luminance(rgb):
    return np.maximum(np.asarray(rgb, np.float64) @ gt.LUMINANCE, 0.0)


def analytic_light_power(lights, scene_radius):
    kind = (lights["position"][:, 3].view(np.int32) & gt.LIGHT_TYPE_MASK) if len(lights) else np.zeros(0, np.int32)
    lum = _luminance(lights["color"][:, :3]) if len(lights) else np.zeros(0)
    power = np.zeros(len(lights))
    point_like = (kind == gt.LIGHT_POINT) | (kind == gt.LIGHT_SPOT)
    power[point_like] = 4 * np.pi * lum[point_like]
    sun = kind == gt.LIGHT_SUN
    power[sun] = np.pi * scene_radius ** 2 * lum[sun]
    area = kind == gt.LIGHT_AREA
    if area.any():
        u = np.linalg.norm(lights["axis_u"][area, :3], axis=1)
        v = np.linalg.norm(lights["axis_v"][area, :3], axis=1)
        ellipse = lights["axis_v"][area, 3].view(np.int32) == gt.AREA_ELLIPSE
        power[area] = np.pi * lum[area] * np.where(ellipse, np.pi * u * v, 4 * u * v)
    return power


def build_emitters(scene, bounds=None):
    """(emitters (K,) gpu_types.EMITTER, each triangle's rank among its mesh's emissive triangles (N,) int32 (-1:
    none), world pick probability, each scene instance's first Emitter (I,) int32 (-1: it emits nothing)).
 `bounds` is the scene's (2, 3) world box (SceneBVH.bounds); None: the instances' transformed mesh boxes. Emissive
triangles are listed per instance: instance i's entry for its mesh's emissive triangle of rank r is
emitters[first[i] + r], with its world-space vertices and its probability, which the shade kernel looks up there
when a bounce hits it (hit_shading). A mesh triangle is in its mesh's emissive list when any instance gives it an
emitting material and it has an area; in an
    instance that does not make it emit, its entry has probability 0."""
    tris = scene.triangles
    n = tris.shape[0]
    if bounds is None:
        bounds = world_bounds(scene)
    lo, hi = np.asarray(bounds[0]), np.asarray(bounds[1])
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)

    light_power = analytic_light_power(scene.lights, radius)
    table, slots, meshes = scene.instances, scene.material_slots, scene.meshes
    emits = _luminance(scene.material_emission) > 0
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

    parts_v, parts_power, parts_material = [], [], []
    offset = len(light_power)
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
        parts_power.append(2 * np.pi * _luminance(scene.material_emission[material]) * area)
        parts_material.append(material)
        first[i] = offset
        offset += tri_index.size
    tri_v = np.concatenate(parts_v) if parts_v else np.zeros((0, 3, 3), np.float32)
    tri_power = np.concatenate(parts_power) if parts_power else np.zeros(0)
    tri_material = np.concatenate(parts_material) if parts_material else np.zeros(0, np.int32)

    world_radiance = np.asarray(scene.world_color, np.float64)
    if scene.world_texture >= 0:  # an environment map: its solid-angle mean radiance x the multiplier
        world_radiance = world_radiance * mean_color(scene.textures[scene.world_texture])
    world_power = 4 * np.pi ** 2 * radius ** 2 * float(_luminance(world_radiance))

    power = np.concatenate([light_power, tri_power, [world_power] if world_power > 0 else []])
    k = power.size
    emitters = np.zeros(k, gt.EMITTER)
    if k == 0:
        return emitters, rank, 0.0, first
    total = power.sum()
    # A light whose estimate is 0 (black, or zero-sized) can still be picked rarely, never with probability 0
    # where it does emit, so sampling stays unbiased.
    prob = power / total if total > 0 else np.full(k, 1.0 / k)
    nl, ne = len(light_power), tri_power.size
    kind = np.concatenate([np.full(nl, gt.EMITTER_LIGHT), np.full(ne, gt.EMITTER_TRIANGLE),
                           np.full(k - nl - ne, gt.EMITTER_WORLD)]).astype(np.int32)
    index = np.concatenate([np.arange(nl), tri_material, np.zeros(k - nl - ne, np.int64)]).astype(np.int32)
    raw = emitters.view(np.float32).reshape(k, 12)
    raw.view(np.int32)[:, 3] = kind
    raw.view(np.int32)[:, 7] = index
    raw[:, 11] = prob
    if ne:
        raw[nl:nl + ne, 0:3] = tri_v[:, 0]
        raw[nl:nl + ne, 4:7] = tri_v[:, 1] - tri_v[:, 0]
        raw[nl:nl + ne, 8:11] = tri_v[:, 2] - tri_v[:, 0]
    world_pick = float(prob[-1]) if k > nl + ne else 0.0
    return emitters, rank, world_pick, first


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


def cumulative(emitters):
    """The CDF (K + 1 floats, last exactly 1) the kernel searches to pick an emitter."""
    prob = emitters["e2"][:, 3].astype(np.float64)
    cdf = np.concatenate([[0.0], np.cumsum(prob)])
    if cdf[-1] > 0:
        cdf /= cdf[-1]
    cdf[-1] = 1.0
    return cdf.astype(np.float32)
