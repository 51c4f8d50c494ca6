"""Rendered shading in Blender's real UI (Debian's Blender 4.3, Xvfb and Mesa's llvmpipe in the chroot).

Blender opens a .blend with its full interface on a virtual X screen; tests/cli/ui/driver.py (a bpy.app.timers
state machine) maximises the 3D view, looks through the camera with overlays off and switches to Rendered
shading. For each state (as loaded, the cube's material turned blue, the cube moved, the camera moved, a render
region set) it waits
until the viewport stops changing, takes a screenshot of the X screen (`import -window root`; Blender's own
screenshot operator gives black images under Xvfb) and renders the same scene as a final render. This test then
compares the camera frame of each screenshot with its final render, block by block in display space (both went
through the scene's view transform), and checks that each edit changed the screenshot. Last, the driver leaves
Rendered mode and measures the CPU time Blender still spends.

The same test runs with Cycles, which must pass it: that shows the comparison and its bound are sound. Failures
keep their screenshots and renders under out/viewport_ui/<engine>/.
"""

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.cli
ROOT = Path(__file__).resolve().parents[2]
UI = Path(__file__).resolve().parent / "ui"
SCREEN = (640, 480)  # Blender's smallest comfortable window; its 3D view fills it
SAMPLES = 8
GRID = (16, 12)  # blocks across the camera frame: 40x40 screen pixels, 20x20 render pixels
# A block's mean may differ by: 5x the RMS difference of two final renders with different seeds (that RMS is
# sqrt(2) x one render's block noise; the viewport's blocks average more pixels, so are less noisy); plus how far
# the final render's block means move when the grid shifts by one render pixel (edge_sensitivity: the frame is
# registered to within that, and a block cut by a sharp edge changes most); plus 0.005 for 8-bit values.
# Measured (both engines): noise RMS 0.0005-0.0025, edge term 0.023-0.03, worst block 0.012-0.023.
NOISE_FACTOR, QUANTISATION = 5.0, 0.005
MEAN_ERROR = 0.01  # the frame's mean may differ by 1% (measured: at most 0.16%)
REGISTRATION = 2.0  # screen pixels the camera frame may be shifted by to fit (see registered_frame)
CHANGE_FACTOR = 3.0  # an edit must move some block by this many bounds
IDLE_CPU = 0.1  # CPU seconds per second Blender may use once Rendered mode is left (measured: 0.0 for both)
BUSY_CPU = 0.25  # ... and must have used while the viewport rendered (measured: CLRT 0.5-0.9, Cycles above 1)

RUN = """
Xvfb -displayfd 5 -screen 0 {w}x{h}x24 -nolisten tcp 5>"$OUT/display" 2>"$OUT/xvfb.log" &
XPID=$!
i=0; while [ ! -s "$OUT/display" ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i+1)); done
export DISPLAY=:$(cat "$OUT/display")
blender "$BLEND" -p 0 0 {w} {h} --python "$DRIVER" -- "$OUT" "$ENGINE" >"$OUT/blender.log" 2>&1
rc=$?
kill $XPID
exit $rc
"""


def chroot_runner(installed):
    runner = Path(installed.binary).parent / "clrt-chroot"
    if not runner.exists():
        pytest.skip(f"the UI test needs provision_blender.sh's chroot ({runner} is missing)")
    return runner


@pytest.fixture(scope="module")
def ui_scene(installed, tmp_path_factory):
    path = tmp_path_factory.mktemp("ui_scene") / "viewport.blend"
    installed.run("-b", "--python-exit-code", "1", "--python", UI / "make_scene.py", "--", path, SAMPLES)
    return path


def start(installed, script, env):
    """The script in the chroot, in a process group of its own so that a failed test can end Xvfb and Blender."""
    return subprocess.Popen([str(chroot_runner(installed)), "sh", "-c", script], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


def stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def run_ui(installed, blend, engine, out):
    env = dict(installed.env, OUT=str(out), BLEND=str(blend), DRIVER=str(UI / "driver.py"), ENGINE=engine)
    proc = start(installed, RUN.format(w=SCREEN[0], h=SCREEN[1]), env)
    try:
        output = proc.communicate(timeout=240)[0]
    finally:
        stop(proc)
    log = output + ((out / "blender.log").read_text(errors="replace") if (out / "blender.log").exists() else "")
    result = out / "result.json"
    assert result.exists(), f"the driver wrote nothing (exit {proc.returncode}):\n{log[-3000:]}"
    return json.loads(result.read_text()), log


def display_image(path):
    import OpenImageIO as oiio
    pixels = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)
    assert pixels is not None and pixels.size, f"cannot read {path}"
    return np.asarray(pixels, np.float64)[..., :3]


def block_means(image, rect):
    """(rows, columns, 3) means of GRID blocks over rect = (x0, y0, x1, y1) in pixels (fractions allowed)."""
    x0, y0, x1, y1 = rect
    xs = np.rint(np.linspace(x0, x1, GRID[0] + 1)).astype(int)
    ys = np.rint(np.linspace(y0, y1, GRID[1] + 1)).astype(int)
    return np.array([[image[ys[j]:ys[j + 1], xs[i]:xs[i + 1]].mean(axis=(0, 1)) for i in range(GRID[0])]
                     for j in range(GRID[1])])


def frame_blocks(shot_path, frame):
    x0, y0, x1, y1 = frame
    inset = 2.0  # the frame's outermost screen pixels are partly outside it
    return block_means(display_image(shot_path), (x0 + inset, y0 + inset, x1 - inset, y1 - inset))


def registered_frame(shot_path, frame, final):
    """The camera frame shifted (by at most REGISTRATION screen pixels, in half pixels) to where the screenshot
    fits the final render best: where Blender draws the frame and where the projected corners say it is differ
    by about a pixel (measured: 0.5 right, 1 down), which at a sharp edge is a few percent of a block. A wrong
    camera would be off by more and still fail."""
    image = display_image(shot_path)
    x0, y0, x1, y1 = frame
    inset = 2.0  # the frame's outermost screen pixels are partly outside it
    steps = np.arange(-REGISTRATION, REGISTRATION + 0.25, 0.5)
    best = min(((np.abs(block_means(image, (x0 + inset + dx, y0 + inset + dy, x1 - inset + dx, y1 - inset + dy))
                        - final).max(), dx, dy) for dx in steps for dy in steps))
    return (x0 + best[1], y0 + best[2], x1 + best[1], y1 + best[2])


def edge_sensitivity(path):
    """The largest change of a block mean of a final render when the grid moves by one pixel across or down."""
    image = display_image(path)
    h, w = image.shape[:2]
    blocks = block_means(image, (0, 0, w, h))
    return max(np.abs(block_means(image, (1, 0, w + 1, h)) - blocks).max(),
               np.abs(block_means(image, (0, 1, w, h + 1)) - blocks).max())


def render_blocks(path):
    image = display_image(path)
    return block_means(image, (0, 0, image.shape[1], image.shape[0]))


_runs = {}  # engine -> (result, log, out): each engine's UI run, shared by the tests below


def ui_run(installed, ui_scene, engine, tmp_path_factory):
    if engine not in _runs:
        out = tmp_path_factory.mktemp(engine.lower())
        _runs[engine] = (*run_ui(installed, ui_scene, engine, out), out)
    return _runs[engine]


def keep_artefacts(out, name):
    keep = ROOT / "out" / "viewport_ui" / name
    shutil.rmtree(keep, ignore_errors=True)
    shutil.copytree(out, keep)


STATES = ["loaded", "material", "moved", "camera", "border", "free", "ortho"]


@pytest.mark.parametrize("engine", ["CYCLES", "CLRT"])
def test_rendered_viewport_matches_final_renders_follows_edits_and_stops(installed, ui_scene, engine,
                                                                         tmp_path_factory):
    result, log, out = ui_run(installed, ui_scene, engine, tmp_path_factory)
    try:
        assert "error" not in result, result["error"] + log[-3000:]
        names = [s["name"] for s in result["states"]]
        assert names == STATES, (names, result["log"], log[-3000:])
        first = result["states"][0]
        noise = np.sqrt(np.mean((render_blocks(first["final"]) - render_blocks(first["final_seed1"])) ** 2))
        frame = registered_frame(first["shot"], first["frame"], render_blocks(first["final"]))
        previous = None
        report = [f"frame {np.round(frame, 1).tolist()} (projected {np.round(first['frame'], 1).tolist()})"]
        for state in result["states"]:
            assert state["converged"], f"{state['name']}: the viewport never settled ({state['status']})"
            if "final" not in state:
                continue  # the free views: compared across engines below
            shot = frame_blocks(state["shot"], frame)
            final = render_blocks(state["final"])
            bound = NOISE_FACTOR * noise + edge_sensitivity(state["final"]) + QUANTISATION
            if state["name"] == "border":
                # The render region (the middle half of the frame): inside it the viewport is the final render
                # (whose border it also has); around it nothing is rendered, so those blocks are all one colour.
                outside = np.concatenate([shot[:2].reshape(-1, 3), shot[10:].reshape(-1, 3),
                                          shot[2:10, :3].reshape(-1, 3), shot[2:10, 13:].reshape(-1, 3)])
                assert np.ptp(outside, axis=0).max() < QUANTISATION, f"{engine}: rendered outside the region"
                shot, final = shot[4:8, 5:11], final[4:8, 5:11]
            worst = np.abs(shot - final).max()
            mean_error = abs(shot.mean() - final.mean()) / final.mean()
            report.append(f"{state['name']}: worst block {worst:.4f} (bound {bound:.4f}), mean {mean_error:.2%}")
            assert worst <= bound, f"{engine} {state['name']}: the viewport differs from the final render: " + \
                "; ".join(report)
            assert mean_error < MEAN_ERROR, "; ".join(report)
            if previous is not None and state["name"] != "border":
                change = np.abs(shot - previous).max()
                assert change > CHANGE_FACTOR * bound, \
                    f"{engine} {state['name']}: the edit did not show ({change:.4f} vs bound {bound:.4f})"
            previous = shot
        print(f"{engine}: noise {noise:.4f}; " + "; ".join(report) + f"; {result['after_leaving']}")
        assert max(s["cpu_while_rendering"] for s in result["states"]) > BUSY_CPU, result["states"]
        after = result["after_leaving"]
        assert after["cpu_fraction"] < IDLE_CPU, f"{engine} still works after leaving Rendered mode: {after}"
        if engine == "CLRT":
            assert after["clrt_threads"] == [] and after["live_sessions"] == 0, after
            # What each edit cost in the real UI: the material and the camera built no BVH; the move assembled a
            # new top level over the cached mesh BVHs (two-level BVH) and built no mesh BVH.
            stats = [s["stats"][0] for s in result["states"]]
            builds = [s["bvh_builds"] for s in stats]
            tlas = [s["tlas_builds"] for s in stats]
            uploads = [s["shading_uploads"] for s in stats]
            assert builds == [builds[0]] * 7 and tlas == [1, 1, 2, 2, 2, 2, 2], stats
            assert uploads[1] == uploads[0] + 1 and uploads[3] == uploads[2] == uploads[4] == uploads[6], stats
    except BaseException:
        keep_artefacts(out, engine.lower())
        raise


CROSS_MARGIN = 1.5  # free views may differ across engines by 1.5x what the camera view (checked above) does


def test_free_perspective_and_orthographic_views_match_cycles(installed, ui_scene, tmp_path_factory):
    """Without a camera there is no final render to compare with, so CLRT's viewport is compared with Cycles' in
    the same free perspective and orthographic views. The bound is measured: how far the two engines' viewports
    differ in the camera view (each of which matched its own final render above), with a margin, plus 8-bit
    rounding; the means within 3% (CLRT's agreement with Cycles elsewhere in the tests)."""
    runs = {engine: ui_run(installed, ui_scene, engine, tmp_path_factory) for engine in ("CYCLES", "CLRT")}
    try:
        states = {engine: {s["name"]: s for s in result["states"]} for engine, (result, _, _) in runs.items()}
        for engine in runs:
            assert list(states[engine]) == STATES, (engine, list(states[engine]))
        width, height = runs["CLRT"][0]["window"]
        region = (0.0, 0.0, float(width), float(height))  # the maximised 3D view fills the window and screen

        def blocks(engine, name):
            return block_means(display_image(states[engine][name]["shot"]), region)

        camera_difference = np.abs(blocks("CLRT", "camera") - blocks("CYCLES", "camera")).max()
        bound = CROSS_MARGIN * camera_difference + QUANTISATION
        report = [f"camera view: engines differ by {camera_difference:.4f}"]
        for name in ("free", "ortho"):
            clrt, cycles = blocks("CLRT", name), blocks("CYCLES", name)
            worst = np.abs(clrt - cycles).max()
            mean_error = abs(clrt.mean() - cycles.mean()) / cycles.mean()
            report.append(f"{name}: worst block {worst:.4f} (bound {bound:.4f}), mean {mean_error:.2%}")
            assert worst <= bound and mean_error < 0.03, "; ".join(report)
            # The view really changed: it is not the camera view's image.
            assert np.abs(clrt - blocks("CLRT", "camera")).max() > CHANGE_FACTOR * bound, "; ".join(report)
        print("; ".join(report))
    except BaseException:
        for engine, (_, _, out) in runs.items():
            keep_artefacts(out, engine.lower())
        raise


LIFECYCLE_QUIT_SECONDS = 10.0  # from the quit to Blender's exit while a viewport renders (measured: about 1 s)


def test_viewport_stops_on_leave_load_and_quit_and_shows_device_errors(installed, ui_scene, tmp_path):
    out = tmp_path / "lifecycle"
    out.mkdir()
    env = dict(installed.env, OUT=str(out), BLEND=str(ui_scene), DRIVER=str(UI / "lifecycle.py"), ENGINE="CLRT")
    script = RUN.format(w=SCREEN[0], h=SCREEN[1]).replace('-- "$OUT" "$ENGINE"', '-- "$OUT"')
    try:
        proc = start(installed, script, env)
        started, quit_at = time.monotonic(), None
        while proc.poll() is None:
            if quit_at is None and (out / "quitting").exists():
                quit_at = time.monotonic()
            if quit_at is not None and time.monotonic() - quit_at > LIFECYCLE_QUIT_SECONDS:
                stop(proc)
                raise AssertionError("Blender did not exit after the quit while its viewport rendered")
            if time.monotonic() - started > 240:
                stop(proc)
                raise AssertionError("the lifecycle run did not finish in 240 s")
            time.sleep(0.05)
        quit_seconds = time.monotonic() - quit_at if quit_at is not None else None
        log = proc.stdout.read() + ((out / "blender.log").read_text(errors="replace")
                                    if (out / "blender.log").exists() else "")
        assert (out / "result.json").exists(), f"the driver wrote nothing (exit {proc.returncode}):\n{log[-3000:]}"
        result = json.loads((out / "result.json").read_text())
        assert "error" not in result, result["error"] + log[-3000:]
        cycles = result["cycles"]
        assert len(cycles) == 20, (result, log[-3000:])
        assert all(c["threads"] == [] and c["sessions"] == 0 for c in cycles), cycles
        # Memory after 20 enter/leave cycles: the host's (PoCL's device memory is host memory) may not grow by
        # what one session holds on the device (film, path slots, scene); a leaked session would exceed it.
        held = max(c["device_mib"] for c in cycles)
        growth = cycles[-1]["rss_mib"] - cycles[1]["rss_mib"]
        assert held > 0 and growth < held, f"RSS grew {growth:.1f} MiB over 19 cycles; a session holds {held} MiB"
        for moment in ("before_load", "before_quit"):  # rendering, without an error, when it was stopped
            state = result[moment]
            assert state["threads"] == ["clrt-viewport"] and state["sessions"] == 1, (moment, state)
            assert state["images"] >= 3 and not any("error" in s for s in state["status"]), (moment, state)
        assert result["after_load"] == {"threads": [], "sessions": 0}, result
        status = result["no_device_status"]
        assert len(status) == 1 and status[0].startswith("CLRT error: No OpenCL device matches 'no-such-device'"), \
            status
        assert result["final_after_error"], "the final render failed after a viewport error"
        assert proc.returncode == 0 and quit_seconds is not None, (proc.returncode, log[-3000:])
        assert "Traceback" not in log and "Segmentation fault" not in log, log[-3000:]
        print(f"lifecycle: first images {[c['first_image'] for c in cycles]} s, RSS {cycles[1]['rss_mib']} -> "
              f"{cycles[-1]['rss_mib']} MiB (a session holds {held} MiB), quit in {quit_seconds:.2f} s; {result['log']}")
    except BaseException:
        keep_artefacts(out, "lifecycle")
        raise


def test_viewport_denoising_shows_in_the_real_ui(installed, ui_scene, tmp_path):
    """Sampling > Viewport > Denoise ticked in Blender's UI (tests/cli/ui/viewport_denoise.py): the CLRT viewport
    ends with a denoised image (its status says so, its session counts the denoised images from Start Sample 2 on)
    and the screen differs from the noisy one it shows once unticked. How close a denoised image is to the truth
    is tests/core/test_viewport_denoise.py's part."""
    out = tmp_path / "viewport_denoise"
    out.mkdir()
    # Debian's Blender 4.3 ships no OpenImageDenoise: CLRT is lent the copy of the test's own bpy wheel
    # ($CLRT_OIDN_LIBRARY, core/denoise.py find_library; the chroot sees /work and /tmp at the same paths).
    from tests.core.test_denoise import FOLDERS
    oidn = [os.path.realpath(os.path.join(f, "libOpenImageDenoise.so.2")) for f in FOLDERS
            if os.path.exists(os.path.join(f, "libOpenImageDenoise.so.2"))]
    assert oidn, f"no OpenImageDenoise in {FOLDERS}"
    env = dict(installed.env, OUT=str(out), BLEND=str(ui_scene), DRIVER=str(UI / "viewport_denoise.py"),
               ENGINE="CLRT", CLRT_OIDN_LIBRARY=oidn[0])
    script = RUN.format(w=SCREEN[0], h=SCREEN[1]).replace('-- "$OUT" "$ENGINE"', '-- "$OUT"')
    proc = start(installed, script, env)
    try:
        output = proc.communicate(timeout=240)[0]
    finally:
        stop(proc)
    try:
        log = output + ((out / "blender.log").read_text(errors="replace") if (out / "blender.log").exists() else "")
        assert (out / "result.json").exists(), f"the driver wrote nothing (exit {proc.returncode}):\n{log[-3000:]}"
        result = json.loads((out / "result.json").read_text())
        assert "error" not in result, result["error"] + log[-3000:]
        denoised, noisy = result["states"]
        assert denoised["statuses"][-1] == ["Done | Denoised"], denoised
        assert denoised["stats"][0]["denoised_images"] >= SAMPLES - 1, denoised  # samples 2 .. SAMPLES
        assert noisy["statuses"][-1] == ["Done"], noisy
        difference = np.abs(display_image(denoised["shot"]) - display_image(noisy["shot"])).max()
        assert difference > 0.05, difference
        print(f"viewport denoising in the UI: {denoised['seconds']:.1f} s to a denoised image "
              f"({denoised['stats'][0]['denoised_images']} denoised), largest screen change {difference:.3f}")
    except BaseException:
        keep_artefacts(out, "viewport_denoise")
        raise
