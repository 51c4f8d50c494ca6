"""The texture opcodes of shader programs (types.h SVM_TEX_*): programs encoded by core/svm_textures.py, run by the
device interpreter (kernels/svm_run.cl -> svm_texture in kernels/svm_textures.cl) through the shader-program probe
kernel, against the numpy reference (tests/core/svm_texture_reference.py) with every input in its own register.

What this adds to tests/core/test_svm_textures.py (which holds the functions themselves to the reference): that
each input reaches its parameter through the encoding (a swapped register or variant bit fails here), that every
output is selectable, and that float outputs fill the register. Inputs are random per item and chosen away from
the functions' float32 sensitivities (moderate detail and scale), so the bound is the functions' own: 1e-5
absolute + 1e-5 relative (their measured worst is ~1.4e-6 relative); discontinuous outputs compared where the
reference is clear of a jump."""

import numpy as np
import pytest

from addon.core import gpu_types as G
from addon.core import svm_textures as T
from tests.core import svm_texture_reference as ref
from tests.core.test_svm_nodes import f4, run_program
from tests.core.test_svm_textures import octave_sensitivity

N = 1500


def close(got, want, what, keep=None, atol=1e-5):
    got = np.asarray(got, np.float64)
    want = np.asarray(want, np.float64)
    atol = np.broadcast_to(np.asarray(atol, np.float64), want.shape[:1])
    if want.ndim > 1:
        atol = atol[:, None]
    if keep is not None:
        got, want, atol = got[keep], want[keep], atol[keep]
    bad = ~(np.abs(got - want) <= atol + 1e-5 * np.abs(want))
    if bad.ndim > 1:
        bad = bad.any(-1)
    idx = np.flatnonzero(bad)[:3]
    assert not bad.any(), f"{what}: {int(bad.sum())} items differ, e.g. got {got[idx]} want {want[idx]}"


def uniform(rng, lo, hi):
    return rng.uniform(lo, hi, N).astype(np.float32).astype(np.float64)


def points(rng, spread=4.0):
    return rng.uniform(-spread, spread, (N, 3)).astype(np.float32).astype(np.float64)


@pytest.mark.parametrize("dims", [1, 2, 3, 4])
@pytest.mark.parametrize("kind", [G.NOISE_FBM, G.NOISE_RIDGED_MULTIFRACTAL, G.NOISE_HETERO_TERRAIN])
def test_noise_opcode(device, dims, kind, math_build):
    rng = np.random.default_rng(10 * dims + kind)
    p, w = points(rng), uniform(rng, -3, 3)
    vals = [uniform(rng, 0.5, 3), uniform(rng, 0, 4), uniform(rng, 0, 1), uniform(rng, 1.5, 2.5),
            uniform(rng, 0, 1.2), uniform(rng, 0.5, 2), uniform(rng, -1, 1)]
    inputs = [f4(p), f4(w)] + [f4(v) for v in vals]
    fac, color = ref.noise_texture(dims, kind, True, p, w, *vals)
    # distorted colour points lie near 100-200, where a float32 ulp of the displaced point is amplified by the
    # octaves (as tests/core/test_svm_textures.py measures): 20 ulp * sensitivity on top
    ulp = np.spacing(np.float32(np.abs(p).max(1) * vals[0] + 200)).astype(np.float64)
    seeded = 20 * ulp * octave_sensitivity(vals[1], vals[2], vals[3]) * (1 + np.abs(color).max(1))
    # PoCL's reassociating build moves the distorted Fac's point by ulps of those offset points too (the
    # distortion's noises are evaluated there; tests/core/test_svm_textures.py measures it): the same bound
    fac_atol = 1e-5 + seeded if math_build else 1e-5
    for want_color in (False, True):
        out = run_program(device, lambda b, *v: T.noise(b, *v, dims, kind, True, color=want_color), inputs)
        if want_color:
            close(out[:, :3], color, f"noise colour {dims}D {kind}", atol=1e-5 + seeded)
        else:
            close(out, np.repeat(fac[:, None], 4, 1), f"noise fac {dims}D {kind}", atol=fac_atol)


@pytest.mark.parametrize("dims", [1, 3, 4])
def test_white_noise_opcode(device, dims):
    rng = np.random.default_rng(dims)
    p, w = points(rng, 100), uniform(rng, -100, 100)
    value, color = ref.white_noise(dims, p, w)
    out = run_program(device, lambda b, v, ww: T.white_noise(b, v, ww, dims), [f4(p), f4(w)])
    close(out[:, 0], value, "white noise value")
    out = run_program(device, lambda b, v, ww: T.white_noise(b, v, ww, dims, color=True), [f4(p), f4(w)])
    close(out[:, :3], color, "white noise colour")


@pytest.mark.parametrize("feature,metric,dims", [(G.VORONOI_F1, G.VORONOI_EUCLIDEAN, 3),
                                                 (G.VORONOI_F2, G.VORONOI_MINKOWSKI, 2),
                                                 (G.VORONOI_SMOOTH_F1, G.VORONOI_CHEBYCHEV, 4),
                                                 (G.VORONOI_DISTANCE_TO_EDGE, G.VORONOI_EUCLIDEAN, 3),
                                                 (G.VORONOI_N_SPHERE_RADIUS, G.VORONOI_EUCLIDEAN, 2),
                                                 (G.VORONOI_F1, G.VORONOI_MANHATTAN, 1)])
def test_voronoi_opcode(device, feature, metric, dims):
    rng = np.random.default_rng(100 + 10 * feature + dims)
    p, w = points(rng), uniform(rng, -3, 3)
    vals = [uniform(rng, 0.5, 3), uniform(rng, 0, 2), uniform(rng, 0, 1), uniform(rng, 1.5, 2.5),
            uniform(rng, 0.2, 1), uniform(rng, 0.8, 2.5), uniform(rng, 0, 1)]
    inputs = [f4(p), f4(w)] + [f4(v) for v in vals]
    want = ref.voronoi(dims, feature, metric, True, p, w, *vals)
    clear = want["margin"] > 1e-4
    outputs = {"Radius": want["radius"][:, None]} if feature == G.VORONOI_N_SPHERE_RADIUS else \
        {"Distance": want["distance"][:, None]}
    if feature not in (G.VORONOI_DISTANCE_TO_EDGE, G.VORONOI_N_SPHERE_RADIUS):
        outputs.update(Color=want["color"], Position=want["position"], W=want["w"][:, None])
    for name, value in outputs.items():
        out = run_program(device, lambda b, *v: T.voronoi(b, *v, dims, feature, metric, True, name), inputs)
        got = out[:, :3] if value.shape[1] == 3 else out  # a float output fills all four components
        value = value if value.shape[1] == 3 else np.repeat(value, 4, 1)
        continuous = name in ("Distance", "Radius") and feature != G.VORONOI_N_SPHERE_RADIUS
        close(got, value, f"voronoi {name}", None if continuous else clear)


@pytest.mark.parametrize("kind,direction,profile", [(G.WAVE_BANDS, G.WAVE_DIRECTION_Y, G.WAVE_SINE),
                                                    (G.WAVE_RINGS, G.WAVE_DIRECTION_Z, G.WAVE_TRIANGLE),
                                                    (G.WAVE_BANDS, G.WAVE_DIRECTION_DIAGONAL, G.WAVE_TRIANGLE)])
def test_wave_opcode(device, kind, direction, profile):
    """Bound 1e-4: n reaches ~200 here, whose float32 ulp carries through the profile."""
    rng = np.random.default_rng(kind * 7 + direction)
    p = points(rng)
    vals = [uniform(rng, 0.3, 2), uniform(rng, 0, 3), uniform(rng, 0, 4), uniform(rng, 0.5, 2), uniform(rng, 0, 1),
            uniform(rng, -2, 2)]
    want = ref.wave(kind, direction, profile, p, *vals)
    out = run_program(device, lambda b, *v: T.wave(b, *v, kind, direction, profile), [f4(p)] + [f4(v) for v in vals])
    assert np.abs(out[:, 0] - want).max() < 1e-4


def test_gradient_checker_magic_opcodes(device):
    rng = np.random.default_rng(4)
    p = points(rng, 1.5)
    for kind in range(7):
        out = run_program(device, lambda b, v: T.gradient(b, v, kind), [f4(p)])
        close(out[:, 0], ref.gradient(kind, p), f"gradient {kind}")
    c1, c2, scale = rng.random((N, 3)), rng.random((N, 3)), uniform(rng, 0.5, 4)
    fac, q = ref.checker(p, scale)
    clear = (np.abs(q - np.round(q)) > 1e-4).all(1)
    inputs = [f4(p), f4(c1), f4(c2), f4(scale)]
    out = run_program(device, lambda b, *v: T.checker(b, *v), inputs)
    close(out[:, 0], fac, "checker fac", clear)
    out = run_program(device, lambda b, *v: T.checker(b, *v, color=True), inputs)
    close(out[:, :3], np.where(fac[:, None] == 1, c1, c2), "checker colour", clear)
    scale, distortion = uniform(rng, 0.3, 2), uniform(rng, 0.2, 1.5)
    for depth in (0, 3):
        fac, color = ref.magic(depth, p, scale, distortion)
        out = run_program(device, lambda b, *v: T.magic(b, *v, depth, color=True), [f4(p), f4(scale), f4(distortion)])
        close(out[:, :3], color, f"magic colour {depth}")


def test_brick_opcode(device):
    rng = np.random.default_rng(5)
    p = points(rng)
    c1, c2, mortar = rng.random((N, 3)), rng.random((N, 3)), rng.random((N, 3))
    vals = [uniform(rng, 0.5, 3), uniform(rng, 0.01, 0.08), uniform(rng, 0.2, 1), uniform(rng, -0.5, 0.5),
            uniform(rng, 0.4, 1), uniform(rng, 0.15, 0.4)]
    f, tint, edge = ref.brick(p, *vals, 0.4, 3, 1.3, 2)
    clear = (edge > 1e-4) & (np.abs(edge - vals[1]) > 1e-4)
    # the mortar's smoothstep slope times float32's error in the edge distance (test_svm_textures.py's bound)
    ulp = np.spacing(np.float32(np.abs(p).max(1) * vals[0])).astype(np.float64)
    tol = 1e-6 + 4 * ulp * 1.5 / (vals[1] * vals[2])
    inputs = [f4(p), f4(c1), f4(c2), f4(mortar)] + [f4(v) for v in vals]
    for want_color in (False, True):
        out = run_program(device, lambda b, *v: T.brick(b, *v[:10], 0.4, 3, 1.3, 2, color=want_color), inputs)
        if want_color:
            close(out[:, :3], ref.brick_color(f, tint, c1, c2, mortar), "brick colour", clear, tol)
        else:
            close(out[:, 0], f, "brick fac", clear, tol)
