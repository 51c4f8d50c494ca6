"""Comparing CLRT with Cycles within bounds measured from the noise of both."""

import numpy as np

BLOCK = 8  # pixels per side of a comparison block
SIGMAS = 5.0  # a block may differ by this many standard deviations of its measured noise ...
SYSTEMATIC = 0.03  # ... plus this fraction of its value (the 3%: different samplers, filters, float paths)


def luminance(rgb):
    return rgb[..., :3] @ np.array([0.2126, 0.7152, 0.0722], np.float32)


def blocks(image, block=BLOCK):
    h, w = image.shape[:2]
    h2, w2 = h // block * block, w // block * block
    img = image[:h2, :w2]
    return img.reshape(h2 // block, block, w2 // block, block, *img.shape[2:]).mean(axis=(1, 3))


def block_noise(a, b):
    """Standard deviation of one render's block means, per block, from two renders that differ only in seed:
    var(a - b) = 2 var(a). Per-block estimates from one pair are themselves noisy, so they are floored at the
    image-wide median."""
    diff = np.abs(blocks(a) - blocks(b)) / np.sqrt(2.0)
    return np.maximum(diff, np.median(diff))


def compare(clrt_a, clrt_b, cycles_a, cycles_b, label):
    """Assert mean radiance within 3% and every block within the noise bound; returns a report dict."""
    lc, lc2, ly, ly2 = (luminance(x["Combined"]) for x in (clrt_a, clrt_b, cycles_a, cycles_b))
    mean_c, mean_y = float(lc.mean()), float(ly.mean())
    rel_mean = abs(mean_c - mean_y) / mean_y
    sigma = np.sqrt(block_noise(lc, lc2) ** 2 + block_noise(ly, ly2) ** 2)
    bc, by = blocks(lc), blocks(ly)
    bound = SIGMAS * sigma + SYSTEMATIC * np.maximum(bc, by) + 1e-4
    excess = np.abs(bc - by) / bound
    report = {"scene": label, "mean_clrt": mean_c, "mean_cycles": mean_y, "rel_mean_diff": rel_mean,
              "median_block_noise_rel": float(np.median(sigma / np.maximum(by, 1e-6))),
              "worst_block_ratio": float(excess.max()),
              "worst_block_rel_diff": float((np.abs(bc - by) / np.maximum(by, 1e-6)).max())}
    print(f"\n{label}: " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                  for k, v in report.items()))
    assert rel_mean < 0.03, f"{label}: mean radiance differs by {100 * rel_mean:.2f}% (CLRT {mean_c}, Cycles {mean_y})"
    assert excess.max() <= 1.0, (f"{label}: block {np.unravel_index(excess.argmax(), excess.shape)} differs by "
                                 f"{excess.max():.2f}x its bound")
    return report


def both_hit(clrt, cycles, far=1e9):
    """Pixels where every sample of both engines hit geometry (depth finite) and away from depth edges."""
    dc, dy = clrt["Depth"][..., 0], cycles["Depth"][..., 0]
    mask = (dc < far) & (dy < far)
    # Pixel-filter footprints straddling a silhouette average different surfaces: drop pixels where depth is not
    # locally linear (a plane seen at a grazing angle changes depth fast, but linearly).
    pad = np.pad(dy, 1, mode="edge")
    laplace = np.abs(pad[:-2, 1:-1] + pad[2:, 1:-1] + pad[1:-1, :-2] + pad[1:-1, 2:] - 4 * dy)
    smooth = laplace < 0.02 * np.maximum(dy, 1e-3)
    return mask & smooth
