"""The pixel filter: Blackman-Harris (Cycles' default) of a given width in pixels, importance-sampled through a
table of its inverse CDF that the camera kernel interpolates.

As in Cycles, Blender's Filter Width is not the Blackman-Harris window's full extent: Cycles spreads the window over
twice the width (its filter_table), so the default 1.5 px has a 3 px footprint, most of its weight within the
middle 1.5 px."""

import numpy as np

TABLE_SIZE = 256  # kernels/camera.cl FILTER_TABLE_SIZE


def blackman_harris(x, width):
    """The (unnormalised) filter at offset x pixels, zero beyond width / 2."""
    n = np.clip(np.asarray(x, np.float64) / width + 0.5, 0.0, 1.0)
    w = (0.35875 - 0.48829 * np.cos(2 * np.pi * n) + 0.14128 * np.cos(4 * np.pi * n)
         - 0.01168 * np.cos(6 * np.pi * n))
    return np.where(np.abs(x) <= 0.5 * width, w, 0.0)


FOOTPRINT_PER_WIDTH = 2.0  # Cycles' Blackman-Harris window spans twice the Filter Width


def filter_table(width):
    """Offsets (pixels) at TABLE_SIZE evenly spaced CDF values in [0, 1] for Blender's Filter Width `width`; all
    zero for a width of (near) 0."""
    if width <= 1e-6:
        return np.zeros(TABLE_SIZE, np.float32)
    extent = FOOTPRINT_PER_WIDTH * width
    xs = np.linspace(-0.5 * extent, 0.5 * extent, 4097)
    pdf = blackman_harris(xs, extent)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(xs))])
    cdf /= cdf[-1]
    return np.interp(np.linspace(0.0, 1.0, TABLE_SIZE), cdf, xs).astype(np.float32)
