#!/usr/bin/env python3
"""Device cost of the procedural texture nodes (kernels/svm_textures.cl): nanoseconds per evaluation of each node
at typical settings, through the test probe kernels (tests/core/kernels/svm_texture_probes.cl), over 2^18 random
points. Each kernel is run once to warm up, then timed `--repeats` times, interleaved with the others, and the
median is reported; the Gradient (a few flops) is the floor every probe pays in memory traffic. Not a test:
nothing is asserted.

    .venv/bin/python scripts/benchmark_svm_textures.py [--json out/svm-textures.json]
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from addon.core import get_device  # noqa: E402
from addon.core import gpu_types as G  # noqa: E402
from tests.core.probes import probe_program  # noqa: E402


def params(n, *values):
    p = np.zeros((n, 8), np.float32)
    p[:, :len(values)] = values
    return p


# (name, kernel, params row or None, int modes): Blender's defaults unless said
CASES = [
    ("Gradient linear", "gradient_texture_probe", None, (G.GRADIENT_LINEAR,)),
    ("White Noise 3D (value + colour)", "white_noise_probe", None, (3,)),
    ("Noise 3D fBm, detail 2 (Fac + Color)", "noise_texture_probe", (5, 2, 0.5, 2, 0, 1, 0), (3, G.NOISE_FBM, 1)),
    ("Noise 3D fBm, detail 8 (Fac + Color)", "noise_texture_probe", (5, 8, 0.5, 2, 0, 1, 0), (3, G.NOISE_FBM, 1)),
    ("Noise 4D fBm, detail 2, distortion 1", "noise_texture_probe", (5, 2, 0.5, 2, 0, 1, 1), (4, G.NOISE_FBM, 1)),
    ("Voronoi 3D F1 Euclidean", "voronoi_texture_probe", (5, 0, 0.5, 2, 1, 0.5, 1),
     (3, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, 0)),
    ("Voronoi 3D Smooth F1", "voronoi_texture_probe", (5, 0, 0.5, 2, 1, 0.5, 1),
     (3, G.VORONOI_SMOOTH_F1, G.VORONOI_EUCLIDEAN, 0)),
    ("Voronoi 3D Distance to Edge", "voronoi_texture_probe", (5, 0, 0.5, 2, 1, 0.5, 1),
     (3, G.VORONOI_DISTANCE_TO_EDGE, G.VORONOI_EUCLIDEAN, 0)),
    ("Voronoi 4D F1", "voronoi_texture_probe", (5, 0, 0.5, 2, 1, 0.5, 1), (4, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, 0)),
    ("Wave bands, distortion 1, detail 2", "wave_texture_probe", (5, 1, 2, 1, 0.5, 0),
     (G.WAVE_BANDS, G.WAVE_DIRECTION_X, G.WAVE_SINE)),
    ("Checker", "checker_texture_probe", (5,), ()),
    ("Brick", "brick_texture_probe", (5, 0.02, 0.1, 0, 0.5, 0.25, 0.5, 1), (2, 1)),
    ("Magic depth 2", "magic_texture_probe", (5, 1), (2,)),
]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default=None)
    ap.add_argument("--count", type=int, default=1 << 18)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    device = get_device(args.device)
    kernels = device.kernels(probe_program(device))
    n = args.count
    rng = np.random.default_rng(1)
    points = device.upload(rng.uniform(-2, 2, (n, 4)).astype(np.float32))
    out = device.empty(n * 32)
    launches = []
    for name, kernel, row, modes in CASES:
        bufs = [points] + ([device.upload(params(n, *row))] if row is not None else []) + [out]
        launches.append((name, kernels[kernel], bufs, [np.int32(m) for m in modes] + [np.int32(n)]))
    times = {name: [] for name, *_ in CASES}
    for r in range(args.repeats + 1):
        for name, kernel, bufs, ints in launches:
            device.queue.finish()
            t = time.perf_counter()
            kernel(device.queue, (n,), None, *bufs, *ints)
            device.queue.finish()
            if r:  # the first round warms up
                times[name].append(time.perf_counter() - t)
    result = {"device": device.info.label, "count": n,
              "ns_per_eval": {k: statistics.median(v) / n * 1e9 for k, v in times.items()}}
    floor = result["ns_per_eval"]["Gradient linear"]
    print(f"{device.info.label}, {n} points, median of {args.repeats}")
    for k, v in result["ns_per_eval"].items():
        print(f"  {k:42s} {v:9.1f} ns  ({v / floor:6.1f} x Gradient)")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
