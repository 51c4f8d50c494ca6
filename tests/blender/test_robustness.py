"""Issue 5 inside bpy: missing OpenCL, kernel build failures, memory that does not fit, degenerate scenes, tiles,
cancel in every phase, determinism, and the user's data left as it was."""

import hashlib
import math
import os
import re
import shutil
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from . import scenes

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]


def _render_error(bpy, **kwargs):
    with pytest.raises(RuntimeError) as err:
        bpy.ops.render.render(**kwargs)
    return str(err.value)


# --- 1. no OpenCL ------------------------------------------------------------------------------------------------
NO_OPENCL = textwrap.dedent("""
    import sys, tempfile, os
    sys.path.insert(0, os.getcwd())
    if os.environ.get("CLRT_TEST_NO_PYOPENCL"):
        sys.modules["pyopencl"] = None  # an installation without pyopencl: importing it raises ImportError
    import bpy, addon
    addon.register()
    from tests.blender import scenes
    from addon.ui import preferences
    scene = scenes.box_with_area_light(16, 16)
    scenes.configure(scene, "CLRT", 1)
    print("ENGINE", scene.render.engine)

    class Layout:
        def __init__(self):
            self.labels, self.props = [], []
        def box(self):
            return self
        def label(self, text="", **_):
            self.labels.append(text)
        def prop(self, data, name, **_):
            self.props.append(name)
    layout = Layout()
    stub = type("Stub", (), {"layout": layout})()
    preferences.CLRTPreferences.draw(stub, bpy.context)
    print("PREFS", " ".join(layout.labels), "| props:", layout.props)
    print("DEVICES", preferences._devices())
    scene.render.filepath = os.path.join(tempfile.mkdtemp(), "out.exr")
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError as exc:
        print("RENDER-ERROR", exc)
    print("ALIVE, wrote:", os.path.exists(scene.render.filepath))
""")


@pytest.mark.parametrize("missing", ["driver", "pyopencl"])
def test_no_opencl_platform_reports_what_to_install(bpy_clrt, tmp_path, missing):
    """With the ICD loader pointed at a missing vendor directory there is no OpenCL at all (or, second case, no
    pyopencl): CLRT stays the selected engine, the render fails with the install hint, the preferences show the
    same text, nothing crashes."""
    env = dict(os.environ, OCL_ICD_VENDORS=str(tmp_path / "no-vendors"))
    if missing == "pyopencl":
        env = dict(os.environ, CLRT_TEST_NO_PYOPENCL="1")
    env.pop("CLRT_DEVICE", None)
    proc = subprocess.run([sys.executable, "-c", NO_OPENCL], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=120)
    out = proc.stdout
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert "ENGINE CLRT" in out
    what = "No OpenCL platform found" if missing == "driver" else "pyopencl is not installed"
    error = next(line for line in out.splitlines() if line.startswith("RENDER-ERROR"))
    assert what in error and "pocl-opencl-icd" in error, error
    prefs = next(line for line in out.splitlines() if line.startswith("PREFS"))
    assert what in prefs and "pocl-binary-distribution" in prefs, prefs
    assert "props: []" in prefs, "the preferences show an (empty) device list instead of the message"
    assert "ALIVE, wrote: False" in out


# --- 2. kernel build failure -------------------------------------------------------------------------------------
def test_kernel_build_failure_reports_the_log_once_and_the_fix_needs_no_restart(fresh, bpy_clrt, monkeypatch,
                                                                                tmp_path):
    from addon.core import device as device_module
    broken = tmp_path / "kernels"
    shutil.copytree(device_module.KERNEL_DIR, broken)
    with open(broken / device_module.MAIN_KERNEL, "a") as f:
        f.write("\n__kernel void clrt_broken_on_purpose(__global float *x) { x[0] = undefined_name_42; }\n")
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(device_module.KERNEL_DIR_ENV, str(broken))
    scene = scenes.box_with_area_light(16, 16)
    scenes.configure(scene, "CLRT", 1)
    for attempt in range(2):  # a failed build is not memoised: the second render compiles (and fails) again
        message = _render_error(bpy_clrt)
        assert "OpenCL kernel build failed on" in message, message
        assert message.count("undefined_name_42") >= 1
        log_lines = [line for line in message.splitlines() if "undefined_name_42" in line and "error" in line]
        assert len(log_lines) == 1, f"the compiler log should appear once:\n{message}"
    monkeypatch.delenv(device_module.KERNEL_DIR_ENV)  # the fix
    image = scenes.render(scene, "CLRT", 2, path=str(tmp_path / "fixed.exr"))
    assert image["Combined"][..., :3].mean() > 0.05


# --- 3. memory that does not fit ---------------------------------------------------------------------------------
def test_a_frame_too_large_for_the_device_is_refused_before_allocating(fresh, bpy_clrt, monkeypatch):
    """Untiled, a square frame whose Combined film alone exceeds the device's largest allocation (24000 x 24000 on
    PoCL's 8 GiB) is refused by the pre-flight check, with the sizes, before any device buffer exists (device
    allocations counted)."""
    from addon.core import get_device
    from addon.core.device import Device
    dev = get_device()
    allocations = []
    allocate = Device._allocate
    monkeypatch.setattr(Device, "_allocate", lambda self, *a, **k: allocations.append(a) or allocate(self, *a, **k))
    side = max(24000, math.isqrt(dev.device.max_mem_alloc_size // 16) + 64)
    assert side <= 65536, "Blender's largest resolution"
    scene = scenes.box_with_area_light(side, side)
    scenes.configure(scene, "CLRT", 1)
    scene.clrt.use_tiling = False
    message = _render_error(bpy_clrt)
    print(message)
    assert f"Rendering {side}x{side}" in message and "MiB" in message, message
    assert f"largest allocation is {dev.device.max_mem_alloc_size / 2**20:.0f} MiB" in message, message
    assert "fall back" in message or "No other OpenCL device" in message, message  # the fallback was tried
    assert allocations == [], f"{len(allocations)} device buffers were allocated before the refusal"


def test_tiles_render_the_whole_frame_like_one_piece(fresh, bpy_clrt, tmp_path):
    """Tiles of 16 px over a 40 x 24 frame (3 x 2 tiles, ragged at the edges) give the image of an untiled render
    within noise, with every tile written, and the pixel passes agree exactly where they don't depend on
    noise (Depth of a flat wall seen by a pinhole camera is the same sample for sample only in expectation,
    so it is compared within noise too)."""
    scene = scenes.box_with_area_light(40, 24)
    images = {}
    for tile_size, use in ((16, True), (2048, False)):
        scene.clrt.use_tiling, scene.clrt.tile_size = use, tile_size
        images[use] = scenes.render(scene, "CLRT", 64, seed=3, path=str(tmp_path / f"{use}.exr"))
    tiled, whole = images[True]["Combined"][..., :3], images[False]["Combined"][..., :3]
    for ty in range(0, 24, 16):
        for tx in range(0, 40, 16):
            assert tiled[ty:ty + 16, tx:tx + 16].mean() > 0.05, f"tile at {tx},{ty} is black"
    assert abs(tiled.mean() / whole.mean() - 1) < 0.03
    depth_t, depth_w = images[True]["Depth"][..., 0], images[False]["Depth"][..., 0]
    np.testing.assert_allclose(np.median(depth_t, axis=0), np.median(depth_w, axis=0), rtol=0.05)


def test_a_16k_frame_renders_in_tiles_with_bounded_memory_and_esc_keeps_the_first_tile(fresh, bpy_clrt,
                                                                                      monkeypatch, capfd):
    """16384 x 16384 in 2048-pixel tiles: device and host memory stay at one tile's worth. The whole frame takes
    about a minute at 1 sample on the 2-core PoCL machine, so Esc after the first tile's sample ends it: one tile
    is rendered (Renderer.render calls counted) and the other 63 are skipped."""
    import resource
    from addon.core.integrator import Renderer
    tiles_rendered = []
    renderer_render = Renderer.render
    monkeypatch.setattr(Renderer, "render", lambda self, settings, *a, **k: tiles_rendered.append(settings.region)
                        or renderer_render(self, settings, *a, **k))
    scene = bpy_clrt.context.scene
    scene.render.resolution_x = scene.render.resolution_y = 16384
    vl = scene.view_layers[0]
    vl.use_pass_z = vl.use_pass_normal = False
    scenes.mesh_object("Floor", *scenes.quad(4.0))
    scenes.add_light('SUN', (0, 0, 5), energy=3.0)
    scenes.add_camera((0, -5, 3), (0, 0, 0))
    scenes.configure(scene, "CLRT", 1, bounces=0)
    assert scene.clrt.use_tiling and scene.clrt.tile_size == 2048  # the defaults
    _cancel_in(monkeypatch, "sampling")
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    bpy_clrt.ops.render.render()
    grew = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - rss_before
    out = capfd.readouterr().out
    print(out, f"peak RSS grew {grew / 2**20:.0f} MiB")
    assert re.search(r"CLRT: [01] samples of 16384x16384 on", out) and "64 tiles" in out, out
    assert tiles_rendered == [(0, 0, 2048, 2048)], tiles_rendered
    assert grew < 2 * 2**30, f"peak RSS grew {grew / 2**30:.1f} GiB for one 2048x2048 tile"


@pytest.mark.parametrize("crop", [False, True])
def test_tiles_inside_a_render_border_land_where_the_untiled_border_does(fresh, bpy_clrt, tmp_path, crop):
    """A border of 30 x 22 pixels cut into 8-pixel tiles (ragged on both sides) against the same border untiled:
    the Depth pass (noise-free with a near-zero pixel filter) must agree pixel for pixel, in the frame or cropped."""
    scene = scenes.box_with_area_light(48, 40)
    r = scene.render
    r.use_border, r.use_crop_to_border = True, crop
    r.border_min_x, r.border_max_x = 0.2, 0.825
    r.border_min_y, r.border_max_y = 0.1, 0.65
    scene.clrt.filter_width = 0.01  # pixel centres only: Depth then depends on where pixels land, not on jitter
    depth = {}
    for use in (True, False):
        scene.clrt.use_tiling, scene.clrt.tile_size = use, 8
        depth[use] = scenes.render(scene, "CLRT", 16, seed=2, path=str(tmp_path / f"{use}.exr"))["Depth"][..., 0]
    assert depth[True].shape == depth[False].shape == ((22, 30) if crop else (40, 48))
    inside = (depth[False] > 0) & (depth[False] < 1e9)  # outside an uncropped border Blender leaves 0
    assert inside.sum() >= 0.9 * 22 * 30, inside.sum()
    np.testing.assert_array_equal((depth[True] > 0) & (depth[True] < 1e9), inside)  # same pixels in the border
    hit = inside
    np.testing.assert_allclose(depth[True][hit], depth[False][hit], rtol=0.02)


# --- 4. degenerate scenes ----------------------------------------------------------------------------------------
def test_scene_without_camera_is_reported(fresh, bpy_clrt):
    scenes.mesh_object("Floor", *scenes.quad(2.0))
    scenes.configure(bpy_clrt.context.scene, "CLRT", 1)
    message = _render_error(bpy_clrt)
    assert "camera" in message.lower(), message


def test_empty_scene_and_only_lights_render_the_world(fresh, bpy_clrt, tmp_path):
    scene = bpy_clrt.context.scene
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.25, 0.5, 0.75, 1)
    scenes.add_camera((0, -3, 1), (0, 0, 0))
    empty = scenes.render(scene, "CLRT", 1, path=str(tmp_path / "empty.exr"))
    np.testing.assert_allclose(empty["Combined"][..., :3].reshape(-1, 3).mean(axis=0), (0.25, 0.5, 0.75),
                               rtol=1e-5)
    assert (empty["Depth"] == 1e10).all()
    scenes.add_light('POINT', (0, 0, 2), energy=100.0)
    scenes.add_light('SUN', (0, 0, 5), energy=2.0)
    lights = scenes.render(scene, "CLRT", 1, path=str(tmp_path / "lights.exr"))
    np.testing.assert_array_equal(lights["Combined"], empty["Combined"])  # lights are invisible to camera rays


def test_zero_area_faces_and_nan_vertices_render_and_name_the_object(fresh, bpy_clrt, tmp_path):
    scene = bpy_clrt.context.scene
    floor = scenes.mesh_object("Floor", *scenes.quad(6.0))
    # Zero-area faces: a collapsed quad, a sliver with three collinear points, a face on one repeated point.
    degenerate = scenes.mesh_object("Slivers", [(0, 0, 1), (0, 0, 1), (1, 0, 1), (1, 0, 1),
                                                (0, 0, 0.5), (0.5, 0, 0.5), (1, 0, 0.5), (2, 2, 2)],
                                    [(0, 1, 2, 3), (4, 5, 6), (7, 7, 7)])
    broken = scenes.mesh_object("Broken", [(0, 0, 0.2), (1, 0, 0.2), (1, 1, 0.2), (0, 1, 0.2), (2, 2, 0.2)],
                                [(0, 1, 2, 3), (1, 4, 2)])
    broken.data.vertices[4].co = (math.nan, 0.0, math.inf)
    scenes.add_light('SUN', (0, 0, 5), energy=3.0)
    scenes.add_camera((0, -6, 4), (0, 0, 0))
    scenes.configure(scene, "CLRT", 4)
    scene.render.resolution_x = scene.render.resolution_y = 24
    from addon.engine import CLRTRenderEngine
    image = scenes.render(scene, "CLRT", 4, path=str(tmp_path / "degenerate.exr"))
    arrays, stats = CLRTRenderEngine.last_export
    assert stats.skipped_triangles == 1
    assert np.isfinite(arrays.triangles).all() and np.isfinite(arrays.normals).all()
    assert arrays.triangle_count == 2 + 2 + 1 + 1 + 2  # floor, collapsed quad, sliver, point face, Broken minus 1
    assert np.isfinite(image["Combined"]).all() and image["Combined"][..., :3].mean() > 0.05
    assert floor and degenerate
    # The warning names the object (bpy turns WARNING reports into log lines, not exceptions).
    assert any("'Broken'" in w and "NaN or infinite" in w for w in stats.warnings), stats.warnings


def test_zero_samples_is_one_sample_as_in_cycles(fresh, bpy_clrt, tmp_path):
    """Samples can't go below 1 (the property's minimum, as Cycles' own Samples): 0 becomes 1, which renders."""
    scene = scenes.box_with_area_light(16, 16)
    scene.clrt.samples = 0
    assert scene.clrt.samples == 1
    scene.cycles.samples = 0
    assert scene.cycles.samples == 1
    scene.render.engine = "CLRT"
    scene.render.filepath = str(tmp_path / "one.exr")
    bpy_clrt.ops.render.render(write_still=True)
    assert scenes.read_exr(str(tmp_path / "one.exr"))["Combined"][..., :3].mean() > 0.01


def _fingerprint(bpy):
    """What the user made: every datablock collection's names, mesh geometry, object transforms and settings,
    as {item: digest}, so a failure names what changed."""
    parts = {}

    def put(key, data):
        parts[key] = hashlib.sha256(data if isinstance(data, bytes) else str(data).encode()).hexdigest()[:16]

    for attr in ("objects", "meshes", "materials", "lights", "cameras", "worlds", "collections", "node_groups",
                 "curves", "images", "textures", "scenes"):
        # Blender itself adds the "Render Result" image on the first render.
        put(attr, sorted(d.name for d in getattr(bpy.data, attr) if d.name not in ("Render Result",)))
    for mesh in bpy.data.meshes:
        co = np.empty(len(mesh.vertices) * 3, np.float32)
        mesh.vertices.foreach_get("co", co)
        put(f"mesh {mesh.name}", co.tobytes() + f"{len(mesh.polygons)} {len(mesh.loops)}".encode()
            + str([m.name for m in mesh.materials if m]).encode())
    for obj in bpy.data.objects:
        # The transform as the user set it (matrix_world is a cache Blender refreshes on evaluation).
        put(f"object {obj.name}", (tuple(obj.location), tuple(obj.rotation_euler), tuple(obj.scale),
                                   obj.parent.name if obj.parent else None, obj.hide_render,
                                   [m.name for m in obj.modifiers], obj.data.name if obj.data else None))
    for scene in bpy.data.scenes:
        put(f"scene {scene.name}", (scene.frame_current, scene.camera.name if scene.camera else None,
                                    scene.render.resolution_x, scene.render.engine,
                                    [(p, getattr(scene.clrt, p)) for p in scene.clrt.bl_rna.properties.keys()
                                     if p != "rna_type"]))
    return parts


def test_rendering_leaves_the_users_data_unchanged(fresh, bpy_clrt, tmp_path):
    scenes.smooth_object_on_plane(24, 24)  # a modifier stack, smooth shading, two lights
    scenes.instances(24, 24)  # a new scene replaces it; this one has instances and hidden objects
    bpy = bpy_clrt
    font = bpy.data.curves.new("Text", 'FONT')
    font.body = "CLRT"
    bpy.context.scene.collection.objects.link(bpy.data.objects.new("Text", font))
    broken = scenes.mesh_object("Broken", [(0, 0, 0), (1, 0, 0), (math.nan, 1, 0)], [(0, 1, 2)])
    scenes.configure(bpy.context.scene, "CLRT", 2)
    before = _fingerprint(bpy)
    scenes.render(bpy.context.scene, "CLRT", 2, path=str(tmp_path / "a.exr"))
    bpy.context.scene.frame_set(2)
    bpy.context.scene.frame_set(1)
    scenes.render(bpy.context.scene, "CLRT", 2, path=str(tmp_path / "b.exr"))
    assert _fingerprint(bpy) == before
    assert math.isnan(broken.data.vertices[2].co.x)  # the broken vertex is skipped, not "repaired"


# --- 5. cancel ---------------------------------------------------------------------------------------------------
def _cancel_in(monkeypatch, phase):
    """Esc pressed the first time the engine looks at it during `phase`; returns {'looks_after': how many more
    times the engine looked, 'phases_after': the phases it looked from after the press}."""
    from addon.engine import CLRTRenderEngine
    pressed = {"looks_after": 0, "phases_after": set()}

    def cancel_requested(self):
        if "at" in pressed:
            pressed["looks_after"] += 1
            if self.phase != phase:
                pressed["phases_after"].add(self.phase)
            return True
        if self.phase == phase:
            pressed["at"] = self.phase
            return True
        return False

    monkeypatch.setattr(CLRTRenderEngine, "cancel_requested", cancel_requested)
    return pressed


def _big_grid(bpy, subdivisions):
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=subdivisions, y_subdivisions=subdivisions, size=4)
    scenes.add_camera((0, -5, 3), (0, 0, 0))
    scenes.add_light('SUN', (0, 0, 5), rotation=(0.3, 0.2, 0), energy=3.0)
    scene = bpy.context.scene
    scenes.configure(scene, "CLRT", 1, bounces=1)
    scene.render.resolution_x = scene.render.resolution_y = 16
    return scene


def test_a_million_triangles_render_and_esc_stops_export_and_bvh(fresh, bpy_clrt, monkeypatch, tmp_path, capfd):
    """A 1M-triangle grid: the export looks at Esc between each step of reading the mesh (looks counted; the
    longest gap between two looks is printed, not asserted: this machine's timings are not the product's), the
    BVH build is watched, and Esc in either phase ends the render at that look, with nothing rendered and no
    later phase entered."""
    from addon.core import session
    from addon.engine import CLRTRenderEngine
    bpy = bpy_clrt
    scene = _big_grid(bpy, 720)  # 720^2 quads: 1.04M triangles
    looks = []  # when the engine looked at Esc, and in which phase (it never is pressed here)

    def cancel_requested(self):
        looks.append((time.perf_counter(), self.phase))
        return False

    monkeypatch.setattr(CLRTRenderEngine, "cancel_requested", cancel_requested)
    start = time.perf_counter()
    image = scenes.render(scene, "CLRT", 1, bounces=1, path=str(tmp_path / "big.exr"))
    full = time.perf_counter() - start
    gaps = {}
    for (t0, phase), (t1, _) in zip(looks, looks[1:]):
        gaps[phase] = max(gaps.get(phase, 0.0), t1 - t0)
    counts = {phase: sum(p == phase for _, p in looks) for phase in {p for _, p in looks}}
    print("looks at Esc per phase:", counts, "longest gap (s):", {k: round(v, 3) for k, v in gaps.items()})
    assert {"export", "bvh"} <= set(gaps), gaps
    # One instance: the look before it, five between the steps of read_mesh, one after the read and one after
    # moving a mesh this big into world space.
    assert counts["export"] >= 8, counts
    monkeypatch.undo()
    arrays, _ = CLRTRenderEngine.last_export
    assert arrays.triangle_count == 2 * 720 * 720
    assert image["Combined"][..., :3].mean() > 0.05
    assert "BVH built" in capfd.readouterr().out
    start = time.perf_counter()  # unchanged geometry: the BVH of the last render is reused
    again = scenes.render(scene, "CLRT", 1, bounces=1, path=str(tmp_path / "again.exr"))
    second = time.perf_counter() - start
    print(f"1M triangles: first render {full:.2f} s, second (BVH reused) {second:.2f} s")
    assert "BVH reused" in capfd.readouterr().out
    np.testing.assert_array_equal(again["Combined"], image["Combined"])
    for phase in ("export", "bvh"):
        scene.objects["Grid"].data.vertices[0].co.z += 0.01  # an edited mesh: its BVH must be built again
        pressed = _cancel_in(monkeypatch, phase)
        image = scenes.render(scene, "CLRT", 1, bounces=1, path=str(tmp_path / f"{phase}.exr"))
        print(f"{phase}: looks after Esc {pressed['looks_after']}, phases after it {pressed['phases_after']}")
        said = "cancelled during export" if phase == "export" else "cancelled while building BVH"
        assert said in capfd.readouterr().out
        assert pressed["looks_after"] == 0 and not pressed["phases_after"], pressed  # it ended at that look
        assert not image["Combined"].any()  # nothing was rendered, and Blender wrote the (empty) frame
        if phase == "bvh":  # the build stops at its next level in the background and keeps nothing
            for t in [t for t in threading.enumerate() if t.name == "clrt-prepare"]:
                t.join(120)
            assert session.BLAS_CACHE.built == 0, "a cancelled BVH build was kept"
    monkeypatch.undo()


def test_esc_during_a_cold_kernel_build_returns_at_once(fresh, bpy_clrt, monkeypatch, tmp_path, capfd):
    """A source no cache has seen compiles from scratch (about a second or more on PoCL); Esc at the first look
    during the build ends the render at that look, before the build is done (its compile not yet counted when the
    render returns), the build finishes in the background and the next render uses it."""
    from addon.core import device as device_module, get_device
    fresh_source = tmp_path / "kernels"
    shutil.copytree(device_module.KERNEL_DIR, fresh_source)
    with open(fresh_source / device_module.MAIN_KERNEL, "a") as f:
        # A kernel of its own (a comment alone would hit PoCL's own cache of preprocessed sources).
        nonce = time.time_ns() % 1_000_000_007
        f.write(f"\n__kernel void clrt_cold_build_{nonce}(__global int *x) {{ x[0] = {nonce % 1000}; }}\n")
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(device_module.KERNEL_DIR_ENV, str(fresh_source))
    scene = scenes.box_with_area_light(16, 16)
    pressed = _cancel_in(monkeypatch, "kernels")
    dev = get_device()
    compiles = dev.compile_count
    scenes.render(scene, "CLRT", 1, path=str(tmp_path / "cancelled.exr"))
    compiled_at_return = dev.compile_count
    assert "cancelled while building kernels" in capfd.readouterr().out
    assert pressed["looks_after"] == 0 and not pressed["phases_after"], pressed
    assert compiled_at_return == compiles, "the render waited for the kernel build"
    workers = [t for t in threading.enumerate() if t.name == "clrt-prepare"]
    for t in workers:
        t.join(60)
    built = dev.compile_count
    assert built > compiles  # it finished in the background ...
    from addon.engine import CLRTRenderEngine
    monkeypatch.setattr(CLRTRenderEngine, "cancel_requested", lambda self: False)
    image = scenes.render(scene, "CLRT", 2, path=str(tmp_path / "after.exr"))
    assert dev.last_build_source == "memory" and dev.compile_count == built  # ... and is reused
    assert image["Combined"][..., :3].mean() > 0.05


def test_a_frame_where_only_transforms_change_builds_only_the_top_level(fresh, bpy_clrt, tmp_path, capfd):
    """Mesh BVHs are cached by content: a frame that only moves an object reuses every mesh BVH (the top level
    over the instances is rebuilt, and the image follows the move); editing a mesh rebuilds that mesh alone."""
    import re
    scene = scenes.smooth_object_on_plane(16, 16)
    counts, images = [], []
    cube = bpy_clrt.data.objects["Cube"]
    for frame, change in ((1, None), (2, None), (3, "move"), (4, None), (5, "edit")):
        if change == "move":
            cube.location = (0.3, 0, 0.6)
        elif change == "edit":
            cube.data.vertices[0].co.z += 0.2
            cube.data.update()
        images.append(scenes.render(scene, "CLRT", 1, path=str(tmp_path / f"{frame}.exr"))["Combined"])
        out = capfd.readouterr().out
        built, reused = (int(v) for v in re.search(r"\((\d+) mesh BVHs built by the \w+ builder, (\d+) reused\)", out).groups())
        counts.append((built, reused))
        assert ("BVH reused" in out) == (built == 0), out
    assert counts == [(2, 0), (0, 2), (0, 2), (0, 2), (1, 1)], counts
    assert not np.array_equal(images[1], images[2])  # the moved cube shows where it moved to
    np.testing.assert_array_equal(images[2], images[3])
    scene.camera.location.x += 0.5  # the camera is not geometry: the BVH stays
    scenes.render(scene, "CLRT", 1, path=str(tmp_path / "camera.exr"))
    assert "BVH reused" in capfd.readouterr().out


def test_esc_during_a_slow_sample_returns_without_it_and_keeps_the_finished_samples(fresh, bpy_clrt, monkeypatch,
                                                                                   tmp_path, capfd):
    """Esc while the second sample is under way and does not finish (the test holds its first kernel launch):
    the engine returns without it, with the first sample's passes, bit for bit those of a 1-sample render, says
    so, and the held sample finishes in the background before the next render starts on the device. The sample
    is held by the test, not slow by chance, so the check does not depend on the machine's speed."""
    from addon.core import session
    from addon.core import integrator
    from addon.engine import CLRTRenderEngine
    scene = scenes.box_with_area_light(48, 48)
    one = scenes.render(scene, "CLRT", 1, bounces=8, path=str(tmp_path / "one.exr"))
    monkeypatch.setattr(session, "SLOW_SAMPLE", 0.0)  # keep a copy of the passes after every sample
    # One sample per wave: a 48x48 frame would otherwise render many samples per wave (core/sample_waves.py), and
    # Esc keeps the finished waves.
    monkeypatch.setenv("CLRT_WAVE_SLOTS", "1")
    release = threading.Event()
    camera_launches = []
    enqueue = integrator.enqueue

    def held_enqueue(device, kernel, *args):
        if kernel.function_name == "generate_camera_rays":
            camera_launches.append(1)
            if len(camera_launches) == 2:  # the second sample's first kernel
                release.wait(120)
        return enqueue(device, kernel, *args)

    monkeypatch.setattr(integrator, "enqueue", held_enqueue)
    def cancel_requested(self):  # Esc once the first sample is done
        return self.phase == "sampling" and self.samples_done >= 1

    monkeypatch.setattr(CLRTRenderEngine, "cancel_requested", cancel_requested)
    try:
        image = scenes.render(scene, "CLRT", 50, bounces=8, path=str(tmp_path / "kept.exr"))
        held = not release.is_set()
    finally:
        release.set()
    out = capfd.readouterr().out
    print(out)
    assert held and len(camera_launches) == 2, "the engine waited for the held sample"
    assert "stopped during a slow sample; kept the 1 finished samples" in out, out
    for name in ("Combined", "Depth", "Normal"):
        np.testing.assert_array_equal(image[name], one[name], err_msg=name)
    monkeypatch.undo()
    again = scenes.render(scene, "CLRT", 1, bounces=8,
                          path=str(tmp_path / "next.exr"))  # waits for the background sample, then renders
    np.testing.assert_array_equal(again["Combined"], one["Combined"])


# --- 7. determinism ----------------------------------------------------------------------------------------------
def test_same_scene_seed_and_device_give_bit_identical_passes(fresh, bpy_clrt, tmp_path):
    scene = scenes.smooth_object_on_plane(48, 32)
    a = scenes.render(scene, "CLRT", 8, seed=11, bounces=3, path=str(tmp_path / "a.exr"))
    b = scenes.render(scene, "CLRT", 8, seed=11, bounces=3, path=str(tmp_path / "b.exr"))
    c = scenes.render(scene, "CLRT", 8, seed=12, bounces=3, path=str(tmp_path / "c.exr"))
    for name in ("Combined", "Depth", "Normal"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert not np.array_equal(a["Combined"], c["Combined"])
    scene.clrt.tile_size = 16  # 3 x 2 tiles, each with its own derived seed: still the same image every time
    tiled = [scenes.render(scene, "CLRT", 8, seed=11, bounces=3, path=str(tmp_path / f"t{i}.exr")) for i in (0, 1)]
    for name in ("Combined", "Depth", "Normal"):
        np.testing.assert_array_equal(tiled[0][name], tiled[1][name], err_msg=f"tiled {name}")


TWO_PROCESSES = textwrap.dedent("""
    import hashlib, os, sys
    sys.path.insert(0, os.getcwd())
    import bpy, addon
    addon.register()
    from addon.engine import CLRTRenderEngine
    CLRTRenderEngine.keep_last_export = True  # the export is read below
    from tests.blender import scenes
    from tests.blender.test_materials import sphere_on_floor
    scene = sphere_on_floor(lambda: scenes.material("Sphere", (0.8, 0.5, 0.3)))
    scenes.render(scene, "CLRT", 8, seed=7, bounces=3, path=sys.argv[1])
    arrays, _ = CLRTRenderEngine.last_export
    print("TRIANGLES", hashlib.sha256(arrays.triangles.tobytes() + arrays.normals.tobytes()).hexdigest())
""")


def test_same_scene_and_seed_give_byte_identical_images_in_two_processes(bpy_clrt, tmp_path):
    """The suite's sphere on a floor, built by two Blender processes (bpy) with the UV-sphere operator and rendered
    with the same seed: byte-identical passes. The operator gives the sphere's faces in another order in each
    process, and Blender's smooth normals differ in their last bit with it; before the export made order and
    normals canonical (addon/export/canonical.py), 82-107 of 3,072 pixels differed by up to 2.4e-7."""
    hashes, images = [], []
    for i in (1, 2):
        path = str(tmp_path / f"process{i}.exr")
        proc = subprocess.run([sys.executable, "-c", TWO_PROCESSES, path], capture_output=True, text=True,
                              cwd=ROOT, timeout=300)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
        hashes.append(next(line for line in proc.stdout.splitlines() if line.startswith("TRIANGLES")))
        images.append(scenes.read_exr(path))
    assert hashes[0] == hashes[1], "the two processes exported different triangles or normals"
    for name in ("Combined", "Depth", "Normal"):
        a, b = images[0][name], images[1][name]
        differ = np.count_nonzero((a != b).any(axis=-1))
        assert a.tobytes() == b.tobytes(), f"{name}: {differ} of {a.shape[0] * a.shape[1]} pixels differ"
    assert images[0]["Combined"][..., :3].mean() > 0.05  # a real image, not two identical black frames


def test_a_finished_render_releases_its_export_and_device_scene(fresh, bpy_clrt, monkeypatch, tmp_path):
    """After a render, nothing of its scene stays in memory but the mesh BVHs (kept for the next frame): the
    export's SceneArrays (textures included: a 1024 x 1024 float image here, 16 MiB) and every Renderer and
    SceneOnDevice are gone once Python's collector has run, where the engine's last_export used to hold the
    export until the next render (an 8k texture: 1382 MiB held, 358 MiB once released). Checked by the objects
    alive (gc), which is exact, not by RSS, which the allocator's caching blurs. keep_last_export (the tests'
    default) is turned off as a user's Blender has it."""
    import gc
    import numpy as np
    from addon.core import SceneArrays
    from addon.core.integrator import Renderer, SceneOnDevice
    from addon.engine import CLRTRenderEngine
    from . import scenes
    monkeypatch.setattr(CLRTRenderEngine, "keep_last_export", False)
    monkeypatch.setattr(CLRTRenderEngine, "last_export", None)  # an earlier test's
    image = bpy_clrt.data.images.new("Big", 1024, 1024, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    image.pixels.foreach_set(np.random.default_rng(1).uniform(size=1024 * 1024 * 4).astype(np.float32))
    image.update()
    scenes.textured_plane(fresh, scenes.textured_material("Big", image))

    def alive():
        gc.collect()
        return [type(o).__name__ for o in gc.get_objects() if isinstance(o, (SceneArrays, Renderer, SceneOnDevice))]
    before = alive()  # what other tests left (none, run alone)
    passes = scenes.render(fresh, "CLRT", 2, 1, path=str(tmp_path / "big.exr"))
    assert passes["Combined"][..., :3].mean() > 0.01  # it rendered the plane
    assert CLRTRenderEngine.last_export is None
    assert alive() == before
    # With keep_last_export the export stays, and the device scene still does not.
    monkeypatch.setattr(CLRTRenderEngine, "keep_last_export", True)
    scenes.render(fresh, "CLRT", 2, 1, path=str(tmp_path / "big2.exr"))
    assert sorted(alive()) == sorted(before + ["SceneArrays"])
    assert CLRTRenderEngine.last_export[0].textures[0].pixels.nbytes == 1024 * 1024 * 16
