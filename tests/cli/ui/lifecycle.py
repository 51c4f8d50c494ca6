"""Drives Blender's UI through a CLRT viewport's life for tests/cli/test_viewport_ui.py:
`blender scene.blend --python lifecycle.py -- OUT`.

20 times enter Rendered shading, wait for the first image and leave (threads and memory afterwards); enter it
again and load the file while it renders; enter it with no usable OpenCL device (the message, and a final render
afterwards); finally enter it once more and quit Blender while it renders. Results go to OUT/result.json after
every step; OUT/quitting is written just before the quit.
"""

import json
import os
import sys
import threading
import time
import traceback

import bpy

OUT = sys.argv[sys.argv.index("--") + 1]
CYCLES = 20
TIMEOUT = 60.0
result = {"cycles": [], "log": []}
T0 = time.monotonic()


def mark(step):
    result["log"].append(f"{time.monotonic() - T0:.2f} {step}")


def save():
    with open(os.path.join(OUT, "result.json.tmp"), "w") as f:
        json.dump(result, f, indent=1)
    os.replace(os.path.join(OUT, "result.json.tmp"), os.path.join(OUT, "result.json"))


def module():
    return next(m for n, m in sys.modules.items() if n.endswith(".viewport") and hasattr(m, "live_status"))


def shading(kind):
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                space = area.spaces.active
                space.region_3d.view_perspective = "CAMERA"
                space.shading.type = kind
                return
    raise RuntimeError("no 3D view")


def clrt_threads():
    return [t.name for t in threading.enumerate() if t.name.startswith("clrt-viewport")]


def rss_mib():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:")) / 1024


def images_so_far():
    return sum(s.get("images", 0) for s in module().live_stats())


def steps():
    """A generator of delays: each `yield d` hands control back to Blender for d seconds."""
    bpy.context.scene.render.engine = "CLRT"
    bpy.context.scene.clrt.viewport_samples = 100000  # keeps rendering until told to stop
    for cycle in range(CYCLES):
        shading("RENDERED")
        start = time.monotonic()
        while images_so_far() == 0 and time.monotonic() - start < TIMEOUT:
            yield 0.05
        first = time.monotonic() - start
        device_bytes = max((s["device_bytes"] for s in module().live_stats()), default=0)
        shading("SOLID")
        yield 0.2  # Blender frees the viewport's engine on the next redraw
        result["cycles"].append({"first_image": round(first, 3), "rss_mib": round(rss_mib(), 1),
                                 "device_mib": round(device_bytes / 2 ** 20, 2),
                                 "threads": clrt_threads(), "sessions": len(module().live_status())})
        save()

    mark("cycles done")
    # Load the file while the viewport renders.
    shading("RENDERED")
    start = time.monotonic()
    while images_so_far() < 3 and time.monotonic() - start < TIMEOUT:
        yield 0.05
    result["before_load"] = {"threads": clrt_threads(), "sessions": len(module().live_status()),
                             "images": images_so_far(), "status": module().live_status()}
    bpy.ops.wm.open_mainfile(filepath=bpy.data.filepath)
    yield 0.5
    result["after_load"] = {"threads": clrt_threads(), "sessions": len(module().live_status())}
    save()

    mark("loaded")
    # No usable OpenCL device: a message, no crash, and the final render still works once the device is back.
    bpy.context.scene.render.engine = "CLRT"
    os.environ["CLRT_DEVICE"] = "no-such-device"
    shading("RENDERED")
    start = time.monotonic()
    while not any("error" in s for s in module().live_status()) and time.monotonic() - start < TIMEOUT:
        yield 0.1
    result["no_device_status"] = module().live_status()
    shading("SOLID")
    yield 0.3
    del os.environ["CLRT_DEVICE"]
    bpy.context.scene.render.filepath = os.path.join(OUT, "after_error.png")
    bpy.ops.render.render(write_still=True)
    result["final_after_error"] = os.path.exists(bpy.context.scene.render.filepath)
    save()

    mark("no-device checked")
    # Quit while rendering.
    bpy.context.scene.clrt.viewport_samples = 100000
    shading("RENDERED")
    start = time.monotonic()
    while images_so_far() < 3 and time.monotonic() - start < TIMEOUT:
        yield 0.05
    result["before_quit"] = {"threads": clrt_threads(), "sessions": len(module().live_status()),
                             "images": images_so_far(), "status": module().live_status()}
    mark("quitting")
    save()
    open(os.path.join(OUT, "quitting"), "w").close()
    bpy.ops.wm.quit_blender()


class Runner:
    def __init__(self):
        self.steps = steps()

    def __call__(self):
        try:
            return next(self.steps)
        except StopIteration:
            return None
        except Exception:
            result["error"] = traceback.format_exc()
            save()
            bpy.ops.wm.quit_blender()
            return None


bpy.app.timers.register(Runner(), first_interval=1.0, persistent=True)  # persistent: survives the file load
