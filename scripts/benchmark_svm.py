"""Shader-program cost: a scene without programs against the code before programs existed, and the interpreter's
cost per shading point.

    .venv/bin/python scripts/benchmark_svm.py [--base DIR] [--rounds 5] [--size 320x180] [--spp 16]

Variants, each in its own process (so each imports its own add-on), interleaved round by round on the same
device so that load on a shared machine hits them alike:

- `base`: the Cornell box on the add-on in DIR (a checkout of the commit before programs, e.g. made with
  `git archive <commit> addon | tar -x -C DIR`); skipped without --base;
- `none`: the same scene on this checkout (no material has a program: the kernels skip the interpreter);
- `program`: the same scene with every material's base colour, roughness and closure weight computed by a
  program of N instructions (Generated coordinates, Math, Mix, a Color Ramp table), which renders the same
  colours as `none` (the program computes them from constants).

Prints samples per CPU second per variant (the process's CPU time, PoCL's threads included: on a shared
machine it moves far less than wall time; on a GPU use wall time, also printed; median over rounds), the ratios (per round, and their median), and the
program's extra seconds per closest-hit ray (the rays counted with a profiling queue in a separate pass).
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent.parent


def constant_program(closure_count, colours, roughness):
    """A program that computes each closure's base colour, roughness and weight from constants through about
    a dozen instructions per closure (so the result equals the constants)."""
    from addon.core import svm
    from addon.core.svm import ProgramBuilder
    b = ProgramBuilder()
    gen = b.geometry("generated")
    zero = b.math("MULTIPLY", b.convert("average", gen), b.const(0.0))  # 0 that depends on the shading point
    one = b.math("ADD", zero, b.const(1.0))
    table = np.repeat(np.linspace(0, 1, svm.RAMP_TABLE_SIZE)[:, None], 4, 1).astype(np.float32)
    for k in range(closure_count):
        ramp = b.emit(svm.SVM_RAMP, 1, (zero,), records=table)  # 0 at fac 0
        colour = b.emit(svm.SVM_MIX, svm.SVM_MIX_COLOR, (one, ramp, b.const(colours[k])))
        b.bind(k, "base_color", colour)
        r = b.emit(svm.SVM_MAP_RANGE, svm.SVM_MAP_RANGE_LINEAR, (one, b.const(0.0), b.const(1.0), b.const(0.0),
                                                                 b.const(float(roughness[k])), b.const(4.0)))
        b.bind(k, "roughness", r)
        b.bind(k, "weight", b.math("SQRT", one))
    return b.finish()


def scene(variant):
    from addon.core.procedural import cornell_box
    s = cornell_box().normalized()
    if variant == "program":
        s.programs = [constant_program(len(c), [x.base_color for x in c], [x.roughness for x in c])
                      for c in s.closures]
    return s


def run_variant(variant, width, height, spp, rounds_json):
    from addon.core import Renderer, RenderSettings
    from addon.core.device import get_device
    device = get_device()
    renderer = Renderer(scene(variant), device)
    settings = RenderSettings(width=width, height=height, samples=spp, max_bounces=4, seed=1)
    renderer.render(RenderSettings(width=width, height=height, samples=1, max_bounces=4))  # warm up
    start, cpu = time.perf_counter(), time.process_time()
    renderer.render(settings)
    seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    # CPU time of this process (PoCL's worker threads included) is what a CPU device spends on the work, and
    # moves far less than wall time when other processes share the cores; the ratios use it
    result = {"variant": variant, "samples_per_second": spp / cpu_seconds, "wall_samples_per_second": spp / seconds,
              "device": device.name}
    if variant != "base":
        profiled = Renderer(scene(variant), get_device(profiling=True))
        profiled.render(RenderSettings(width=width, height=height, samples=1, max_bounces=4))
        result["closest_rays_per_sample"] = profiled.stats.rays["primary"] + profiled.stats.rays["diffuse"]
        program = renderer.on_device.program_records
        result["program_records"] = program
    print(json.dumps(result))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", help="a checkout of the add-on before shader programs (its folder holds addon/)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--variant", help=argparse.SUPPRESS)
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    if args.variant:
        run_variant(args.variant, width, height, args.spp, None)
        return
    variants = (["base"] if args.base else []) + ["none", "program"]
    results = {v: [] for v in variants}
    extra = {}
    for r in range(args.rounds):
        for v in variants:
            root = args.base if v == "base" else str(HERE)
            env = dict(os.environ, PYTHONPATH=root)
            out = subprocess.run([sys.executable, str(HERE / "scripts" / "benchmark_svm.py"), "--variant", v,
                                  "--size", args.size, "--spp", str(args.spp)], cwd=root, env=env,
                                 capture_output=True, text=True, check=True)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            results[v].append(row["samples_per_second"])
            extra[v] = row
            print(f"round {r + 1} {v}: {row['samples_per_second']:.3f} samples per CPU second "
                  f"({row['wall_samples_per_second']:.3f} per wall second)", flush=True)
    med = {v: float(np.median(x)) for v, x in results.items()}
    print(json.dumps({"median_samples_per_second": med, "rounds": results, "device": extra["none"]["device"]}))
    # per-round ratios (the variants of one round ran back to back): their median is robust to load changes
    pairs = [("none", "base"), ("program", "none")] if "base" in med else [("program", "none")]
    for a, b in pairs:
        ratios = [x / y for x, y in zip(results[a], results[b])]
        print(f"{a} / {b}: median of rounds {np.median(ratios):.3f} (rounds {np.round(ratios, 3).tolist()}), "
              f"of medians {med[a] / med[b]:.3f}")
    rays = extra["program"]["closest_rays_per_sample"]
    per_ray = (1 / med["program"] - 1 / med["none"]) / max(rays, 1)
    print(f"interpreter: {per_ray * 1e9:.1f} CPU ns per closest-hit ray ({rays} rays per sample, "
          f"{extra['program']['program_records']} program records)")


if __name__ == "__main__":
    main()
