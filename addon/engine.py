"""The CLRT RenderEngine: a thin shim. It reads Blender's settings, exports the depsgraph, and hands the frame to
the bpy-free render session (core/session.py), answering its callbacks with bpy calls."""

import sys
import time
import traceback

import bpy
import numpy as np

from . import export, viewport
from .core import DeviceError, KernelBuildError, RenderCancelled, SceneError, film_parts, passes, session
from .core.errors import KernelNotCached
from .core.bvh import chosen_builder
from .core.denoise import NOISY_PASS
from .settings import denoise_settings, device_spec, fall_back_on_memory, render_devices, render_settings, sums_path

class CLRTRenderEngine(bpy.types.RenderEngine):
    bl_idname = "CLRT"
    bl_label = "CLRT"
    bl_use_preview = True  # material, world and light thumbnails and Preview panels: _render_preview
    bl_use_shading_nodes_custom = False  # Blender's own material, world and light node panels show
    bl_use_postprocess = True
    # The viewport's Material Preview shading stays EEVEE's; Rendered shading is CLRT's own (view_update/view_draw:
    # addon/viewport.py); data-block previews (thumbnails, the Preview panel) are CLRT's (bl_use_preview).
    bl_use_eevee_viewport = True
    last_export = None  # (SceneArrays, ExportStats) of the latest render, kept only with keep_last_export
    # Tests and scripts/benchmark.py turn this on. Off, the export (its textures: an 8k float image is 1 GiB) is
    # released with the render instead of staying until the next one; the mesh BVHs stay (core/session.py
    # BLAS_CACHE: a frame that only moves objects reuses them).
    keep_last_export = False

    def update_render_passes(self, scene=None, renderlayer=None):
        for p in passes.enabled_passes(renderlayer):  # the pass registry, core/passes.py
            self.register_pass(scene, renderlayer, p.name, p.channels, p.chan_id, p.kind)
        for name, p in passes.aov_passes(renderlayer):  # the view layer's Shader AOVs, under their own names
            self.register_pass(scene, renderlayer, name, p.channels, p.chan_id, p.kind)
        for name, p in passes.lightgroup_passes(renderlayer):  # Light Groups: "Combined_<group>", as Cycles
            self.register_pass(scene, renderlayer, name, p.channels, p.chan_id, p.kind)
        if scene is not None and scene.clrt.use_denoising and renderlayer.clrt.use_denoising:
            self.register_pass(scene, renderlayer, NOISY_PASS, 4, "RGBA", 'COLOR')  # as Cycles' engine.py

    def view_update(self, context, depsgraph):
        viewport.view_update(self, context, depsgraph)

    def view_draw(self, context, depsgraph):
        viewport.view_draw(self, context, depsgraph)

    def __del__(self):
        viewport.free(self)  # Rendered mode left, the area closed or another file loaded: the session stops
        parent = getattr(super(), "__del__", None)  # none in Blender 4.3 and 5.0; later versions may add one
        if parent is not None:
            parent()

    def render(self, depsgraph):
        CLRTRenderEngine.last_export = None  # a render whose export fails must not leave the previous one's here
        self.phase = "starting"
        self.samples_done = 0  # samples of the current tile finished (for the status line and tests)
        self.result_started = False
        self.bvh_reused = False
        self.blas_counts = (0, 0)
        try:
            if self.is_preview:
                return self._render_preview(depsgraph)
            self._render(depsgraph)
        except (DeviceError, KernelBuildError, SceneError, ValueError, MemoryError) as exc:
            self._fail(str(exc))
        except Exception as exc:  # keep Blender alive, but say what broke and where
            traceback.print_exc()
            self._fail(f"CLRT failed: {type(exc).__name__}: {exc}")

    @staticmethod
    def pass_names(depsgraph):
        """The registry's names of the passes the view layer asks for, its Shader AOVs' and Light Groups' slots
        included."""
        return [p.name for p in passes.enabled_passes(depsgraph.view_layer)] + \
            [p.name for _, p in passes.aov_passes(depsgraph.view_layer)] + \
            [p.name for _, p in passes.lightgroup_passes(depsgraph.view_layer)]

    def _empty_result(self, depsgraph):
        """Begin and end a (black) result: Blender 5.0 crashes writing a still after a render that made none."""
        if self.result_started:
            return
        from .export.camera import border_region, frame_size
        render = depsgraph.scene.render
        width, height = frame_size(render)
        x0, y0, x1, y1 = border_region(render, width, height) or (0, 0, width, height)
        self.end_result(self.begin_result(0, 0, x1 - x0, y1 - y0, layer=depsgraph.view_layer.name))
        self.result_started = True

    def cancel_requested(self):
        """Esc in the UI (RenderEngine.test_break); a Python method, so tests can stand in for the key press."""
        return self.test_break()

    def _fail(self, message):
        # An ERROR report ends the render; a command-line render (`blender -b ... -f 1`) then writes no image
        # and exits with code 1 (checked by tests/cli), so a farm sees the failed frame.
        # Blender prints the report itself; the log line repeats only its first line, so a compiler log shows once.
        self.report({'ERROR'}, message)
        print(f"CLRT error: {message.splitlines()[0] if message else ''}", file=sys.stderr, flush=True)

    def _render_preview(self, depsgraph):
        """A thumbnail or the Properties editor's Preview (Blender's preview scene, in its preview job thread):
        PREVIEW_SAMPLES samples on a Device of the viewport's pool that uses cached kernels only; when they are
        not cached nothing is rendered (Blender keeps the previous thumbnail) and they are built in the
        background, after which the previews are asked for again (_refresh_previews). core/preview.py."""
        from .core import preview
        from .core.viewport import POOL
        from .export.camera import frame_size
        scene = depsgraph.scene
        width, height = frame_size(scene.render)
        settings = preview.preview_settings(render_settings(scene, width, height, None, argv=[]))
        settings.validate()
        device = POOL.borrow(device_spec())
        device.cached_only = True  # a light's node tree evaluated on it at export, too
        try:
            arrays, stats = export.export_scene(depsgraph, self.camera_override, cancelled=self.cancel_requested,
                                                light_device=lambda: device)
        except KernelNotCached as exc:
            started = preview.build_in_background(exc.build, device, POOL.give_back)
            if not started:
                POOL.give_back(device)
            print(f"CLRT preview: not rendered, {exc}" + ("; building them in the background" if started else
                  "; a background build is under way"), flush=True)
            PreviewRefresh.watch()
            return
        except BaseException:
            device.cached_only = False
            POOL.give_back(device)
            if isinstance(sys.exc_info()[1], RenderCancelled):
                return
            raise
        if scene.render.film_transparent:  # a thumbnail: Blender's preview file hides its floor from the camera
            arrays = preview.hide_icon_floor(arrays)
        for message in stats.warnings:
            if not message.startswith(f"Material '{preview.ICON_FLOOR_MATERIAL}'"):
                print(f"CLRT preview: {message}", flush=True)
        result = {}

        def on_sample(done, total, film):
            if "result" not in result:
                result["result"] = self.begin_result(0, 0, width, height, layer=depsgraph.view_layer.name)
            image = film.read(passes.COMBINED)
            result["result"].layers[0].passes["Combined"].rect.foreach_set(
                np.ascontiguousarray(image[::-1], np.float32).ravel())  # Blender's rows start at the bottom
            self.update_result(result["result"])
            self.update_progress(done / max(total, 1))
            return not self.test_break()

        start = time.perf_counter()
        film = preview.render_preview(arrays, settings, device, POOL.give_back, on_sample, self.test_break)
        if film is None and "result" not in result:
            print("CLRT preview: not rendered, its kernels are not cached yet"
                  + ("; building them in the background" if preview.building() else ""), flush=True)
            PreviewRefresh.watch()  # ask again once they are built
        else:
            print(f"CLRT preview: {width}x{height}, {settings.samples} samples in "
                  f"{time.perf_counter() - start:.2f} s", flush=True)
        if "result" in result:
            self.end_result(result["result"])
            self.result_started = True

    def _render(self, depsgraph):
        scene = depsgraph.scene
        from .export.camera import border_region, frame_size
        width, height = frame_size(scene.render)
        settings = render_settings(scene, width, height, border_region(scene.render, width, height))
        settings.validate()
        x0, y0, x1, y1 = settings.window()
        tiles = session.tile_windows(settings.window(), scene.clrt.tile_size if scene.clrt.use_tiling else 0)
        # -- --clrt-sums PART.npz: the raw sums of the frame's samples, for a farm's merge (core/film_parts.py).
        # Written whatever happens once sampling may start, so a stopped part says so and the merge refuses it.
        part_path = sums_path(scene.frame_current)
        self.part = film_parts.PartSums(settings, tiles, scene.clrt.samples) if part_path else None
        try:
            self._render_tiles(depsgraph, settings, tiles)
        finally:
            if self.part is not None:
                self.part.save(part_path)
                x = self.part.settings
                state = "complete" if self.part.complete() else "INCOMPLETE"
                print(f"CLRT: sums of samples {x.sample_start} .. {x.sample_start + x.samples - 1} ({state}) "
                      f"written to {part_path}", flush=True)

    def _render_tiles(self, depsgraph, settings, tiles):
        scene = depsgraph.scene
        x0, y0, x1, y1 = settings.window()

        self.update_stats("", "Exporting scene")
        self.phase = "export"
        start = time.perf_counter()
        CLRTRenderEngine.last_export = None
        try:
            # light node trees run on the first device the frame renders on (asked only when a tree needs it)
            # motion blur: the camera's and the instances' matrices at the shutter's start and end (frame_set)
            motion_warnings = []
            motion = export.motion.sample_shutter(self, depsgraph, self.camera_override or depsgraph.scene.camera,
                                                  motion_warnings.append)
            arrays, stats = export.export_scene(depsgraph, self.camera_override, cancelled=self.cancel_requested,
                                                light_device=lambda: render_devices()[0], motion=motion)
            stats.warnings = motion_warnings + list(stats.warnings)
        except RenderCancelled:
            print("CLRT: cancelled during export", flush=True)
            return self._empty_result(depsgraph)
        export_s = time.perf_counter() - start
        if CLRTRenderEngine.keep_last_export:
            CLRTRenderEngine.last_export = (arrays, stats)
        for message in stats.warnings:
            self.report({'WARNING'}, message)
        if self.cancel_requested():
            return self._empty_result(depsgraph)
        what = f"Rendering {x1 - x0}x{y1 - y0}" + (f" in {len(tiles)} tiles" if len(tiles) > 1 else "") + \
            f" ({arrays.triangle_count} triangles)"
        frame = BlenderFrame(self, depsgraph.view_layer.name, self.part,
                             cryptomatte_metadata(arrays, depsgraph.view_layer.name, self.pass_names(depsgraph)),
                             {p.name: name for name, p in passes.aov_passes(depsgraph.view_layer) +
                              passes.lightgroup_passes(depsgraph.view_layer)})
        report = session.render_frame(arrays, settings, tiles, self.pass_names(depsgraph), render_devices(), frame,
                                      fall_back=fall_back_on_memory(), what=what,
                                      denoising=denoise_settings(scene, depsgraph.view_layer))
        self.bvh_reused = report.bvh_reused
        if not report.prepared:
            return self._empty_result(depsgraph)
        total = time.perf_counter() - start
        tile_note = f", {len(tiles)} tiles" if len(tiles) > 1 else ""
        where = " + ".join(f"{name} ({n} samples)" for name, n in report.shares.items()) if report.shares else \
            report.device.name
        picked = f" (sample numbers {settings.sample_start} .. {settings.sample_start + settings.samples - 1})" \
            if settings.sample_start or self.part is not None else ""
        print(f"CLRT: {report.samples} samples{picked} of {x1 - x0}x{y1 - y0} on {where} in {total:.2f} s "
              f"(export {export_s:.2f} s, BVH + kernels {report.prepare_seconds:.2f} s, "
              f"BVH {'reused' if report.bvh_reused else 'built'} ({report.blas_counts[0]} mesh BVHs built by the "
              f"{chosen_builder()} builder, "
              f"{report.blas_counts[1]} reused), kernels from {report.device.last_build_source}, "
              f"{stats.triangles} triangles ({stats.instanced_triangles} instanced), {stats.meshes_read} meshes "
              f"read for {stats.objects} objects, "
              f"{stats.lights} lights{tile_note}{_program_note(stats)}"
              f"{f', denoised by {report.denoiser} in {report.denoise_seconds:.2f} s' if report.denoiser else ''})",
              flush=True)


def cryptomatte_metadata(arrays, layer_name, pass_names):
    """{render result metadata key: value} of the Cryptomatte layers asked for (name, hash, conversion and the
    manifest of the scene's names, as Cycles writes them): what the compositor's Cryptomatte node reads."""
    from .core import cryptomatte
    out = {}
    names = {"object": arrays.object_names, "material": arrays.material_names, "asset": arrays.asset_names}
    for kind, prefix in cryptomatte.KINDS:
        if f"{prefix}00" in pass_names:
            out.update(cryptomatte.metadata(layer_name, prefix, names[kind] or []))
    return out


def _program_note(stats):
    """The render report's shader-program part: how many materials have one and their buffer's bytes."""
    programs = stats.shader_programs
    if not programs:
        return ""
    listed = ", ".join(f"{name} {size} B" for name, size in sorted(programs.items()))
    return f", shader programs: {listed}"


class BlenderFrame(session.FrameHost):
    """The session's callbacks, answered with the engine's bpy calls (the session calls them from the engine's
    own thread)."""

    def __init__(self, engine, layer, part=None, metadata=None, renamed=None):
        self.engine, self.layer, self.part = engine, layer, part
        self.metadata = metadata or {}  # stamped on the render result once (Cryptomatte's manifest)
        self.renamed = renamed or {}  # registry name -> Blender's pass name (a Shader AOV slot -> the AOV's name)

    def film_done(self, tile, film):
        if self.part is not None:
            self.part.add_tile(tile, film)

    def cancelled(self):
        return self.engine.cancel_requested()

    def phase(self, name):
        self.engine.phase = name

    def status(self, text):
        self.engine.update_stats("", text)

    def progress(self, fraction, samples_done):
        self.engine.samples_done = samples_done
        self.engine.update_progress(fraction)

    def warning(self, message):
        self.engine.report({'WARNING'}, message)

    def begin_tile(self, tile, window):
        tx0, ty0, tx1, ty1 = tile
        x0, y0, _, y1 = window
        # Blender's result rows count from the bottom of the rendered window, the film's from the top.
        result = self.engine.begin_result(tx0 - x0, (y1 - y0) - (ty1 - y0), tx1 - tx0, ty1 - ty0, layer=self.layer)
        self.engine.result_started = True
        return result

    def write_tile(self, result, passes, final):
        layer = result.layers[0]
        for name, image in passes.items():
            name = self.renamed.get(name, name)
            if name in layer.passes:
                # Blender's rows start at the bottom of the image, the film's at the top.
                layer.passes[name].rect.foreach_set(np.ascontiguousarray(image[::-1], np.float32).ravel())
        if final and self.metadata:
            # on the render's own result (as Cycles: RE_engine_get_result), not the tile's: Blender writes that
            # one's stamp data to the file and the compositor's Cryptomatte node reads it
            whole = self.engine.get_result()
            for key, value in self.metadata.items():
                whole.stamp_data_add_field(key, value)
            self.metadata = {}
        if not final:
            self.engine.update_result(result)

    def end_tile(self, result):
        self.engine.end_result(result)


class PreviewRefresh:
    """Asks Blender for the previews again once the background kernel build a preview started has ended: a
    main-thread timer (bpy.app.timers; started from the preview's job thread only through `watch`'s flag, which
    the add-on's own timer reads) tags the materials, worlds and lights that have a preview, which makes Blender
    render their previews anew."""
    INTERVAL = 0.5  # seconds between looks at the build
    _wanted = [False]
    _seen = [0]

    @classmethod
    def watch(cls):
        cls._wanted[0] = True

    @classmethod
    def tick(cls):
        from .core import preview
        try:
            if cls._wanted[0] and not preview.building() and preview.builds_finished() != cls._seen[0]:
                cls._wanted[0] = False
                cls._seen[0] = preview.builds_finished()
                tagged = [block for blocks in (bpy.data.materials, bpy.data.worlds, bpy.data.lights)
                          for block in blocks if block.preview is not None]
                for block in tagged:
                    block.update_tag()
                print(f"CLRT preview: kernels built, {len(tagged)} previews asked for again", flush=True)
        except Exception:
            traceback.print_exc()
        return cls.INTERVAL


def register():
    bpy.utils.register_class(CLRTRenderEngine)
    if not bpy.app.timers.is_registered(PreviewRefresh.tick):
        bpy.app.timers.register(PreviewRefresh.tick, first_interval=PreviewRefresh.INTERVAL, persistent=True)


def unregister():
    if bpy.app.timers.is_registered(PreviewRefresh.tick):
        bpy.app.timers.unregister(PreviewRefresh.tick)
    bpy.utils.unregister_class(CLRTRenderEngine)
    session.BLAS_CACHE.clear()  # the last render's mesh BVHs (host memory) go with the add-on
