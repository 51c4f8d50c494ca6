"""Shader-program nodes against numpy references of Cycles' definitions (svm_reference.py): each node is encoded
by core/svm.py, run by the device interpreter (kernels/svm_run.cl) through the probe kernel
(kernels/svm_probes.cl) over thousands of random inputs, and compared with the float64 reference computed from
the same float32 inputs.

Tolerance: float32 evaluation of the same formula, 1e-4 relative plus 1e-5 absolute (transcendental functions
in OpenCL are within a few ulp). Functions with jumps (floor, comparisons, modulo, ...) can land on the other side
of a jump when float32 and float64 round an intermediate differently: at most 0.2% of the items may differ there,
and only those items whose reference has a jump within 1e-4 of the input; everything else must match.
Logarithm to a base near 1 divides by log(b) near 0: there the allowance grows by what an absolute error of 2^-21
in each log makes of the quotient (the OpenCL C spec's bound for log in [0.5, 2] under
-cl-fast-relaxed-math, which GPU builds use; an H200 missed the plain tolerance on 1 of 4000 items, 5748.87 for
5747.75, base 1.0001)."""

import numpy as np
import pytest

from addon.core import svm
from addon.core.svm import ProgramBuilder
from tests.core import svm_reference as ref
from tests.core.probes import probe_kernel

N = 4000
RNG = np.random.default_rng(15)


def run_program(device, build, inputs, geom=None):
    """Encode build(builder, *input values) and run it over N items; returns (N, 4) float32."""
    b = ProgramBuilder()
    values = [b.preloaded(k) for k in range(len(inputs))]
    result = build(b, *values)
    program = b.finish(keep=[result])
    count = inputs[0].shape[0] if inputs else geom.shape[0] // 4
    packed = np.ascontiguousarray(np.stack([np.asarray(x, np.float32).reshape(count, 4) for x in inputs], 1)
                                  if inputs else np.zeros((count, 1, 4), np.float32))
    if geom is None:
        geom = np.zeros((count * 4, 4), np.float32)
        geom[1::4, 2] = 1.0
        geom[2::4, 2] = 1.0
    out = np.zeros((count, 4), np.float32)
    tex = device.upload(np.zeros(1, np.dtype([("layout", (np.int32, 4))])))
    texels = device.upload(np.zeros((1, 4), np.float32))
    out_buf = device.empty(out.nbytes)
    kernel = probe_kernel(device, "svm_probe")
    kernel(device.queue, (count,), None, device.upload(program.records), device.upload(packed),
           np.int32(len(inputs)), device.upload(np.asarray(geom, np.float32)), tex, texels, out_buf,
           np.int32(program.registers[result]), np.int32(count))
    device.cl.enqueue_copy(device.queue, out, out_buf)
    return out


def f4(x):
    """(N,) floats or (N, 3) vectors as (N, 4) float32 registers."""
    x = np.asarray(x, np.float32)
    out = np.zeros((x.shape[0], 4), np.float32)
    if x.ndim == 1:
        out[:] = x[:, None]
    else:
        out[:, :x.shape[1]] = x
    return out


def assert_close(got, want, inputs_jump=None, what="", allowance=0.0):
    """`allowance`: absolute error allowed on top of the float32 tolerance (per item or one number)."""
    want = np.asarray(want, np.float64)
    got = np.asarray(got, np.float64)
    finite = np.isfinite(want)
    bad = ~(np.abs(got - want) <= 1e-5 + 1e-4 * np.abs(want) + allowance) & finite
    if want.ndim > 1:
        bad = bad.any(axis=-1)
    if inputs_jump is not None:
        allowed = inputs_jump if inputs_jump.ndim == 1 else inputs_jump.any(axis=-1)
        assert not (bad & ~allowed).any(), f"{what}: {int((bad & ~allowed).sum())} items differ away from a jump"
        assert bad.sum() <= 0.002 * bad.size, f"{what}: {int(bad.sum())} items differ at jumps"
    else:
        idx = np.flatnonzero(bad)[:3]
        assert not bad.any(), f"{what}: {int(bad.sum())} items differ, e.g. got {got[idx]} want {want[idx]}"


def near_jump(f, *args, eps=1e-4):
    """Whether the reference f jumps within eps of the inputs (any argument nudged by eps relative)."""
    base = np.asarray(f(*args), np.float64)
    jump = np.zeros(base.shape, bool)
    for k, a in enumerate(args):
        if a is None:
            continue
        for s in (-1, 1):
            moved = list(args)
            moved[k] = a + s * eps * (1 + np.abs(a))
            jump |= np.abs(np.asarray(f(*moved)) - base) > 1e-3 * (1 + np.abs(base))
    return jump


def log_quotient_allowance(a, b, want):
    """The error of log(a) / log(b) when each log is off by up to 2^-21 absolute (module docstring):
    |d(la / lb)| <= e / |lb| + e |la / lb| / |lb|."""
    lb = np.abs(np.log(np.where(b > 0, b, 1.0)))
    with np.errstate(divide="ignore"):
        return np.where((a > 0) & (b > 0) & (lb > 0), 2.0 ** -21 * (1 + np.abs(want)) / lb, 0.0)


JUMPY_MATH = {"LESS_THAN", "GREATER_THAN", "SIGN", "COMPARE", "ROUND", "FLOOR", "CEIL", "TRUNC", "FRACT",
              "MODULO", "FLOORED_MODULO", "WRAP", "SNAP", "PINGPONG", "POWER", "ARCTAN2"}


def math_inputs(op):
    a = RNG.uniform(-4, 4, N)
    b = RNG.uniform(-4, 4, N)
    c = RNG.uniform(-1, 2, N)
    if op in ("POWER",):
        b = np.where(RNG.random(N) < 0.3, np.round(b), b)  # integer exponents of negative bases
    if op in ("ARCSINE", "ARCCOSINE"):
        a = RNG.uniform(-1.5, 1.5, N)
    if op in ("SINH", "COSH", "EXPONENT"):
        a = RNG.uniform(-10, 10, N)
    a[:8] = 0.0
    b[4:12] = 0.0  # safe division, modulo and snap by zero
    return [x.astype(np.float32) for x in (a, b, c)]


@pytest.mark.parametrize("op", sorted(svm.MATH_OPS))
@pytest.mark.parametrize("clamp", [False, True])
def test_math(device, op, clamp):
    a, b, c = math_inputs(op)
    got = run_program(device, lambda p, x, y, z: p.math(op, x, y, z, clamp=clamp), [f4(a), f4(b), f4(c)])[:, 0]
    f = lambda a, b, c: np.clip(ref.MATH[op](a, b, c), 0, 1) if clamp else ref.MATH[op](a, b, c)
    want = f(a.astype(np.float64), b.astype(np.float64), c.astype(np.float64))
    jump = near_jump(f, a.astype(np.float64), b.astype(np.float64), c.astype(np.float64)) \
        if op in JUMPY_MATH else None
    if op == "TANGENT":  # tan near its poles: compare where it is tame
        want = np.where(np.abs(np.cos(a)) > 1e-2, want, np.nan)
    allowance = log_quotient_allowance(a.astype(np.float64), b.astype(np.float64), want) \
        if op == "LOGARITHM" else 0.0
    assert_close(got, want, jump, op, allowance)


@pytest.mark.parametrize("op", sorted(svm.VECTOR_MATH_OPS))
def test_vector_math(device, op):
    a, b, c = (RNG.uniform(-3, 3, (N, 3)).astype(np.float32) for _ in range(3))
    scale = RNG.uniform(-2, 2, N).astype(np.float32)
    if op == "REFRACT":
        scale = RNG.uniform(0.5, 2, N).astype(np.float32)
        a = ref.safe_normalize(a.astype(np.float64)).astype(np.float32)
    b[:5] = 0.0
    value = op in svm.VECTOR_MATH_VALUE_OPS
    flags = svm.SVM_FLAG_VALUE if value else 0

    def build(p, x, y, z, s):
        d = s if op in ("SCALE", "REFRACT") else z
        return p.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS[op], (x, y, d), flags)

    got = run_program(device, build, [f4(a), f4(b), f4(c), f4(scale)])
    f = lambda a, b, c, s: ref.VECTOR_MATH[op](a, b, c, s)
    args = [x.astype(np.float64) for x in (a, b, c, scale)]
    want = f(*args)
    got = got[:, 0] if value else got[:, :3]
    jumpy = op in ("SIGN", "FLOOR", "CEIL", "FRACTION", "MODULO", "WRAP", "SNAP", "FACEFORWARD", "POWER")
    jump = near_jump(f, *args) if jumpy else None
    if op == "TANGENT":
        want = np.where(np.abs(np.cos(args[0])) > 1e-2, want, np.nan)
    assert_close(got, want, jump, op)


@pytest.mark.parametrize("mode", sorted(svm.BLEND_MODES))
@pytest.mark.parametrize("clamp", [False, True])
def test_mix_color(device, mode, clamp):
    t = RNG.uniform(-0.2, 1.2, N).astype(np.float32)
    c1 = RNG.uniform(-0.1, 1.3, (N, 3)).astype(np.float32)
    c2 = RNG.uniform(-0.1, 1.3, (N, 3)).astype(np.float32)
    c2[:20] = c2[:20, :1]  # greys: no hue or saturation to take
    c1[20:40] = 0.0
    flags = (svm.SVM_FLAG_CLAMP if clamp else 0) | svm.SVM_FLAG_CLAMP_FACTOR
    got = run_program(device, lambda p, f, x, y: p.emit(svm.SVM_MIX, svm.SVM_MIX_COLOR + svm.BLEND_MODES[mode],
                                                          (f, x, y), flags), [f4(t), f4(c1), f4(c2)])[:, :3]
    f = lambda t, c1, c2: (np.clip(ref.blend(mode, np.clip(t, 0, 1), c1, c2), 0, 1) if clamp
                           else ref.blend(mode, np.clip(t, 0, 1), c1, c2))
    args = [x.astype(np.float64) for x in (t, c1, c2)]
    jumpy = mode in ("HUE", "SATURATION", "VALUE", "COLOR", "OVERLAY", "DODGE", "BURN", "DIVIDE")
    assert_close(got, f(*args), near_jump(f, *args) if jumpy else None, mode)


def test_mix_float_and_vector(device):
    t = RNG.uniform(-0.5, 1.5, N).astype(np.float32)
    a, b = (RNG.uniform(-2, 2, (N, 3)).astype(np.float32) for _ in range(2))
    tv = RNG.uniform(-0.5, 1.5, (N, 3)).astype(np.float32)
    got = run_program(device, lambda p, f, x, y: p.emit(svm.SVM_MIX, svm.SVM_MIX_FLOAT, (f, x, y)),
                      [f4(t), f4(a[:, 0]), f4(b[:, 0])])[:, 0]
    assert_close(got, a[:, 0] + t * (b[:, 0].astype(np.float64) - a[:, 0]), what="float")
    got = run_program(device, lambda p, f, x, y: p.emit(svm.SVM_MIX, svm.SVM_MIX_VECTOR, (f, x, y),
                                                        svm.SVM_FLAG_CLAMP_FACTOR), [f4(t), f4(a), f4(b)])[:, :3]
    tc = np.clip(t, 0, 1)[:, None]
    assert_close(got, a + tc * (b.astype(np.float64) - a), what="vector")
    got = run_program(device, lambda p, f, x, y: p.emit(svm.SVM_MIX, svm.SVM_MIX_VECTOR_NONUNIFORM, (f, x, y)),
                      [f4(tv), f4(a), f4(b)])[:, :3]
    assert_close(got, a + tv * (b.astype(np.float64) - a), what="non-uniform")


@pytest.mark.parametrize("kind", ["LINEAR", "STEPPED", "SMOOTHSTEP", "SMOOTHERSTEP"])
@pytest.mark.parametrize("clamp", [False, True])
def test_map_range(device, kind, clamp):
    v, fmin, fmax, tmin, tmax = (RNG.uniform(-2, 2, N).astype(np.float32) for _ in range(5))
    steps = RNG.integers(0, 6, N).astype(np.float32)
    fmax[:10] = fmin[:10]
    variant = getattr(svm, f"SVM_MAP_RANGE_{kind}")
    got = run_program(device, lambda p, *x: p.emit(svm.SVM_MAP_RANGE, variant, x,
                                                   svm.SVM_FLAG_CLAMP if clamp else 0),
                      [f4(x) for x in (v, fmin, fmax, tmin, tmax, steps)])[:, 0]
    f = lambda *x: ref.map_range(kind, clamp, *x)
    args = [x.astype(np.float64) for x in (v, fmin, fmax, tmin, tmax, steps)]
    assert_close(got, f(*args), near_jump(f, *args) if kind in ("STEPPED", "SMOOTHSTEP") else None, kind)


@pytest.mark.parametrize("variant", [0, 1])
def test_clamp(device, variant):
    v, lo, hi = (RNG.uniform(-2, 2, N).astype(np.float32) for _ in range(3))
    got = run_program(device, lambda p, *x: p.emit(svm.SVM_CLAMP, variant, x), [f4(v), f4(lo), f4(hi)])[:, 0]
    l2, h2 = (np.minimum(lo, hi), np.maximum(lo, hi)) if variant else (lo, hi)
    assert_close(got, np.minimum(np.maximum(v, l2), h2), what="clamp")


@pytest.mark.parametrize("interpolate", [False, True])
def test_ramp_table(device, interpolate):
    table = RNG.random((svm.RAMP_TABLE_SIZE, 4)).astype(np.float32)
    f = RNG.uniform(-0.2, 1.2, N).astype(np.float32)
    got = run_program(device, lambda p, x: p.emit(svm.SVM_RAMP, int(interpolate), (x,), records=table), [f4(f)])
    want = ref.table_lookup(table, f.astype(np.float64), interpolate)
    g = np.clip(f.astype(np.float64), 0, 1) * (svm.RAMP_TABLE_SIZE - 1)
    jump = np.abs(g - np.round(g)) < 1e-3 if not interpolate else None
    assert_close(got, want, jump, "ramp")


def test_curves(device):
    table = np.sort(RNG.random((svm.RAMP_TABLE_SIZE, 4)), axis=0).astype(np.float32)
    lo, hi = -0.25, 1.5
    fac = RNG.uniform(0, 1, N).astype(np.float32)
    color = RNG.uniform(-0.8, 2.2, (N, 3)).astype(np.float32)
    records = np.concatenate([np.array([[lo, 1 / (hi - lo), 0, 0]], np.float32), table])
    got = run_program(device, lambda p, f, c: p.emit(svm.SVM_CURVES, 0, (f, c), records=records),
                      [f4(fac), f4(color)])[:, :3]
    x = (color.astype(np.float64) - np.float32(lo)) * np.float32(1 / (hi - lo))
    curved = np.stack([ref.table_lookup(table, x[:, k], True, True)[:, k] for k in range(3)], -1)
    assert_close(got, color + fac[:, None] * (curved - color), what="curves")


@pytest.mark.parametrize("space", ["RGB", "HSV", "HSL"])
def test_separate_combine(device, space):
    rgb = RNG.uniform(0, 1, (N, 3)).astype(np.float32)
    rgb[:20] = rgb[:20, :1]
    sp = getattr(svm, f"SVM_COLOR_{space}")
    to = {"RGB": lambda x: x, "HSV": ref.rgb_to_hsv, "HSL": ref.rgb_to_hsl}[space]
    back = {"RGB": lambda x: x, "HSV": ref.hsv_to_rgb, "HSL": ref.hsl_to_rgb}[space]
    for k in range(3):
        got = run_program(device, lambda p, c: p.emit(svm.SVM_SEPARATE, sp | (k << 2), (c,)), [f4(rgb)])[:, 0]
        want = to(rgb.astype(np.float64))[:, k]
        if space != "RGB" and k == 0:  # hue wraps at 0 / 1 for reds
            got, want = np.where(np.abs(got - want) > 0.5, got - np.sign(got - want), got), want
        assert_close(got, want, what=f"separate {space} {k}")
    comp = RNG.uniform(0, 1, (N, 3)).astype(np.float32)
    got = run_program(device, lambda p, x, y, z: p.emit(svm.SVM_COMBINE, sp, (x, y, z)),
                      [f4(comp[:, 0]), f4(comp[:, 1]), f4(comp[:, 2])])[:, :3]
    want = back(comp.astype(np.float64))
    assert_close(got, want, near_jump(back, comp.astype(np.float64)) if space == "HSV" else None, f"combine {space}")


def test_invert_gamma_bright_contrast_hsv(device):
    fac = RNG.uniform(0, 1, N).astype(np.float32)
    col = RNG.uniform(-0.2, 1.5, (N, 3)).astype(np.float32)
    got = run_program(device, lambda p, f, c: p.emit(svm.SVM_INVERT, 0, (f, c)), [f4(fac), f4(col)])[:, :3]
    assert_close(got, col + fac[:, None] * ((1 - col.astype(np.float64)) - col), what="invert")

    gamma = RNG.uniform(0, 3, N).astype(np.float32)
    gamma[:10] = 0
    got = run_program(device, lambda p, c, g: p.emit(svm.SVM_GAMMA, 0, (c, g)), [f4(col), f4(gamma)])[:, :3]
    g = gamma.astype(np.float64)[:, None]
    c64 = col.astype(np.float64)
    want = np.where(g == 0, 1.0, np.where(c64 > 0, np.abs(c64) ** g, c64))
    assert_close(got, want, what="gamma")

    bright, contrast = RNG.uniform(-1, 1, N).astype(np.float32), RNG.uniform(-1, 1, N).astype(np.float32)
    got = run_program(device, lambda p, c, b, k: p.emit(svm.SVM_BRIGHT_CONTRAST, 0, (c, b, k)),
                      [f4(col), f4(bright), f4(contrast)])[:, :3]
    a = 1 + contrast.astype(np.float64)[:, None]
    want = np.maximum(a * c64 + (bright - contrast * 0.5).astype(np.float64)[:, None], 0)
    assert_close(got, want, what="brightness/contrast")

    hue, sat, val = (RNG.uniform(0, 2, N).astype(np.float32) for _ in range(3))
    colp = np.abs(col)
    got = run_program(device, lambda p, *x: p.emit(svm.SVM_HSV, 0, x),
                      [f4(hue), f4(sat), f4(val), f4(fac), f4(colp)])[:, :3]

    def hsv_node(hue, sat, val, fac, col):
        h = ref.rgb_to_hsv(col)
        h[:, 0] = ref.fract(h[:, 0] + hue + 0.5)
        h[:, 1] = np.clip(h[:, 1] * sat, 0, 1)
        h[:, 2] *= val
        out = ref.hsv_to_rgb(h)
        return np.maximum(fac[:, None] * out + (1 - fac[:, None]) * col, 0)

    args = [x.astype(np.float64) for x in (hue, sat, val, fac, colp)]
    assert_close(got, hsv_node(*args), near_jump(hsv_node, *args), "hue/saturation/value")


def random_geometry(backfacing=None):
    n = ref.safe_normalize(RNG.normal(size=(N, 3)))
    i = ref.safe_normalize(RNG.normal(size=(N, 3)))
    i = np.where(np.sum(i * n, -1, keepdims=True) < 0, -i, i)  # I on the side N faces, as shade.cl makes it
    geom = np.zeros((N * 4, 4), np.float32)
    geom[0::4, :3] = RNG.uniform(-1, 1, (N, 3))
    geom[1::4, :3] = n
    geom[2::4, :3] = i
    geom[3::4, :2] = RNG.random((N, 2))
    back = RNG.random(N) < 0.5 if backfacing is None else np.full(N, backfacing)
    geom[3::4, 2] = back
    return geom, n, i, back


def test_fresnel_and_layer_weight(device):
    geom, n, i, back = random_geometry()
    ior = RNG.uniform(1.0, 2.5, N).astype(np.float32)
    blend = RNG.uniform(0, 1, N).astype(np.float32)
    cos = np.sum(n.astype(np.float32).astype(np.float64) * i.astype(np.float32), -1)
    got = run_program(device, lambda p, x: p.emit(svm.SVM_FRESNEL, 0, (x, None)), [f4(ior)], geom)[:, 0]
    eta = np.where(back, 1 / ior.astype(np.float64), ior)
    assert_close(got, ref.fresnel_dielectric_cos(cos, eta), what="fresnel")
    got = run_program(device, lambda p, x: p.emit(svm.SVM_LAYER_WEIGHT, 0, (x, None)), [f4(blend)], geom)[:, 0]
    eta = np.maximum(1 - blend.astype(np.float64), 1e-5)
    eta = np.where(back, eta, 1 / eta)
    assert_close(got, ref.fresnel_dielectric_cos(cos, eta), what="layer weight fresnel")
    got = run_program(device, lambda p, x: p.emit(svm.SVM_LAYER_WEIGHT, 1, (x, None)), [f4(blend)], geom)[:, 0]
    b = np.clip(blend.astype(np.float64), 0, 1 - 1e-5)
    b = np.where(b < 0.5, 2 * b, 0.5 / (1 - b))
    want = 1 - np.where(blend == 0.5, np.abs(cos), np.abs(cos) ** b)
    assert_close(got, want, what="layer weight facing")


@pytest.mark.parametrize("kind", ["POINT", "TEXTURE", "VECTOR", "NORMAL"])
def test_mapping(device, kind):
    v, loc = (RNG.uniform(-2, 2, (N, 3)).astype(np.float32) for _ in range(2))
    rot = RNG.uniform(-np.pi, np.pi, (N, 3)).astype(np.float32)
    scale = RNG.uniform(-2, 2, (N, 3)).astype(np.float32)
    got = run_program(device, lambda p, *x: p.emit(svm.SVM_MAPPING, getattr(svm, f"SVM_MAPPING_{kind}"), x),
                      [f4(v), f4(loc), f4(rot), f4(scale)])[:, :3]
    want = ref.mapping(kind, *(x.astype(np.float64) for x in (v, loc, rot, scale)))
    # the texture mapping divides by the scale: compare relative to the size of the result
    assert_close(got / (1 + np.abs(want).max(-1, keepdims=True)), want / (1 + np.abs(want).max(-1, keepdims=True)),
                 what=kind)


def test_geometry_and_texture_coordinates(device):
    geom, n, i, back = random_geometry()
    p = geom[0::4, :3]
    for which, want in (("position", p), ("normal", n), ("incoming", i), ("object", p),
                        ("generated", p * 0.5 + 0.5), ("uv", np.c_[geom[3::4, :2], np.zeros(N)]),
                        ("reflection", 2 * np.sum(n * i, -1, keepdims=True) * n - i)):
        got = run_program(device, lambda b: b.geometry(which), [], geom)[:, :3]
        assert_close(got, want, what=which)
    got = run_program(device, lambda b: b.geometry("backfacing"), [], geom)[:, 0]
    assert np.array_equal(got, back.astype(np.float32))


def test_conversions(device):
    col = RNG.uniform(-1, 2, (N, 3)).astype(np.float32)
    got = run_program(device, lambda p, c: p.convert("luminance", c), [f4(col)])[:, 0]
    assert_close(got, col @ ref.LUMINANCE, what="luminance")
    got = run_program(device, lambda p, c: p.convert("average", c), [f4(col)])[:, 0]
    assert_close(got, col.astype(np.float64).mean(-1), what="average")
    got = run_program(device, lambda p, c: p.convert("splat", c), [f4(col[:, 0])])[:, :3]
    assert_close(got, np.repeat(col[:, :1], 3, 1), what="splat")


def test_register_reuse_keeps_long_chains_in_few_registers(device):
    """A chain of 200 dependent Math nodes needs two live values at a time: it fits the register file, and the
    interpreter follows it exactly (the result of x -> x * 1.01 + 0.001, 200 times, against float32 numpy)."""
    x = RNG.uniform(0, 1, N).astype(np.float32)

    def build(p, v):
        k, c = p.const(1.01), p.const(0.001)
        for _ in range(200):
            v = p.math("MULTIPLY_ADD", v, k, c)
        return v

    got = run_program(device, build, [f4(x)])[:, 0]
    want = x.copy()
    for _ in range(200):
        want = want * np.float32(1.01) + np.float32(0.001)
    np.testing.assert_allclose(got, want, rtol=1e-5)


def test_too_many_live_values_is_a_clear_error():
    """SVM_REGISTERS values all needed at the end fit; one more raises ProgramError (the export then warns and
    renders the material's constant inputs)."""
    for count, fits in ((svm.SVM_REGISTERS, True), (svm.SVM_REGISTERS + 1, False)):
        b = ProgramBuilder()
        values = [b.const(float(k)) for k in range(count)]
        if fits:
            program = b.finish(keep=values)
            assert sorted(program.registers.values()) == list(range(count))
        else:
            with pytest.raises(svm.ProgramError):
                b.finish(keep=values)


def test_texture_opcode_operands(device):
    """A texture instruction (SVM_TEXTURE_FIRST..LAST) carries its Vector and 21 more inputs as types.h says:
    six in the header, the rest in its first data record; svm_operand reads them back in order, unbound ones as
    zero, and the constants follow that record."""
    b = ProgramBuilder()
    values = [b.preloaded(k) for k in range(svm.SVM_REGISTERS)]
    inputs = [values[(5 * k + 3) % svm.SVM_REGISTERS] for k in range(22)]
    inputs[9] = None
    constants = np.arange(8, dtype=np.float32).reshape(2, 4)
    records = np.concatenate([np.zeros((1, 4), np.float32), constants])
    b.emit(svm.SVM_TEXTURE_FIRST, 5, inputs[:7], records=records, extra_args=inputs[7:])
    program = b.finish(keep=values)
    assert program.records.view(np.int32)[0, 3] == 3  # three data records follow the header
    np.testing.assert_array_equal(program.records[2:4], constants)
    out = np.zeros((23, 4), np.float32)
    buf = device.empty(out.nbytes)
    probe_kernel(device, "svm_operand_probe")(device.queue, (1,), None, device.upload(program.records), buf)
    device.cl.enqueue_copy(device.queue, out, buf)
    want = [0.0 if v is None else float(program.registers[v] + 1) for v in inputs] + [0.0]
    np.testing.assert_array_equal(out[:, 0], want)
    # a texture with only header inputs: record 0 says "unbound" for the rest, not register 0
    b = ProgramBuilder()
    values = [b.preloaded(k) for k in range(svm.SVM_REGISTERS)]
    b.emit(svm.SVM_TEXTURE_FIRST, 0, (values[4],), records=np.zeros((1, 4), np.float32))
    program = b.finish(keep=values)
    probe_kernel(device, "svm_operand_probe")(device.queue, (1,), None, device.upload(program.records), buf)
    device.cl.enqueue_copy(device.queue, out, buf)
    np.testing.assert_array_equal(out[:, 0], [float(program.registers[values[4]] + 1)] + [0.0] * 22)
