"""Evaluated meshes -> object-space triangle arrays (each mesh read once, all through foreach_get), and the checks
on the matrices that place them."""

import numpy as np

from . import attributes, canonical

# Object types whose geometry CLRT reads. Curves, surfaces and text evaluate (since Blender 3.0) to a geometry set
# whose mesh the depsgraph lists as a separate instance of type MESH, so those objects themselves are skipped;
# metaballs are converted with to_mesh(); point clouds and hair curves (CURVES) become round primitives
# (export/round_geometry.py).
GEOMETRY_TYPES = {"MESH", "META", "POINTCLOUD", "CURVES"}
ROUND_TYPES = {"POINTCLOUD", "CURVES"}


class LocalMesh:
    """One mesh datablock's triangles in its own space; read once and shared by every instance."""

    __slots__ = ("positions", "normals", "uvs", "slots", "colors", "corner_loops", "corner_verts", "tri_faces",
                 "attributes", "round_primitives")

    def __init__(self, positions, normals, uvs, slots, colors=None, corner_loops=None, corner_verts=None,
                 tri_faces=None):
        self.positions = positions  # (N, 3, 3) float32
        self.normals = normals  # (N, 3, 3) float32 corner normals
        self.uvs = uvs  # (N, 3, 2) float32, or None
        self.slots = slots  # (N,) int32 material slot index per triangle
        self.colors = colors  # (N, 3, 4) float32 RGBA per corner: the render colour attribute, or None
        # Where each triangle corner came from, in this order: (N, 3) loop and vertex indices, (N,) the face; named
        # attributes (export/attributes.py) are read through them when a material asks for one
        self.corner_loops, self.corner_verts, self.tri_faces = corner_loops, corner_verts, tri_faces
        self.attributes = {}  # name -> (N, 3, 4) float32 channel values, or None: the mesh has no such attribute
        # (N, 8) float32 round primitives (core/round_primitives.py) of a point cloud or curves; None: triangles
        self.round_primitives = None

    @property
    def triangle_count(self):
        return self.positions.shape[0]


def _get(collection, attr, count, width, dtype):
    out = np.empty(count * width, dtype)
    if count:
        collection.foreach_get(attr, out)
    return out.reshape(count, width) if width > 1 else out


def read_mesh(mesh, check=None):
    """A LocalMesh from a (evaluated) bpy.types.Mesh. `check()` runs between the reads (a big mesh takes about a
    second in all) and may raise to stop."""
    check = check or (lambda: None)
    mesh.calc_loop_triangles()
    check()
    tris = mesh.loop_triangles
    nt = len(tris)
    corners = _get(tris, "loops", nt, 3, np.int32)  # loop (corner) index of each triangle corner
    polys = _get(tris, "polygon_index", nt, 1, np.int32)
    check()
    co = _get(mesh.vertices, "co", len(mesh.vertices), 3, np.float32)
    loop_vert = _get(mesh.loops, "vertex_index", len(mesh.loops), 1, np.int32)
    positions = np.take(co, np.take(loop_vert, corners), axis=0)  # np.take: faster than fancy indexing
    check()
    normals = np.take(_canonical_corner_normals(mesh, co, loop_vert), corners, axis=0)
    check()
    uvs = None
    uv_layer = next((layer for layer in mesh.uv_layers if layer.active_render), None)
    if uv_layer is not None and len(mesh.loops):
        uvs = np.take(_get(uv_layer.data, "uv", len(mesh.loops), 2, np.float32), corners, axis=0)
    material_index = _get(mesh.polygons, "material_index", len(mesh.polygons), 1, np.int32)
    slots = np.take(material_index, polys) if nt else np.zeros(0, np.int32)
    check()
    colors = render_colors(mesh, corners, loop_vert)
    # The same geometry in the same order in every process (canonical.py says why)
    origin = (corners, np.take(loop_vert, corners), np.repeat(polys.reshape(-1, 1), 3, axis=1))
    *arrays, loops, verts, faces = canonical.canonical_order(positions, normals, uvs, slots, colors, followers=origin)
    return LocalMesh(*arrays, corner_loops=loops, corner_verts=verts, tri_faces=faces[:, 0].copy())


def read_attribute(local, mesh, name, warn=None):
    """The mesh's attribute `name` on the LocalMesh's corners (read once, then kept in local.attributes), or None
    when it has none. `mesh`: the bpy mesh the LocalMesh was read from."""
    if name not in local.attributes:
        local.attributes[name] = None if local.corner_loops is None else attributes.read_channel(
            mesh, name, local.corner_loops, local.corner_verts, local.tri_faces, warn)
    return local.attributes[name]


def render_colors(mesh, corners, loop_vert):
    """(N, 3, 4) float32 RGBA per triangle corner of the mesh's render colour attribute (what a Color Attribute
    node with an empty name reads, in Cycles too), or None without one. Point-domain colours go to every corner
    of their vertex; byte colours are read in scene linear (Blender converts them from sRGB, as Cycles does)."""
    attrs = getattr(mesh, "color_attributes", None)
    if attrs is None or not len(attrs) or not len(corners):
        return None
    index = getattr(attrs, "render_color_index", -1)
    if not 0 <= index < len(attrs):
        return None
    attr = attrs[index]
    if attr.domain == "CORNER":
        values = _get(attr.data, "color", len(mesh.loops), 4, np.float32)
        return np.take(values, corners, axis=0)
    if attr.domain == "POINT":
        values = _get(attr.data, "color", len(mesh.vertices), 4, np.float32)
        return np.take(values, np.take(loop_vert, corners), axis=0)
    return None


def _canonical_corner_normals(mesh, co, loop_vert):
    """Blender's corner normals with their float32 rounding made independent of the mesh's face order."""
    polygons = mesh.polygons
    count = len(polygons)
    loop_start = _get(polygons, "loop_start", count, 1, np.int32).astype(np.int64)
    loop_total = _get(polygons, "loop_total", count, 1, np.int32).astype(np.int64)
    smooth = _get(polygons, "use_smooth", count, 1, bool)
    return canonical.canonical_corner_normals(_corner_normals(mesh, len(mesh.loops)), co, loop_vert, loop_start,
                                              loop_total, smooth)


def _corner_normals(mesh, loop_count):
    """Per-corner shading normals: flat, smooth and custom split normals all end up here (Blender 4.1+ API,
    with the pre-4.1 split-normal API as a fallback)."""
    if hasattr(mesh, "corner_normals"):
        return _get(mesh.corner_normals, "vector", loop_count, 3, np.float32)
    mesh.calc_normals_split()  # pragma: no cover - Blender < 4.1
    return _get(mesh.loops, "normal", loop_count, 3, np.float32)


def invertible_matrices(matrices):
    """Per (I, 4, 4) object-to-world matrix, whether it can place an instance: finite, affine, with an invertible
    3x3 whose inverse is finite too (a zero scale on any axis makes it singular)."""
    m = np.asarray(matrices, np.float64).reshape(-1, 4, 4)
    ok = np.isfinite(m).all(axis=(1, 2)) & np.isclose(m[:, 3], (0, 0, 0, 1)).all(axis=1)
    lin = np.where(ok[:, None, None], m[:, :3, :3], np.eye(3))
    with np.errstate(all="ignore"):
        det = np.linalg.det(lin)
        scale = np.abs(lin).max(axis=(1, 2))
        ok &= np.isfinite(det) & (np.abs(det) > 1e-30 * np.maximum(scale, 1e-300) ** 3)
        inv = np.linalg.inv(np.where(ok[:, None, None], lin, np.eye(3)))
    return ok & np.isfinite(inv).all(axis=(1, 2))


def finite_shading(positions, normals, uvs):
    """(normals, uvs) with non-finite values replaced: corner normals by the face's geometric normal (+Z for a
    zero-area face), UVs by 0. Blender can hand out NaN normals for degenerate or NaN-adjacent faces."""
    bad_n = ~np.isfinite(normals).all(axis=2)
    if bad_n.any():
        from ..core.scene import geometric_normals
        with np.errstate(all="ignore"):
            normals = np.where(bad_n[..., None], geometric_normals(positions), normals).astype(np.float32)
        still = ~np.isfinite(normals).all(axis=2)  # a face so large that its cross product overflows
        normals[still] = (0.0, 0.0, 1.0)
    if not np.isfinite(uvs).all():
        uvs = np.where(np.isfinite(uvs), uvs, 0.0).astype(np.float32)
    return normals, uvs


def matrix_to_numpy(matrix):
    return np.array([list(row) for row in matrix], np.float64)
