"""scripts/clrt_farm.py with a real Blender (Debian's 4.3) on loopback: a Dask scheduler and two workers render
frames (both get work, a rerun skips what is done, a worker killed mid-frame has its frame finished by the other),
one frame's samples in 4 parts merge into the 1-part render, a stopped part is refused, and the Open Job
Description template passes `openjd check`. Every process a test starts is stopped by it (the workers' Blenders
die with their worker: clrt_farm's PR_SET_PDEATHSIG, checked)."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.cli.conftest import _unavailable

pytestmark = pytest.mark.cli
ROOT = Path(__file__).resolve().parents[2]
FARM = ROOT / "scripts" / "clrt_farm.py"
SIZE = ("32", "24")
SAMPLES = 8
# Merged float64 sums of 4 float32 part sums against the 1-part film's float32 sums: float32 rounding of the sums.
# Measured (PoCL, 32x24, 8 samples), max |difference| / max |channel|: R 3.5e-8, G 7.9e-8, B 5.0e-8, A 0, albedo
# 8.2e-8, Depth 1.1e-7, Normal and Position 1.2e-7; allowed 1e-6 (about 8 float32 ulps of the largest value). A
# part that rendered the wrong samples differs by the noise (~0.3).
ROUNDING = 1e-6
TIMEOUT = 240  # seconds for one farm command (a guard against a hang, not a measure of speed)

SETUP = """
import bpy, sys
s = bpy.context.scene
s.render.image_settings.file_format = 'OPEN_EXR'
s.render.image_settings.color_depth = '32'
s.clrt.samples = {samples}; s.clrt.max_bounces = 2; s.clrt.time_limit = {time_limit}
bpy.ops.wm.save_as_mainfile(filepath=r'{out}')
"""


def need(module):
    try:
        __import__(module)
    except ImportError as exc:
        _unavailable(f"{module} is not installed (requirements.txt): {exc}")


def read_exr(path):
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    assert pixels is not None and pixels.size, f"cannot read {path}: {buf.geterror()}"
    return dict(zip(buf.spec().channelnames, np.moveaxis(np.asarray(pixels, np.float32), -1, 0)))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Processes:
    """Processes a test started, each logging to a file; all stopped (SIGTERM, then SIGKILL) at the end."""

    def __init__(self, tmp, env):
        self.tmp, self.env, self.procs = tmp, env, {}

    def start(self, name, *args):
        log = self.tmp / f"{name}.log"
        f = open(log, "w")
        proc = subprocess.Popen([sys.executable, str(FARM), *map(str, args)], stdout=f, stderr=subprocess.STDOUT,
                                env=self.env, cwd=ROOT)
        self.procs[name] = (proc, log, f)
        return proc

    def log(self, name):
        return self.procs[name][1].read_text()

    def wait_for(self, name, text, timeout=60):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.log(name):
                return
            if self.procs[name][0].poll() is not None:
                break
            time.sleep(0.1)
        raise AssertionError(f"{name} did not print {text!r}:\n{self.log(name)[-3000:]}")

    def stop(self, name, sig=signal.SIGTERM):
        proc, _, f = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(sig)
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        f.close()

    def stop_all(self):
        for name in list(self.procs):
            self.stop(name)


@pytest.fixture(scope="module")
def farm_env(installed):
    need("distributed")
    return dict(installed.env, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))


@pytest.fixture(scope="module")
def scenes(installed, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("farm_scenes")
    room = tmp / "room.blend"
    installed.run("-b", "--factory-startup", "--python-exit-code", "1", "--python", ROOT / "scripts" /
                  "make_demo_blend.py", "--", room, "--room", "--size", *SIZE, "--animated")  # frames 1-3 differ
    out = {}
    for name, samples, limit in (("tiny", SAMPLES, 0.0), ("slow", 3000, 0.0), ("stopped", 200000, 0.5)):
        out[name] = tmp / f"{name}.blend"
        installed.script(room, SETUP.format(samples=samples, time_limit=limit, out=out[name]))
    return out


@pytest.fixture(scope="module")
def cluster(installed, farm_env, tmp_path_factory):
    """A scheduler and two workers on 127.0.0.1: (scheduler address, Processes, worker names)."""
    procs = Processes(tmp_path_factory.mktemp("farm_logs"), farm_env)
    address = f"tcp://127.0.0.1:{free_port()}"
    try:
        procs.start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1])
        procs.wait_for("scheduler", "scheduler at")
        for name in ("w1", "w2"):
            procs.start(name, "worker", address, "--name", name, "--host", "127.0.0.1",
                        "--blender", installed.binary)
        for name in ("w1", "w2"):
            procs.wait_for(name, "joined")
        yield address, procs
    finally:
        procs.stop_all()


def farm(env, *args, timeout=TIMEOUT):
    proc = subprocess.run([sys.executable, str(FARM), *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=timeout)
    return proc.returncode, proc.stdout + proc.stderr


def test_two_frames_on_two_workers_and_a_rerun_skips_them(cluster, scenes, farm_env, tmp_path):
    address, _ = cluster
    out = tmp_path / "frames"
    rc, log = farm(farm_env, "render", scenes["tiny"], "--scheduler", address, "--frames", "1-2", "--out", out)
    assert rc == 0, log
    files = sorted(p.name for p in out.iterdir())
    assert files == ["frame_0001.exr", "frame_0002.exr"], (files, log)
    done = [line for line in log.splitlines() if " done on " in line]
    workers = {line.split(" done on ")[1].split()[0] for line in done}
    assert len(done) == 2 and workers == {"w1", "w2"}, log  # a log line per frame, naming its worker
    frames = [read_exr(out / f) for f in files]
    assert frames[0]["R"].mean() > 0.01 and np.abs(frames[0]["R"] - frames[1]["R"]).mean() > 0.01
    stamps = [(out / f).stat().st_mtime_ns for f in files]
    rc, log = farm(farm_env, "render", scenes["tiny"], "--scheduler", address, "--frames", "1-3", "--out", out)
    assert rc == 0, log
    assert "frame 1 skipped" in log and "frame 2 skipped" in log and "2 skipped, 1 rendered, 0 failed" in log, log
    assert [(out / f).stat().st_mtime_ns for f in files] == stamps
    assert (out / "frame_0003.exr").exists() and not (out / ".clrt-partial").exists()


def test_split_samples_merge_equals_the_one_part_render(cluster, scenes, farm_env, installed, tmp_path):
    address, _ = cluster
    merged = {}
    for k in (4, 1):
        out = tmp_path / f"split{k}"
        rc, log = farm(farm_env, "render", scenes["tiny"], "--scheduler", address, "--frame", "2",
                       "--split-samples", k, "--out", out)
        assert rc == 0, log
        assert f"{k} parts merged" in log and log.count(" done on ") == k, log
        merged[k] = read_exr(out / "frame_0002.exr")
    # The plain render of the frame (Blender's own EXR writer) is the 1-part merge, bit for bit.
    installed.run("-b", scenes["tiny"], "-E", "CLRT", "-o", tmp_path / "plain" / "f_####", "-f", "2")
    plain = read_exr(tmp_path / "plain" / "f_0002.exr")
    assert sorted(plain) == ["A", "B", "G", "R"]
    for c in "RGBA":
        np.testing.assert_array_equal(merged[1][c], plain[c], err_msg=c)
    # the passes the view layer asks for (here Combined alone), as Blender's own EXR holds them
    assert sorted(merged[4]) == sorted(merged[1]) == sorted(plain)
    worst = {}
    for name, ref in merged[1].items():
        ref = np.where(ref >= 1e9, 0, ref).astype(np.float64)  # Depth's background (1e10) where nothing was hit
        got = np.where(merged[4][name] >= 1e9, 0, merged[4][name]).astype(np.float64)
        scale = max(np.abs(ref).max(), 1e-30)
        worst[name] = np.abs(got - ref).max() / scale
        assert worst[name] <= ROUNDING, (name, worst[name])
    print("4 parts vs 1, max |difference| / max |channel|:", {k: f"{v:.2g}" for k, v in worst.items()})


def test_a_stopped_part_is_refused(scenes, farm_env, installed, tmp_path):
    """A part stopped by its time limit (as by Esc or a signal) writes its sums marked incomplete; the merge refuses
    it and writes nothing."""
    part = tmp_path / "p0.npz"
    _, log = installed.run("-b", scenes["stopped"], "-E", "CLRT", "-o", tmp_path / "img_####", "-f", "1", "--",
                           "--clrt-samples", "0:100000", "--clrt-sums", part)
    assert "(INCOMPLETE) written to" in log, log[-2000:]
    rc, log = farm(farm_env, "merge", part, "--out", tmp_path / "merged.exr")
    assert rc == 1 and "merge refused" in log and "is incomplete" in log and "the render was stopped" in log, log
    assert not (tmp_path / "merged.exr").exists()
    rc, log = installed.run("-b", scenes["tiny"], "-E", "CLRT", "-o", tmp_path / "bad_####", "-f", "1", "--",
                            "--clrt-samples", "5", check=False)
    assert rc != 0 and "--clrt-samples takes START:COUNT or PART/PARTS" in log, log[-2000:]


def test_openjd_templates_pass_check_and_run(scenes, farm_env, installed, tmp_path):
    """`openjd check` of both templates; `openjd run` of two frames, and of one frame in 2 sample parts and its
    merge (the Merge step with its dependency), which equals the plain frame within float32 rounding."""
    need("openjd.cli")
    out = tmp_path / "out"
    for split in (0, 2):
        rc, text = farm(farm_env, "openjd", scenes["tiny"], "--frames", "1-250", "--split-samples", split,
                        "--out", out / f"split{split}", "--template-dir", tmp_path)
        assert rc == 0, text
        template = json.loads(text)
        assert template["specificationVersion"] == "jobtemplate-2023-09"
        assert [s["name"] for s in template["steps"]] == (["Render", "Merge"] if split else ["Render"])
        if split:
            assert template["steps"][1]["dependencies"] == [{"dependsOn": "Render"}]
        path = tmp_path / f"job{split}.json"
        path.write_text(text)
        proc = subprocess.run([sys.executable, "-m", "openjd", "check", str(path)], capture_output=True,
                              text=True, env=farm_env, timeout=60)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        # The scene lies outside the template's folder: no default (OpenJD refuses those), the run passes it.
        assert "default" not in template["parameterDefinitions"][0]
        step = ["--step", "Merge", "--run-dependencies"] if split else ["--step", "Render"]
        proc = subprocess.run([sys.executable, "-m", "openjd", "run", str(path), *step,
                               "-p", f"BlendFile={scenes['tiny']}", "-p", f"Blender={installed.binary}",
                               "-p", f"Frames={'1' if split else '1-2'}"],
                              capture_output=True, text=True, env=farm_env, timeout=TIMEOUT)
        log = proc.stdout + proc.stderr
        assert proc.returncode == 0 and "All actions completed successfully" in log, log[-4000:]
    assert sorted(p.name for p in (out / "split0").glob("*.exr")) == ["frame_0001.exr", "frame_0002.exr"]
    plain, merged = read_exr(out / "split0" / "frame_0001.exr"), read_exr(out / "split2" / "frame_0001.exr")
    for c in "RGBA":
        assert np.abs(merged[c] - plain[c]).max() <= ROUNDING * max(np.abs(plain[c]).max(), 1e-30), c


def test_a_worker_killed_mid_frame_has_its_frame_finished_by_the_other(cluster, scenes, farm_env, tmp_path):
    """Last in this module: it leaves the cluster one worker."""
    address, procs = cluster
    out = tmp_path / "killed"
    client = subprocess.Popen([sys.executable, str(FARM), "render", str(scenes["slow"]), "--scheduler", address,
                               "--frames", "1", "--out", str(out)], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, env=farm_env, cwd=ROOT)
    try:
        deadline, victim = time.monotonic() + 60, None
        while victim is None and time.monotonic() < deadline:  # the frame's folder names the worker rendering it
            staged = list((out / ".clrt-partial").glob("frame_0001-*")) if (out / ".clrt-partial").exists() else []
            if staged:
                victim = staged[0].name.split("-")[1]
            time.sleep(0.05)
        assert victim in ("w1", "w2"), "the frame did not start"
        time.sleep(1.0)  # Blender is up and rendering
        mine = f"{out / '.clrt-partial'}/frame_0001-{victim}-"
        assert rendering_into(mine), "the killed worker's Blender was not found"
        procs.stop(victim, signal.SIGKILL)
        # Its Blender dies with it (PR_SET_PDEATHSIG; without it, the closed log pipe ends it at its next status
        # line, as measured), long before the frame (about 6 s) would have finished.
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and rendering_into(mine):
            time.sleep(0.1)
        assert not rendering_into(mine), rendering_into(mine)
        log, _ = client.communicate(timeout=TIMEOUT)
    finally:
        if client.poll() is None:
            client.kill()
            client.wait()
    other = ({"w1", "w2"} - {victim}).pop()
    assert client.returncode == 0, log
    assert f"frame 1 done on {other} " in log, (victim, log)
    assert (out / "frame_0001.exr").exists() and read_exr(out / "frame_0001.exr")["R"].mean() > 0.01
    assert not rendering_into(out), rendering_into(out)


def rendering_into(folder):
    """Command lines of the processes that name `folder` (a path or its start: a Blender writing a frame there)."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if str(folder) in cmd and "blender" in cmd and proc.name != str(os.getpid()):
            found.append(cmd)
    return found
