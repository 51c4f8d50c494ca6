#!/usr/bin/env python3
"""Render CLRT's bundled core demo (a Cornell-like box built from core arrays, no Blender) to an image file.

    .venv/bin/python scripts/render_demo.py --out out/demo.png [--width 640 --height 480 --samples 64]

PNG/JPEG outputs get Blender's "Standard" view (sRGB); EXR stays scene-linear.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from addon.core import RenderSettings, Renderer  # noqa: E402
from addon.core.procedural import cornell_box  # noqa: E402


def linear_to_srgb(rgb):
    rgb = np.clip(rgb, 0.0, None)
    return np.where(rgb <= 0.0031308, 12.92 * rgb, 1.055 * np.power(rgb, 1 / 2.4) - 0.055)


def write_image(path, rgba):
    import OpenImageIO as oiio
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = rgba.shape[:2]
    if path.suffix.lower() == ".exr":
        spec, pixels = oiio.ImageSpec(w, h, 4, "float"), rgba.astype(np.float32)
    else:
        rgb = linear_to_srgb(rgba[..., :3])
        spec, pixels = oiio.ImageSpec(w, h, 3, "uint8"), (np.clip(rgb, 0, 1) * 255 + 0.5).astype(np.uint8)
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), spec) or not out.write_image(pixels):
        raise SystemExit(f"could not write {path}: {oiio.geterror()}")
    out.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/demo.png")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--device", default=None, help="OpenCL device: index, platform:device or name")
    args = ap.parse_args()

    start = time.perf_counter()
    renderer = Renderer(cornell_box(), args.device)
    print(f"CLRT demo on {renderer.device.info.label}: BVH {renderer.on_device.bvh.stats()}", flush=True)

    def progress(done, total, film):
        print(f"\rsample {done}/{total}", end="", flush=True)

    settings = RenderSettings(width=args.width, height=args.height, samples=args.samples, seed=args.seed)
    film = renderer.render(settings, on_sample=progress)
    write_image(args.out, film.read_combined())
    print(f"\nwrote {args.out} in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
