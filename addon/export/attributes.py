"""Named mesh attributes -> per-triangle-corner float4 channels (SceneArrays.corner_attributes, read by the
Attribute node, a named Color Attribute and a named UV Map; encoding in kernels/types.h "SVM_ATTRIBUTE"), and the
Object, Instancer and View Layer lookups.

Only the names the scene's compiled materials read are exported (`AttributeChannels`, filled by the shader-graph
compiler). Each mesh's attribute of that name is converted as Cycles converts it when it syncs a mesh: a float,
integer or boolean f becomes (f, f, f), a 2D vector (x, y, 0), a vector (x, y, z), all with alpha 1; colours keep
their alpha (a quaternion is read as the colour (w, x, y, z), as Cycles reads it); byte colours are read in scene
linear (Blender converts them from sRGB, as Cycles does). A point value goes to every corner of its vertex, a face
value to the corners of its triangles, an edge value is averaged onto its vertices (as Cycles does). UV maps are
corner FLOAT2 attributes, so a UV map named by an Attribute node is its (u, v, 0) (and its Fac u: 2D values are
marked, types.h says how). A mesh without the attribute gets the missing marker (zeros, -0.0 in each triangle's
first corner's w)."""

import numpy as np

# data type -> (the bpy field foreach_get reads, its width, numpy dtype of the read): the types Cycles reads (a
# quaternion as the float4 (w, x, y, z); 2D integers and matrices as missing: measured in
# tests/blender/test_attributes.py)
_FIELDS = {"FLOAT": ("value", 1, np.float32), "INT": ("value", 1, np.int32), "INT8": ("value", 1, np.int32),
           "BOOLEAN": ("value", 1, bool), "FLOAT2": ("vector", 2, np.float32),
           "FLOAT_VECTOR": ("vector", 3, np.float32), "FLOAT_COLOR": ("color", 4, np.float32),
           "BYTE_COLOR": ("color", 4, np.float32), "QUATERNION": ("value", 4, np.float32)}
_DOMAINS = ("POINT", "CORNER", "FACE", "EDGE")


class AttributeChannels:
    """The attribute names the scene's materials read, each given a channel index on first use: mesh attributes
    (`names`, SceneArrays.corner_attributes) and Object / Instancer ones (`instance_keys`, (kind, name) pairs,
    SceneArrays.instance_attributes)."""

    def __init__(self, view_layer_rgba=None):
        self.names = []
        self.instance_keys = []
        self._index = {}
        # name -> RGBA of a View Layer attribute (view_layer_rgba below, bound to the exported view layer); None:
        # every View Layer attribute is missing
        self.view_layer_rgba = view_layer_rgba or (lambda name: (0.0, 0.0, 0.0, 0.0))

    def channel(self, name):
        return self._add(self.names, name)

    def instance_channel(self, kind, name):
        """kind: "OBJECT" or "INSTANCER"."""
        return self._add(self.instance_keys, (kind, name))

    def _add(self, table, key):
        found = self._index.get((id(table), key))
        if found is None:
            found = self._index[(id(table), key)] = len(table)
            table.append(key)
        return found


def _property_rgba(block, name):
    """Blender's RGBA of the ID's property `name` (a custom property first, then an RNA path such as "color"):
    a number v is (v, v, v, 1), a float array of up to 4 fills (0, 0, 0, 1) from the start; None when there is
    none or it is something else (text, an integer array)."""
    if block is None:
        return None
    value = None
    try:
        value = block.get(name)
    except (TypeError, AttributeError):
        pass
    if value is None:
        try:
            value = block.path_resolve(name)
        except (ValueError, TypeError, AttributeError):
            return None
    if isinstance(value, (bool, int, float)):
        v = float(value)
        return (v, v, v, 1.0)
    # The length first: a path such as "data.vertices" resolves to a collection whose listing makes a Python
    # object per element (0.12-0.24 s for 90k vertices, per instance: 31 s for an export). Only 1-4 floats count.
    try:
        if not 1 <= len(value) <= 4:
            return None
        items = list(value)
    except TypeError:
        return None
    if not all(isinstance(x, float) for x in items):
        return None
    rgba = [0.0, 0.0, 0.0, 1.0]
    rgba[:len(items)] = items
    return tuple(rgba)


def instance_rgba(inst, obj, kind, name, cache=None):
    """The value an Object (or Instancer) attribute `name` has for one depsgraph instance, as Blender looks it up
    for Cycles: for Instancer on an instance, the geometry-nodes instance attribute of that name first (of the
    instancer's own instances: one level), then its particle settings' and its instancer's property; then the
    object's and its data's; zero RGBA where none has it. `cache`: a dict kept for one export (each instancer's
    instance attributes are read once)."""
    blocks = []
    if kind == "INSTANCER" and getattr(inst, "is_instance", False):
        found = _geometry_instance_rgba(inst, name, {} if cache is None else cache)
        if found is not None:
            return found
        psys = getattr(inst, "particle_system", None)
        if psys is not None:
            blocks.append(psys.settings)
        blocks.append(getattr(inst, "parent", None))
    blocks += [obj, getattr(obj, "data", None)]
    for block in blocks:
        found = _property_rgba(block, name)
        if found is not None and all(np.isfinite(found)):
            return found
    return (0.0, 0.0, 0.0, 0.0)


def _geometry_instance_rgba(inst, name, cache):
    """The instancer's geometry-nodes instance attribute `name` at this instance, as Blender reads it for Cycles
    (converted to RGBA as a mesh attribute is): the instancer's own instances are the persistent id's second
    level (the first is 0), so a nested instance reads its outer instance's value (Blender would ask the nested
    instances first). None when the instancer has no instances or no such attribute."""
    parent = getattr(inst, "parent", None)
    if parent is None or not hasattr(parent, "evaluated_geometry"):
        return None
    key = (parent.as_pointer(), name)
    if key not in cache:
        cache[key] = None
        geometry = parent.evaluated_geometry()
        points = geometry.instances_pointcloud() if geometry is not None else None
        attr = points.attributes.get(name) if points is not None else None
        found = _FIELDS.get(attr.data_type) if attr is not None else None
        if found is not None:
            field, width, dtype = found
            raw = np.empty(len(attr.data) * width, dtype)
            if len(attr.data):
                attr.data.foreach_get(field, raw)
            cache[key] = _as_float4(raw, width)
    values = cache[key]
    index = int(inst.persistent_id[1])  # 2147483647 past the last level: out of range below
    if values is None or not 0 <= index < values.shape[0]:
        return None
    return tuple(float(v) for v in values[index])


def missing(count):
    """The channel of `count` triangles without the attribute (types.h: zeros, -0.0 in the first corner's w)."""
    values = np.zeros((count, 3, 4), np.float32)
    values[:, 0, 3] = np.float32(-0.0)
    return values


def _as_float4(values, width):
    """(E, 4) float32 of the attribute's values (E, width) as types.h encodes them."""
    v = np.asarray(values, np.float64).reshape(-1, width)
    out = np.zeros((v.shape[0], 4), np.float64)
    out[:, 3] = 1.0
    if width == 1:
        out[:, :3] = v
    elif width == 4:  # colours and quaternions: all four components, the fourth the alpha
        out[:] = v
    else:
        out[:, :width] = v
    out = np.where(np.isfinite(out), out, 0.0)
    out[:, 3] = np.where(out[:, 3] == 0.0, 0.0, out[:, 3])  # a stored -0.0 alpha is +0.0: -0.0 marks "missing"
    return out.astype(np.float32)


def _edge_to_vertices(mesh, values):
    """An edge attribute on the vertices: each vertex the mean of its edges' values (zero without edges)."""
    edges = np.empty(len(mesh.edges) * 2, np.int32)
    if len(mesh.edges):
        mesh.edges.foreach_get("vertices", edges)
    edges = edges.reshape(-1, 2)
    sums = np.zeros((len(mesh.vertices), values.shape[1]), np.float64)
    counts = np.zeros(len(mesh.vertices), np.float64)
    for end in (0, 1):
        np.add.at(sums, edges[:, end], values)
        np.add.at(counts, edges[:, end], 1.0)
    return (sums / np.maximum(counts, 1.0)[:, None]).astype(np.float32)


def read_channel(mesh, name, corner_loops, corner_verts, tri_faces, warn=None):
    """(N, 3, 4) float32 of the mesh's attribute `name` on its N triangles' corners (given as their loop indices,
    vertex indices and faces, (N, 3), (N, 3), (N,)), or None when the mesh has no such attribute (or one CLRT
    cannot convert: `warn` names it)."""
    attr = mesh.attributes.get(name) if name else None
    if attr is None:
        return None
    found = _FIELDS.get(attr.data_type)
    if found is None or attr.domain not in _DOMAINS:
        if warn is not None:
            warn(f"Mesh {mesh.name!r}: the attribute {name!r} ({attr.data_type} on {attr.domain}) cannot be read "
                 f"by a shader (it reads zero)")
        return None
    field, width, dtype = found
    count = len(attr.data)
    raw = np.empty(count * width, dtype)
    if count:
        attr.data.foreach_get(field, raw)
    values = _as_float4(raw, width)
    if attr.domain == "EDGE":
        values = _edge_to_vertices(mesh, values)
    if attr.domain in ("POINT", "EDGE"):
        corners = np.take(values, corner_verts, axis=0)
    elif attr.domain == "CORNER":
        corners = np.take(values, corner_loops, axis=0)
    else:  # FACE
        corners = np.repeat(np.take(values, tri_faces, axis=0)[:, None, :], 3, axis=1)
    if width == 2:
        corners[:, 1, 3] = np.float32(-0.0)  # types.h: a 2D value (Fac its x)
    return corners


def view_layer_rgba(scene, view_layer, name):
    """The value of a View Layer attribute, as Blender looks it up for Cycles: the view layer's property, else the
    scene's, else its world's; zero RGBA where none has it. One constant for the whole render."""
    for block in (view_layer, scene, getattr(scene, "world", None)):
        found = _property_rgba(block, name)
        if found is not None and all(np.isfinite(found)):
            return found
    return (0.0, 0.0, 0.0, 0.0)
