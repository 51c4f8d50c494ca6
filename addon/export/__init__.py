"""Depsgraph -> SceneArrays. Only `export_scene` is meant to be called from outside."""

from dataclasses import dataclass, field

import zlib

import numpy as np

from ..core import SceneArrays, light_table, visible_to_camera
from ..core import gpu_types as gt
from ..core import round_primitives as rp
from ..core import lightgroups, passes
from ..core.errors import RenderCancelled
from ..core.scene import instance_table
from . import attributes, camera, lights, materials, meshes, round_geometry, textures, world
from . import motion as shutter

CANCEL_CHECK_EVERY = 32  # instances between two looks at Esc (mesh reads look between their steps as well)


@dataclass
class ExportStats:
    objects: int = 0  # geometry instances exported
    meshes_read: int = 0  # distinct meshes read (shared data read once)
    triangles: int = 0  # distinct triangles: each mesh once, however many instances it has
    instanced_triangles: int = 0  # triangles as rendered: each mesh's count times its instances
    lights: int = 0
    skipped_triangles: int = 0  # triangles left out for NaN or infinite vertex coordinates
    shader_programs: dict = field(default_factory=dict)  # material name -> its shader program's device bytes
    warnings: list = field(default_factory=list)


class Warnings:
    """Collects each distinct warning once."""

    def __init__(self):
        self.messages = []

    def __call__(self, message):
        if message not in self.messages:
            self.messages.append(message)


def _visible_to_camera(obj):
    return getattr(obj, "visible_camera", True)


def _ray_visibility(obj):
    """The INSTANCE_VISIBLE_* bits of an object's Ray Visibility (Object Properties > Visibility)."""
    bits = gt.INSTANCE_VISIBLE_CAMERA if _visible_to_camera(obj) else 0
    if any(getattr(obj, f"visible_{ray}", True) for ray in ("diffuse", "glossy", "transmission")):
        bits |= gt.INSTANCE_VISIBLE_BOUNCE
    if getattr(obj, "visible_shadow", True):
        bits |= gt.INSTANCE_VISIBLE_SHADOW
    return bits


# View layer passes CLRT does not write yet (Blender's toggle -> its pass name): named in the render report.
_UNSUPPORTED_PASSES = (("cycles.use_pass_shadow_catcher", "Shadow Catcher"), ("use_pass_vector", "Vector"),
                       ("use_pass_shadow", "Shadow"))


def _warn_unsupported_passes(view_layer, warn):
    for toggle, name in _UNSUPPORTED_PASSES:
        owner, attribute = view_layer, toggle
        if "." in toggle:
            group, attribute = toggle.split(".")
            owner = getattr(view_layer, group, None)
        if getattr(owner, attribute, False):
            warn(f"View layer {view_layer.name!r}: the {name} pass is not supported yet (not written)")
    kept, dropped = passes.view_layer_lightgroups(view_layer)
    if dropped:
        warn(f"View layer {view_layer.name!r}: CLRT renders the first {passes.MAX_LIGHTGROUPS} Light Groups; "
             f"{', '.join(repr(n) for n in dropped)} left out (no pass; their lights are in no group)")


def _lightgroup(owner, slots):
    """The Light Group slot of an object or world (its lightgroup name in the view layer's list), else NO_GROUP:
    a name the view layer lacks puts it in no group, as in Cycles."""
    owner = getattr(owner, "original", owner)
    return slots.get(getattr(owner, "lightgroup", "") or "", lightgroups.NO_GROUP)


def _is_holdout(inst, obj, view_layer):
    """Whether an instance is held out (Object > Visibility > Holdout, or its collection's Holdout in the view
    layer), as Cycles asks it: of the instancer for an instance, of the object itself otherwise."""
    owner = inst.parent if inst.is_instance and inst.parent is not None else obj
    owner = getattr(owner, "original", owner)  # an evaluated object answers False: its base flags are not set
    try:
        return bool(owner.holdout_get(view_layer=view_layer))
    except (AttributeError, TypeError, RuntimeError):
        return bool(getattr(owner, "is_holdout", False))


class _Geometry:
    """The exported meshes (object space, each once) and the instances that place them."""

    def __init__(self, warn):
        self.warn = warn
        self.mesh_index = {}  # mesh key -> index into the mesh lists, None for a mesh with nothing to render
        self.positions, self.normals, self.uvs, self.slots = [], [], [], []
        self.colors = []  # per mesh: (N, 3, 4) corner colours or None (Color Attribute)
        self.round = []  # per mesh: (N, 8) round primitives (point clouds, curves) or None (triangles)
        self.locals, self.kept = [], []  # per mesh: its LocalMesh, and the triangles kept of it (None: all)
        self.channels = []  # per mesh: attribute name -> (N, 3, 4) channel values, None where the mesh lacks it
        self.first = 0
        self.rows = []  # (first triangle, count) per mesh
        self.slot_counts = []  # per mesh: the slots its triangles use (highest + 1)
        self.slot_pool = {}  # a tuple of material indices -> its offset in slot_values
        self.slot_values = []
        self.inst_mesh, self.inst_matrix, self.inst_slots, self.inst_visibility, self.inst_names = [], [], [], [], []
        self.inst_color, self.inst_random = [], []  # Object Info > Color and Random (shader programs)
        self.inst_attributes = []  # per instance: the RGBA of each Object / Instancer attribute known by then
        self.inst_pass_index = []  # per instance: its object's pass_index (Object Index pass)
        self.inst_motion = []  # per instance: its (2, 4, 4) matrices at the shutter's start and end, or None
        self.inst_assets = []  # per instance: its object's top parent's name (Cryptomatte Asset)
        self._keep = []
        self.skipped_triangles = 0
        self.instanced_triangles = 0

    def add_mesh(self, key, local, obj):
        """Index of the new mesh, or None when it has no finite triangle."""
        index = None
        if local is not None and local.triangle_count:
            positions, normals, slots = local.positions, local.normals, local.slots
            uvs = local.uvs if local.uvs is not None else np.zeros((local.triangle_count, 3, 2), np.float32)
            colors = getattr(local, "colors", None)
            prims = local.round_primitives
            finite = np.isfinite(positions).all(axis=(1, 2))
            if prims is not None:
                finite &= np.isfinite(prims).all(axis=1)
            kept = None if finite.all() else finite
            if not finite.all():
                bad = int(np.count_nonzero(~finite))
                self.warn(f"Object {obj.name!r}: skipped {bad} of {finite.size} triangle(s) with NaN or infinite "
                          f"vertex coordinates")
                positions, normals, uvs, slots = positions[finite], normals[finite], uvs[finite], slots[finite]
                colors = None if colors is None else colors[finite]
                prims = None if prims is None else prims[finite]
                self.skipped_triangles += bad
            if positions.shape[0]:
                normals, uvs = meshes.finite_shading(positions, normals, uvs)
                slots = np.maximum(slots, 0).astype(np.int32)
                index = len(self.rows)
                self.positions.append(positions)
                self.normals.append(normals)
                self.uvs.append(uvs)
                self.slots.append(slots)
                self.colors.append(None if colors is None else
                                   np.where(np.isfinite(colors), colors, 0.0).astype(np.float32))
                self.round.append(prims)
                self.rows.append((self.first, positions.shape[0]))
                self.locals.append(local)
                self.kept.append(kept)
                self.channels.append({})
                self.slot_counts.append(int(slots.max()) + 1)
                self.first += positions.shape[0]
        self.mesh_index[key] = index
        return index

    def read_attributes(self, mesh, obj, names):
        """Make mesh `mesh` (an index) carry every attribute in `names` that it has, read from obj's geometry
        where its LocalMesh has not read it yet (a material of this instance may have asked for a new name)."""
        have = self.channels[mesh]
        wanted = [name for name in names if name not in have]
        if not wanted:
            return
        local, kept = self.locals[mesh], self.kept[mesh]
        if local.round_primitives is not None:  # point clouds and curves carry no named attributes yet
            for name in wanted:
                have[name] = None
            return

        def read(bpy_mesh):
            for name in wanted:
                values = meshes.read_attribute(local, bpy_mesh, name, self.warn)
                have[name] = values if values is None or kept is None else values[kept]

        if all(name in local.attributes for name in wanted):
            read(None)
        else:
            _with_mesh(obj, read)
        for name in wanted:
            have.setdefault(name, None)

    def add_instance(self, mesh, matrix, named_slots, visibility, color=(1.0, 1.0, 1.0, 1.0), random=0.0,
                     attributes=(), pass_index=0, motion=None, asset=None):
        """Place a mesh; named_slots is (object name, its slots' material indices), the same tuple object for
        every instance of one object; color and random are its Object Info, pass_index its object's (Object
        Index pass); attributes the RGBA of the Object / Instancer attributes known so far (a later channel is
        never read by this instance's materials)."""
        key = (mesh, id(named_slots))
        offset = self.slot_pool.get(key)
        if offset is None:
            # A triangle's slot past the object's last slot takes the last one, as Blender clamps material_index.
            slot_ids = named_slots[1]
            values = tuple(int(v) for v in slot_ids[np.minimum(np.arange(self.slot_counts[mesh]), len(slot_ids) - 1)])
            offset = self.slot_pool.get(values)
            if offset is None:
                offset = self.slot_pool[values] = len(self.slot_values)
                self.slot_values.extend(values)
            self.slot_pool[key] = offset
            self._keep.append(named_slots)  # id() stays unique while the tuple lives
        self.inst_mesh.append(mesh)
        self.inst_matrix.append(matrix)
        self.inst_slots.append((offset, self.slot_counts[mesh]))
        self.inst_visibility.append(visibility)
        self.inst_names.append(named_slots[0])
        self.inst_color.append(tuple(color))
        self.inst_random.append(random)
        self.inst_attributes.append(tuple(attributes))
        self.inst_pass_index.append(int(pass_index))
        self.inst_motion.append(motion)
        self.inst_assets.append(named_slots[0] if asset is None else asset)

    def drop_unplaceable(self):
        """Leave out instances whose matrix cannot place them (singular or not finite: one warning per object);
        returns how many instances stay."""
        if not self.inst_mesh:
            return 0
        good = meshes.invertible_matrices(np.asarray(self.inst_matrix, np.float64))
        for name in dict.fromkeys(n for n, ok in zip(self.inst_names, good) if not ok):
            self.warn(f"Object {name!r}: skipped instance(s) with a singular or non-finite matrix")
        keep = np.flatnonzero(good)
        for attr in ("inst_mesh", "inst_matrix", "inst_slots", "inst_visibility", "inst_names", "inst_color",
                     "inst_random", "inst_attributes", "inst_pass_index", "inst_motion", "inst_assets"):
            values = getattr(self, attr)
            setattr(self, attr, [values[i] for i in keep])
        self.instanced_triangles = int(sum(self.rows[m][1] for m in self.inst_mesh))
        return len(self.inst_mesh)

    def scene_arrays(self, attribute_names=(), instance_keys=()):
        """SceneArrays keyword arguments: triangles, normals, uvs, material_ids (slots), meshes, instances,
        material_slots, corner colours, the channels of `attribute_names` and the per-instance ones of
        `instance_keys` ((kind, name) pairs)."""
        if not self.inst_mesh:
            return {"triangles": np.zeros((0, 3, 3), np.float32)}
        slots = np.asarray(self.inst_slots, np.int32).reshape(-1, 2)
        instances = instance_table(np.asarray(self.inst_mesh, np.int32), np.asarray(self.inst_matrix, np.float64),
                                   slot_offset=slots[:, 0], slot_count=slots[:, 1],
                                   visibility=np.asarray(self.inst_visibility, np.int32))
        return {"triangles": np.concatenate(self.positions), "normals": np.concatenate(self.normals),
                "uvs": np.concatenate(self.uvs), "material_ids": np.concatenate(self.slots),
                "meshes": np.asarray(self.rows, np.int64), "instances": instances,
                "material_slots": np.asarray(self.slot_values, np.int32),
                "instance_color": np.asarray(self.inst_color, np.float32).reshape(-1, 4),
                "instance_random": np.asarray(self.inst_random, np.float32),
                "instance_pass_index": np.asarray(self.inst_pass_index, np.int32),
                "object_names": list(self.inst_names), "asset_names": list(self.inst_assets),
                "corner_colors": self._corner_colors(), **self._corner_attributes(attribute_names),
                **self._instance_attributes(instance_keys), "instance_motion": self._instance_motion(),
                **self._round_primitives()}

    def _round_primitives(self):
        """mesh_kinds and round_primitives (core/round_primitives.py) where a mesh is a point cloud or curves;
        nothing otherwise."""
        if all(r is None for r in self.round):
            return {}
        kinds = np.array([rp.MESH_TRIANGLES if r is None else rp.MESH_ROUND for r in self.round], np.int32)
        return {"mesh_kinds": kinds,
                "round_primitives": np.concatenate([np.zeros((p.shape[0], rp.ROUND_FLOATS), np.float32) if r is None
                                                    else r for p, r in zip(self.positions, self.round)])}

    def _instance_motion(self):
        """(I, 2, 4, 4) matrices at the shutter's start and end (motion blur), None where no instance has any."""
        if all(m is None for m in self.inst_motion):
            return None
        return np.stack([np.stack([m, m]) if steps is None else steps
                         for m, steps in zip(self.inst_matrix, self.inst_motion)])

    def _instance_attributes(self, keys):
        """instance_attributes (I, K, 4): each instance's values, zero for a channel added after it) and their
        names ("object:name", "instancer:name"); nothing when no material reads one."""
        if not keys:
            return {}
        values = np.zeros((len(self.inst_attributes), len(keys), 4), np.float32)
        for i, row in enumerate(self.inst_attributes):
            if row:
                values[i, :len(row)] = row
        return {"instance_attributes": values,
                "instance_attribute_names": [f"{kind.lower()}:{name}" for kind, name in keys]}

    def _corner_attributes(self, names):
        """corner_attributes (one channel per name: every mesh's values, the missing marker where a mesh lacks
        it) and attribute_names; nothing when no material reads an attribute."""
        if not names:
            return {}
        channels = np.stack([np.concatenate([
            values if (values := have.get(name)) is not None else attributes.missing(p.shape[0])
            for p, have in zip(self.positions, self.channels)]) for name in names])
        return {"corner_attributes": channels, "attribute_names": list(names)}

    def _corner_colors(self):
        """Every mesh's corner colours in one (N, 3, 4) array (zero for a mesh without a colour attribute, as
        Cycles reads one), or None when no mesh has any: such scenes carry no colour buffer."""
        if all(c is None for c in self.colors):
            return None
        return np.concatenate([np.zeros((p.shape[0], 3, 4), np.float32) if c is None else c
                               for p, c in zip(self.positions, self.colors)])


def _instance_random(inst):
    """Object Info > Random of a depsgraph instance in [0, 1]: its random_id (Blender's per-instance number of
    instanced objects) scaled as Cycles scales it in float32; an object that is not an instance (random_id 0)
    gets a hash of its name instead. Not guaranteed to be Cycles' numbers."""
    rid = getattr(inst, "random_id", 0) & 0xFFFFFFFF
    if rid == 0:
        rid = zlib.crc32(inst.object.name.encode("utf-8"))
    return float(np.float32(rid) * (np.float32(1.0) / np.float32(4294967295.0)))


def _mesh_key(inst, obj):
    """What identifies shared geometry: the evaluated mesh datablock when the object is a mesh (linked duplicates,
    collection and geometry-nodes instances share it), else the evaluated object (curves and text are converted
    per object)."""
    data = obj.data
    if obj.type == "MESH" and data is not None:
        return ("mesh", data.as_pointer())
    if obj.type in meshes.ROUND_TYPES and data is not None:
        return (obj.type, data.as_pointer())
    return ("object", obj.as_pointer())


def _with_mesh(obj, use):
    """use(bpy mesh) on obj's evaluated geometry (a temporary to_mesh() copy for curves, text and metaballs)."""
    if obj.type == "MESH":
        use(obj.data)
        return
    mesh = obj.to_mesh()
    try:
        if mesh is not None:
            use(mesh)
    finally:
        obj.to_mesh_clear()


def _read_geometry(obj, check=None):
    if obj.type == "POINTCLOUD":
        return round_geometry.read_point_cloud(obj.data)
    if obj.type == "CURVES":
        return round_geometry.read_curves(obj.data)
    if obj.type == "MESH":
        return meshes.read_mesh(obj.data, check)
    mesh = obj.to_mesh()
    try:
        return meshes.read_mesh(mesh, check) if mesh is not None else None
    finally:
        obj.to_mesh_clear()


def export_scene(depsgraph, camera_object=None, cancelled=None, mesh_cache=None, light_device=None, motion=None):
    """(SceneArrays, ExportStats) of an evaluated depsgraph. `cancelled()` is asked every few instances and
    between the steps of each mesh read; when it returns True the export stops with RenderCancelled. Nothing in
    the depsgraph or in bpy.data is changed (evaluated meshes are only read; curves and text use temporary
    to_mesh() copies).

    `mesh_cache`, a dict kept by the caller, holds the meshes read (in object space) for the next export: the
    viewport passes the same one after an edit that changed no geometry (a material, light or world edit), so
    no mesh is read again, and clears it after any other edit (an edited mesh keeps its evaluated pointer).

    `light_device`, a function returning a core Device, is where light node trees are run (export/light_nodes.py),
    asked only when one needs the device; None: core.get_device().

    `motion`, an export.motion.ShutterMotion (motion blur: the camera's and the instances' matrices at the
    shutter's start and end), becomes the camera's and the instances' motion; None: nothing moves."""
    warn = Warnings()
    stats = ExportStats()

    def check():
        if cancelled is not None and cancelled():
            raise RenderCancelled("export")

    texture_table = textures.TextureTable(warn)
    # the attribute names the materials read, filled as they compile; View Layer ones folded from this view layer
    channels = attributes.AttributeChannels(
        lambda name: attributes.view_layer_rgba(depsgraph.scene, depsgraph.view_layer, name))
    _warn_unsupported_passes(depsgraph.view_layer, warn)
    group_slots = passes.lightgroup_slots(depsgraph.view_layer)  # Light Groups: name -> slot
    aovs, dropped = passes.view_layer_aovs(depsgraph.view_layer)
    if dropped:
        warn(f"View layer {depsgraph.view_layer.name!r}: CLRT renders the first {passes.MAX_AOVS} Shader AOVs; "
             f"{', '.join(repr(n) for n in dropped)} left out (no pass)")
    table = materials.MaterialTable(warn, texture_table, channels,
                                    {name: (k, kind) for k, (name, kind) in enumerate(aovs)})
    geometry = _Geometry(warn)
    slot_tables = {}  # (object name, its slots' materials) -> (name, material indices): one lookup per object
    instancer_cache = {}  # (instancer, name) -> its geometry-nodes instance attribute (Instancer attributes)
    cache = {} if mesh_cache is None else mesh_cache
    light_records = []
    light_factors = {}  # light datablock -> its node tree's factor (lights.light_record)
    for index, inst in enumerate(depsgraph.object_instances):
        if index % CANCEL_CHECK_EVERY == 0:
            check()
        obj = inst.object
        if obj.type == "LIGHT":
            if not getattr(obj, "visible_diffuse", True):
                continue  # CLRT's surfaces are all diffuse: a light that skips diffuse rays lights nothing
            rec = lights.light_record(obj.data, meshes.matrix_to_numpy(inst.matrix_world), warn, light_device,
                                      light_factors)
            if rec is not None:
                rec = lightgroups.light_in_group(visible_to_camera(rec, _visible_to_camera(obj)),
                                                 _lightgroup(obj, group_slots))
                light_records.append(rec)
            continue
        if obj.type not in meshes.GEOMETRY_TYPES:
            continue
        if obj.type == "MESH":
            _warn_particle_hair(obj, warn)
        visibility = _ray_visibility(obj)
        if not visibility:
            continue
        if _is_holdout(inst, obj, depsgraph.view_layer):
            visibility |= gt.INSTANCE_HOLDOUT
        visibility |= lightgroups.instance_flag(_lightgroup(obj, group_slots))  # its emission's group
        if getattr(obj, "is_shadow_catcher", False):
            warn(f"Object {obj.name!r}: Shadow Catcher is not supported yet (rendered as an ordinary object)")
        key = _mesh_key(inst, obj)
        mesh = geometry.mesh_index.get(key, False)
        if mesh is False:
            local = cache.get(key, False)
            if local is False:  # not read for an earlier export (the viewport's shading-only edits)
                local = _read_geometry(obj, check)
                cache[key] = local
                stats.meshes_read += 1
            mesh = geometry.add_mesh(key, local, obj)
            check()
        if mesh is None:
            continue
        # Keyed by the slots' materials, not by the object: the depsgraph hands geometry-nodes instances out as
        # temporary objects whose addresses are reused.
        key = (obj.name, tuple(s.material.as_pointer() if s.material else 0 for s in obj.material_slots))
        slots = slot_tables.get(key)
        if slots is None:
            slots = slot_tables[key] = (obj.name, table.slot_table(obj))
        geometry.read_attributes(mesh, obj, channels.names)  # what its materials (and earlier ones) read
        matrix = meshes.matrix_to_numpy(inst.matrix_world)
        geometry.add_instance(mesh, matrix, slots, visibility,
                              tuple(obj.color), _instance_random(inst),
                              [attributes.instance_rgba(inst, obj, kind, name, instancer_cache)
                               for kind, name in channels.instance_keys], obj.pass_index,
                              None if motion is None else motion.instance(shutter.instance_key(inst), matrix),
                              _asset_name(obj))
    if any(r is not None for r in geometry.round) and _curve_shape(depsgraph.scene) == "RIBBONS" and \
            any(inst.object.type == "CURVES" for inst in depsgraph.object_instances):
        warn("Curves are rendered as 3D curves (round tubes), not as Cycles' Rounded Ribbons (Render > Curves > "
             "Shape)")
    stats.objects = geometry.drop_unplaceable()
    stats.skipped_triangles = geometry.skipped_triangles
    scene = depsgraph.scene
    background = world.export_world(scene.world, texture_table, warn, channels.view_layer_rgba)
    cam = camera.export_camera(camera_object if camera_object is not None else scene.camera, warn)
    if motion is not None:
        cam.motion, cam.shutter_curve = motion.camera, motion.shutter_curve
    arrays = SceneArrays(
        **geometry.scene_arrays(channels.names, channels.instance_keys),
        **table.scene_arrays(),
        lights=light_table(light_records),
        camera=cam,
        world_color=background.color, world_texture=background.texture, world_rotation=background.rotation,
        world_program=background.program, mist=world.export_mist(scene.world),
        ao_distance=world.export_ao_distance(scene.world),
        world_volume=world.export_world_volume(scene.world, warn),
        world_lightgroup=_lightgroup(scene.world, group_slots) if scene.world is not None else lightgroups.NO_GROUP,
        textures=texture_table.textures)
    if group_slots and (arrays.world_volume is not None or arrays.material_volume is not None):
        warn(f"View layer {depsgraph.view_layer.name!r}: in a scene with a volume, Light Groups hold only the light "
             "of light samples at surfaces and of emitters and the world that rays find; volume emission, light "
             "scattered in a volume and lights with a size that rays pass are in no group")
    stats.triangles = arrays.triangle_count
    stats.instanced_triangles = geometry.instanced_triangles
    stats.lights = len(light_records)
    stats.shader_programs = table.program_bytes()
    stats.warnings = warn.messages
    return arrays, stats


def _curve_shape(scene):
    """Cycles' curve shape setting (Render > Curves > Shape: RIBBONS or THICK), None without the Cycles add-on."""
    settings = getattr(scene, "cycles_curves", None)
    return getattr(settings, "shape", None)


def _warn_particle_hair(obj, warn):
    """Particle-system hair is not in the depsgraph as Curves: say so rather than render the emitter alone."""
    for system in getattr(obj, "particle_systems", ()):
        settings = system.settings
        if settings.type == "HAIR" and settings.render_type == "PATH":
            warn(f"Object {obj.name!r}: particle hair {system.name!r} is not rendered (convert it to a Curves "
                 f"object: Object > Convert > Curves)")


def _asset_name(obj):
    """Cryptomatte's asset of an object: its top parent's name, its own without a parent (as Cycles)."""
    top = obj
    while top.parent is not None:
        top = top.parent
    return top.name
