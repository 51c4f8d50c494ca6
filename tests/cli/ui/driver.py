"""Drives Blender's full UI for tests/cli/test_viewport_ui.py: `blender scene.blend --python driver.py -- OUT ENGINE`.

A bpy.app.timers state machine (the UI keeps running between steps): maximise the 3D view, look through the
camera with overlays off, switch to Rendered shading, then for each state (as loaded, material colour changed,
cube moved, camera moved, a render region set, then a free perspective and an orthographic view) wait until the viewport stops changing, screenshot the X screen (`import -window root`)
and render the same scene as a final render; last, leave Rendered mode and measure the CPU time Blender still
uses. Everything goes to OUT/result.json (written after every step, so a hang still leaves what happened),
with OUT/done written at the end.
"""

import json
import os
import subprocess
import sys
import threading
import time
import traceback

import bpy
from bpy_extras import view3d_utils

OUT, ENGINE = sys.argv[sys.argv.index("--") + 1:][:2]
STABLE_SHOTS = 2  # identical screenshots in a row, with Blender idle between them, that count as converged
SHOT_GAP = 0.4  # seconds between them
IDLE_CPU = 0.15  # CPU seconds per second below which Blender counts as idle (between screenshots)
CONVERGE_TIMEOUT = 90.0
result = {"engine": ENGINE, "states": [], "log": []}


def log(message):
    result["log"].append(f"{time.monotonic():.2f} {message}")
    print("DRIVER:", message, flush=True)


def save():
    with open(os.path.join(OUT, "result.json.tmp"), "w") as f:
        json.dump(result, f, indent=1)
    os.replace(os.path.join(OUT, "result.json.tmp"), os.path.join(OUT, "result.json"))


def view3d():
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                region = next(r for r in area.regions if r.type == "WINDOW")
                return window, area, region
    raise RuntimeError("no 3D view")


def screen_bytes():
    return subprocess.run(["xwd", "-root", "-silent"], capture_output=True, check=True).stdout


def screenshot(name):
    path = os.path.join(OUT, name)
    subprocess.run(["import", "-window", "root", path], check=True)
    return path


def cpu_seconds():
    with open("/proc/self/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def clrt_viewport():
    return next((m for n, m in sys.modules.items() if n.endswith(".viewport") and hasattr(m, "live_status")), None)


def camera_frame(window, region):
    """The camera frame's corners in screenshot pixels (x right, y down from the screen's top-left)."""
    scene = bpy.context.scene
    cam = scene.camera
    rv3d = region.data
    corners = []
    for v in cam.data.view_frame(scene=scene):
        p = view3d_utils.location_3d_to_region_2d(region, rv3d, cam.matrix_world @ v)
        if p is None:  # behind a free view
            return None
        corners.append((region.x + p.x, window.height - (region.y + p.y)))
    xs, ys = [c[0] for c in corners], [c[1] for c in corners]
    return [min(xs), min(ys), max(xs), max(ys)]


def final_render(name, seed=0):
    scene = bpy.context.scene
    scene.cycles.seed = scene.clrt.seed = seed
    scene.render.filepath = os.path.join(OUT, name)
    bpy.ops.render.render(write_still=True)
    scene.cycles.seed = scene.clrt.seed = 0
    return scene.render.filepath


EDITS = [
    ("loaded", None),
    ("material", lambda: bpy.data.materials["Red"].node_tree.nodes["Principled BSDF"].inputs["Base Color"]
     .__setattr__("default_value", (0.03, 0.1, 0.8, 1.0))),
    ("moved", lambda: bpy.data.objects["Cube"].location.__setitem__(0, 1.6)),
    ("camera", lambda: bpy.context.scene.camera.location.__setitem__(2, 6.5)),
    ("border", lambda: set_border(0.25, 0.75, 0.25, 0.75)),
    # Views without a camera, compared across engines by the test (no final render to compare with).
    ("free", lambda: free_view("PERSP")),
    ("ortho", lambda: free_view("ORTHO")),
]
FINAL_RENDERS = {"loaded", "material", "moved", "camera", "border"}


def free_view(kind):
    from math import radians
    from mathutils import Euler
    rv3d = view3d()[1].spaces.active.region_3d
    rv3d.view_perspective = kind
    rv3d.view_location = (0.8, 0.3, 0.0)
    rv3d.view_rotation = Euler((radians(58), 0.0, radians(32))).to_quaternion()
    rv3d.view_distance = 11.0


def set_border(x0, x1, y0, y1):
    render = bpy.context.scene.render
    render.border_min_x, render.border_max_x, render.border_min_y, render.border_max_y = x0, x1, y0, y1
    render.use_border = True  # Render Region: in camera view the viewport renders only that part of the frame


class Machine:
    def __init__(self):
        self.step = self.setup
        self.started = time.monotonic()

    def __call__(self):
        try:
            delay = self.step()
        except Exception:
            result["error"] = traceback.format_exc()
            log("failed: " + result["error"])
            delay = None
        save()
        if delay is None:
            open(os.path.join(OUT, "done"), "w").close()
            bpy.ops.wm.quit_blender()
        return delay

    def setup(self):
        bpy.context.scene.render.engine = ENGINE
        window, area, region = view3d()
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.screen.screen_full_area(use_hide_panels=True)
        self.step = self.enter_rendered
        return 0.5

    def enter_rendered(self):
        window, area, region = view3d()
        space = area.spaces.active
        space.region_3d.view_perspective = "CAMERA"
        space.overlay.show_overlays = False
        space.show_gizmo = False
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.view3d.view_center_camera()
        space.shading.type = "RENDERED"
        result["region"] = [region.x, region.y, region.width, region.height]
        result["window"] = [window.width, window.height]
        log(f"Rendered shading on, region {region.width}x{region.height}")
        self.state = 0
        self.begin_wait()
        return SHOT_GAP

    def begin_wait(self):
        self.last, self.same, self.wait_start = None, 0, time.monotonic()
        self.cpu_at = self.interval = (time.monotonic(), cpu_seconds())
        self.step = self.wait_converged

    def wait_converged(self):
        # Converged: the screen stopped changing and Blender stopped working (a slow sample leaves the screen
        # unchanged for a while, but not the CPU idle).
        now, cpu = time.monotonic(), cpu_seconds()
        idle = (cpu - self.interval[1]) / max(now - self.interval[0], 1e-3) < IDLE_CPU
        self.interval = (now, cpu)
        shot = screen_bytes()
        self.same = self.same + 1 if shot == self.last and idle else 0
        self.last = shot
        module = clrt_viewport()
        status = module.live_status() if module is not None and ENGINE == "CLRT" else []
        errors = [s for s in status if "error" in s.lower()]
        if errors:
            raise RuntimeError(f"viewport error: {errors}")
        busy = ENGINE == "CLRT" and not (status and all(s.startswith("Done") for s in status))
        elapsed = time.monotonic() - self.wait_start
        if (self.same < STABLE_SHOTS - 1 or busy) and elapsed < CONVERGE_TIMEOUT:
            return SHOT_GAP
        name, _ = EDITS[self.state]
        window, area, region = view3d()
        now, cpu = time.monotonic(), cpu_seconds()
        state = {"name": name, "converged": elapsed < CONVERGE_TIMEOUT, "seconds": round(elapsed, 2),
                 "status": status, "stats": module.live_stats() if module is not None and ENGINE == "CLRT" else [], "shot": screenshot(f"{ENGINE.lower()}_{self.state}_{name}_viewport.png"),
                 "frame": camera_frame(window, region),
                 "cpu_while_rendering": (cpu - self.cpu_at[1]) / max(now - self.cpu_at[0], 1e-3)}
        if name in FINAL_RENDERS:
            state["final"] = final_render(f"{ENGINE.lower()}_{self.state}_{name}_final.png")
        if self.state == 0:  # a second seed: the renders' own noise, for the comparison's bound
            state["final_seed1"] = final_render(f"{ENGINE.lower()}_{self.state}_{name}_final_seed1.png", seed=1)
        result["states"].append(state)
        log(f"state {name}: converged in {elapsed:.1f} s ({status})")
        self.state += 1
        if self.state < len(EDITS):
            EDITS[self.state][1]()
            self.begin_wait()
            return SHOT_GAP
        self.step = self.leave_rendered
        return 0.1

    def leave_rendered(self):
        window, area, region = view3d()
        area.spaces.active.shading.type = "SOLID"
        self.left_at = time.monotonic()
        self.step = self.measure_idle
        return 1.0  # time for the engine to be freed and the work to stop

    def measure_idle(self):
        module = clrt_viewport()
        threads = [t.name for t in threading.enumerate() if t.name.startswith("clrt")]
        cpu_start, t0 = cpu_seconds(), time.monotonic()
        time.sleep(1.0)  # the UI is idle anyway: nothing is drawing
        result["after_leaving"] = {
            "cpu_fraction": (cpu_seconds() - cpu_start) / (time.monotonic() - t0),
            "clrt_threads": threads,
            "live_sessions": len(module.live_status()) if module is not None else None,
            "stopped_after": round(time.monotonic() - self.left_at, 2)}
        log(f"after leaving Rendered: {result['after_leaving']}")
        return None


bpy.app.timers.register(Machine(), first_interval=1.0)
