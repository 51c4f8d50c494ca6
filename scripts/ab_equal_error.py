#!/usr/bin/env python3
"""CLRT's time per sample on the equal-error scenes (scripts/equal_error.py) for two or more source trees,
alternately: an A/B comparison of a kernel change on the scenes where it matters (sun + sky, HDRI, many lights),
which scripts/ab_render_time.py's core scenes do not have.

One long-lived child process per tree imports that tree's `addon` through its scripts/equal_error.py; scene by
scene, each child builds the scene and renders a warm-up (kernel build), then round after round the children
render it in turn, one at a time, so load that drifts over the run falls on all trees alike. Reports, per scene, each tree's median wall
and process CPU seconds per sample and the median over rounds of B / A (CPU time counts PoCL's threads: the kernels'
work, steadier than wall time). Not a test: nothing is asserted; the images differ where the change changes them.

A tree is a folder with `addon/`, `scripts/` and `tests/blender/`, e.g. a commit's made with
`mkdir /tmp/base && git archive <commit> addon scripts tests | tar -x -C /tmp/base`.

    .venv/bin/python scripts/ab_equal_error.py /tmp/base . --scenes outdoor,hdri_glossy_glass --rounds 5
"""

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path


def child(tree, names, width, height, spp):
    """Serve renders: read a scene name per line, answer one JSON line with its wall and CPU seconds."""
    tree = Path(tree).resolve()
    sys.path.insert(0, str(tree / "scripts"))
    import equal_error as ee  # puts its tree first on sys.path
    import addon
    assert Path(addon.__file__).resolve().is_relative_to(tree), addon.__file__
    addon.register()
    out_dir = Path("/tmp/clrt-ab-equal-error") / tree.name
    out_dir.mkdir(parents=True, exist_ok=True)
    current, sc = None, None
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        name = line.strip()
        if name != current:  # a scene's builder starts from an empty file, so one scene lives at a time
            current, sc = name, ee.SCENES[name](width, height)
            ee.render(sc, 'CLRT', 1, 1, out_dir, name)  # warm-up: kernel build, caches
        _, secs, cpu = ee.render(sc, 'CLRT', spp, 11, out_dir, name)
        print(json.dumps({"scene": name, "seconds": secs, "cpu_seconds": cpu}), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("trees", nargs="*", help="source trees (folders with addon/, scripts/, tests/)")
    ap.add_argument("--scenes", default="cornell,outdoor,hdri_glossy_glass,many_lights")
    ap.add_argument("--size", default="160x120", help="WIDTHxHEIGHT (default 160x120, as equal_error.py)")
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", default=None, help="write every row here")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    names = args.scenes.split(",")
    width, height = (int(v) for v in args.size.split("x"))
    if args.child:
        return child(args.child, names, width, height, args.samples)
    if len(args.trees) < 2:
        ap.error("give at least two trees")
    procs = [subprocess.Popen([sys.executable, __file__, "--child", t, "--scenes", args.scenes, "--size", args.size,
                               "--samples", str(args.samples)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True) for t in args.trees]

    def answer(p):
        while True:
            line = p.stdout.readline()
            if not line:
                raise SystemExit("a child process ended early")
            if line.startswith("{"):
                return json.loads(line)

    for p in procs:
        answer(p)  # ready
    rows = []
    for name in names:
        for round_ in range(args.rounds):
            order = list(range(len(procs)))
            if round_ % 2:
                order.reverse()
            for i in order:
                procs[i].stdin.write(name + "\n")
                procs[i].stdin.flush()
                row = answer(procs[i])
                row.update(tree=args.trees[i], round=round_)
                rows.append(row)
    for p in procs:
        p.stdin.close()
        p.wait()
    print(f"{args.size}, {args.samples} spp, {args.rounds} rounds; seconds per sample, median (wall / CPU):")
    for name in names:
        cells = []
        for tree in args.trees:
            mine = [r for r in rows if r["scene"] == name and r["tree"] == tree]
            cells.append(f"{tree}: {statistics.median(r['seconds'] for r in mine) / args.samples:.4f} / "
                         f"{statistics.median(r['cpu_seconds'] for r in mine) / args.samples:.4f}")
        ratios = []
        for tree in args.trees[1:]:
            for key in ("seconds", "cpu_seconds"):
                per_round = [b[key] / a[key] for a, b in zip(
                    [r for r in rows if r["scene"] == name and r["tree"] == args.trees[0]],
                    [r for r in rows if r["scene"] == name and r["tree"] == tree])]
                ratios.append(f"{tree}/{args.trees[0]} {key.split('_')[0]} x{statistics.median(per_round):.3f}")
        print(f"  {name:<18} " + "  ".join(cells) + "  " + "  ".join(ratios))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
