"""numpy references of Blender's shader nodes as Cycles defines them (intern/cycles/kernel/svm/*.h, util/color.h),
written from those definitions in float64 for the shader-program tests (test_svm_nodes.py). Arrays broadcast:
floats are (N,), vectors and colours (N, 3)."""

import numpy as np

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def safe_divide(a, b):
    return np.where(b != 0, a / np.where(b != 0, b, 1), 0.0)


def safe_pow(a, b):
    a, b = np.broadcast_arrays(np.asarray(a, np.float64), np.asarray(b, np.float64))
    integer = b == np.trunc(b)
    with np.errstate(divide="ignore"):  # 0 ** negative: the a == 0 branch below answers 0
        mag = np.abs(a) ** b
        pos = np.abs(a) ** b
    odd = np.mod(np.trunc(b), 2) != 0
    neg = np.where(integer, np.where(odd, -mag, mag), 0.0)
    out = np.where(a < 0, neg, np.where(a == 0, 0.0, pos))
    return np.where(b == 0, 1.0, out)


def wrap(v, hi, lo):
    r = hi - lo
    return np.where(r != 0, v - r * np.floor((v - lo) / np.where(r != 0, r, 1)), lo)


def smoothmin(a, b, c):
    h = np.maximum(c - np.abs(a - b), 0) / np.where(c != 0, c, 1)
    return np.where(c != 0, np.minimum(a, b) - h ** 3 * c / 6.0, np.minimum(a, b))


def fract(a):
    return a - np.floor(a)


MATH = {
    "ADD": lambda a, b, c: a + b,
    "SUBTRACT": lambda a, b, c: a - b,
    "MULTIPLY": lambda a, b, c: a * b,
    "DIVIDE": lambda a, b, c: safe_divide(a, b),
    "MULTIPLY_ADD": lambda a, b, c: a * b + c,
    "POWER": lambda a, b, c: safe_pow(a, b),
    "LOGARITHM": lambda a, b, c: np.where((a > 0) & (b > 0), safe_divide(np.log(np.abs(a) + (a <= 0)),
                                                                          np.log(np.abs(b) + (b <= 0))), 0.0),
    "SQRT": lambda a, b, c: np.sqrt(np.maximum(a, 0)),
    "INVERSE_SQRT": lambda a, b, c: np.where(a > 0, 1 / np.sqrt(np.abs(a) + (a <= 0)), 0.0),
    "ABSOLUTE": lambda a, b, c: np.abs(a),
    "EXPONENT": lambda a, b, c: np.exp(a),
    "MINIMUM": lambda a, b, c: np.minimum(a, b),
    "MAXIMUM": lambda a, b, c: np.maximum(a, b),
    "LESS_THAN": lambda a, b, c: (a < b).astype(float),
    "GREATER_THAN": lambda a, b, c: (a > b).astype(float),
    "SIGN": lambda a, b, c: np.sign(a),
    "COMPARE": lambda a, b, c: (np.abs(a - b) <= np.maximum(c, 1e-5)).astype(float),
    "SMOOTH_MIN": lambda a, b, c: smoothmin(a, b, c),
    "SMOOTH_MAX": lambda a, b, c: -smoothmin(-a, -b, c),
    "ROUND": lambda a, b, c: np.floor(a + 0.5),
    "FLOOR": lambda a, b, c: np.floor(a),
    "CEIL": lambda a, b, c: np.ceil(a),
    "TRUNC": lambda a, b, c: np.trunc(a),
    "FRACT": lambda a, b, c: fract(a),
    "MODULO": lambda a, b, c: np.where(b != 0, np.fmod(a, np.where(b != 0, b, 1)), 0.0),
    "FLOORED_MODULO": lambda a, b, c: np.where(b != 0, a - np.floor(a / np.where(b != 0, b, 1)) * b, 0.0),
    "WRAP": lambda a, b, c: wrap(a, b, c),
    "SNAP": lambda a, b, c: np.floor(safe_divide(a, b)) * b,
    "PINGPONG": lambda a, b, c: np.where(b != 0, np.abs(fract((a - b) / np.where(b != 0, 2 * b, 1)) * b * 2 - b),
                                         0.0),
    "SINE": lambda a, b, c: np.sin(a),
    "COSINE": lambda a, b, c: np.cos(a),
    "TANGENT": lambda a, b, c: np.tan(a),
    "ARCSINE": lambda a, b, c: np.arcsin(np.clip(a, -1, 1)),
    "ARCCOSINE": lambda a, b, c: np.arccos(np.clip(a, -1, 1)),
    "ARCTANGENT": lambda a, b, c: np.arctan(a),
    "ARCTAN2": lambda a, b, c: np.arctan2(a, b),
    "SINH": lambda a, b, c: np.sinh(a),
    "COSH": lambda a, b, c: np.cosh(a),
    "TANH": lambda a, b, c: np.tanh(a),
    "RADIANS": lambda a, b, c: np.radians(a),
    "DEGREES": lambda a, b, c: np.degrees(a),
}


def _dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def safe_normalize(a):
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return np.where(n != 0, a / np.where(n != 0, n, 1), 0.0)


def _refract(a, b, eta):
    n = safe_normalize(b)
    d = _dot(n, a)
    k = 1 - eta[:, None] ** 2 * (1 - d * d)
    return np.where(k < 0, 0.0, eta[:, None] * a - (eta[:, None] * d + np.sqrt(np.maximum(k, 0))) * n)


# (vector result, value result) of Vector Math; s is the Scale (float)
VECTOR_MATH = {
    "ADD": lambda a, b, c, s: a + b,
    "SUBTRACT": lambda a, b, c, s: a - b,
    "MULTIPLY": lambda a, b, c, s: a * b,
    "DIVIDE": lambda a, b, c, s: safe_divide(a, b),
    "MULTIPLY_ADD": lambda a, b, c, s: a * b + c,
    "CROSS_PRODUCT": lambda a, b, c, s: np.cross(a, b),
    "PROJECT": lambda a, b, c, s: np.where(_dot(b, b) != 0, _dot(a, b) / np.where(_dot(b, b) != 0, _dot(b, b), 1)
                                           * b, 0.0),
    "REFLECT": lambda a, b, c, s: a - 2 * _dot(safe_normalize(b), a) * safe_normalize(b),
    "REFRACT": lambda a, b, c, s: _refract(a, b, s),
    "FACEFORWARD": lambda a, b, c, s: np.where(_dot(c, b) < 0, a, -a),
    "DOT_PRODUCT": lambda a, b, c, s: _dot(a, b)[:, 0],
    "DISTANCE": lambda a, b, c, s: np.linalg.norm(a - b, axis=-1),
    "LENGTH": lambda a, b, c, s: np.linalg.norm(a, axis=-1),
    "SCALE": lambda a, b, c, s: a * s[:, None],
    "NORMALIZE": lambda a, b, c, s: safe_normalize(a),
    "ABSOLUTE": lambda a, b, c, s: np.abs(a),
    "POWER": lambda a, b, c, s: safe_pow(a, b),
    "SIGN": lambda a, b, c, s: np.sign(a),
    "MINIMUM": lambda a, b, c, s: np.minimum(a, b),
    "MAXIMUM": lambda a, b, c, s: np.maximum(a, b),
    "FLOOR": lambda a, b, c, s: np.floor(a),
    "CEIL": lambda a, b, c, s: np.ceil(a),
    "FRACTION": lambda a, b, c, s: fract(a),
    "MODULO": lambda a, b, c, s: MATH["MODULO"](a, b, None),
    "WRAP": lambda a, b, c, s: wrap(a, b, c),
    "SNAP": lambda a, b, c, s: np.floor(safe_divide(a, b)) * b,
    "SINE": lambda a, b, c, s: np.sin(a),
    "COSINE": lambda a, b, c, s: np.cos(a),
    "TANGENT": lambda a, b, c, s: np.tan(a),
}


def rgb_to_hsv(rgb):
    rgb = np.asarray(rgb, np.float64)
    cmax, cmin = rgb.max(axis=-1), rgb.min(axis=-1)
    delta = cmax - cmin
    s = np.where(cmax != 0, delta / np.where(cmax != 0, cmax, 1), 0.0)
    c = (cmax[:, None] - rgb) / np.where(delta != 0, delta, 1)[:, None]
    h = np.where(rgb[:, 0] == cmax, c[:, 2] - c[:, 1],
                 np.where(rgb[:, 1] == cmax, 2 + c[:, 0] - c[:, 2], 4 + c[:, 1] - c[:, 0])) / 6
    h = np.where(h < 0, h + 1, h)
    h = np.where(s != 0, h, 0.0)
    return np.stack([h, s, cmax], axis=-1)


def hsv_to_rgb(hsv):
    h, s, v = (np.asarray(hsv, np.float64)[:, k] for k in range(3))
    h = np.where(h == 1, 0.0, h) * 6
    i = np.floor(h)
    f = h - i
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    table = [np.stack(x, -1) for x in ((v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q))]
    k = np.clip(i, 0, 5).astype(int)
    k = np.where((i < 0) | (i > 5), 5, k)
    out = np.choose(k[:, None], table)
    return np.where((s == 0)[:, None], np.stack([v, v, v], -1), out)


def rgb_to_hsl(rgb):
    cmax, cmin = rgb.max(axis=-1), rgb.min(axis=-1)
    l = np.minimum(1.0, (cmax + cmin) / 2)
    d = cmax - cmin
    dd = np.where(d != 0, d, 1)
    s = np.where(l > 0.5, d / np.where(2 - cmax - cmin != 0, 2 - cmax - cmin, 1), d / np.where(cmax + cmin != 0,
                                                                                                cmax + cmin, 1))
    r, g, b = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    h = np.where(cmax == r, (g - b) / dd + np.where(g < b, 6, 0), np.where(cmax == g, (b - r) / dd + 2,
                                                                           (r - g) / dd + 4)) / 6
    same = cmax == cmin
    return np.stack([np.where(same, 0, h), np.where(same, 0, s), l], -1)


def hsl_to_rgb(hsl):
    h6 = hsl[:, 0] * 6
    n = np.clip(np.stack([np.abs(h6 - 3) - 1, 2 - np.abs(h6 - 2), 2 - np.abs(h6 - 4)], -1), 0, 1)
    chroma = (1 - np.abs(2 * hsl[:, 2] - 1)) * hsl[:, 1]
    return (n - 0.5) * chroma[:, None] + hsl[:, 2:3]


def blend(mode, t, c1, c2):
    """Mix Color, as Cycles' svm_mix; t (N,), colours (N, 3)."""
    t = t[:, None]
    tm = 1 - t
    lerp = lambda x: tm * c1 + t * x
    if mode == "MIX":
        return lerp(c2)
    if mode == "ADD":
        return lerp(c1 + c2)
    if mode == "MULTIPLY":
        return lerp(c1 * c2)
    if mode == "SUBTRACT":
        return lerp(c1 - c2)
    if mode == "SCREEN":
        return 1 - (tm + t * (1 - c2)) * (1 - c1)
    if mode == "DIVIDE":
        return np.where(c2 != 0, tm * c1 + t * c1 / np.where(c2 != 0, c2, 1), c1)
    if mode == "DIFFERENCE":
        return lerp(np.abs(c1 - c2))
    if mode == "EXCLUSION":
        return lerp(c1 + c2 - 2 * c1 * c2)
    if mode == "DARKEN":
        return lerp(np.minimum(c1, c2))
    if mode == "LIGHTEN":
        return lerp(np.maximum(c1, c2))
    if mode == "OVERLAY":
        return np.where(c1 < 0.5, c1 * (tm + 2 * t * c2), 1 - (tm + 2 * t * (1 - c2)) * (1 - c1))
    if mode == "DODGE":
        tmp = 1 - t * c2
        return np.where(c1 != 0, np.where(tmp <= 0, 1.0, np.minimum(c1 / np.where(tmp != 0, tmp, 1), 1.0)), c1)
    if mode == "BURN":
        tmp = tm + t * c2
        return np.where(tmp <= 0, 0.0, np.clip(1 - (1 - c1) / np.where(tmp != 0, tmp, 1), 0, 1))
    if mode in ("HUE", "COLOR"):
        hsv2 = rgb_to_hsv(c2)
        hsv = rgb_to_hsv(c1)
        hsv[:, 0] = hsv2[:, 0]
        if mode == "COLOR":
            hsv[:, 1] = hsv2[:, 1]
        return np.where((hsv2[:, 1] == 0)[:, None], c1, lerp(hsv_to_rgb(hsv)))
    if mode == "SATURATION":
        hsv = rgb_to_hsv(c1)
        hsv2 = rgb_to_hsv(c2)
        s = hsv[:, 1].copy()
        hsv[:, 1] = tm[:, 0] * s + t[:, 0] * hsv2[:, 1]
        return np.where((s == 0)[:, None], c1, hsv_to_rgb(hsv))
    if mode == "VALUE":
        hsv = rgb_to_hsv(c1)
        hsv2 = rgb_to_hsv(c2)
        hsv[:, 2] = tm[:, 0] * hsv[:, 2] + t[:, 0] * hsv2[:, 2]
        return hsv_to_rgb(hsv)
    if mode == "SOFT_LIGHT":
        scr = 1 - (1 - c2) * (1 - c1)
        return tm * c1 + t * ((1 - c1) * c2 * c1 + c1 * scr)
    if mode == "LINEAR_LIGHT":
        return c1 + t * (2 * c2 - 1)
    raise KeyError(mode)


def smoothstep(e0, e1, x):
    t = (x - e0) / np.where(e1 - e0 != 0, e1 - e0, 1)
    return np.where(x < e0, 0.0, np.where(x >= e1, 1.0, (3 - 2 * t) * t * t))


def smootherstep(e0, e1, x):
    x = np.clip(safe_divide(x - e0, e1 - e0), 0, 1)
    return x ** 3 * (x * (x * 6 - 15) + 10)


def map_range(kind, clamp, v, fmin, fmax, tmin, tmax, steps):
    if kind == "LINEAR":
        f = safe_divide(v - fmin, fmax - fmin)
    elif kind == "STEPPED":
        f = safe_divide(v - fmin, fmax - fmin)
        f = np.where(steps > 0, np.floor(f * (steps + 1)) / np.where(steps > 0, steps, 1), 0.0)
    elif kind == "SMOOTHSTEP":
        f = np.where(fmin > fmax, 1 - smoothstep(fmax, fmin, v), smoothstep(fmin, fmax, v))
    else:
        f = np.where(fmin > fmax, 1 - smootherstep(fmax, fmin, v), smootherstep(fmin, fmax, v))
    r = tmin + f * (tmax - tmin)
    if clamp and kind in ("LINEAR", "STEPPED"):
        r = np.where(tmin > tmax, np.clip(r, tmax, tmin), np.clip(r, np.minimum(tmin, tmax), tmax))
    return r


def table_lookup(table, f, interpolate, extrapolate=False):
    """Cycles' rgb_ramp_lookup over a (S, 4) table."""
    size = table.shape[0]
    out = np.empty((f.size, 4))
    lo, hi = f < 0, f > 1
    g = np.clip(f, 0, 1) * (size - 1)
    i = np.clip(g.astype(int), 0, size - 1)
    t = g - i
    r = table[i].astype(np.float64)
    nxt = table[np.minimum(i + 1, size - 1)]
    r = np.where(((t > 0) & interpolate)[:, None], (1 - t)[:, None] * r + t[:, None] * nxt, r)
    out[:] = r
    if extrapolate:
        out[lo] = table[0] + (table[0] - table[1]) * (-f[lo])[:, None] * (size - 1)
        out[hi] = table[-1] + (table[-1] - table[-2]) * (f[hi] - 1)[:, None] * (size - 1)
    return out


def fresnel_dielectric_cos(cosi, eta):
    c = np.abs(cosi)
    g = eta * eta - 1 + c * c
    gs = np.sqrt(np.maximum(g, 0))
    A = (gs - c) / np.where(gs + c != 0, gs + c, 1)
    B = (c * (gs + c) - 1) / np.where(c * (gs - c) + 1 != 0, c * (gs - c) + 1, 1)
    return np.where(g > 0, 0.5 * A * A * (1 + B * B), 1.0)


def euler_matrix(r):
    """(N, 3, 3) rotation of XYZ Euler angles (Blender: X first, then Y, then Z)."""
    out = []
    for x, y, z in r:
        rx = np.array([[1, 0, 0], [0, np.cos(x), -np.sin(x)], [0, np.sin(x), np.cos(x)]])
        ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
        rz = np.array([[np.cos(z), -np.sin(z), 0], [np.sin(z), np.cos(z), 0], [0, 0, 1]])
        out.append(rz @ ry @ rx)
    return np.array(out)


def mapping(kind, v, loc, rot, scale):
    m = euler_matrix(rot)
    if kind == "POINT":
        return np.einsum("nij,nj->ni", m, v * scale) + loc
    if kind == "TEXTURE":
        return safe_divide(np.einsum("nji,nj->ni", m, v - loc), scale)
    if kind == "VECTOR":
        return np.einsum("nij,nj->ni", m, v * scale)
    return safe_normalize(np.einsum("nij,nj->ni", m, safe_divide(v, scale)))


# --- spectral nodes (kernels/svm_spectral.cl) --------------------------------------------------------------------
def cie_1931_table():
    """(81, 3) float64: the kernel's CIE 1931 table at 5 nm from 380 nm, read from the kernel source (its values
    are checked against the CIE's published properties in tests/core/test_svm_spectral.py)."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[2] / "addon" / "kernels" / "svm_spectral.cl").read_text()
    body = text[text.index("svm_cie_1931[SVM_CIE_COUNT * 3] = {"):]
    body = re.sub(r"/\*.*?\*/", "", body[body.index("{") + 1:body.index("};")])
    return np.array([float(v.strip().rstrip("f")) for v in body.split(",")], np.float64).reshape(81, 3)


XYZ_TO_REC709 = np.array([[3.2404542, -1.5371385, -0.4985314],  # D65 white, the sRGB specification's matrix
                          [-0.9692660, 1.8760108, 0.0415560],
                          [0.0556434, -0.2040259, 1.0572252]])
REC709_LUMINANCE = np.array([0.2126729, 0.7151522, 0.0721750])


def wavelength(nm, table):
    """Cycles' Wavelength node: the table rounded to 4 decimals (as Cycles tabulates it), interpolated linearly
    with the index truncated toward zero (black outside [0, 80)), to Rec.709, / 2.52, clamped at zero."""
    rounded = np.round(table, 4)
    x = (np.asarray(nm, np.float64) - 380.0) / 5.0
    i = np.trunc(x).astype(np.int64)
    inside = (i >= 0) & (i < 80) & (x > -1)
    k = np.clip(i, 0, 79)
    t = (x - k)[:, None]
    xyz = rounded[k] + t * (rounded[k + 1] - rounded[k])
    rgb = xyz @ XYZ_TO_REC709.T / 2.52
    return np.where(inside[:, None], np.maximum(rgb, 0.0), 0.0)


def blackbody(kelvin, table, step_nm=5.0, first_nm=380.0):
    """Cycles' Blackbody node's definition: Planck's radiance at the temperature clamped to [800, 12000] K,
    weighted by the colour matching functions `table` (rows every step_nm from first_nm), in Rec.709, normalised
    to luminance 1, clamped at zero."""
    t = np.clip(np.asarray(kelvin, np.float64), 800.0, 12000.0)
    um = (first_nm + step_nm * np.arange(table.shape[0])) * 1e-3
    radiance = 1.0 / (um[None, :] ** 5 * np.expm1(1.4388e4 / (um[None, :] * t[:, None])))
    rgb = (radiance @ table) @ XYZ_TO_REC709.T
    return np.maximum(rgb / (rgb @ REC709_LUMINANCE)[:, None], 0.0)
