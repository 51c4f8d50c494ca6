"""Point clouds and hair curves -> round primitives (core/round_primitives.py): a Point Cloud's points as spheres of
their `radius`, a Curves object's curves as round cone pieces along each curve with its points' `radius`."""

import numpy as np

from ..core import round_primitives as rp
from .meshes import LocalMesh

# Blender's radius where a point cloud or a curves object has no `radius` attribute (its geometry's default)
DEFAULT_RADIUS = 0.01


def _attribute(geometry, name, width, domain_size, data_type=None):
    """(domain_size, width) float32 values of a point attribute, or None where the geometry has none."""
    attr = geometry.attributes.get(name)
    if attr is None or attr.domain != "POINT" or len(attr.data) != domain_size:
        return None
    key = "vector" if width == 3 else "value"
    out = np.empty(domain_size * width, np.float32 if data_type is None else data_type)
    if domain_size:
        attr.data.foreach_get(key, out)
    return out.reshape(domain_size, width) if width > 1 else out


def _material_slots(geometry, domain_size, domain="POINT"):
    attr = geometry.attributes.get("material_index")
    if attr is None or attr.domain != domain or len(attr.data) != domain_size:
        return np.zeros(domain_size, np.int32)
    out = np.empty(domain_size, np.int32)
    if domain_size:
        attr.data.foreach_get("value", out)
    return np.maximum(out, 0)


def _local(prims, slots, uvs):
    """A LocalMesh of round primitives: box stand-ins as its triangles (SceneArrays.normalized makes them again),
    no normals (the device computes them), their Point / Hair Info as uvs (core.round_primitives.info_uvs)."""
    n = prims.shape[0]
    local = LocalMesh(rp.proxy_triangles(prims), np.zeros((n, 3, 3), np.float32), uvs,
                      np.asarray(slots, np.int32))
    local.round_primitives = prims
    return local


def read_point_cloud(pointcloud):
    """A LocalMesh of a (evaluated) bpy.types.PointCloud's points as spheres."""
    n = len(pointcloud.points)
    positions = _attribute(pointcloud, "position", 3, n)
    if positions is None or n == 0:
        return None
    radius = _attribute(pointcloud, "radius", 1, n)
    radius = np.full(n, DEFAULT_RADIUS, np.float32) if radius is None else radius
    return _local(rp.spheres(positions, radius), _material_slots(pointcloud, n), rp.sphere_info(radius))


def read_curves(curves):
    """A LocalMesh of a (evaluated) bpy.types.Curves' curves as round cone pieces: Catmull-Rom through the
    control points, or straight pieces for Poly curves (core.round_primitives.tessellate_curves)."""
    n = len(curves.points)
    count = len(curves.curves)
    positions = _attribute(curves, "position", 3, n)
    if positions is None or n == 0 or count == 0:
        return None
    radius = _attribute(curves, "radius", 1, n)
    radius = np.full(n, DEFAULT_RADIUS, np.float32) if radius is None else radius
    offsets = np.empty(count + 1, np.int32)
    curves.curve_offset_data.foreach_get("value", offsets)
    types = curves.attributes.get("curve_type")
    kinds = np.zeros(count, np.int8)
    if types is not None and types.domain == "CURVE" and len(types.data) == count:
        types.data.foreach_get("value", kinds)
    slots = _material_slots(curves, count, domain="CURVE")
    pieces, owners, intercepts = [], [], []
    poly = kinds == 1  # CURVE_TYPE_POLY: straight between the points; the others as Catmull-Rom
    for linear in (False, True):
        chosen = np.flatnonzero(poly == linear)
        if chosen.size == 0:
            continue
        idx = np.concatenate([np.arange(offsets[c], offsets[c + 1]) for c in chosen])
        sizes = offsets[chosen + 1] - offsets[chosen]
        sub_offsets = np.concatenate([[0], np.cumsum(sizes)])
        prims, owner, along = rp.tessellate_curves(positions[idx], radius[idx], sub_offsets, linear=linear)
        pieces.append(prims)
        owners.append(chosen[owner])
        intercepts.append(along)
    prims = np.concatenate(pieces)
    return _local(prims, slots[np.concatenate(owners)], rp.curve_info(np.concatenate(intercepts)))
