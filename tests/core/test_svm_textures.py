"""The procedural texture nodes on the device (kernels/svm_textures.cl, through the probe kernels of
tests/core/kernels/svm_texture_probes.cl) against the float64 numpy reference of Cycles' definitions
(tests/core/svm_texture_reference.py), over thousands of random points and parameters per case.

Tolerances come from float32 rounding: the device works in float32 (and its noise lattice, hashes and octave
coordinates are the same float32 values as the reference's), so a continuous output differs from float64 by a few
ulps of the values it sums; the measured worst cases are given per test. Discontinuous outputs (Voronoi colour and
position, Checker, Brick, Saw waves) are compared away from their discontinuities, where float32 and float64 may
land on different sides: the reference reports how far each point is from one, and only points within 1e-4 of one
are left out (a handful of thousands).
"""

import os

import numpy as np
import pytest

from addon.core import gpu_types as G
from addon.core.device import STRICT_MATH_ENV
from tests.core import svm_texture_reference as ref
from tests.core.probes import probe_program

N = 3000
_programs = {}


def run(device, name, points, params, *modes):
    """out (N, 8) of probe kernel `name` over points (N, 4), params (N, 8) or None, and int modes."""
    key = (id(device), os.environ.get(STRICT_MATH_ENV))  # the math_build fixture switches PoCL's build
    prog = _programs.get(key)
    if prog is None:
        prog = _programs[key] = probe_program(device)
    kernel = device.kernels(prog)[name]
    points = np.ascontiguousarray(points, np.float32)
    n = len(points)
    args = [device.upload(points)]
    if params is not None:
        args.append(device.upload(np.ascontiguousarray(params, np.float32)))
    out = device.empty(n * 32)
    local = 64
    kernel(device.queue, ((n + local - 1) // local * local,), (local,), *args, out, *[np.int32(m) for m in modes],
           np.int32(n))
    host = np.empty((n, 8), np.float32)
    device.cl.enqueue_copy(device.queue, host, out)
    return host.astype(np.float64)


def random_points(rng, n=N, spread=8.0):
    return rng.uniform(-spread, spread, size=(n, 4)).astype(np.float32)


def params_of(*columns):
    n = len(columns[0])
    p = np.zeros((n, 8), np.float32)
    for i, c in enumerate(columns):
        p[:, i] = c
    return p


def assert_close(got, want, atol, rtol=0.0, what=""):
    err = np.abs(got - want)
    bound = atol + rtol * np.abs(want)
    worst = int(np.argmax(err - bound))
    assert np.all(err <= bound), (f"{what}: worst |device - reference| {err[worst]:.3g} at row {worst} "
                                  f"(device {got[worst]}, reference {want[worst]}), bound {bound[worst]:.3g}")


# ---- Perlin noise and the Noise Texture node ----

NOISE_TYPES = [G.NOISE_FBM, G.NOISE_MULTIFRACTAL, G.NOISE_HYBRID_MULTIFRACTAL, G.NOISE_RIDGED_MULTIFRACTAL,
               G.NOISE_HETERO_TERRAIN]


@pytest.mark.parametrize("dims", [1, 2, 3, 4])
def test_signed_noise_is_perlin_scaled_per_dimension(device, dims):
    """Detail 0, roughness 0.5, lacunarity 2, scale 1, no distortion, not normalized: Fac is snoise_Nd itself.
    Also pins the range Cycles' factors give it (|Fac| <= 1 and the spread of values near it): a wrong scale
    factor or gradient set moves both. Measured worst error 3e-7 (float32 of values <= 1): bound 2e-6."""
    rng = np.random.default_rng(10 + dims)
    pts = random_points(rng, spread=50.0)
    n = len(pts)
    params = params_of(np.ones(n), np.zeros(n), np.full(n, 0.5), np.full(n, 2.0), np.zeros(n), np.ones(n),
                       np.zeros(n))
    out = run(device, "noise_texture_probe", pts, params, dims, G.NOISE_FBM, 0)
    want, _ = ref.noise_texture(dims, G.NOISE_FBM, False, pts[:, :3], pts[:, 3], np.ones(n), np.zeros(n),
                                np.full(n, 0.5), np.full(n, 2.0), np.zeros(n), np.ones(n), np.zeros(n))
    assert_close(out[:, 0], want, 2e-6, what=f"snoise {dims}D")
    assert np.abs(want).max() <= 1.0
    assert np.abs(want).max() > 0.5  # OSL's factors bring the extremes near +-1, not to +-0.25 or +-4


def octave_sensitivity(detail, roughness, lacunarity):
    """sum over the octaves evaluated (i <= detail + 1) of (roughness * lacunarity)^i: how much a change of the
    point is amplified by the octaves (each scales the point by lacunarity^i and weighs it by roughness^i)."""
    k = np.arange(17)[None, :]
    on = k <= np.trunc(detail)[:, None] + 1
    return ((roughness[:, None] * lacunarity[:, None]) ** k * on).sum(1)


@pytest.mark.parametrize("kind", NOISE_TYPES)
@pytest.mark.parametrize("dims", [1, 2, 3, 4])
def test_noise_texture_matches_reference(device, dims, kind, math_build):
    """Random detail (fractional, 0-8), roughness, lacunarity (1.5-2.5), offset, gain, distortion (half the rows
    0) and scale: Fac and Color.

    Strict build: undistorted, the octaves see the same float32 points on both sides, and the error is float32
    rounding of the sums: measured worst 1.4e-6 * (1 + |value|) over all types (hetero terrain reaches values
    ~100); bound 5e-6 * (1 + |value|). Distorted, the device's float32 noise displacement rounds the point to a
    neighbouring float32 now and then (an ulp of the coordinate), and the octaves amplify that by
    octave_sensitivity: measured worst 7.7 ulp * sensitivity * (1 + |value|); bound 20 of those on top.

    Reassociating build (PoCL's default): the distortion's noises at the point plus seed offsets in [100, 200]
    round there differently, so a displaced point moves by ulps of that offset point, and the seeded Color
    channels' points do too, distorted or not: measured worst 5.4 (distorted) and 2.1 (undistorted) such ulps *
    sensitivity * (1 + |value|) over all dims and types (Zen 3, PoCL 3.0); bound 20 of those on top, every row."""
    rng = np.random.default_rng(100 * dims + kind)
    pts = random_points(rng)
    n = len(pts)
    scale = rng.uniform(0.2, 3.0, n)
    detail = np.where(rng.random(n) < 0.2, np.round(rng.uniform(0, 8, n)), rng.uniform(0, 8, n))
    roughness = rng.uniform(0.0, 1.0, n)
    lacunarity = rng.uniform(1.5, 2.5, n)
    offset = rng.uniform(0.0, 1.5, n)
    gain = rng.uniform(0.0, 2.0, n)
    distortion = np.where(rng.random(n) < 0.5, 0.0, rng.uniform(-2.0, 2.0, n))
    params = params_of(scale, detail, roughness, lacunarity, offset, gain, distortion)
    cols = [params[:, i].astype(np.float64) for i in range(7)]  # the float32 values the device gets
    ulp = np.spacing(np.float32(np.abs(pts).max(1) * cols[0])).astype(np.float64)
    sensitivity = octave_sensitivity(cols[1], cols[2], cols[3])
    moved = np.where(cols[6] != 0, 20.0 * ulp * sensitivity, 0.0)
    # Color's green and blue are at the point plus a seed offset in [100, 200]: an ulp there is larger
    ulp_seeded = np.spacing(np.float32(np.abs(pts).max(1) * cols[0] + 200.0)).astype(np.float64)
    moved_seeded = np.where(cols[6] != 0, 20.0 * ulp_seeded * sensitivity, 0.0)
    if math_build:
        moved = moved_seeded = 20.0 * ulp_seeded * sensitivity
    for normalize in (0, 1) if kind == G.NOISE_FBM else (0,):
        out = run(device, "noise_texture_probe", pts, params, dims, kind, normalize)
        fac, color = ref.noise_texture(dims, kind, bool(normalize), pts[:, :3], pts[:, 3], *cols)
        what = f"{dims}D type {kind} normalize {normalize}"
        assert_close(out[:, 0], fac, (5e-6 + moved) * (1 + np.abs(fac)), what=f"Fac {what}")
        for c in range(3):
            assert_close(out[:, 1 + c], color[:, c], (5e-6 + (moved if c == 0 else moved_seeded))
                         * (1 + np.abs(color[:, c])),
                         what=f"Color[{c}] {what}")


def test_noise_normalize_maps_fbm_into_unit_range(device):
    """Normalized fBm is 0.5 + 0.5 * sum / (sum of amplitudes): inside [0, 1] whatever the detail; its mean is 0.5
    (Perlin noise is symmetric). A property of the definition, checked on the device over 3000 points."""
    rng = np.random.default_rng(7)
    pts = random_points(rng, spread=100.0)
    n = len(pts)
    params = params_of(np.ones(n), rng.uniform(0, 15, n), rng.uniform(0, 1, n), np.full(n, 2.0), np.zeros(n),
                       np.ones(n), np.zeros(n))
    out = run(device, "noise_texture_probe", pts, params, 3, G.NOISE_FBM, 1)
    assert out[:, 0].min() >= 0.0 and out[:, 0].max() <= 1.0
    assert abs(out[:, 0].mean() - 0.5) < 0.02  # standard error of the mean ~0.002


# ---- White Noise ----

@pytest.mark.parametrize("dims", [1, 2, 3, 4])
def test_white_noise_is_the_hash_of_the_bits(device, dims):
    """Value and Color are lookup3 hashes of the point's float32 bits mapped to [0, 1]: the device and the
    reference agree to float32 rounding of that one division (bound 1e-7); -0 and +0 hash differently, as in
    Cycles, so a few exact zeros are included."""
    rng = np.random.default_rng(dims)
    pts = random_points(rng, spread=1000.0)
    pts[:5] = 0.0
    pts[5:10] = -0.0
    out = run(device, "white_noise_probe", pts, None, dims)
    value, color = ref.white_noise(dims, pts[:, :3], pts[:, 3])
    assert_close(out[:, 0], value, 1e-7, what=f"Value {dims}D")
    for c in range(3):
        assert_close(out[:, 1 + c], color[:, c], 1e-7, what=f"Color[{c}] {dims}D")
    assert abs(value.mean() - 0.5) < 0.03


def _lookup3_hashword(words, initval):
    """Bob Jenkins' hashword() (lookup3.c) on Python ints, for at most 4 words (one mix() round, then final())."""
    m = 0xFFFFFFFF

    def rot(x, k):
        return ((x << k) | (x >> (32 - k))) & m

    a = b = c = (0xDEADBEEF + (len(words) << 2) + initval) & m
    words = list(words)
    if len(words) > 3:
        a, b, c = (a + words[0]) & m, (b + words[1]) & m, (c + words[2]) & m
        for shift_src, k in (("c", 4), ("a", 6), ("b", 8), ("c", 16), ("a", 19), ("b", 4)):
            if shift_src == "c":
                a = ((a - c) & m) ^ rot(c, k); c = (c + b) & m
            elif shift_src == "a":
                b = ((b - a) & m) ^ rot(a, k); a = (a + c) & m
            else:
                c = ((c - b) & m) ^ rot(b, k); b = (b + a) & m
        words = words[3:]
    for i, w in enumerate(words):
        if i == 0:
            a = (a + w) & m
        elif i == 1:
            b = (b + w) & m
        else:
            c = (c + w) & m
    for x, y, k in (("c", "b", 14), ("a", "c", 11), ("b", "a", 25), ("c", "b", 16), ("a", "c", 4), ("b", "a", 14),
                    ("c", "b", 24)):
        v = {"a": a, "b": b, "c": c}
        r = ((v[x] ^ v[y]) - rot(v[y], k)) & m
        if x == "a":
            a = r
        elif x == "b":
            b = r
        else:
            c = r
    return c


@pytest.mark.parametrize("words", [1, 2, 3, 4])
def test_reference_hash_is_lookup3(words):
    """The reference's vectorised hash against a scalar big-integer hashword() with Cycles' initval 13."""
    rng = np.random.default_rng(words)
    keys = rng.integers(0, 2 ** 32, size=(200, words), dtype=np.uint64).astype(np.uint32)
    got = ref.hash_words(*[keys[:, i] for i in range(words)])
    want = [_lookup3_hashword([int(k) for k in row], 13) for row in keys]
    assert [int(g) for g in got] == want


# ---- Voronoi ----

FEATURES = [G.VORONOI_F1, G.VORONOI_F2, G.VORONOI_SMOOTH_F1, G.VORONOI_DISTANCE_TO_EDGE, G.VORONOI_N_SPHERE_RADIUS]
METRICS = [G.VORONOI_EUCLIDEAN, G.VORONOI_MANHATTAN, G.VORONOI_CHEBYCHEV, G.VORONOI_MINKOWSKI]


def voronoi_case(device, dims, feature, metric, normalize, seed, n=1500, fractal=True):
    rng = np.random.default_rng(seed)
    pts = random_points(rng, n, spread=6.0)
    scale = rng.uniform(0.5, 3.0, n)
    detail = (np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0, 3, n)) if fractal else np.zeros(n))
    roughness = rng.uniform(0, 1, n)
    lacunarity = rng.uniform(1.5, 2.5, n)
    smoothness = rng.uniform(0.2, 1.0, n)
    exponent = rng.uniform(0.7, 3.0, n)
    randomness = np.where(rng.random(n) < 0.2, 1.0, rng.uniform(0, 1, n))
    params = params_of(scale, detail, roughness, lacunarity, smoothness, exponent, randomness)
    cols = [params[:, i].astype(np.float64) for i in range(7)]
    out = run(device, "voronoi_texture_probe", pts, params, dims, feature, metric, normalize)
    want = ref.voronoi(dims, feature, metric, bool(normalize), pts[:, :3], pts[:, 3], *cols)
    return out, want


@pytest.mark.parametrize("feature", FEATURES)
@pytest.mark.parametrize("dims", [1, 2, 3, 4])
def test_voronoi_matches_reference(device, dims, feature):
    """Euclidean, random detail (0-3), roughness, lacunarity, smoothness, randomness and scale; normalized and not.
    Distance (or Radius) is continuous: bound 2e-5 (+1e-5 relative; measured worst ~2e-6, float32 of distances
    ~1 summed over up to 4 octaves). Colour and position jump where two feature points are equally near, so
    they are compared where the reference's F1/F2 gap is over 1e-4 (all but a few points per thousand)."""
    for normalize in (0, 1):
        out, want = voronoi_case(device, dims, feature, G.VORONOI_EUCLIDEAN, normalize, 1000 * dims + feature)
        what = f"{dims}D feature {feature} normalize {normalize}"
        key = "radius" if feature == G.VORONOI_N_SPHERE_RADIUS else "distance"
        assert_close(out[:, 0], want[key], 2e-5, 1e-5, f"{key} {what}")
        if feature in (G.VORONOI_DISTANCE_TO_EDGE, G.VORONOI_N_SPHERE_RADIUS):
            assert np.all(out[:, 1:] == 0.0)  # Cycles writes 0 to the outputs these features do not produce
            continue
        clear = want["margin"] > 1e-4
        assert clear.mean() > 0.97
        for c in range(3):
            assert_close(out[clear, 1 + c], want["color"][clear, c], 2e-5, 1e-5, f"color {what}")
            assert_close(out[clear, 4 + c], want["position"][clear, c], 2e-5, 1e-5, f"position {what}")
        assert_close(out[clear, 7], want["w"][clear], 2e-5, 1e-5, f"W {what}")


@pytest.mark.parametrize("metric", METRICS[1:])
@pytest.mark.parametrize("dims", [2, 3, 4])
@pytest.mark.parametrize("feature", [G.VORONOI_F1, G.VORONOI_F2, G.VORONOI_SMOOTH_F1])
def test_voronoi_metrics_match_reference(device, dims, metric, feature):
    """Manhattan, Chebychev and Minkowski (exponent 0.7-3), normalized (which divides by the metric's largest
    distance): Distance within 2e-5 + 2e-5 relative (Minkowski's pow adds a few ulps: measured worst ~4e-6)."""
    out, want = voronoi_case(device, dims, feature, metric, 1, 7000 + 100 * dims + 10 * metric + feature, n=1000)
    assert_close(out[:, 0], want["distance"], 2e-5, 2e-5, f"distance {dims}D metric {metric} feature {feature}")
    clear = want["margin"] > 1e-4
    assert_close(out[clear, 1], want["color"][clear, 0], 2e-5, 1e-5, f"color {dims}D metric {metric}")


@pytest.mark.parametrize("dims", [2, 3])
def test_voronoi_limit_parameters_match_reference(device, dims):
    """Lacunarity 0 with detail > 0 (the later octaves are evaluated at the origin, as Blender 4.5+ does), and
    Smooth F1 with smoothness 0 (Cycles evaluates F1, not 0 / 0): Distance and Colour, bound as above."""
    rng = np.random.default_rng(40 + dims)
    n = 800
    pts = random_points(rng, n, spread=6.0)
    params = params_of(rng.uniform(0.5, 3, n), rng.uniform(0.5, 3, n), rng.uniform(0.1, 1, n), np.zeros(n),
                       np.ones(n), np.ones(n), rng.uniform(0, 1, n))
    cols = [params[:, i].astype(np.float64) for i in range(7)]
    out = run(device, "voronoi_texture_probe", pts, params, dims, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, 0)
    want = ref.voronoi(dims, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, False, pts[:, :3], pts[:, 3], *cols)
    assert_close(out[:, 0], want["distance"], 2e-5, 1e-5, "distance, lacunarity 0")
    clear = want["margin"] > 1e-4
    assert_close(out[clear, 1], want["color"][clear, 0], 2e-5, 1e-5, "colour, lacunarity 0")
    params[:, 1] = 0.0  # detail 0
    params[:, 4] = 0.0  # smoothness 0
    smooth = run(device, "voronoi_texture_probe", pts, params, dims, G.VORONOI_SMOOTH_F1, G.VORONOI_EUCLIDEAN, 0)
    f1 = run(device, "voronoi_texture_probe", pts, params, dims, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, 0)
    assert np.array_equal(smooth, f1)


def test_voronoi_f1_is_the_nearest_feature_point(device):
    """An independent check of F1's meaning: for 3D, randomness 1, detail 0, the Distance is the minimum over a
    5x5x5 block (not just the 3x3x3 that Cycles searches) of the distances to the hashed feature points, so the
    +-1 neighbourhood loses nothing; and Position is that point over the scale."""
    rng = np.random.default_rng(5)
    n = 500
    pts = random_points(rng, n, spread=5.0)
    params = params_of(np.ones(n), np.zeros(n), np.full(n, 0.5), np.full(n, 2.0), np.ones(n), np.ones(n),
                       np.ones(n))
    out = run(device, "voronoi_texture_probe", pts, params, 3, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, 0)
    p = np.zeros((n, 4))
    p[:, :3] = pts[:, :3]
    cell = np.floor(p)
    best = np.full(n, np.inf)
    for o in ref._neighbours(3, 2):
        fp = cell + o + ref.voronoi_cell_point(cell + o, 3)
        best = np.minimum(best, np.linalg.norm(fp - p, axis=1))
    assert_close(out[:, 0], best, 2e-6, what="F1 distance against a 5^3 search")
    assert_close(np.linalg.norm(out[:, 4:7] - pts[:, :3], axis=1), best, 2e-5, what="|Position - p|")


# ---- Wave, Gradient, Checker, Brick, Magic ----

@pytest.mark.parametrize("profile", [G.WAVE_SINE, G.WAVE_SAW, G.WAVE_TRIANGLE])
@pytest.mark.parametrize("kind,direction", [(G.WAVE_BANDS, d) for d in range(4)] + [(G.WAVE_RINGS, d)
                                                                                      for d in range(4)])
def test_wave_matches_reference(device, kind, direction, profile):
    """Random scale, phase, distortion (half 0) with fBm detail 0-6, detail scale and roughness. n grows to ~500
    (20 per unit, scale 3, coordinates 8), so float32's n carries ~3e-5 absolute error: bound 2e-4 (+ the same
    relative for the distortion's fBm). Saw jumps once per period: compared away from the jump."""
    rng = np.random.default_rng(300 + 10 * kind + 3 * direction + profile)
    pts = random_points(rng)
    n = len(pts)
    params = params_of(rng.uniform(0.2, 3.0, n), np.where(rng.random(n) < 0.5, 0, rng.uniform(-5, 5, n)),
                       rng.uniform(0, 6, n), rng.uniform(0.5, 3, n), rng.uniform(0, 1, n), rng.uniform(-3, 3, n))
    cols = [params[:, i].astype(np.float64) for i in range(6)]
    out = run(device, "wave_texture_probe", pts, params, kind, direction, profile)
    want = ref.wave(kind, direction, profile, pts[:, :3], *cols)
    keep = np.ones(n, bool)
    if profile == G.WAVE_SAW:
        keep = (want > 1e-3) & (want < 1 - 1e-3)
    assert_close(out[keep, 0], want[keep], 2e-4, what=f"wave {kind} {direction} {profile}")


@pytest.mark.parametrize("kind", range(7))
def test_gradient_matches_reference(device, kind):
    """All seven types over [-1.5, 1.5]^3: bound 1e-6 (float32 of values in [0, 1])."""
    rng = np.random.default_rng(kind)
    pts = random_points(rng, spread=1.5)
    out = run(device, "gradient_texture_probe", pts, None, kind)
    assert_close(out[:, 0], ref.gradient(kind, pts[:, :3]), 1e-6, what=f"gradient {kind}")


def test_checker_matches_reference(device):
    """Fac is 0 or 1 and Color is the chosen colour, compared away (1e-4) from cell faces."""
    rng = np.random.default_rng(3)
    pts = random_points(rng)
    n = len(pts)
    params = params_of(rng.uniform(0.3, 5.0, n))
    out = run(device, "checker_texture_probe", pts, params)
    fac, p = ref.checker(pts[:, :3], params[:, 0])
    clear = (np.abs(p - np.round(p)) > 1e-4).all(1)
    assert clear.mean() > 0.99
    assert np.array_equal(out[clear, 0], fac[clear])
    want = np.where(fac[:, None] == 1, [0.9, 0.8, 0.7], [0.1, 0.2, 0.3])
    assert_close(out[clear, 1:4].ravel(), want[clear].ravel(), 1e-7, what="checker colour")
    assert 0.4 < fac.mean() < 0.6


@pytest.mark.parametrize("offset_frequency,squash_frequency", [(2, 2), (3, 1), (0, 0)])
def test_brick_matches_reference(device, offset_frequency, squash_frequency):
    """Random mortar size and smoothness, bias, brick width, row height, offset and squash: Fac and Color, away
    (1e-4) from brick edges and mortar boundaries, where float32 may pick the other brick. The mortar is a
    smoothstep of (1 - edge / size) / smooth, so float32's error in the distance to the edge (a few ulps of the
    coordinate) is amplified by up to 1.5 / (size * smooth): bound 1e-6 plus 4 ulp times that slope."""
    rng = np.random.default_rng(offset_frequency * 10 + squash_frequency)
    pts = random_points(rng)
    n = len(pts)
    params = params_of(rng.uniform(0.5, 5, n), rng.uniform(0.0, 0.1, n), np.where(rng.random(n) < 0.2, 0,
                                                                                  rng.uniform(0, 1, n)),
                       rng.uniform(-1, 1, n), rng.uniform(0.3, 1.0, n), rng.uniform(0.1, 0.5, n),
                       rng.uniform(0, 1, n), rng.uniform(0.5, 2, n))
    c = [params[:, i].astype(np.float64) for i in range(8)]
    out = run(device, "brick_texture_probe", pts, params, offset_frequency, squash_frequency)
    f, tint, edge = ref.brick(pts[:, :3], c[0], c[1], c[2], c[3], c[4], c[5], c[6], offset_frequency, c[7],
                              squash_frequency)
    clear = (edge > 1e-4) & (np.abs(edge - c[1]) > 1e-4)
    assert clear.mean() > 0.99
    ulp = np.spacing(np.float32(np.abs(pts[:, :3]).max(1) * c[0])).astype(np.float64)
    slope = np.where(c[2] > 0, 1.5 / (c[1] * np.maximum(c[2], 1e-9)), 0.0)
    tol = (1e-6 + 4 * ulp * slope)[clear]
    assert_close(out[clear, 0], f[clear], tol, what="brick fac")
    color = ref.brick_color(f, tint, np.array([0.8, 0.1, 0.1]), np.array([0.2, 0.6, 0.3]),
                            np.array([0.05, 0.05, 0.5]))
    assert_close(out[clear, 1:4].ravel(), color[clear].ravel(), np.repeat(tol, 3) + 1e-6, what="brick colour")
    assert 0.0 < f.mean() < 1.0  # both bricks and mortar are hit


@pytest.mark.parametrize("depth", [0, 1, 2, 5, 10])
def test_magic_matches_reference(device, depth):
    """Random scale (0.2-5) and distortion (0.1-2). The first sines take arguments up to 15 pi scale, whose
    float32 ulp is the error that starts; each level multiplies it by at most max(1, distortion) (the sines are
    1-Lipschitz, then scaled by distortion). Measured worst 7.1 ulp * max(1, distortion)^depth; bound 16."""
    rng = np.random.default_rng(depth)
    pts = random_points(rng, spread=4.0)
    n = len(pts)
    params = params_of(rng.uniform(0.2, 5, n), rng.uniform(0.1, 2, n))
    c = [params[:, i].astype(np.float64) for i in range(2)]
    out = run(device, "magic_texture_probe", pts, params, depth)
    fac, color = ref.magic(depth, pts[:, :3].astype(np.float64), c[0], c[1])
    ulp = np.spacing(np.float32(15 * np.pi * c[0])).astype(np.float64)
    tol = 16 * ulp * np.maximum(1.0, c[1]) ** depth
    assert_close(out[:, 0], fac, tol, what=f"magic fac depth {depth}")
    for k in range(3):
        assert_close(out[:, 1 + k], color[:, k], tol, what=f"magic colour depth {depth}")
