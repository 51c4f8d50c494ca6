#!/usr/bin/env python3
"""Diagnosis of the many-instance render (issue 10: 10,000 instances faulted on an H200 with
INVALID_COMMAND_QUEUE, rendered on PoCL): the benchmark's instance scene (scripts/benchmark.py sphere_instance_scene) by
case, each in its own process so that a device fault ends only that case. Every case first checks the two-level
BVH's arrays on the host (references in range, every instance and triangle in exactly one leaf, depths against
the stack sizes the program is built with), then renders. Not a test.

Cases (--cases, comma-separated; COUNT is the number of instances):
  render:COUNT     the benchmark's render (320x180, 4 spp, 4 bounces)
  numpy:COUNT      the same, both levels built by the numpy builder
  stack64:COUNT    the same with both traversal stacks 64 deep
  primary:COUNT    camera rays only (no bounce)
  tracer:COUNT     closest hits of the camera's rays through core.tracer (intersect only, no shading)
  big:COUNT        the render at 1280x720
  lists:COUNT      the render with launches sized by the live lists' lengths (CLRT_LAUNCH_SIZES=lists)
  KIND-sync:COUNT  any of these with every launch waited for (a fault names its kernel)

--repeat R renders (or traces) R times in each case's process after one set-up; --rounds N runs the case list N
times. The summary counts, per case, the processes that faulted and the renders done before a fault.

    CLRT_DEVICE=NVIDIA python3 scripts/instances_probe.py --cases render:1000,render:10000,numpy:10000
"""

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import numpy as np  # noqa: E402


def check_tree(nodes, root, item_count, stack_size, what):
    """Walk a BVH's flat node array from `root`: every reference in range, every item in exactly one leaf, no node
    reached twice; returns its depth (inner nodes on the longest path) and raises on the first fault."""
    from addon.core import gpu_types as gt
    bits = nodes.view(np.uint32).reshape(-1, 16) if nodes.size else np.zeros((0, 16), np.uint32)
    seen_items = np.zeros(item_count, np.int32)
    seen_nodes = np.zeros(bits.shape[0], bool)
    depth = 0
    todo = [(int(root), 0)]
    while todo:
        ref, level = todo.pop()
        if ref & gt.LEAF_FLAG:
            first = (ref & ~gt.LEAF_FLAG) >> gt.LEAF_COUNT_BITS
            count = (ref & ((1 << gt.LEAF_COUNT_BITS) - 1)) + 1
            if first + count > item_count:
                raise AssertionError(f"{what}: leaf [{first}, {first + count}) past {item_count} items")
            seen_items[first:first + count] += 1
            depth = max(depth, level)
            continue
        if not 0 <= ref < bits.shape[0]:
            raise AssertionError(f"{what}: node reference {ref} outside {bits.shape[0]} nodes")
        if seen_nodes[ref]:
            raise AssertionError(f"{what}: node {ref} reached twice")
        seen_nodes[ref] = True
        todo.append((int(bits[ref, 3]), level + 1))
        todo.append((int(bits[ref, 11]), level + 1))
    if (seen_items != 1).any():
        raise AssertionError(f"{what}: {(seen_items == 0).sum()} items in no leaf, {(seen_items > 1).sum()} in "
                             f"several")
    if depth + 1 > stack_size:
        raise AssertionError(f"{what}: depth {depth} needs a stack of {depth + 1}, the program has {stack_size}")
    return depth


def synchronous_launches(integrator):
    """Every launch waited for at once, so a device fault names its kernel and launch number."""
    real = integrator.enqueue
    launches = []

    def enqueue(dev, kernel, count):
        ev = real(dev, kernel, count)
        launches.append(kernel.function_name)
        try:
            dev.queue.finish()
        except Exception as exc:
            raise RuntimeError(f"launch {len(launches)} ({kernel.function_name} over {count}) faulted: {exc}; "
                               f"the launches before it: {launches[-8:-1]}") from exc
        return ev
    integrator.enqueue = enqueue


def case(kind, count, repeat=1):
    sync = kind.endswith("-sync")
    kind = kind.removesuffix("-sync")
    if kind == "numpy":
        os.environ["CLRT_BVH_BUILDER"] = "numpy"
    if kind == "lists":
        os.environ["CLRT_LAUNCH_SIZES"] = "lists"
    from addon.core import Device, RenderSettings, Renderer, choose_device
    from addon.core import kernel_launch
    from addon.core.integrator import SceneOnDevice
    from addon.core.scene_bvh import build_scene_bvh
    from benchmark import sphere_instance_scene
    from addon.core.tracer import Tracer
    if sync:
        from addon.core import integrator
        synchronous_launches(integrator)
    if kind == "stack64":
        kernel_launch.STACK_ROUNDING = 64
    scene = sphere_instance_scene(count)
    cam = scene.camera
    sbvh = build_scene_bvh(scene)
    defines = kernel_launch.program_defines(sbvh, False)
    tlas_depth = check_tree(sbvh.tlas.nodes, sbvh.tlas.root, sbvh.instance_count, defines["TLAS_STACK_SIZE"], "TLAS")
    blas_depth = check_tree(sbvh.nodes, int(sbvh.blas_root[0]), sbvh.triangles.shape[0], defines["BVH_STACK_SIZE"],
                            "BLAS")
    print(f"  {kind}:{count}: host check passed (TLAS {sbvh.tlas.nodes.shape[0]} nodes, depth {tlas_depth}, "
          f"stack {defines['TLAS_STACK_SIZE']}; BLAS depth {blas_depth}, stack {defines['BVH_STACK_SIZE']}; "
          f"builder {os.environ.get('CLRT_BVH_BUILDER', 'auto')}, library {os.environ.get('CLRT_BVH_LIBRARY')})",
          flush=True)
    device = Device(choose_device(None))
    w, h = (1280, 720) if kind == "big" else (320, 180)
    t = time.perf_counter()
    if kind == "tracer":
        tracer = Tracer(sbvh, device)
        d = cam.to_device(w, h)
        ys, xs = np.mgrid[0:h, 0:w]
        sx, sy = (xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2
        fwd, right, up = d["forward"][:3], d["right"][:3], d["up"][:3]
        dirs = fwd + sx[..., None] * right + sy[..., None] * up
        dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
        for r in range(repeat):
            t = time.perf_counter()
            hits = tracer.closest(np.broadcast_to(cam.matrix_world[:3, 3], dirs.shape).reshape(-1, 3),
                                  dirs.reshape(-1, 3))
            print(f"  {kind}:{count}: repeat {r + 1}: traced {dirs.shape[0] * dirs.shape[1]} rays, "
                  f"{int((hits[1] >= 0).sum())} hit, {time.perf_counter() - t:.2f} s", flush=True)
        return
    renderer = Renderer(SceneOnDevice(device, scene, sbvh), device)
    renderer.render(RenderSettings(width=16, height=16, samples=1))
    bounces = 0 if kind == "primary" else 4
    for r in range(repeat):
        t = time.perf_counter()
        film = renderer.render(RenderSettings(width=w, height=h, samples=4, max_bounces=bounces))
        img = film.read_combined()
        print(f"  {kind}:{count}: repeat {r + 1}: rendered {w}x{h}, 4 spp, {bounces} bounces in "
              f"{time.perf_counter() - t:.2f} s, mean {float(np.mean(img[..., :3])):.4f}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default="render:1000,render:10000,numpy:10000,stack64:10000,primary:10000,"
                                       "tracer:10000,render:4000,render:7000")
    ap.add_argument("--timeout", type=float, default=90.0)
    ap.add_argument("--repeat", type=int, default=1, help="renders per case process (after one set-up)")
    ap.add_argument("--rounds", type=int, default=1, help="times the whole case list runs")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        kind, count = args.child.split(":")
        return case(kind, int(count), args.repeat)
    tally = {}
    for spec in [s for _ in range(args.rounds) for s in args.cases.split(",")]:
        t = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, __file__, "--child", spec, "--repeat", str(args.repeat)],
                                  capture_output=True, text=True, timeout=args.timeout)
            lines = (proc.stdout + proc.stderr).strip().splitlines()
            status = "ok" if proc.returncode == 0 else f"FAILED (exit {proc.returncode})"
        except subprocess.TimeoutExpired as exc:
            out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
            lines, status = out.strip().splitlines(), "TIMEOUT"
        print(f"{spec}: {status} after {time.perf_counter() - t:.1f} s", flush=True)
        shown = lines if status == "ok" else lines[-12:]
        print("\n".join("    " + line for line in shown), flush=True)
        runs = tally.setdefault(spec, [0, 0, 0])  # processes, processes that did not end well, renders done
        runs[0] += 1
        runs[1] += status != "ok"
        runs[2] += sum(": repeat " in line for line in lines)
    print("summary (case: processes, of them faulted or timed out, renders done):", flush=True)
    for spec, (runs, bad, renders) in tally.items():
        print(f"  {spec}: {runs}, {bad}, {renders}", flush=True)


if __name__ == "__main__":
    main()
