#!/usr/bin/env python3
"""Time per sample of two (or more) source trees of CLRT on the same device, alternately: an A/B comparison of a
change to the render loop or the kernels, on the scenes of scripts/benchmark.py (cornell, bunny-grid-1M,
bunny-cornell). Each round runs every tree once, in its own process (a process imports one tree's `addon`), so
load that drifts over the run hits all trees alike. Reports wall and process CPU seconds per sample (CPU time
counts the driver's threads: on PoCL that is the kernels' work, steadier than wall time on a loaded machine)
and, per tree and scene, the median over the rounds. Not a test: nothing is asserted.

A tree is a folder with `addon/` and `scripts/`, e.g. an older commit's made with
`mkdir base && git archive <commit> addon scripts | tar -x -C base`. The scenes are built by this file's
`scripts/benchmark.py`, so every tree renders the same scenes.

    .venv/bin/python scripts/ab_render_time.py base .                                # PoCL, 320x180
    CLRT_DEVICE=nvidia python3 scripts/ab_render_time.py base . --size 1920x1080 --samples 16 --rounds 3
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCENES = ("cornell", "bunny-grid-1M", "bunny-cornell")


def child(args):
    """Render every scene with one tree's code and print one JSON line per timed render."""
    tree = Path(args.tree).resolve()
    sys.path.insert(0, str(tree))
    import addon.core as core  # this tree's: imported before benchmark.py, which puts its own tree on sys.path
    assert Path(core.__file__).resolve().is_relative_to(tree), core.__file__
    sys.path.insert(0, str(HERE))
    import numpy as np
    import benchmark as bench
    from addon.core.procedural import cornell_box, load_obj
    bunny = load_obj(Path(args.meshes) / "stanford-bunny.obj")
    builders = {"cornell": cornell_box,
                "bunny-grid-1M": lambda: bench.grid_scene(bench.grid_of(bench.fit_into_box(bunny, np.zeros(3), 1.0),
                                                                         15)),
                "bunny-cornell": lambda: bench.mesh_in_cornell_box(bunny)}
    width, height = (int(v) for v in args.size.split("x"))
    for name in args.scenes.split(","):
        renderer = core.Renderer(builders[name](), core.get_device())
        settings = core.RenderSettings(width=width, height=height, samples=args.samples, max_bounces=4)
        renderer.render(core.RenderSettings(width=width, height=height, samples=1, max_bounces=4))  # warm-up
        wall, cpu = time.perf_counter(), time.process_time()
        renderer.render(settings)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        print(json.dumps({"tree": args.tree, "scene": name, "size": args.size, "samples": args.samples,
                          "wall_ms_per_sample": 1e3 * wall / args.samples,
                          "cpu_ms_per_sample": 1e3 * cpu / args.samples, "load": os.getloadavg()[0]}), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("trees", nargs="+", help="source trees (folders with addon/ and scripts/)")
    ap.add_argument("--size", default="320x180", help="WIDTHxHEIGHT (default 320x180)")
    ap.add_argument("--samples", type=int, default=8, help="samples per timed render (after a 1-sample warm-up)")
    ap.add_argument("--rounds", type=int, default=3, help="how many times each tree runs, alternately")
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--meshes", default=str(HERE.parents[1] / "shared" / "meshes"))
    ap.add_argument("--json", default=None, help="write every row here")
    ap.add_argument("--tree", help=argparse.SUPPRESS)  # internal: the child process's tree
    args = ap.parse_args()
    if args.tree:
        return child(args)
    rows = []
    for _ in range(args.rounds):
        for tree in args.trees:
            cmd = [sys.executable, __file__, *args.trees, "--tree", tree, "--size", args.size, "--samples",
                   str(args.samples), "--scenes", args.scenes, "--meshes", args.meshes]
            out = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout
            for line in out.splitlines():
                if line.startswith("{"):
                    print(line, flush=True)
                    rows.append(json.loads(line))
    print(f"\nmedian ms per sample over {args.rounds} rounds ({args.size}, {args.samples} spp, 4 bounces):")
    for scene in args.scenes.split(","):
        for tree in args.trees:
            mine = [r for r in rows if r["scene"] == scene and r["tree"] == tree]
            print(f"  {scene:<14} {tree:<28} wall {statistics.median(r['wall_ms_per_sample'] for r in mine):9.2f}"
                  f"  cpu {statistics.median(r['cpu_ms_per_sample'] for r in mine):9.2f}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
