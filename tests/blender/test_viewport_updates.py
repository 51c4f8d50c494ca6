"""What real depsgraph updates make the viewport do (addon/viewport.py's records, core/viewport.py's plan).

Each edit is made through bpy as the UI would make it; the depsgraph's own updates (captured in
depsgraph_update_post) are turned into records and planned. The truth is what the edit can change: a material,
world or light edit changes no triangle (SHADING), a moved object or edited mesh does (GEOMETRY), a camera edit
changes only the view (VIEW), hiding an object changes the visible set (GEOMETRY), a selection nothing.
The export after each SHADING edit is checked to have the same triangles, and after each GEOMETRY edit others;
after a SHADING edit the viewport's export reuses the meshes read before, and must equal a fresh export.
"""

import bpy
import numpy as np
import pytest

from addon import export, viewport
from addon.core import viewport as core

from . import scenes


@pytest.fixture
def edits(bpy_clrt):
    scene = scenes.empty_scene()
    scene.render.engine = "CLRT"
    red = scenes.material("Red", (0.8, 0.1, 0.1), kind="PRINCIPLED")
    cube = scenes.mesh_object("Cube", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [(0, 1, 2, 3)], red)
    scenes.mesh_object("Floor", [(-5, -5, -1), (5, -5, -1), (5, 5, -1), (-5, 5, -1)], [(0, 1, 2, 3)])
    light = bpy.data.objects.new("Light", bpy.data.lights.new("Light", "POINT"))
    scene.collection.objects.link(light)
    scenes.add_camera((0, -5, 3), (0, 0, 0))
    captured = []

    def capture(scene, depsgraph):
        captured.append(viewport.update_records(depsgraph))

    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    cache = {}
    export.export_scene(depsgraph, scene.camera, mesh_cache=cache)
    state = {"visible": viewport.visible_objects(depsgraph), "triangles": exported(depsgraph)}
    bpy.app.handlers.depsgraph_update_post.append(capture)

    def edit(change):
        captured.clear()
        change()
        depsgraph = bpy.context.evaluated_depsgraph_get()
        depsgraph.update()
        records = [r for batch in captured for r in batch]
        if any(r.id_type in ("SCENE", "COLLECTION") for r in records):  # as view_update does
            visible = viewport.visible_objects(depsgraph)
            records += viewport.visibility_records(state["visible"], visible)
            state["visible"] = visible
        before, state["triangles"] = state["triangles"], exported(depsgraph)
        action = core.plan_updates(records)
        if action == core.SHADING:  # as view_update does: the meshes read before are reused, and equal
            reused, stats = export.export_scene(depsgraph, depsgraph.scene.camera, mesh_cache=cache)
            fresh = export.export_scene(depsgraph, depsgraph.scene.camera)[0]
            assert stats.meshes_read == 0
            for name in ("triangles", "normals", "uvs", "material_ids", "material_albedo", "lights"):
                np.testing.assert_array_equal(getattr(reused, name), getattr(fresh, name), err_msg=name)
        elif action == core.GEOMETRY:
            cache.clear()
            export.export_scene(depsgraph, depsgraph.scene.camera, mesh_cache=cache)
        return action, not np.array_equal(before, state["triangles"])

    yield edit, cube, red, light
    bpy.app.handlers.depsgraph_update_post.remove(capture)


def exported(depsgraph):
    """The world-space triangles the export describes (each mesh placed by its instances)."""
    return export.export_scene(depsgraph, depsgraph.scene.camera)[0].flattened().triangles


def base_color(material, value):
    material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = value


def test_real_depsgraph_updates_trigger_what_the_edit_needs(edits):
    edit, cube, red, light = edits
    camera = bpy.context.scene.camera
    cases = [
        ("material colour", lambda: base_color(red, (0.1, 0.1, 0.8, 1)), core.SHADING),
        ("world strength", lambda: bpy.context.scene.world.node_tree.nodes["Background"].inputs["Strength"]
         .__setattr__("default_value", 0.5), core.SHADING),
        ("light power", lambda: setattr(light.data, "energy", 500.0), core.SHADING),
        ("light moved", lambda: setattr(light, "location", (1, 2, 3)), core.SHADING),
        ("camera moved", lambda: setattr(camera, "location", (0.5, -5, 3)), core.VIEW),
        ("camera lens", lambda: setattr(camera.data, "lens", 50.0), core.VIEW),
        ("object moved", lambda: setattr(cube, "location", (0.3, 0, 0)), core.GEOMETRY),
        ("mesh edited", lambda: (cube.data.vertices[0].co.__setitem__(2, 0.5), cube.data.update()),
         core.GEOMETRY),
        ("object hidden", lambda: cube.hide_set(True), core.GEOMETRY),
        ("object shown", lambda: cube.hide_set(False), core.GEOMETRY),
        ("selection", lambda: light.select_set(True), core.NONE),
    ]
    for name, change, expected in cases:
        action, triangles_changed = edit(change)
        assert core.ACTION_NAMES[action] == core.ACTION_NAMES[expected], name
        # The cheaper paths are only taken where the triangles really stayed the same.
        assert triangles_changed == (expected == core.GEOMETRY), name
