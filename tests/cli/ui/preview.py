"""Material preview thumbnails through Blender's own preview system, for tests/cli/test_preview.py:
`blender -p 0 0 W H --python preview.py -- OUT ENGINE`, in the full UI (previews render in a UI job, which
background mode never runs).

A bpy.app.timers state machine: for each material of MATERIALS (a Principled BSDF of that base colour) it asks
for the thumbnail as the Asset Browser's "Generate Preview" does (ED_OT_lib_id_generate_preview), and waits until
`preview.image_pixels_float` holds an image. With CLRT the kernel cache is cold ($CLRT_CACHE_DIR is a fresh
folder): the first request must render nothing while CLRT builds its kernels in the background; the driver records
that, waits for the build and asks again. Everything goes to OUT/result.json; each thumbnail to
OUT/<engine>_<material>.npy.
"""

import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ui_steps import Recorder, run_steps  # noqa: E402
import numpy as np

OUT, ENGINE = sys.argv[sys.argv.index("--") + 1:][:2]
MATERIALS = {"Red": (0.8, 0.05, 0.05), "Blue": (0.05, 0.1, 0.8)}
ONLY = os.environ.get("PREVIEW_MATERIALS")  # a comma-separated subset (the Cycles reference renders Red alone)
if ONLY:
    MATERIALS = {name: MATERIALS[name] for name in ONLY.split(",")}
TIMEOUT = 150.0  # seconds for one thumbnail (a cold CLRT build included)
result = {"engine": ENGINE, "materials": {}, "log": []}

recorder = Recorder(OUT, "PREVIEW DRIVER", result)
log, save = recorder.log, recorder.save


def clrt_preview():
    return next((m for n, m in sys.modules.items() if n.endswith(".core.preview") and hasattr(m, "building")),
                None)


def request(material):
    log(f"asking for the preview of {material.name}")
    with bpy.context.temp_override(window=bpy.context.window_manager.windows[0], id=material):
        bpy.ops.ed.lib_id_generate_preview()


def pixels(material):
    preview = material.preview
    if preview is None:
        return None
    w, h = preview.image_size
    a = np.array(preview.image_pixels_float[:], np.float32)
    if not a.size or not a.max() > 0.0:
        return None
    return a.reshape(h, w, 4)


def steps():
    """A generator of delays; the timer resumes it after each."""
    scene = bpy.context.scene
    scene.render.engine = ENGINE
    # Cycles renders previews with the viewport's sampling: as few samples as CLRT's previews take, no denoising
    scene.cycles.preview_samples = 16
    scene.cycles.use_preview_adaptive_sampling = False
    scene.cycles.use_preview_denoising = False
    scene.cycles.device = "CPU"
    for name, colour in MATERIALS.items():
        mat = bpy.data.materials.new(name)
        mat.use_nodes = True
        mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*colour, 1.0)
    yield 0.5
    for name in MATERIALS:
        mat = bpy.data.materials[name]
        entry = result["materials"][name] = {"requests": 1}
        start = time.monotonic()
        request(mat)
        module = clrt_preview()
        if ENGINE == "CLRT" and name == "Red":
            # the first request ends in a background build (or, were the kernels cached after all, a render)
            while time.monotonic() - start < TIMEOUT and module.renders() == 0 and \
                    (module.builds_finished() == 0 or module.building()):
                yield 0.2
            # what the first request did: no render (the kernels were not cached), one background build
            entry["refused_first"] = pixels(mat) is None
            entry["renders_before_build"] = module.renders()
            entry["builds"] = module.builds_finished()
            entry["build_seconds"] = time.monotonic() - start
            entry["build_error"] = module.last_build_error()
            log(f"first request: {entry}")
            request(mat)
            entry["requests"] += 1
        asked, builds = time.monotonic(), module.builds_finished() if module is not None else 0
        while pixels(mat) is None and time.monotonic() - start < TIMEOUT:
            if ENGINE == "CLRT" and not module.building() and not module.rendering() and \
                    (module.builds_finished() != builds or time.monotonic() - asked > 30.0):
                request(mat)  # another build ended, or the preview job did not come back: ask again
                entry["requests"] += 1
                asked, builds = time.monotonic(), module.builds_finished()
            yield 0.2
        image = pixels(mat)
        entry["seconds"] = time.monotonic() - start
        entry["rendered"] = image is not None
        if image is not None:
            path = os.path.join(OUT, f"{ENGINE.lower()}_{name.lower()}.npy")
            np.save(path, image)
            entry["path"] = path
            entry["size"] = list(image.shape[:2])
        if module is not None:
            entry["clrt_renders"] = module.renders()
        log(f"{name}: {entry}")
        save()


run_steps(steps(), recorder)
