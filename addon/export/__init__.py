"""Depsgraph -> SceneArrays. Only `export_scene` is meant to be called from outside."""

from dataclasses import dataclass, field

import numpy as np

from ..core import SceneArrays, light_table, visible_to_camera
from ..core.integrator import RenderCancelled
from . import camera, lights, materials, meshes, textures, world

BIG_MESH = 100_000  # triangles: after moving an instance this big into world space, look at Esc once more
CANCEL_CHECK_EVERY = 32  # instances between two looks at Esc (mesh reads look between their steps as well)


@dataclass
class ExportStats:
    objects: int = 0  # geometry instances exported
    meshes_read: int = 0  # distinct meshes read (shared data read once)
    triangles: int = 0
    lights: int = 0
    skipped_triangles: int = 0  # triangles left out for NaN or infinite vertex coordinates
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


def _mesh_key(inst, obj):
    """What identifies shared geometry: the evaluated mesh datablock when the object is a mesh (linked duplicates,
    collection and geometry-nodes instances share it), else the evaluated object (curves and text are converted
    per object)."""
    data = obj.data
    if obj.type == "MESH" and data is not None:
        return ("mesh", data.as_pointer())
    return ("object", obj.as_pointer())


def _read_geometry(obj, check=None):
    if obj.type == "MESH":
        return meshes.read_mesh(obj.data, check)
    mesh = obj.to_mesh()
    try:
        return meshes.read_mesh(mesh, check) if mesh is not None else None
    finally:
        obj.to_mesh_clear()


def export_scene(depsgraph, camera_object=None, cancelled=None, mesh_cache=None):
    """(SceneArrays, ExportStats) of an evaluated depsgraph. `cancelled()` is asked every few instances and
    between the steps of each mesh read; when it returns True the export stops with RenderCancelled. Nothing in
    the depsgraph or in bpy.data is changed (evaluated meshes are only read; curves and text use temporary
    to_mesh() copies).

    `mesh_cache`, a dict kept by the caller, holds the meshes read (in object space) for the next export: the
    viewport passes the same one after an edit that changed no geometry (a material, light or world edit), so
    no mesh is read again, and clears it after any other edit (an edited mesh keeps its evaluated pointer)."""
    warn = Warnings()
    stats = ExportStats()

    def check():
        if cancelled is not None and cancelled():
            raise RenderCancelled("export")

    texture_table = textures.TextureTable(warn)
    table = materials.MaterialTable(warn, texture_table)
    cache = {} if mesh_cache is None else mesh_cache
    parts_pos, parts_nrm, parts_uv, parts_mat = [], [], [], []
    light_records = []
    for index, inst in enumerate(depsgraph.object_instances):
        if index % CANCEL_CHECK_EVERY == 0:
            check()
        obj = inst.object
        if obj.type == "LIGHT":
            if not getattr(obj, "visible_diffuse", True):
                continue  # CLRT's surfaces are all diffuse: a light that skips diffuse rays lights nothing
            rec = lights.light_record(obj.data, meshes.matrix_to_numpy(inst.matrix_world), warn)
            if rec is not None:
                light_records.append(visible_to_camera(rec, _visible_to_camera(obj)))
            continue
        if obj.type not in meshes.GEOMETRY_TYPES or not _visible_to_camera(obj):
            continue
        key = _mesh_key(inst, obj)
        local = cache.get(key, False)
        if local is False:
            local = _read_geometry(obj, check)
            cache[key] = local
            stats.meshes_read += 1
            check()
        if local is None or local.triangle_count == 0:
            continue
        positions, normals = meshes.transform(local, meshes.matrix_to_numpy(inst.matrix_world))
        if local.triangle_count > BIG_MESH:
            check()
        uvs = local.uvs if local.uvs is not None else np.zeros((local.triangle_count, 3, 2), np.float32)
        slot_ids = table.slot_table(obj)
        mats = slot_ids[np.clip(local.slots, 0, len(slot_ids) - 1)]
        finite = np.isfinite(positions).all(axis=(1, 2))
        if not finite.all():
            bad = int(np.count_nonzero(~finite))
            warn(f"Object {obj.name!r}: skipped {bad} of {finite.size} triangle(s) with NaN or infinite vertex "
                 f"coordinates")
            positions, normals, uvs, mats = positions[finite], normals[finite], uvs[finite], mats[finite]
            stats.skipped_triangles += bad
            if positions.shape[0] == 0:
                continue
        normals, uvs = meshes.finite_shading(positions, normals, uvs)
        parts_pos.append(positions)
        parts_nrm.append(normals)
        parts_uv.append(uvs)
        parts_mat.append(mats)
        stats.objects += 1
    scene = depsgraph.scene
    background = world.export_world(scene.world, texture_table, warn)
    arrays = SceneArrays(
        triangles=np.concatenate(parts_pos) if parts_pos else np.zeros((0, 3, 3), np.float32),
        normals=np.concatenate(parts_nrm) if parts_nrm else None,
        uvs=np.concatenate(parts_uv) if parts_uv else None,
        material_ids=np.concatenate(parts_mat).astype(np.int32) if parts_mat else None,
        **table.scene_arrays(),
        lights=light_table(light_records),
        camera=camera.export_camera(camera_object if camera_object is not None else scene.camera, warn),
        world_color=background.color, world_texture=background.texture, world_rotation=background.rotation,
        textures=texture_table.textures)
    stats.triangles = arrays.triangle_count
    stats.lights = len(light_records)
    stats.warnings = warn.messages
    return arrays, stats
