"""Equirectangular environments: Blender's direction <-> (u, v) mapping, the radiance lookup, and the luminance
importance-sampling table kernels/environment.cl draws world directions from.

Mapping (Cycles' equirectangular projection, Blender's default Environment Texture): for a unit direction d in the
environment's frame, u = 0.5 - atan2(d.y, d.x) / (2 pi), v = 0.5 + atan2(d.z, hypot(d.x, d.y)) / pi. So u = 0.5
looks along +x, u = 0.25 along +y, u = 0 (= 1) along -x, v = 1 is the zenith (+z). The texture is looked up
bilinearly (or Closest), repeating in u and in v: Cycles repeats environment images in v too, so within half a texel
of a pole the top and bottom rows blend (measured in bpy's Cycles: half the top row's value at the zenith).

Importance table: the map is cut into a grid of cells (the texture's size, or a coarser grid for big maps). Each
cell's weight is the mean over the cell of the interpolated luminance (integrated exactly, so every cell where the
looked-up radiance is not zero has a weight above zero, and MIS never meets a direction it cannot sample, short of
float32 rounding a cell's probability to zero) times the cell's solid angle. Sampling picks a row from the marginal CDF, a cell in it from that row's conditional
CDF, and a uniform point in the cell; the solid-angle pdf of a direction is pdf_uv / (2 pi^2 cos(elevation)).

Buffer layout (float32): the marginal CDF over rows (height + 1 values, 0 ... 1), then one conditional CDF per row
(width + 1 values each). Probabilities are differences of neighbouring CDF values, in the kernel and here alike,
so the pdf is exactly the chance the float search lands in a cell.

The functions below are the host side and a float64 reference the tests hold the kernel to.
"""

import numpy as np

from .gpu_types import LUMINANCE

MAX_TABLE_WIDTH = 2048  # cells across; a bigger map is integrated onto a coarser grid (height: width / 2 at most)
ROWS_PER_CHUNK = 256  # texel rows integrated at a time when building the table


def direction_to_uv(d):
    """(..., 2) equirectangular (u, v) of (..., 3) directions in the environment frame (float64)."""
    d = np.asarray(d, np.float64)
    u = 0.5 - np.arctan2(d[..., 1], d[..., 0]) / (2 * np.pi)
    v = 0.5 + np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1])) / np.pi
    return np.stack([u, v], axis=-1)


def uv_to_direction(uv):
    """Unit directions (..., 3) for (..., 2) equirectangular coordinates (float64): the inverse of direction_to_uv."""
    uv = np.asarray(uv, np.float64)
    phi = (0.5 - uv[..., 0]) * 2 * np.pi
    elevation = (uv[..., 1] - 0.5) * np.pi
    c = np.cos(elevation)
    return np.stack([c * np.cos(phi), c * np.sin(phi), np.sin(elevation)], axis=-1)


def lookup(texture, uv):
    """(..., 4) float64 texels at (..., 2) uv: bilinear (or Closest), repeating in u and v."""
    px = np.asarray(texture.pixels, np.float64)
    h, w = px.shape[:2]
    uv = np.asarray(uv, np.float64)
    x, y = uv[..., 0] * w, uv[..., 1] * h
    if texture.interpolation == "Closest":
        return px[np.mod(np.floor(y).astype(np.int64), h), np.mod(np.floor(x).astype(np.int64), w)]
    x, y = x - 0.5, y - 0.5
    fx, fy = np.floor(x), np.floor(y)
    tx, ty = (x - fx)[..., None], (y - fy)[..., None]
    ix, iy = fx.astype(np.int64), fy.astype(np.int64)
    x0, x1 = np.mod(ix, w), np.mod(ix + 1, w)
    y0, y1 = np.mod(iy, h), np.mod(iy + 1, h)
    a = px[y0, x0] * (1 - tx) + px[y0, x1] * tx
    b = px[y1, x0] * (1 - tx) + px[y1, x1] * tx
    return a * (1 - ty) + b * ty


def _axis_integrals(values, cells, linear):
    """Integrals over `cells` equal cells of [0, N] (texel units) of the function interpolated from values (..., N)
    along the last axis, repeating beyond the ends: piecewise linear between texel centres (linear) or constant
    per texel."""
    n = values.shape[-1]
    bounds = np.linspace(0.0, n, cells + 1)
    if linear:
        # Knots at texel centres -0.5, 0.5, ..., n + 0.5 (one extra each side from the repetition).
        knots = np.concatenate([values[..., -1:], values, values[..., :1]], axis=-1)
        prefix = np.concatenate([np.zeros_like(knots[..., :1]),
                                 np.cumsum(0.5 * (knots[..., :-1] + knots[..., 1:]), axis=-1)], axis=-1)
        s = bounds + 0.5
        k = np.minimum(np.floor(s).astype(np.int64), n)
        t = s - k
        a, b = knots[..., k], knots[..., k + 1]
        antiderivative = prefix[..., k] + a * t + (b - a) * (0.5 * t * t)
    else:
        prefix = np.concatenate([np.zeros_like(values[..., :1]), np.cumsum(values, axis=-1)], axis=-1)
        k = np.minimum(np.floor(bounds).astype(np.int64), n - 1)
        antiderivative = prefix[..., k] + values[..., k] * (bounds - k)
    return np.diff(antiderivative, axis=-1)


def table_size(texture):
    """(width, height) of the importance grid for a texture."""
    h, w = texture.pixels.shape[:2]
    width = min(w, MAX_TABLE_WIDTH)
    return width, min(h, max(width // 2, 1))


def cell_weights(texture, multiplier=(1.0, 1.0, 1.0), size=None):
    """(height, width) float64: each cell's solid angle x the mean over the cell (in uv) of the interpolated
    luminance of multiplier x texture."""
    width, height = size if size is not None else table_size(texture)
    px = np.asarray(texture.pixels)
    h, w = px.shape[:2]
    weights = np.asarray(multiplier, np.float64).reshape(3) * LUMINANCE
    linear = texture.interpolation != "Closest"
    along_u = np.empty((h, width))
    for r in range(0, h, ROWS_PER_CHUNK):  # float64 work arrays for a few hundred rows at a time, not a whole 8k map
        rows = px[r:r + ROWS_PER_CHUNK, :, :3].astype(np.float64)
        lum = np.maximum(rows @ weights, 0.0)  # a negative texel would make a negative pdf: treat it as black
        along_u[r:r + ROWS_PER_CHUNK] = _axis_integrals(lum, width, linear)
    cells = _axis_integrals(along_u.T, height, linear).T  # (height, width)
    mean = cells / ((w / width) * (h / height))  # mean luminance over each cell
    elevation = (np.arange(height + 1) / height - 0.5) * np.pi
    band = np.diff(np.sin(elevation))  # solid angle of a row band / (2 pi)
    return mean * (band / width)[:, None] * (2 * np.pi)


def mean_color(texture):
    """The map's solid-angle mean RGB (what a world of it sends, averaged over the sphere), float64."""
    px = np.asarray(texture.pixels)
    h = px.shape[0]
    # Along u the interpolant repeats, so its mean there is the mean of the texels, Linear or Closest.
    rows = np.concatenate([px[r:r + ROWS_PER_CHUNK, :, :3].astype(np.float64).mean(axis=1)
                           for r in range(0, h, ROWS_PER_CHUNK)]).T  # (3, h)
    bands = _axis_integrals(rows, h, texture.interpolation != "Closest")  # per texel row
    elevation = (np.arange(h + 1) / h - 0.5) * np.pi
    # Each row band's mean times its solid angle share; rows are thin enough that cos(elevation) is taken as
    # constant across one (the same approximation the table makes).
    return (bands * (0.5 * np.diff(np.sin(elevation)))).sum(axis=1)


def _cdf(p):
    """CDF (..., n + 1) from non-negative weights (..., n); a row without weight becomes uniform."""
    total = p.sum(axis=-1, keepdims=True)
    p = np.where(total > 0, p, 1.0)
    c = np.concatenate([np.zeros_like(p[..., :1]), np.cumsum(p, axis=-1)], axis=-1)
    c /= c[..., -1:]
    c[..., -1] = 1.0
    return c


def build_table(texture, multiplier=(1.0, 1.0, 1.0), size=None):
    """(float32 table for kernels/environment.cl, (width, height))."""
    width, height = size if size is not None else table_size(texture)
    w = cell_weights(texture, multiplier, (width, height))
    if not w.sum() > 0:  # a black map: sample the sphere uniformly (cell weight = solid angle)
        w = cell_weights(type(texture)(np.ones_like(texture.pixels), "Closest"), (1, 1, 1), (width, height))
    marginal = _cdf(w.sum(axis=1))
    conditional = _cdf(w)
    table = np.concatenate([marginal.astype(np.float32), conditional.astype(np.float32).reshape(-1)])
    return table, (width, height)


# --- float64 reference of the kernel's sampling, for the tests ----------------------------------------------------
def _split(table, size):
    width, height = size
    t = np.asarray(table, np.float64)
    return t[:height + 1], t[height + 1:].reshape(height, width + 1)


def sample_uv(table, size, u1, u2):
    """((N, 2) uv, (N,) pdf in uv) of the kernel's sampling for random numbers u1 (column) and u2 (row)."""
    width, height = size
    marginal, conditional = _split(table, size)
    u1, u2 = np.asarray(u1, np.float64), np.asarray(u2, np.float64)
    j = np.searchsorted(marginal[1:height], u2, side="right")
    p_row = marginal[j + 1] - marginal[j]
    rows = conditional[j]
    i = np.sum(rows[:, 1:width] <= u1[:, None], axis=1)
    p_col = rows[np.arange(len(i)), i + 1] - rows[np.arange(len(i)), i]
    fu = (u1 - rows[np.arange(len(i)), i]) / p_col
    fv = (u2 - marginal[j]) / p_row
    uv = np.stack([(i + fu) / width, (j + fv) / height], axis=-1)
    return uv, p_row * p_col * width * height


def direction_pdf(table, size, d):
    """Solid-angle pdf (N,) with which the kernel's sampling draws environment-frame directions d (N, 3)."""
    width, height = size
    marginal, conditional = _split(table, size)
    uv = direction_to_uv(d)
    i = np.clip(np.floor(uv[:, 0] * width).astype(np.int64), 0, width - 1)
    j = np.clip(np.floor(uv[:, 1] * height).astype(np.int64), 0, height - 1)
    p_uv = (marginal[j + 1] - marginal[j]) * (conditional[j, i + 1] - conditional[j, i]) * width * height
    cos_elevation = np.hypot(d[:, 0], d[:, 1])
    return np.where(cos_elevation > 0, p_uv / (2 * np.pi ** 2 * np.maximum(cos_elevation, 1e-300)), 0.0)
