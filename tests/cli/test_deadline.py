"""scripts/deadline: CLRT on AWS Deadline Cloud's Blender adaptor (deadline-cloud-for-blender 0.6.9), run on this
machine with the adaptor's daemon mode under `openjd run` of the adaptor's own job template (nothing talks to a
service: the adaptor's telemetry is opted out and checked to be). Blender is Debian's 4.3 with the extension
installed (tests/cli/conftest.py)."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.cli.conftest import _unavailable

pytestmark = pytest.mark.cli
ROOT = Path(__file__).resolve().parents[2]
OVERLAY = ROOT / "scripts" / "deadline"  # the package `pip install scripts/deadline` installs
SIZE = ("32", "24")
TIMEOUT = 240  # seconds for one `openjd run` (a guard against a hang; measured about 14 s for two frames)
# 256 samples: a frame takes about 1.5 s on PoCL, so CLRT prints several status lines (one each 50 ms poll,
# core/session.py POLL_SECONDS) before it ends; at 16 samples the second frame (BVH and kernels reused) finished
# between two polls and only the stock 100 % came.
SETUP = """
import bpy
s = bpy.context.scene
s.clrt.samples = 256; s.clrt.max_bounces = 2
bpy.ops.wm.save_as_mainfile(filepath=r'{out}')
"""
# A CLRT status line as Blender 4.3 prints it in the background (copied from a render of the demo scene).
STATUS = ("Fra:1 Mem:10.87M (Peak 11.14M) | Time:00:02.71 | Sample 3/64 | 0.2 s | cpu-skylake-avx512-AMD EPYC | "
          "984 triangles in 4 instances (984 instanced) | device memory 11.8 MiB (191 B/triangle, 144 B/instance)")


def overlay():
    try:
        import deadline.blender_adaptor  # noqa: F401
    except ImportError as exc:
        _unavailable(f"deadline-cloud-for-blender is not installed (requirements.txt): {exc}")
    if str(OVERLAY) not in sys.path:
        sys.path.insert(0, str(OVERLAY))
    from deadline import clrt_blender_adaptor
    return clrt_blender_adaptor


def test_the_progress_pattern_reads_clrt_status_lines_the_stock_ones_do_not():
    """The stock adaptor's patterns (Cycles, EEVEE) miss CLRT's line (the issue); the overlay's reads it, tiles
    counted (a tile renders all its samples before the next starts)."""
    overlay()
    from deadline.blender_adaptor.BlenderAdaptor.adaptor import BlenderAdaptor
    from deadline.clrt_blender_adaptor.adaptor import CLRT_PROGRESS, ClrtBlenderAdaptor, tile_progress

    stock = BlenderAdaptor({"render_engine": "cycles"})._get_regex_callbacks()
    assert any("Sample" in p.pattern for c in stock for p in c.regex_list)  # the Cycles pattern is among them
    assert not any(p.search(STATUS) for c in stock for p in c.regex_list)
    assert tile_progress(CLRT_PROGRESS.search(STATUS)) == 100 * 3 / 64
    tiled = STATUS.replace("| Sample 3/64", "| Tile 2/4 | Sample 32/64")
    assert tile_progress(CLRT_PROGRESS.search(tiled)) == 100 * (64 + 32) / (4 * 64)
    assert CLRT_PROGRESS.search("Fra:1 Mem:10.87M | Time:00:00.01 | Building BVH") is None
    ours = ClrtBlenderAdaptor({"render_engine": "clrt"})._get_regex_callbacks()
    assert [p.pattern for c in ours for p in c.regex_list].count(CLRT_PROGRESS.pattern) == 1


def test_the_init_data_schema_accepts_clrt_where_the_stock_one_refuses_it():
    overlay()
    import jsonschema
    from deadline.blender_adaptor.BlenderAdaptor import adaptor as stock
    from deadline.clrt_blender_adaptor.adaptor import _ValidatorsAcceptingClrt
    from openjd.adaptor_runtime.adaptors import AdaptorDataValidators
    schemas = os.path.join(os.path.dirname(stock.__file__), "schemas")
    data = {"scene_file": "/x.blend", "render_engine": "clrt", "gpu_device": "NONE"}
    with pytest.raises(jsonschema.ValidationError, match="'clrt' is not one of"):  # the error
        AdaptorDataValidators.for_adaptor(schemas).init_data.validate(data)
    _ValidatorsAcceptingClrt.for_adaptor(schemas).init_data.validate(data)
    assert stock.AdaptorDataValidators is _ValidatorsAcceptingClrt  # what the stock on_start and on_run call
    with pytest.raises(jsonschema.ValidationError):
        _ValidatorsAcceptingClrt.for_adaptor(schemas).init_data.validate(dict(data, render_engine="luxcore"))


def test_the_template_is_the_adaptors_own_with_clrt():
    overlay()
    import yaml
    from deadline.clrt_blender_adaptor import job_template
    with open(job_template.stock_template_path(), encoding="utf-8") as f:
        stock = yaml.safe_load(f)
    ours = job_template.clrt_template()
    text = yaml.safe_dump(ours)
    assert text.count("command: clrt-blender-openjd") == 3 and "command: blender-openjd" not in text
    params = {p["name"]: p for p in ours["parameterDefinitions"]}
    assert params["RenderEngine"]["allowedValues"] == ["eevee", "workbench", "cycles", "clrt"]
    # Undo the three changes: what is left is the stock template.
    params["RenderEngine"]["allowedValues"].remove("clrt")
    params["GPUDevice"]["description"] = params["GPUDevice"]["description"].replace(job_template.GPU_DEVICE_NOTE, "")
    undone = json.dumps(ours).replace('"command": "clrt-blender-openjd"', '"command": "blender-openjd"')
    assert json.loads(undone) == stock


def test_gpu_device_to_clrt_device():
    overlay()
    from deadline.clrt_blender_adaptor.engines import clrt_device_spec
    assert clrt_device_spec("NONE") is None and clrt_device_spec("") is None and clrt_device_spec(None) is None
    assert clrt_device_spec("OPTIX") == clrt_device_spec("CUDA") == "NVIDIA CUDA"
    assert clrt_device_spec("HIP") == "AMD Accelerated Parallel Processing"  # not "amd": PoCL's AMD CPU matches
    assert clrt_device_spec(" 0,1 ") == "0,1" and clrt_device_spec("all") == "all"


@pytest.fixture(scope="module")
def job(installed, tmp_path_factory):
    """(scene, the overlay's template, the stock template, env with the `clrt-blender-openjd` command on PATH)."""
    pkg = overlay()
    try:
        import openjd.cli  # noqa: F401
    except ImportError as exc:
        _unavailable(f"openjd-cli is not installed (requirements.txt): {exc}")
    tmp = tmp_path_factory.mktemp("deadline")
    room, scene = tmp / "room.blend", tmp / "scene.blend"
    installed.run("-b", "--factory-startup", "--python-exit-code", "1", "--python", ROOT / "scripts" /
                  "make_demo_blend.py", "--", room, "--room", "--size", *SIZE, "--animated")  # frames 1, 2 differ
    installed.script(room, SETUP.format(out=scene))
    # What `pip install scripts/deadline` puts on PATH, without installing into the shared venv.
    bin_dir = tmp / "bin"
    bin_dir.mkdir()
    command = bin_dir / "clrt-blender-openjd"
    command.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m deadline.clrt_blender_adaptor "$@"\n')
    command.chmod(0o755)
    env = dict(installed.env, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
               PYTHONPATH=os.pathsep.join(filter(None, [str(OVERLAY), os.environ.get("PYTHONPATH")])),
               BLENDER_EXECUTABLE=installed.binary, DEADLINE_CLOUD_TELEMETRY_OPT_OUT="true")
    template = tmp / "clrt_blender_template.yaml"
    proc = subprocess.run([str(command), "template"], capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    template.write_text(proc.stdout)
    from deadline.clrt_blender_adaptor.job_template import stock_template_path
    return scene, template, Path(stock_template_path()), env


def openjd_run(env, template, scene, out, *params):
    proc = subprocess.run([sys.executable, "-m", "openjd", "run", str(template), "--step", "RenderBlender",
                           "-p", f"BlenderFile={scene}", "-p", f"OutputDir={out}", "-p", "RenderEngine=clrt",
                           *[a for p in params for a in ("-p", p)]],
                          capture_output=True, text=True, env=env, timeout=TIMEOUT)
    return proc.returncode, proc.stdout + proc.stderr


def read_png(path):
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    assert pixels is not None and pixels.size, f"cannot read {path}: {buf.geterror()}"
    return np.asarray(pixels, np.float32)


def test_the_stock_template_refuses_clrt(job, tmp_path):
    scene, _, stock, env = job
    rc, log = openjd_run(env, stock, scene, tmp_path / "out", "Frames=1")
    assert rc != 0 and "Parameter RenderEngine value (clrt) not in allowedValues" in log, log[-3000:]
    assert not (tmp_path / "out").exists()


def test_daemon_renders_two_clrt_frames_reusing_the_bvh(job, tmp_path):
    """The template's RenderBlender step: `clrt-blender-openjd daemon start` opens the scene in one Blender, a
    `daemon run` per frame renders it there, `daemon stop` quits it."""
    scene, template, _, env = job
    subprocess.run([sys.executable, "-m", "openjd", "check", str(template)], check=True, capture_output=True,
                   env=env, timeout=60)
    out = tmp_path / "out"
    rc, log = openjd_run(env, template, scene, out, "Frames=1-2")
    assert rc == 0 and "All actions completed successfully" in log, log[-4000:]
    assert "Deadline Cloud telemetry is not enabled" in log and "telemetry is enabled" not in log, log[-4000:]
    assert log.count("BlenderClient: Blender Version") == 1 and log.count("Read blend:") == 1, log[-4000:]
    # One Blender, two tasks: the second renders with the first one's mesh BVHs and compiled kernels.
    renders = re.findall(r"CLRT: \d+ samples .* BVH (built|reused) \((\d+) mesh BVHs built.*?kernels from ([a-z ]+),",
                         log)
    assert len(renders) == 2, log[-4000:]
    assert renders[0][0] == "built" and int(renders[0][1]) > 0, renders
    assert renders[1] == ("reused", "0", "memory"), renders
    # CLRT's status lines moved each task's progress (values strictly between 0 and 100 come only from them;
    # the stock callbacks say 0 at the start and 100 at a frame's end), rising within a task.
    tasks = log.split("--------- Running Task")[1:]
    assert len(tasks) == 2
    for task in tasks:
        values = [float(v) for v in re.findall(r"openjd_progress: ([0-9.]+)", task)]
        inner = [v for v in values if 0 < v < 100]
        assert inner and inner == sorted(inner) and values[-1] == 100, values
    frames = [read_png(out / f"ViewLayer_output_{f:04d}.png") for f in (1, 2)]
    means, change = [image[..., :3].mean() for image in frames], np.abs(frames[0] - frames[1]).mean()
    print(f"frame means {means}, mean |frame 2 - frame 1| {change:.3f}")
    # Measured (PoCL, 256 samples): means 0.50 and 0.50, the frames differ by 0.08 on average (the animated scene).
    assert min(means) > 0.1 and change > 0.01, (means, change)


def test_gpu_device_reaches_clrt_and_a_missing_device_fails_the_task(job, tmp_path):
    """GPUDevice=METAL becomes CLRT_DEVICE="Apple", which no device of a Linux machine matches: CLRT's error names
    the devices there are, the task fails and writes no image (not a black frame)."""
    scene, template, _, env = job
    out = tmp_path / "out"
    rc, log = openjd_run(env, template, scene, out, "Frames=1", "GPUDevice=METAL")
    assert rc != 0, log[-4000:]
    assert "CLRT devices: Apple" in log and "No OpenCL device matches 'Apple'. Available:" in log, log[-4000:]
    assert "Blender exited early and did not render successfully" in log, log[-4000:]
    assert not out.exists() or not list(out.glob("*.png")), list(out.iterdir())


CHECK_ENGINE = """
import sys
sys.path += sys.argv[sys.argv.index("--") + 1:]
from deadline.clrt_blender_adaptor.clrt_handler import ClrtHandler
try:
    ClrtHandler().set_render_scene({"render_scene": "Scene"})
except RuntimeError as exc:
    print("refused:", exc)
else:
    print("engine set:", __import__("bpy").context.scene.render.engine)
"""


def test_a_blender_without_the_extension_is_told_so(installed, tmp_path):
    """The handler's engine check, in a Blender whose user folder has no CLRT (a worker where it is missing); with
    CLRT installed the same handler sets the engine in test_daemon_renders_two_clrt_frames_reusing_the_bvh."""
    overlay()
    import deadline.blender_adaptor
    folders = [str(OVERLAY), str(Path(deadline.blender_adaptor.__file__).parents[2])]
    script = tmp_path / "check_engine.py"
    script.write_text(CHECK_ENGINE)
    bare = tmp_path / "bare_user"
    bare.mkdir()
    _, log = installed.run("-b", "--python-exit-code", "1", "--python", script, "--", *folders,
                           env={"BLENDER_USER_RESOURCES": str(bare)})
    assert "refused: The CLRT render engine is not installed in this Blender" in log, log[-3000:]
