"""The extension zip installed into a real Blender (Debian's 4.3) and used from the command line."""

import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.blender import compare

pytestmark = pytest.mark.cli
ROOT = Path(__file__).resolve().parents[2]
SIZE = ("64", "48")
SAMPLES = 64
LEAK_BOUND_KB = 12 * 1024


def read_image(path):
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    assert pixels is not None and pixels.size, f"cannot read {path}: {buf.geterror()}"
    return {"Combined": np.asarray(pixels, np.float32)}


def make_scene(installed, path, *flags):
    installed.run("-b", "--factory-startup", "--python-exit-code", "1", "--python",
                  ROOT / "scripts" / "make_demo_blend.py", "--", path, "--room", "--size", *SIZE, *flags)
    return path


SETUP = """
import bpy
s = bpy.context.scene
s.world.node_tree.nodes['Background'].inputs['Strength'].default_value = 0.0  # CLRT doesn't sample the world yet
s.render.image_settings.file_format = 'OPEN_EXR'
s.render.image_settings.color_depth = '32'
s.cycles.samples = {samples}; s.cycles.seed = {seed}; s.cycles.use_denoising = False
s.cycles.max_bounces = s.cycles.diffuse_bounces = 4
s.cycles.sample_clamp_indirect = 0.0; s.cycles.light_sampling_threshold = 0.0
s.cycles.use_adaptive_sampling = False; s.cycles.device = 'CPU'
s.clrt.samples = {samples}; s.clrt.seed = {seed}; s.clrt.max_bounces = 4; s.clrt.sample_clamp_indirect = 0.0
bpy.ops.wm.save_as_mainfile(filepath=r'{out}')
"""


def configured(installed, blend, tmp_path, seed):
    out = tmp_path / f"{blend.stem}_seed{seed}.blend"
    installed.script(blend, SETUP.format(samples=SAMPLES, seed=seed, out=out))
    return out


def render(installed, blend, engine, out_dir, *frames, extra=(), env=None, check=True):
    pattern = out_dir / f"{engine.lower()}_####"
    args = ["-b", blend, "-E", engine, "-o", pattern, *frames, *extra]
    return installed.run(*args, env=env, check=check)


def test_extension_installs_and_renders_a_frame_like_cycles(installed, tmp_path):
    blend = make_scene(installed, tmp_path / "room.blend")
    images = {}
    for seed in (1, 2):
        conf = configured(installed, blend, tmp_path, seed)
        for engine in ("CLRT", "CYCLES"):
            out_dir = tmp_path / f"{engine}_{seed}"
            _, log = render(installed, conf, engine, out_dir, "-f", "1")
            files = sorted(out_dir.glob("*.exr"))
            assert [f.name for f in files] == [f"{engine.lower()}_0001.exr"], log[-2000:]
            images[engine, seed] = read_image(files[0])
            if engine == "CLRT":  # the bundled pyopencl found the chroot's PoCL through its ICD loader
                assert f"CLRT: {SAMPLES} samples of {SIZE[0]}x{SIZE[1]} on " in log, log[-2000:]
                # build_extension bundled the compiled BVH builder's wheel for this platform (built here)
                assert "mesh BVHs built by the compiled builder" in log, log[-2000:]
    compare.compare(images["CLRT", 1], images["CLRT", 2], images["CYCLES", 1], images["CYCLES", 2],
                    "CLI frame (Blender 4.3, PoCL)")


def test_animation_writes_three_different_correct_frames(installed, tmp_path):
    blend = make_scene(installed, tmp_path / "anim.blend", "--animated")
    frames = {}
    for seed in (1, 2):
        conf = configured(installed, blend, tmp_path, seed)
        for engine in ("CLRT", "CYCLES"):
            out_dir = tmp_path / f"{engine}_{seed}"
            _, log = render(installed, conf, engine, out_dir, "-a")
            files = sorted(out_dir.glob("*.exr"))
            assert [f.name for f in files] == [f"{engine.lower()}_{i:04d}.exr" for i in (1, 2, 3)], log[-2000:]
            frames[engine, seed] = [read_image(f) for f in files]
    clrt = frames["CLRT", 1]
    for i in range(3):
        compare.compare(clrt[i], frames["CLRT", 2][i], frames["CYCLES", 1][i], frames["CYCLES", 2][i],
                        f"CLI animation frame {i + 1}")
    noise = np.abs(clrt[0]["Combined"] - frames["CLRT", 2][0]["Combined"]).mean()
    for a, b in ((0, 1), (1, 2), (0, 2)):
        change = np.abs(clrt[a]["Combined"] - clrt[b]["Combined"]).mean()
        assert change > 3 * noise, f"frames {a + 1} and {b + 1} barely differ ({change} vs noise {noise})"


def test_failing_render_exits_nonzero_with_the_error_in_the_log(installed, tmp_path):
    blend = make_scene(installed, tmp_path / "room.blend")
    rc, log = render(installed, blend, "CLRT", tmp_path / "out", "-f", "1", env={"CLRT_DEVICE": "no-such-device"},
                     check=False)
    assert rc != 0, log[-3000:]
    assert "No OpenCL device matches 'no-such-device'" in log, log[-3000:]
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir()), "a failed frame wrote a file"


def test_device_from_the_command_line(installed, tmp_path):
    blend = make_scene(installed, tmp_path / "room.blend")
    rc, log = render(installed, blend, "CLRT", tmp_path / "bad", "-f", "1", extra=("--", "--clrt-device", "nope"),
                     check=False)
    assert rc != 0 and "No OpenCL device matches 'nope'" in log, log[-3000:]
    _, log = render(installed, blend, "CLRT", tmp_path / "good", "-f", "1", extra=("--", "--clrt-device", "0"))
    assert len(list((tmp_path / "good").glob("*.png"))) == 1, log[-2000:]


LONG_ANIMATION = """
import bpy
s = bpy.context.scene
s.frame_start, s.frame_end = 1, {frames}
s.render.resolution_x, s.render.resolution_y = 32, 32
s.render.image_settings.file_format = 'PNG'
s.clrt.samples = 1; s.clrt.max_bounces = 1
bpy.ops.wm.save_as_mainfile(filepath=r'{out}')
"""

RSS_PROBE = """
import bpy
def _clrt_rss(*_):
    with open('/proc/self/status') as f:
        kb = next(int(line.split()[1]) for line in f if line.startswith('VmRSS:'))
    print('CLRT-RSS-KB', bpy.context.scene.frame_current, kb, flush=True)
bpy.app.handlers.render_post.append(_clrt_rss)
"""
FRAMES = 200


def test_long_animation_keeps_memory_flat_and_compiles_once(installed, tmp_path):
    """200 frames (32x32, 1 sample) with `-a`: every frame is written, the kernels are built once (from the
    compiler or the disk cache) and reused from memory for every later frame, on one OpenCL context, and the
    process's resident memory stays flat: after the first 20 frames (allocator and driver warm-up) it grows by
    less than LEAK_BOUND_KB over the remaining 180 frames (a leak of one frame's film and path-slot buffers alone,
    220 KiB at 32x32, would add 39 MiB)."""
    blend = make_scene(installed, tmp_path / "anim.blend", "--animated")  # the cube and camera move every frame
    long = tmp_path / "long.blend"
    installed.script(blend, LONG_ANIMATION.format(frames=FRAMES, out=long))
    out_dir = tmp_path / "frames"
    _, log = installed.run("-b", long, "--python-expr", RSS_PROBE, "-E", "CLRT", "-o", out_dir / "f_####", "-a",
                           timeout=600)
    files = sorted(out_dir.glob("*.png"))
    assert len(files) == FRAMES, log[-3000:]
    engine_lines = [line for line in log.splitlines() if line.startswith("CLRT: 1 samples of 32x32")]
    assert len(engine_lines) == FRAMES, log[-3000:]
    built = [line for line in engine_lines if "kernels from memory" not in line]
    assert len(built) <= 1, built[:3]
    rss = {int(f): int(kb) for _, f, kb in (line.split() for line in log.splitlines()
                                           if line.startswith("CLRT-RSS-KB"))}
    assert len(rss) == FRAMES, log[-3000:]
    growth = rss[FRAMES] - rss[20]
    print(f"RSS frame 1 {rss[1]} KiB, frame 20 {rss[20]} KiB, frame {FRAMES} {rss[FRAMES]} KiB "
          f"(growth over the last {FRAMES - 20} frames {growth} KiB)")
    assert growth < LEAK_BOUND_KB, f"RSS grew {growth} KiB from frame 20 to frame {FRAMES}"


def test_no_opencl_platform_fails_the_frame_with_the_install_hint(installed, tmp_path):
    """The bundled pyopencl's ICD loader pointed at a missing vendor directory: no OpenCL at all. The frame fails
    with what to install, Blender exits 1 (not a crash signal) and writes no image."""
    blend = make_scene(installed, tmp_path / "room.blend")
    # Left missing: the loader may fall back to its default vendors for an empty directory, not a missing one.
    empty = tmp_path / "no-vendors"
    rc, log = render(installed, blend, "CLRT", tmp_path / "out", "-f", "1", env={"OCL_ICD_VENDORS": str(empty)},
                     check=False)
    assert rc == 1, (rc, log[-3000:])
    assert "No OpenCL platform found" in log and "pocl-opencl-icd" in log, log[-3000:]
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_kernel_build_failure_shows_the_compiler_log_once(installed, tmp_path):
    broken = tmp_path / "kernels"
    shutil.copytree(ROOT / "addon" / "kernels", broken)
    with open(broken / "clrt.cl", "a") as f:
        f.write("\n__kernel void clrt_broken_on_purpose(__global float *x) { x[0] = undefined_name_42; }\n")
    blend = make_scene(installed, tmp_path / "room.blend")
    rc, log = render(installed, blend, "CLRT", tmp_path / "out", "-f", "1", check=False,
                     env={"CLRT_KERNEL_DIR": str(broken), "CLRT_CACHE_DIR": str(tmp_path / "cache")})
    assert rc == 1, (rc, log[-3000:])
    assert "OpenCL kernel build failed on" in log, log[-3000:]
    errors = [line for line in log.splitlines() if "undefined_name_42" in line and "error" in line]
    assert len(errors) == 1, log[-3000:]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupting_an_animation_stops_blender_and_keeps_the_written_frames(installed, tmp_path, sig):
    """Ctrl-C (SIGINT) or closing Blender / a farm manager's stop (SIGTERM) during `-a` ends the render: Blender
    exits inside the frame it was rendering instead of rendering on or hanging (no process is left behind: the
    sampling thread is a daemon of Blender's process), and the frames finished before stay on disk, whole. The
    signal comes once Blender's status line shows the third frame's first sample done (not after a sleep)."""
    blend = make_scene(installed, tmp_path / "anim.blend", "--animated")
    long = tmp_path / "long.blend"
    installed.script(blend, LONG_ANIMATION.format(frames=1000, out=long).replace(
        "s.clrt.samples = 1", "s.clrt.samples = 2000"))
    out_dir = tmp_path / "frames"
    proc = subprocess.Popen([installed.binary, "-b", long, "-E", "CLRT", "-o", out_dir / "f_####", "-a"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=installed.env)
    progress = re.compile(r"^Fra:(\d+) .*\| Sample (\d+)/(\d+)")  # Blender's status line of each poll
    lines = []
    try:
        for line in proc.stdout:  # until the third frame has finished a sample: two written, one under way
            lines.append(line)
            m = progress.match(line)
            if m and int(m.group(1)) == 3 and int(m.group(2)) >= 1:
                break
        proc.send_signal(sig)
        rest, _ = proc.communicate(timeout=60)  # a guard against a hang, not a measure of speed
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    log = "".join(lines) + rest
    after = [tuple(int(g) for g in m.groups()) for m in map(progress.match, rest.splitlines()) if m]
    print(f"Blender exited {proc.returncode} after {sig.name}; {len(after)} status lines after it, last {after[-1:]}")
    # It stopped inside the third frame: no later frame started and the third did not run to its 2000 samples.
    assert all(frame == 3 and done < total for frame, done, total in after), log[-3000:]
    assert "Fra:4 " not in rest, log[-3000:]
    files = sorted(out_dir.glob("*.png"))
    assert 2 <= len(files) <= 3, log[-3000:]
    for f in files[:2]:
        assert read_image(f)["Combined"].mean() > 0.01


SIGINT_TRIES = 6


def test_ctrl_c_while_the_kernels_build_ends_blender_without_an_abort(installed, tmp_path):
    """Ctrl-C (SIGINT) while the kernels build (each try with an empty kernel cache, so the driver is compiling):
    Blender ends without a crash signal and without "terminate called without an active exception". Before
    core/background.py (the process waits at exit for OpenCL work under way) it aborted with rc -6 in 3 of 8 tries
    (issue 32); if it still did, all SIGINT_TRIES tries would pass with probability (5/8)^6 = 6%. The signal comes
    once Blender's status line says the driver is compiling them ("Compiling kernels for <device>: N s"; not after
    a sleep)."""
    blend = make_scene(installed, tmp_path / "room.blend")
    for attempt in range(SIGINT_TRIES):
        env = dict(installed.env, CLRT_CACHE_DIR=str(tmp_path / f"cache_{attempt}"))
        proc = subprocess.Popen([installed.binary, "-b", blend, "-E", "CLRT", "-o", tmp_path / f"out_{attempt}_####",
                                 "-f", "1"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        lines = []
        try:
            for line in proc.stdout:
                lines.append(line)
                if "Compiling kernels for" in line:  # the status line while the driver compiles
                    break
            proc.send_signal(signal.SIGINT)
            rest, _ = proc.communicate(timeout=300)  # a guard against a hang: the build finishes, then Blender exits
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        log = "".join(lines) + rest
        print(f"try {attempt}: Blender exited {proc.returncode} after SIGINT during the kernel build")
        assert any("Compiling kernels for" in line for line in lines), log[-3000:]
        assert proc.returncode >= 0, (attempt, proc.returncode, log[-3000:])
        assert "terminate called" not in log, (attempt, log[-3000:])
