"""Viewport denoising in Blender's real UI, for tests/cli/test_preview.py:
`blender scene.blend --python viewport_denoise.py -- OUT`.

Maximise the 3D view, look through the camera with overlays off, tick Sampling > Viewport > Denoise
(scene.clrt.use_preview_denoising, Start Sample 2) and switch to Rendered shading; wait until the viewport is done
and take a screenshot; then untick it and do the same. The CLRT viewport's status lines and stats (denoised
images) of each state go to OUT/result.json.
"""

import os
import subprocess
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ui_steps import Recorder, run_steps  # noqa: E402

OUT = sys.argv[sys.argv.index("--") + 1]
TIMEOUT = 120.0
result = {"states": [], "log": []}

recorder = Recorder(OUT, "DENOISE DRIVER", result)
log, save = recorder.log, recorder.save


def view3d():
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                return window, area, next(r for r in area.regions if r.type == "WINDOW")
    raise RuntimeError("no 3D view")


def viewport_module():
    return next((m for n, m in sys.modules.items() if n.endswith(".viewport") and hasattr(m, "live_status")), None)


def steps():
    scene = bpy.context.scene
    scene.render.engine = "CLRT"
    scene.clrt.use_preview_denoising = True
    scene.clrt.preview_denoising_start_sample = 2
    window, area, region = view3d()
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.screen.screen_full_area(use_hide_panels=True)
    yield 0.5
    window, area, region = view3d()
    space = area.spaces.active
    space.region_3d.view_perspective = "CAMERA"
    space.overlay.show_overlays = False
    space.show_gizmo = False
    space.shading.type = "RENDERED"
    for name, denoised in (("denoised", True), ("noisy", False)):
        scene.clrt.use_preview_denoising = denoised
        area.tag_redraw()  # view_draw hands the session the new settings
        start, seen = time.monotonic(), []
        yield 0.3
        while time.monotonic() - start < TIMEOUT:
            status = viewport_module().live_status()
            if status and status not in seen[-1:]:
                seen.append(status)
            # done with this state's setting: the status says "Denoised" exactly when denoising is on
            if status and all(s.startswith("Done") and ("Denoised" in s) == denoised for s in status):
                break
            area.tag_redraw()
            yield 0.2
        yield 0.5  # the last image drawn
        shot = os.path.join(OUT, f"{name}.png")
        subprocess.run(["import", "-window", "root", shot], check=True)
        state = {"name": name, "seconds": time.monotonic() - start, "statuses": seen,
                 "stats": viewport_module().live_stats(), "shot": shot}
        log(f"{state}")
        result["states"].append(state)
        save()
    space.shading.type = "SOLID"


run_steps(steps(), recorder)
