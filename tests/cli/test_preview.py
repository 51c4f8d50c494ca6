"""Material preview thumbnails rendered by CLRT through Blender's own preview system (Debian's Blender 4.3 with its
full UI on Xvfb in the chroot: previews render in a UI job, which `blender -b` never runs). tests/cli/ui/preview.py
asks for the thumbnails as the Asset Browser's "Generate Preview" does and reads `preview.image_pixels_float`.

Truth: Cycles' thumbnail of the same material in the same run (the same preview scene Blender builds for an
engine with ray visibility: the floor only in reflections and shadows, a transparent film). CLRT's must match it
block by block and a red material must give a red thumbnail, a blue one a blue thumbnail; the first request, with
a cold kernel cache, must render nothing (CLRT never waits for a kernel build in a preview) and start one build.
"""

import json

import numpy as np
import pytest

from tests.cli.test_viewport_ui import SCREEN, UI, chroot_runner, keep_artefacts, start, stop

pytestmark = pytest.mark.cli

RUN = """
Xvfb -displayfd 5 -screen 0 {w}x{h}x24 -nolisten tcp 5>"$OUT/display" 2>"$OUT/xvfb.log" &
XPID=$!
i=0; while [ ! -s "$OUT/display" ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i+1)); done
export DISPLAY=:$(cat "$OUT/display")
blender -p 0 0 {w} {h} --python "$DRIVER" -- "$OUT" "$ENGINE" >"$OUT/blender.log" 2>&1
rc=$?
kill $XPID
exit $rc
"""
BLOCK = 16  # pixels per side of the compared blocks (8x8 blocks over a 128x128 thumbnail)
# Bounds, from one run of each engine at 16 samples on this machine: the channel means of the whole thumbnail
# differed by 2.0-2.5% (red, blue thumbnails), the worst 16x16 block by 0.085-0.088 (on the sphere's rim, where
# a block is cut by the silhouette and both images are noisy); the bounds are about 2x those.
MEAN_ERROR = 0.05
BLOCK_ERROR = 0.18


def run_driver(installed, engine, out, materials):
    chroot_runner(installed)
    env = dict(installed.env, OUT=str(out), DRIVER=str(UI / "preview.py"), ENGINE=engine,
               PREVIEW_MATERIALS=materials, CLRT_CACHE_DIR=str(out / "kernel-cache"))
    proc = start(installed, RUN.format(w=SCREEN[0], h=SCREEN[1]), env)
    try:
        output = proc.communicate(timeout=240)[0]
    finally:
        stop(proc)
    log = output + ((out / "blender.log").read_text(errors="replace") if (out / "blender.log").exists() else "")
    assert (out / "result.json").exists(), f"the driver wrote nothing (exit {proc.returncode}):\n{log[-3000:]}"
    result = json.loads((out / "result.json").read_text())
    assert "error" not in result, result["error"] + log[-3000:]
    return result, log


def blocks(image):
    h, w = image.shape[:2]
    return image.reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, 4).mean(axis=(1, 3))


def test_material_thumbnails_are_clrts_match_cycles_and_never_wait_for_a_kernel_build(installed, tmp_path):
    runs = {}
    try:
        for engine, materials in (("CYCLES", "Red"), ("CLRT", "Red,Blue")):
            out = tmp_path / engine.lower()
            out.mkdir()
            runs[engine] = (*run_driver(installed, engine, out, materials), out)
        clrt, log, _ = runs["CLRT"]
        red = clrt["materials"]["Red"]
        # Cold cache: the first request rendered nothing and started a build; the thumbnail came afterwards.
        assert red["refused_first"] and red["renders_before_build"] == 0 and red["builds"] == 1, red
        assert red["build_error"] is None and "CLRT preview: not rendered" in log, red
        images = {}
        for name in ("Red", "Blue"):
            entry = clrt["materials"][name]
            assert entry["rendered"] and entry["size"] == [128, 128], entry
            images[name] = np.load(entry["path"])
        assert clrt["materials"]["Blue"]["clrt_renders"] >= 2  # CLRT rendered both (not EEVEE, not a leftover)
        cycles_entry = runs["CYCLES"][0]["materials"]["Red"]
        assert cycles_entry["rendered"], cycles_entry
        cycles = np.load(cycles_entry["path"])
        mean_clrt, mean_cycles = images["Red"].reshape(-1, 4).mean(0), cycles.reshape(-1, 4).mean(0)
        mean_error = np.abs(mean_clrt - mean_cycles) / np.maximum(mean_cycles, 1e-3)
        worst = np.abs(blocks(images["Red"]) - blocks(cycles)).max()
        report = (f"red thumbnail means CLRT {np.round(mean_clrt, 4)} Cycles {np.round(mean_cycles, 4)} "
                  f"(relative {np.round(mean_error, 4)}), worst block {worst:.4f}; first request: {red}")
        print(report)
        assert mean_error.max() < MEAN_ERROR and worst < BLOCK_ERROR, report
        # The colour is the material's: the sphere (the opaque middle) is red in the red one, blue in the blue one.
        for name, channel in (("Red", 0), ("Blue", 2)):
            middle = images[name][48:80, 48:80, :3].reshape(-1, 3).mean(0)
            others = [c for c in range(3) if c != channel]
            assert middle[channel] > 1.5 * middle[others].max(), (name, middle)
    except BaseException:
        for engine, (_, _, out) in runs.items():
            keep_artefacts(out, f"preview-{engine.lower()}")
        raise
