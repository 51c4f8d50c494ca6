#!/usr/bin/env python3
"""CLRT on a render farm: frames and one frame's samples on a Dask cluster, and Open Job Description templates.

    clrt_farm.py scheduler [--host H] [--port P]
    clrt_farm.py worker tcp://HOST:PORT [--device SPEC] [--blender PATH] [--name NAME]
    clrt_farm.py render SCENE.blend --scheduler tcp://HOST:PORT --frames 1-250 --out DIR
    clrt_farm.py render SCENE.blend --scheduler tcp://HOST:PORT --frame N --split-samples K --out DIR
    clrt_farm.py merge --out FRAME.exr PART.npz ...
    clrt_farm.py openjd SCENE.blend --frames 1-250 [--split-samples K] [--out DIR]

A worker renders one task at a time with a real Blender (--blender, else $BLENDER, else the one
scripts/provision_blender.sh installs), with CLRT_DEVICE set from --device: start one worker per GPU. Every worker
must see the .blend and the output folder at the same paths as the client (a shared file system, as farms have).
docs/farm.md says what runs where.

Frames: each frame is one task; Blender writes into a folder of its own under DIR/.clrt-partial and the file is
moved into DIR once Blender exits 0, so a file DIR/frame_NNNN.* is always whole and a rerun skips it. A worker
that dies has its task rerun on another (Dask reschedules a lost worker's tasks); a Blender that fails is retried
(RETRIES times). Split samples: part I of K renders the frame's sample numbers [I*S/K, (I+1)*S/K) of the scene's
S samples (`-- --clrt-samples I/K --clrt-sums PART.npz`, core/film_parts.py), the part's sums come back to the
client as numpy arrays, and the client merges them (float64) into DIR/frame_NNNN.exr, refusing a part that was
stopped or is missing.
"""

import argparse
import asyncio
import ctypes
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

BLENDER_ENV = "CLRT_FARM_BLENDER"  # the worker's Blender, for its tasks
DEVICE_ENV = "CLRT_DEVICE"  # read by CLRT inside Blender (addon/settings.py)
PARTIAL = ".clrt-partial"  # DIR's folder of renders under way
RETRIES = 2  # reruns of a task whose Blender failed (a lost worker's task is rerun by Dask without counting here)
LOG_TAIL = 3000


def parse_frames(text):
    """'1-250', '1,3,5-7', '10-20x2' -> sorted unique frame numbers."""
    frames = set()
    for item in text.replace(" ", "").split(","):
        if not item:
            continue
        step = 1
        if "x" in item:
            item, step = item.split("x")
            step = int(step)
        if "-" in item[1:]:
            i = item.index("-", 1)
            a, b = int(item[:i]), int(item[i + 1:])
            frames.update(range(a, b + 1, step))
        else:
            frames.add(int(item))
    if not frames:
        raise ValueError(f"no frames in {text!r}")
    return sorted(frames)


def frame_name(frame):
    """Blender's name for frame N of `-o DIR/frame_####` (at least 4 digits)."""
    return f"frame_{frame:04d}"


def finished(out_dir, frame):
    """The finished file of a frame in out_dir, or None."""
    for f in sorted(Path(out_dir).glob(frame_name(frame) + ".*")):
        if f.is_file():
            return f
    return None


def default_blender():
    """$BLENDER, else the wrapper scripts/provision_blender.sh provides (the last line it prints)."""
    if os.environ.get("BLENDER"):
        return os.environ["BLENDER"]
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "provision_blender.sh")], capture_output=True, text=True)
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"clrt_farm: no Blender: set --blender or $BLENDER (provision_blender.sh exited "
                         f"{proc.returncode}: {proc.stderr[-1000:]})")
    return lines[-1]


def _die_with_parent():
    """Blender gets SIGKILL when its worker process dies (Linux), so a lost worker leaves no render running."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def run_blender(args, what):
    """Run the worker's Blender with args; returns its log, raises RuntimeError (with the log's end) on failure."""
    blender = os.environ.get(BLENDER_ENV) or default_blender()
    preexec = _die_with_parent if sys.platform.startswith("linux") else None
    proc = subprocess.run([blender, *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          preexec_fn=preexec)
    if proc.returncode != 0:
        raise RuntimeError(f"{what}: Blender exited {proc.returncode} on {socket.gethostname()}:\n"
                           f"{proc.stdout[-LOG_TAIL:]}")
    return proc.stdout


def _worker_info():
    from distributed import get_worker
    try:
        w = get_worker()
        return {"worker": w.address, "worker_name": str(w.name), "host": socket.gethostname()}
    except ValueError:  # run outside a worker (tests, merge)
        return {"worker": "local", "worker_name": "local", "host": socket.gethostname()}


# --- tasks: they run on the workers -------------------------------------------------------------------------

def render_frame_task(blend, frame, out_dir):
    """Render one frame into out_dir (through a folder of its own, moved in when whole); returns what it did."""
    start = time.perf_counter()
    out_dir = Path(out_dir)
    stage = out_dir / PARTIAL / f"{frame_name(frame)}-{_worker_info()['worker_name']}-{uuid.uuid4().hex[:8]}"
    stage.mkdir(parents=True, exist_ok=True)
    try:
        log = run_blender(["-b", blend, "-E", "CLRT", "-o", stage / "frame_####", "-x", "1", "-f", frame],
                          f"frame {frame}")
        files = sorted(stage.glob(frame_name(frame) + ".*"))
        if len(files) != 1:
            raise RuntimeError(f"frame {frame}: Blender wrote {[f.name for f in files]}, not one image:\n"
                               f"{log[-LOG_TAIL:]}")
        target = out_dir / files[0].name
        os.replace(files[0], target)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return dict(_worker_info(), frame=frame, file=str(target), seconds=time.perf_counter() - start,
                engine_line=_engine_line(log))


def render_part_task(blend, frame, index, parts):
    """Render part `index` of `parts` of a frame's samples; returns its sums (core/film_parts.load_part)."""
    from addon.core import film_parts
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="clrt-part-") as tmp:
        npz = Path(tmp) / "part.npz"
        log = run_blender(["-b", blend, "-E", "CLRT", "-o", Path(tmp) / "image_####", "-f", frame, "--",
                           "--clrt-samples", f"{index}/{parts}", "--clrt-sums", npz], f"frame {frame} part {index}")
        if not npz.exists():
            raise RuntimeError(f"frame {frame} part {index}: Blender wrote no sums:\n{log[-LOG_TAIL:]}")
        part = film_parts.load_part(npz)
    part.pop("path")
    return dict(_worker_info(), frame=frame, index=index, part=part, seconds=time.perf_counter() - start,
                engine_line=_engine_line(log))


def _engine_line(log):
    lines = [line for line in log.splitlines() if line.startswith("CLRT: ") and " samples" in line]
    return lines[0] if lines else ""


# --- merge ----------------------------------------------------------------------------------------------------

def exr_channels(passes):
    """(channel names, (H, W, C) float32) of a merged frame: Combined as R, G, B, A, then every other pass as
    `<pass>.<channel>` (Depth.Z, Normal.X, ...), of the passes the merged parts hold."""
    import numpy as np
    from addon.core.passes import PASSES
    names, planes = [], []
    for p in PASSES:
        if p.name not in passes:
            continue  # a pass the render's view layer did not ask for (its film held no sums for it)
        image = passes[p.name]
        for i, c in enumerate(p.chan_id):
            names.append(c if p.name == "Combined" else f"{p.name}.{c}")
            planes.append(image[..., i])
    return names, np.ascontiguousarray(np.stack(planes, axis=-1), np.float32)


def write_exr(path, passes):
    """A float32 OpenEXR of the passes (exr_channels), written whole or not at all."""
    import OpenImageIO as oiio
    names, pixels = exr_channels(passes)
    h, w, c = pixels.shape
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.exr")
    spec = oiio.ImageSpec(w, h, c, oiio.FLOAT)
    spec.channelnames = tuple(names)
    spec.attribute("compression", "zip")
    out = oiio.ImageOutput.create(str(tmp))
    if out is None or not out.open(str(tmp), spec) or not out.write_image(pixels) or not out.close():
        raise RuntimeError(f"cannot write {tmp}: {oiio.geterror()}")
    os.replace(tmp, path)
    return path


def merge_to_exr(parts, out_path):
    """Merge parts (load_part dicts or paths) of one frame into a float OpenEXR; a PartError refuses them."""
    from addon.core import film_parts
    parts = [p if isinstance(p, dict) else film_parts.load_part(p) for p in parts]
    total = int(parts[0]["scene_samples"]) if parts else None
    passes = film_parts.merged_passes(parts, total=total)
    return write_exr(out_path, passes)


# --- commands -------------------------------------------------------------------------------------------------

def cmd_scheduler(args):
    import dask
    from distributed import Scheduler
    # A task goes to a worker only when it is free (no queue of frames waits behind a slow or dying one).
    dask.config.set({"distributed.scheduler.worker-saturation": 1.0})

    async def run():
        async with Scheduler(host=args.host or None, port=args.port, dashboard=False,
                             dashboard_address=None) as s:
            print(f"clrt_farm: scheduler at {s.address}", flush=True)
            await s.finished()

    asyncio.run(run())


def cmd_worker(args):
    from distributed import Worker
    os.environ[BLENDER_ENV] = args.blender or default_blender()
    if args.device:
        os.environ[DEVICE_ENV] = args.device
    # One task at a time: a worker is one GPU (or one CPU device), and Blender takes the whole device.
    name = args.name or f"{socket.gethostname()}-{args.device or 'default'}-{os.getpid()}"

    async def run():
        async with Worker(args.scheduler, nthreads=1, name=name, host=args.host or None, dashboard=False) as w:
            print(f"clrt_farm: worker {w.name} at {w.address} (Blender {os.environ[BLENDER_ENV]}, "
                  f"CLRT_DEVICE={os.environ.get(DEVICE_ENV, '')!s}) joined {args.scheduler}", flush=True)
            await w.finished()

    asyncio.run(run())


def _client(address):
    from distributed import Client
    return Client(address, timeout=30)


def cmd_render(args):
    blend = str(Path(args.scene).resolve())
    out_dir = Path(args.out).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    if args.split_samples:
        return _render_split(args, blend, out_dir)
    import clrt_farm  # submitted by module name, so the workers import the same functions
    from distributed import as_completed
    frames = parse_frames(args.frames)
    todo = []
    for f in frames:
        done = finished(out_dir, f)
        if done is not None:
            print(f"clrt_farm: frame {f} skipped, {done.name} exists", flush=True)
        else:
            todo.append(f)
    failed = []
    if todo:
        client = _client(args.scheduler)
        try:
            token = uuid.uuid4().hex[:8]
            futures = {client.submit(clrt_farm.render_frame_task, blend, f, str(out_dir), pure=False,
                                     retries=RETRIES, key=f"clrt-frame-{f}-{token}"): f for f in todo}
            for n, fut in enumerate(as_completed(futures), 1):
                frame = futures[fut]
                try:
                    r = fut.result()
                except Exception as exc:  # every retry failed
                    failed.append(frame)
                    print(f"clrt_farm: [{n}/{len(todo)}] frame {frame} FAILED: {exc}", flush=True)
                    continue
                print(f"clrt_farm: [{n}/{len(todo)}] frame {frame} done on {r['worker_name']} ({r['worker']}, "
                      f"{r['host']}) in {r['seconds']:.1f} s -> {Path(r['file']).name}", flush=True)
        finally:
            client.close()
    _tidy(out_dir)
    print(f"clrt_farm: {len(frames) - len(todo)} skipped, {len(todo) - len(failed)} rendered, "
          f"{len(failed)} failed", flush=True)
    return 1 if failed else 0


def _render_split(args, blend, out_dir):
    import clrt_farm
    from distributed import as_completed
    from addon.core.film_parts import PartError
    if args.frame is None:
        raise SystemExit("clrt_farm: --split-samples needs --frame N (one frame)")
    frame, k = args.frame, args.split_samples
    target = out_dir / f"{frame_name(frame)}.exr"
    if finished(out_dir, frame) is not None:
        print(f"clrt_farm: frame {frame} skipped, {finished(out_dir, frame).name} exists", flush=True)
        return 0
    client = _client(args.scheduler)
    parts = []
    try:
        token = uuid.uuid4().hex[:8]
        futures = {client.submit(clrt_farm.render_part_task, blend, frame, i, k, pure=False, retries=RETRIES,
                                 key=f"clrt-part-{frame}-{i}-{token}"): i for i in range(k)}
        for n, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            try:
                r = fut.result()
            except Exception as exc:
                print(f"clrt_farm: [{n}/{k}] frame {frame} part {i} FAILED: {exc}", flush=True)
                continue
            p = r["part"]
            print(f"clrt_farm: [{n}/{k}] frame {frame} part {i} (samples {int(p['sample_start'])} .. "
                  f"{int(p['sample_start']) + int(p['sample_count']) - 1}) done on {r['worker_name']} "
                  f"({r['worker']}, {r['host']}) in {r['seconds']:.1f} s", flush=True)
            parts.append(p)
    finally:
        client.close()
    if len(parts) != k:
        print(f"clrt_farm: frame {frame}: {k - len(parts)} of {k} parts failed, nothing merged", flush=True)
        return 1
    try:
        merge_to_exr(parts, target)
    except PartError as exc:
        print(f"clrt_farm: frame {frame}: merge refused: {exc}", flush=True)
        return 1
    print(f"clrt_farm: frame {frame}: {k} parts merged into {target}", flush=True)
    return 0


def _tidy(out_dir):
    partial = out_dir / PARTIAL
    try:
        partial.rmdir()  # only when no render is under way there
    except OSError:
        pass


def cmd_merge(args):
    from addon.core.film_parts import PartError
    parts = list(args.parts)
    if args.dir is not None:  # the OpenJD merge step: the parts the render step wrote for this frame
        parts += [str(p) for p in _part_paths(args.dir, args.frame, args.split_samples)]
        out = Path(args.dir) / f"{frame_name(args.frame)}.exr"
    else:
        out = Path(args.out)
    try:
        merge_to_exr(parts, out)
    except PartError as exc:
        print(f"clrt_farm: merge refused: {exc}", file=sys.stderr, flush=True)
        return 1
    print(f"clrt_farm: {len(parts)} parts merged into {out}", flush=True)
    return 0


def _part_paths(out_dir, frame, parts):
    return [Path(out_dir) / ".clrt-parts" / f"{frame_name(frame)}_part{i}.npz" for i in range(parts)]


def openjd_template(blend, frames, split=0, out_dir=None, python=None, template_dir="."):
    """An Open Job Description job template (jobtemplate-2023-09) as a dict: a Render step over the frames (and,
    with split samples, over the parts), and a Merge step per frame depending on it. OpenJD joins a PATH
    parameter's default to the template's folder, so the defaults are relative to `template_dir` (where the
    template will be saved); a submission may pass any path instead (-p BlendFile=...)."""
    def path_param(name, path, **kw):
        """A PATH parameter; its default only where the path lies under template_dir (OpenJD refuses others:
        a submission then passes -p NAME=PATH)."""
        param = {"name": name, "type": "PATH", **kw}
        relative = os.path.relpath(Path(path).resolve(), Path(template_dir).resolve())
        if not relative.startswith(".."):
            param["default"] = relative
        return param

    blend = Path(blend).resolve()
    out_dir = Path(out_dir).resolve() if out_dir else blend.parent / "render"
    params = [
        path_param("BlendFile", blend, objectType="FILE", dataFlow="IN"),
        path_param("OutputDir", out_dir, objectType="DIRECTORY", dataFlow="OUT"),
        {"name": "Frames", "type": "STRING", "default": frames},
        {"name": "Blender", "type": "STRING", "default": "blender",
         "description": "The Blender that has the CLRT extension installed"},
        {"name": "Device", "type": "STRING", "default": "",
         "description": "CLRT_DEVICE for every task: empty for CLRT's default (every GPU, else the first device)"},
    ]
    blender_args = ["-b", "{{Param.BlendFile}}", "-E", "CLRT"]
    env = [{"name": "CLRTDevice", "variables": {"CLRT_DEVICE": "{{Param.Device}}"}}]
    frame_param = {"name": "Frame", "type": "INT", "range": "{{Param.Frames}}"}
    if not split:
        render = {"name": "Render",
                  "parameterSpace": {"taskParameterDefinitions": [frame_param]},
                  "stepEnvironments": env,
                  "script": {"actions": {"onRun": {
                      "command": "{{Param.Blender}}",
                      "args": blender_args + ["-o", "{{Param.OutputDir}}/frame_####", "-x", "1",
                                              "-f", "{{Task.Param.Frame}}"]}}}}
        steps = [render]
    else:
        params.append({"name": "Python", "type": "STRING", "default": python or sys.executable,
                       "description": "A Python with numpy and OpenImageIO (this repository's .venv) for the merge"})
        params.append({"name": "ClrtFarm", "type": "STRING", "default": str(Path(__file__).resolve()),
                       "description": "scripts/clrt_farm.py of a CLRT checkout the workers can run"})
        render = {"name": "Render",
                  "parameterSpace": {"taskParameterDefinitions": [
                      frame_param, {"name": "Part", "type": "INT", "range": f"0-{split - 1}"}]},
                  "stepEnvironments": env,
                  "script": {"actions": {"onRun": {
                      "command": "{{Param.Blender}}",
                      "args": blender_args + [
                          "-o", "{{Param.OutputDir}}/.clrt-parts/image_####_part{{Task.Param.Part}}",
                          "-f", "{{Task.Param.Frame}}", "--", "--clrt-samples", f"{{{{Task.Param.Part}}}}/{split}",
                          "--clrt-sums", "{{Param.OutputDir}}/.clrt-parts/frame_####_part{{Task.Param.Part}}.npz"]}}}}
        merge = {"name": "Merge",
                 "dependencies": [{"dependsOn": "Render"}],
                 "parameterSpace": {"taskParameterDefinitions": [frame_param]},
                 "script": {"actions": {"onRun": {
                     "command": "{{Param.Python}}",
                     "args": ["{{Param.ClrtFarm}}", "merge", "--dir", "{{Param.OutputDir}}",
                              "--frame", "{{Task.Param.Frame}}", "--split-samples", str(split)]}}}}
        steps = [render, merge]
    return {"specificationVersion": "jobtemplate-2023-09", "name": f"CLRT {blend.name}",
            "parameterDefinitions": params, "steps": steps}


def cmd_openjd(args):
    import json
    parse_frames(args.frames)  # a clear error now rather than on the farm
    template = openjd_template(args.scene, args.frames, args.split_samples, args.out,
                               template_dir=args.template_dir)
    print(json.dumps(template, indent=2))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    s = sub.add_parser("scheduler", help="start a Dask scheduler")
    s.add_argument("--host", default="", help="address to listen on (default: every interface)")
    s.add_argument("--port", type=int, default=8786)
    w = sub.add_parser("worker", help="start a worker (one per GPU) that renders with Blender")
    w.add_argument("scheduler", help="tcp://HOST:PORT")
    w.add_argument("--device", help="CLRT_DEVICE for this worker's renders (e.g. 0, 1, nvidia)")
    w.add_argument("--blender", help="Blender with CLRT installed (default: $BLENDER, else the provisioned one)")
    w.add_argument("--name", help="the worker's name in the logs")
    w.add_argument("--host", default="", help="address the worker listens on")
    r = sub.add_parser("render", help="render frames, or one frame's samples in parts, on the workers")
    r.add_argument("scene")
    r.add_argument("--scheduler", required=True)
    r.add_argument("--frames", help="e.g. 1-250 or 1,5,10-20")
    r.add_argument("--frame", type=int, help="the frame of --split-samples")
    r.add_argument("--split-samples", type=int, default=0, metavar="K", help="render the frame's samples in K parts")
    r.add_argument("--out", required=True)
    m = sub.add_parser("merge", help="merge sample parts into a float OpenEXR")
    m.add_argument("parts", nargs="*")
    m.add_argument("--out", help="the .exr to write")
    m.add_argument("--dir", help="instead of parts and --out: DIR/.clrt-parts/frame_NNNN_partI.npz -> "
                                 "DIR/frame_NNNN.exr (the OpenJD merge step)")
    m.add_argument("--frame", type=int)
    m.add_argument("--split-samples", type=int, default=0)
    o = sub.add_parser("openjd", help="print an Open Job Description job template")
    o.add_argument("scene")
    o.add_argument("--frames", required=True)
    o.add_argument("--split-samples", type=int, default=0, metavar="K")
    o.add_argument("--out", help="the template's default output folder (default: render/ beside the scene)")
    o.add_argument("--template-dir", default=".", help="the folder the template will be saved in: its default "
                                                      "paths are relative to it (default: the current folder)")
    args = ap.parse_args(argv)
    if args.command == "render":
        if bool(args.split_samples) == bool(args.frames) or (args.split_samples and args.frame is None):
            ap.error("render takes --frames A-B, or --frame N --split-samples K")
        if args.split_samples < 0:
            ap.error("--split-samples must be at least 1")
    if args.command == "merge" and (args.dir is None) == (args.out is None):
        ap.error("merge takes PART.npz ... --out FRAME.exr, or --dir DIR --frame N --split-samples K")
    return {"scheduler": cmd_scheduler, "worker": cmd_worker, "render": cmd_render, "merge": cmd_merge,
            "openjd": cmd_openjd}[args.command](args) or 0


if __name__ == "__main__":
    sys.exit(main())
