#!/usr/bin/env python3
"""Adaptive sampling's benchmark (docs/benchmarks.md): the same maximum samples with and without Noise Threshold,
on a scene with easy and hard regions, timed, and each image's error against a reference of many more samples.

The scene (`scene()`): a Cornell box (indirect light, noisy) on a sunlit ground (direct light only: every sample
the same, yet each costs a path), a black sky above. Error: RMSE of Combined rgb against the reference (another seed),
over the whole image and over the pixels where the reference hit geometry (the `_box` fields: box and ground); the reference's own noise
adds to both alike. Prints one JSON line per render and a summary.

    .venv/bin/python scripts/benchmark_adaptive.py [--size 96x72] [--samples 512] [--reference 4096]
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from addon.core import Renderer, RenderSettings, get_device  # noqa: E402
from addon.core.camera import Camera, look_at  # noqa: E402
from addon.core import lights as L  # noqa: E402
from addon.core.procedural import _flat, cornell_box, quad  # noqa: E402


def scene():
    """The Cornell box (indirect light: hard) standing on a large ground lit by a sun from behind it (direct light
    of a delta light on a flat diffuse plane: every sample the same value, easy but not free: each takes a camera
    ray, a shade, a shadow ray and a bounce into the black sky)."""
    s = cornell_box()
    ground = quad((-12, -12, -0.001), (24, 0, 0), (0, 24, 0))
    s.triangles = np.concatenate([s.triangles, ground]).astype(np.float32)
    s.normals = np.concatenate([s.normals, _flat(ground)]).astype(np.float32)
    s.material_ids = np.concatenate([s.material_ids, np.zeros(len(ground), np.int32)])
    box_light = s.lights[0].copy()
    s.lights = np.concatenate([box_light[None], L.light_table([L.sun_light((0, -0.5, -1.0), 2.0)])])
    s.camera = Camera(matrix_world=look_at((0, -5.0, 1.6), (0, 0, 0.7)), lens=30.0)
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", default="96x72")
    ap.add_argument("--samples", type=int, default=512)
    ap.add_argument("--reference", type=int, default=4096)
    ap.add_argument("--threshold", default="0.01,0.002", help="Noise Thresholds, comma-separated")
    ap.add_argument("--device", default=None)
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    device = get_device(args.device)
    renderer = Renderer(scene(), device)
    base = dict(width=width, height=height, max_bounces=8, passes=("Depth",))
    renderer.render(RenderSettings(samples=1, **base))  # build and warm up

    start = time.perf_counter()
    reference = renderer.render(RenderSettings(samples=args.reference, seed=99, **base))
    ref_seconds = time.perf_counter() - start
    ref = reference.read_combined()[..., :3].astype(np.float64)
    box = reference.read("Depth")[..., 0] < 1e9

    def run(label, samples, extra):
        settings = RenderSettings(samples=samples, seed=1, **base, **extra)
        t0 = time.perf_counter()
        film = renderer.render(settings)
        seconds = time.perf_counter() - t0
        image = film.read_combined()[..., :3].astype(np.float64)
        counts = film.pixel_samples()
        counts = np.full(box.shape, float(samples)) if counts is None else counts
        err = (image - ref) ** 2
        row = dict(label=label, device=device.info.label, size=args.size, max_samples=samples,
                   threshold=extra.get("adaptive_threshold"), seconds=round(seconds, 3),
                   samples_per_pixel=round(float(counts.mean()), 1),
                   box_samples_per_pixel=round(float(counts[box].mean()), 1),
                   rmse=float(np.sqrt(err.mean())), rmse_box=float(np.sqrt(err[box].mean())),
                   reference_samples=args.reference, reference_seconds=round(ref_seconds, 1))
        print(json.dumps(row))
        return row

    fixed = run("fixed", args.samples, {})
    for threshold in (float(t) for t in args.threshold.split(",")):
        adaptive = run("adaptive", args.samples, dict(use_adaptive_sampling=True, adaptive_threshold=threshold))
        # every pixel with the adaptive render's mean samples: the same samples spent evenly
        even = run("fixed, adaptive's mean samples", max(1, round(adaptive["samples_per_pixel"])), {})
        print(f"threshold {threshold}: {adaptive['seconds'] / fixed['seconds']:.2f}x the time of {args.samples} "
              f"fixed, {adaptive['samples_per_pixel']:.0f} samples per pixel, RMSE {adaptive['rmse'] / fixed['rmse']:.2f}x "
              f"(box {adaptive['rmse_box'] / fixed['rmse_box']:.2f}x); fixed at the same mean samples: RMSE "
              f"{even['rmse'] / fixed['rmse']:.2f}x in {even['seconds'] / fixed['seconds']:.2f}x the time")


if __name__ == "__main__":
    main()
