"""Inject the biases a user would see into CLRT's renders and check that tests/blender/compare.py catches them.

Input: the .npz files that the Blender tests save with CLRT_COMPARE_DUMP=DIR set (four Combined passes of each
comparison: CLRT seeds a, b and Cycles seeds a, b). For each comparison it prints the unmodified result (which
must pass) and, for each injected bias, whether compare.check fails:

  x1.03 whole image; x1.05 one quadrant (each of the four); x1.05 one 8x8 block (every block position, the
  fraction caught is printed); a colour shift at equal luminance (R +3%, G lowered to keep luminance); doubled
  noise (each CLRT render moved twice as far from the pair's mean).

    python scripts/inject_compare_bias.py DIR [--systematic 0.01] [--local-systematic 0.03]
"""

import argparse
import glob
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tests.blender import compare  # noqa: E402


def scaled(img, factor, rows=slice(None), cols=slice(None)):
    out = img.copy()
    out[rows, cols, :3] *= factor
    return out


def colour_shift(img, amount=0.03):
    """R x (1 + amount), G lowered so that each pixel's luminance is unchanged."""
    out = img.copy()
    r, g = img[..., 0].astype(np.float64), img[..., 1].astype(np.float64)
    out[..., 0] = r * (1 + amount)
    out[..., 1] = g - 0.2126 * amount * r / 0.7152
    return out


def doubled_noise(a, b):
    mean = (a + b) / 2
    return mean + 2 * (a - mean), mean + 2 * (b - mean)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("folder")
    ap.add_argument("--systematic", type=float, default=compare.SYSTEMATIC,
                    help="the whole image's allowance to check with")
    ap.add_argument("--local-systematic", type=float, default=None,
                    help="the quadrants' and blocks' allowance (a test that widens it: pass its value)")
    args = ap.parse_args()
    caught_all = True
    for path in sorted(glob.glob(os.path.join(args.folder, "*.npz"))):
        d = np.load(path)
        ca, cb, ya, yb = (d[k].astype(np.float32) for k in ("ca", "cb", "ya", "yb"))
        name = os.path.basename(path)[:-4]
        measured = compare.MEASURED_NOISE_RATIO.get(name)
        limit = None if measured is None else compare.NOISE_MARGIN * measured
        fails, report = compare.check(ca, cb, ya, yb, args.systematic, limit, local_systematic=args.local_systematic)
        h, w = ca.shape[:2]
        results = {}

        def caught(a, b):
            return bool(compare.check(a, b, ya, yb, args.systematic, limit, local_systematic=args.local_systematic)[0])

        results["x1.03"] = caught(scaled(ca, 1.03), scaled(cb, 1.03))
        quads = [(slice(0, h // 2), slice(0, w // 2)), (slice(0, h // 2), slice(w // 2, None)),
                 (slice(h // 2, None), slice(0, w // 2)), (slice(h // 2, None), slice(w // 2, None))]
        results["quadrant x1.05"] = sum(caught(scaled(ca, 1.05, *q), scaled(cb, 1.05, *q)) for q in quads) / 4
        hit = []
        for by in range(h // 8):
            for bx in range(w // 8):
                q = (slice(8 * by, 8 * by + 8), slice(8 * bx, 8 * bx + 8))
                if ya[q][..., :3].mean() < 1e-3:  # a black block (background) cannot show a scale factor
                    continue
                hit.append(caught(scaled(ca, 1.05, *q), scaled(cb, 1.05, *q)))
        results["block x1.05"] = float(np.mean(hit)) if hit else float("nan")
        results["colour shift"] = caught(colour_shift(ca), colour_shift(cb))
        results["doubled noise"] = caught(*doubled_noise(ca, cb))
        caught_all &= not fails and results["x1.03"] and results["colour shift"] and results["doubled noise"]
        worst = max(v for k, v in report.items() if k.startswith("worst_") and k != "worst_block_rel_diff")
        print(f"{name[:44]:44s} {'FAIL' if fails else 'pass'} worst {worst:.2f}"
              f" ratio {np.round(report['noise_ratio'], 2)} rel {np.round(100 * report['rel_mean_diff'], 2)}% | "
              + " ".join(f"{k}: {v if isinstance(v, bool) else round(v, 2)}" for k, v in results.items()))
        for f in fails:
            print("    ", f)
    return 0 if caught_all else 1


if __name__ == "__main__":
    sys.exit(main())
