"""Rendered shading in the 3D viewport: the Blender side of core/viewport.py's ViewportSession.

view_update turns `depsgraph.updates` into UpdateRecords and exports the scene when they need it; view_draw turns
the region's matrices into a View and draws the session's latest image with the `gpu` module through the engine's
display-space shader, so the scene's view transform and look apply as in a final render. Everything is called on
Blender's main thread; the session renders in its own thread and never touches bpy. A timer redraws the viewports
when a new image is ready, and stops sessions whose viewport left Rendered mode; a file load, disabling the add-on
and quitting stop every session.
"""

import atexit
import sys
import traceback

import bpy
import gpu
import numpy as np
from gpu_extras.batch import batch_for_shader

from . import export
from .core import get_device
from .core import viewport as core
from .core.errors import RenderCancelled
from .settings import device_spec, viewport_settings

REDRAW_INTERVAL = 1.0 / 30.0  # seconds between looks for a new image (and for viewports that left Rendered mode)
_live = {}  # id(engine) -> ViewportState: every running viewport, so nothing outlives a file load or quit
_status_shown = [False]  # whether the status bar shows a viewport error we put there


class _NoCamera:
    """Stands in for a missing scene camera: the viewport looks through its own view, so none is needed."""
    type = "EMPTY"
    name = "viewport"
    matrix_world = np.eye(4)


def update_records(depsgraph):
    """depsgraph.updates as plain core UpdateRecords."""
    records = []
    for update in depsgraph.updates:
        block = update.id
        object_type = block.type if isinstance(block, bpy.types.Object) else ""
        records.append(core.UpdateRecord(block.id_type, block.name, object_type, update.is_updated_transform,
                                         update.is_updated_geometry, update.is_updated_shading))
    return records


def visible_objects(depsgraph):
    """{name: type} of the objects the viewport's depsgraph evaluates: hiding or showing an object, or excluding
    a collection, shows in depsgraph.updates only as an update of the scene."""
    return {obj.name: obj.type for obj in depsgraph.objects}


def visibility_records(before, after):
    """Objects that appeared or disappeared, as geometry updates."""
    changed = set(before.items()) ^ set(after.items())
    return [core.UpdateRecord("OBJECT", name, kind, geometry=True) for name, kind in sorted(changed)]


def view_from_context(context, scene):
    """The View of the region being drawn: its matrices (free, orthographic or camera view) and size; in camera
    view the scene camera's depth of field as well."""
    region, rv3d = context.region, context.region_data
    aperture, focus = 0.0, 10.0
    if rv3d.view_perspective == "CAMERA" and scene.camera is not None:
        cam = export.camera.export_camera(scene.camera, lambda message: None)
        aperture, focus = cam.aperture_radius, cam.focus_distance
    camera = core.camera_from_view(np.array(rv3d.view_matrix), np.array(rv3d.window_matrix), aperture, focus)
    return core.View(camera, int(region.width), int(region.height), render_window(context, scene))


def render_window(context, scene):
    """The render region in region pixels (x0, y0, x1, y1), top-left origin, or None: in camera view the scene's
    render border over the camera frame (Properties > Output > Render Region), in other views the viewport's
    own (View > Render Region)."""
    region, rv3d, space = context.region, context.region_data, context.space_data
    width, height = region.width, region.height
    if rv3d.view_perspective == "CAMERA":
        render = scene.render
        if not render.use_border or scene.camera is None or scene.camera.type != "CAMERA":
            return None
        from bpy_extras.view3d_utils import location_3d_to_region_2d
        corners = [location_3d_to_region_2d(region, rv3d, scene.camera.matrix_world @ v)
                   for v in scene.camera.data.view_frame(scene=scene)]
        if any(c is None for c in corners):
            return None
        left, right = min(c.x for c in corners), max(c.x for c in corners)
        bottom, top = min(c.y for c in corners), max(c.y for c in corners)
        x0, x1 = left + render.border_min_x * (right - left), left + render.border_max_x * (right - left)
        y0, y1 = bottom + render.border_min_y * (top - bottom), bottom + render.border_max_y * (top - bottom)
    else:
        if not getattr(space, "use_render_border", False):
            return None
        x0, x1 = space.render_border_min_x * width, space.render_border_max_x * width
        y0, y1 = space.render_border_min_y * height, space.render_border_max_y * height
    # Blender's y goes up from the region's bottom; the core's window counts rows from the top.
    return (int(np.floor(x0)), int(np.floor(height - y1)), int(np.ceil(x1)), int(np.ceil(height - y0)))


class Display:
    """The GPU texture of the latest image, drawn over the region (or its render region)."""

    def __init__(self):
        self.image = None
        self.texture = None
        self.batch = None
        self.size = None

    def draw(self, engine, scene, image, width, height):
        if image is not self.image:
            h, w = image.pixels.shape[:2]
            # GPU textures start at the bottom row, the film at the top.
            data = gpu.types.Buffer("FLOAT", w * h * 4, np.ascontiguousarray(image.pixels[::-1]).ravel())
            self.texture = gpu.types.GPUTexture((w, h), format="RGBA32F", data=data)
            self.image = image
        shader = gpu.shader.from_builtin("IMAGE")
        left, top, right, bottom = image.placement
        # Region pixels with y up: the image's top edge is at (1 - top) of the height.
        rect = (left * width, (1.0 - bottom) * height, right * width, (1.0 - top) * height)
        if self.batch is None or self.size != rect:
            x0, y0, x1, y1 = rect
            corners = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
            self.batch = batch_for_shader(shader, "TRI_FAN", {"pos": corners,
                                                              "texCoord": ((0, 0), (1, 0), (1, 1), (0, 1))})
            self.size = rect
        gpu.state.blend_set("ALPHA_PREMULT")
        engine.bind_display_space_shader(scene)
        shader.uniform_sampler("image", self.texture)
        self.batch.draw(shader)
        engine.unbind_display_space_shader()
        gpu.state.blend_set("NONE")


class ViewportState:
    """One viewport's session and display, kept on the engine instance."""

    def __init__(self, spec):
        self.display = Display()
        self.session = None
        self.spec = spec
        self.error = None  # an export failure (the session has its own errors)
        self.warned = set()
        self.visible = {}
        self.meshes = {}  # meshes read by the last export, reused by exports after shading-only edits

    def start(self, settings):
        spec = self.spec
        self.session = core.ViewportSession(lambda: core.POOL.borrow(spec), settings, give_back=core.POOL.give_back)

    def status(self):
        if self.error:
            return f"CLRT error: {self.error.splitlines()[0]}"
        return self.session.status() if self.session is not None else ""

    def stop(self):
        if self.session is not None:
            self.session.stop()
        self.meshes.clear()


def _state(engine):
    return getattr(engine, "_clrt_viewport", None)


def view_update(engine, context, depsgraph):
    """RenderEngine.view_update: the first call starts a session with the whole scene; later ones send it what
    the depsgraph's updates need."""
    try:
        scene = depsgraph.scene
        state = _state(engine)
        if state is None or not state.session.running:  # new, or stopped by the timer while the engine lived on
            state = ViewportState(device_spec(context))
            engine._clrt_viewport = state
            _live[id(engine)] = state
            state.start(viewport_settings(engine, scene))
            action = core.GEOMETRY
            state.visible = visible_objects(depsgraph)
            _ensure_timer()
        else:
            records = update_records(depsgraph)
            if any(r.id_type in ("SCENE", "COLLECTION") for r in records):
                visible = visible_objects(depsgraph)
                records += visibility_records(state.visible, visible)
                state.visible = visible
            action = core.plan_updates(records)
        state.session.set_settings(viewport_settings(engine, scene))
        if action in (core.SHADING, core.GEOMETRY):
            state.error = None
            if action == core.GEOMETRY:
                state.meshes.clear()  # read every mesh again: an edited mesh may keep its evaluated pointer
            arrays, stats = export.export_scene(depsgraph, scene.camera or _NoCamera(), mesh_cache=state.meshes,
                                                light_device=lambda: get_device(state.spec))
            for message in stats.warnings:
                if message not in state.warned:
                    state.warned.add(message)
                    print(f"CLRT viewport: {message}", flush=True)
            state.session.update(action, arrays)
        elif action == core.VIEW:
            state.session.update(core.VIEW)
    except RenderCancelled:
        pass
    except Exception as exc:  # shown in the viewport, never a crash
        if not isinstance(exc, ValueError):
            traceback.print_exc()
        state = _state(engine)
        if state is not None:
            state.error = str(exc) or type(exc).__name__
        print(f"CLRT viewport error: {exc}", file=sys.stderr, flush=True)


def view_draw(engine, context, depsgraph):
    """RenderEngine.view_draw: hand the session the current view and draw its latest image."""
    state = _state(engine)
    if state is None or state.session is None:
        return
    if not state.session.running:
        engine.tag_update()  # stopped while the engine lived on: view_update starts a new session
        return
    try:
        scene = depsgraph.scene
        # Settings edits need no depsgraph update to show (equal settings change nothing).
        state.session.set_settings(viewport_settings(engine, scene))
        state.session.set_view(view_from_context(context, scene))
        image = state.session.latest_image()
        if image is not None and state.error is None:
            state.display.draw(engine, scene, image, context.region.width, context.region.height)
        engine.update_stats("", state.status())
    except Exception as exc:
        traceback.print_exc()
        state.error = f"CLRT failed: {type(exc).__name__}: {exc}"


def free(engine):
    """The engine instance goes (Rendered mode left, area closed): stop its session."""
    state = _live.pop(id(engine), None)
    if state is not None:
        state.stop()


def stop_all():
    while _live:
        _live.popitem()[1].stop()


def live_status():
    """The status line of every running viewport (tests read it)."""
    return [state.status() for state in _live.values()]


def live_stats():
    """What every running viewport's session has done (BVH builds, shading uploads, renders; tests read it)."""
    return [dict(state.session.stats) for state in _live.values() if state.session is not None]


def _rendered_clrt_views():
    """How many 3D views show Rendered shading with CLRT."""
    count = 0
    for window in bpy.context.window_manager.windows:
        if window.scene.render.engine != "CLRT":
            continue
        for area in window.screen.areas:
            if area.type == "VIEW_3D" and area.spaces.active.shading.type == "RENDERED":
                count += 1
    return count


def _redraw():
    """Timer: redraw Rendered viewports that have a new image, show errors in the status bar, and stop sessions
    left behind by viewports that are no longer in Rendered mode (Blender frees their engine; this makes sure
    their work stops even if the engine's Python object lingers)."""
    if not _live:
        _set_status_bar(None)
        return None  # started again by the next session
    try:
        rendered = _rendered_clrt_views()
        if rendered == 0:
            stop_all()
            _set_status_bar(None)
            return None
        if any(s.session is not None and s.session.has_new_image for s in _live.values()):
            for window in bpy.context.window_manager.windows:
                for area in window.screen.areas:
                    if area.type == "VIEW_3D" and area.spaces.active.shading.type == "RENDERED":
                        area.tag_redraw()
        errors = [s.status() for s in _live.values() if s.error or (s.session is not None and s.session.error)]
        _set_status_bar(errors[0] if errors else None)
    except Exception:
        traceback.print_exc()
    return REDRAW_INTERVAL


def _set_status_bar(text):
    if text is None and not _status_shown[0]:
        return
    try:
        for window in bpy.context.window_manager.windows:
            window.workspace.status_text_set_internal(text)
        _status_shown[0] = text is not None
    except Exception:
        pass


def _ensure_timer():
    if not bpy.app.timers.is_registered(_redraw):
        bpy.app.timers.register(_redraw, first_interval=REDRAW_INTERVAL)


@bpy.app.handlers.persistent
def _on_load_pre(*args):
    stop_all()


def register():
    bpy.app.handlers.load_pre.append(_on_load_pre)
    atexit.register(stop_all)


def unregister():
    if _on_load_pre in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(_on_load_pre)
    atexit.unregister(stop_all)
    if bpy.app.timers.is_registered(_redraw):
        bpy.app.timers.unregister(_redraw)
    stop_all()
    core.POOL.clear()
