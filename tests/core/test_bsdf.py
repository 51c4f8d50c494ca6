"""The Principled BSDF's metallic/roughness/specular part (kernels/bsdf.cl), probed on the device through the
`bsdf_probe` kernel about the normal +z, against numerical integration and a float64 numpy reference.

Integrals over directions use a Fibonacci sphere of QUAD points (each 4 pi / QUAD sr); Monte Carlo estimates use
the sampler with numpy's random numbers. Sums are taken in float64 (a float32 sum over a million samples alone is
off by about 1%). Roughness 0.2 is the sharpest lobe the quadrature resolves (at 0.05 it misses 0.2-1.6% of the
lobe); smoother surfaces are checked by sampling alone.
"""

import numpy as np
import pytest

from addon.core import Camera, SceneArrays, look_at, render
from addon.core.procedural import uv_sphere

from .bsdf_probe import (assert_near_reference, direction, fibonacci_sphere, layer_share_error, material, probe,
                         reference_eval)

QUAD = 1 << 20
SAMPLES = 1 << 19

# (label, base colour, metallic, roughness, Specular IOR Level)
CASES = [
    ("metal r0.2", (1, 1, 1), 1.0, 0.2, 0.5),
    ("metal r0.5", (1, 1, 1), 1.0, 0.5, 0.5),
    ("metal r0.9", (1, 1, 1), 1.0, 0.9, 0.5),
    ("gold r0.4", (1.0, 0.77, 0.34), 1.0, 0.4, 0.5),
    ("dielectric r0.3", (0.8, 0.8, 0.8), 0.0, 0.3, 0.5),
    ("dielectric r0.9", (0.8, 0.8, 0.8), 0.0, 0.9, 0.5),
    ("half metal r0.4", (0.9, 0.5, 0.2), 0.5, 0.4, 0.5),
    ("specular only r0.3", (0, 0, 0), 0.0, 0.3, 0.5),
    ("strong specular r0.3", (0.5, 0.5, 0.5), 0.0, 0.3, 1.0),
    ("lambert", (0.8, 0.8, 0.8), 0.0, 0.5, 0.0),
]
COSINES = (1.0, 0.6, 0.2)
IDS = [c[0] for c in CASES]


@pytest.fixture(scope="module")
def grid():
    return fibonacci_sphere(QUAD)


def _mat(case):
    _, base, metallic, roughness, level = case
    return material(base, metallic, roughness, 1.5, level)


def upper_hemisphere_pairs(seed, n=1 << 15, min_cos=0.02):
    """Random pairs of unit directions above the horizon, both with cos > min_cos (the same draws as before the
    two tests shared this)."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 3))
    b = rng.normal(size=(n, 3))
    a[:, 2], b[:, 2] = np.abs(a[:, 2]), np.abs(b[:, 2])
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    keep = (a[:, 2] > min_cos) & (b[:, 2] > min_cos)
    return a[keep], b[keep]


def _uniforms(seed, n=SAMPLES):
    return np.random.default_rng(seed).random((n, 3))


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_pdf_integrates_to_the_chance_of_a_sample(device, grid, case):
    """The pdf over the whole sphere integrates to the probability that sampling returns a direction: 1 for the
    diffuse lobe, a little less where visible-normal samples reflect below the horizon (rough and grazing:
    down to 0.60 for roughness 0.9 at normal incidence), never more than 1. Measured: quadrature and sampling
    agree within 2.5e-4 (binomial noise of the sampled fraction at 2^19 samples: up to 7e-4); allow 5 sigma plus
    1e-3 for the quadrature."""
    mat = _mat(case)
    for k, c in enumerate(COSINES):
        wo = direction(c, 0.3)
        ev, _, _ = probe(device, mat, wo[None], grid, [(0, 0, 0)])
        integral = float(np.sum(ev[:, 3], dtype=np.float64) * 4 * np.pi / QUAD)
        _, sm, _ = probe(device, mat, wo[None], [(0, 0, 1)], _uniforms(k))
        valid = float(np.mean(sm[:, 3] > 0))
        sigma = np.sqrt(max(valid * (1 - valid), 1e-6) / SAMPLES)
        assert integral <= 1.0 + 1e-3, (case[0], c, integral)
        assert abs(integral - valid) < 5 * sigma + 1e-3, (case[0], c, integral, valid)
        if case[0] == "lambert":
            assert integral == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_sampled_pdf_equals_evaluated_pdf(device, case):
    """sample() returns the same pdf as pdf() at the direction it chose. Only float32 rounding of the sampled
    direction separates them, which a sharp lobe amplifies: measured at most 4.5e-4 relative (roughness 0.2),
    1e-5 at 0.5; allow 2e-3."""
    mat = _mat(case)
    for k, c in enumerate(COSINES):
        wo = direction(c, 1.1)
        _, sm, _ = probe(device, mat, wo[None], [(0, 0, 1)], _uniforms(10 + k, 1 << 16))
        ok = sm[:, 3] > 0
        ev, _, _ = probe(device, mat, wo[None], sm[ok, :3], [(0, 0, 0)])
        np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=2e-3)


@pytest.mark.parametrize("case", [c for c in CASES if c[0] != "lambert"], ids=IDS[:-1])
def test_eval_matches_the_float64_reference(device, case):
    """The kernel's f against an independent float64 numpy implementation of the same formulas (GGX D,
    height-correlated Smith G2, dielectric and Schlick Fresnel, the Fresnel-weighted diffuse base), for random
    direction pairs above the horizon (cos > 0.02). Measured worst relative difference 3e-4 (float32 near the
    roughness-0.2 peak); allow 2e-3, and layer_share_error(cos_o) of the diffuse term for the layer's tabulated
    albedo (bsdf_probe: measured 0.0035 here, at roughness 0.3)."""
    wo, wi = upper_hemisphere_pairs(7)
    ev, _, _ = probe(device, _mat(case), wo, wi, [(0, 0, 0)])
    _, base, metallic, roughness, level = case
    ref = reference_eval(base, metallic, roughness, 1.5, level, wo, wi)
    table = layer_share_error(wo[:, 2:3]) * (1 - metallic) * max(base) / np.pi if level > 0 else 0.0
    assert_near_reference(ev[:, :3], ref, table, 2e-3, 1e-6 * max(ref.max(), 1e-3))


@pytest.mark.parametrize("case", [CASES[0], CASES[2], CASES[3], CASES[7]], ids=[IDS[0], IDS[2], IDS[3], IDS[7]])
def test_specular_lobe_is_reciprocal(device, case):
    """Conductor and dielectric specular reflection: f(wo, wi) = f(wi, wo) (D, G2 and the Fresnel of wo.h = wi.h
    are symmetric). Only float32 rounding differs: measured at most 2e-5 relative; allow 2e-4. (The diffuse base
    is scaled by 1 - F(cos_o) and is not reciprocal: the layer approximation, as in Cycles' albedo scaling.)"""
    a, b = upper_hemisphere_pairs(3)
    mat = _mat(case)
    ab, _, _ = probe(device, mat, a, b, [(0, 0, 0)])
    ba, _, _ = probe(device, mat, b, a, [(0, 0, 0)])
    np.testing.assert_allclose(ab[:, :3], ba[:, :3], rtol=2e-4, atol=1e-7 * ab[:, :3].max())


def albedo_mc(device, mat, c, seed, n=SAMPLES):
    """(mean, standard error) of f cos / pdf over sampled directions: the directional albedo, per channel."""
    _, _, wt = probe(device, mat, direction(c, 0.7)[None], [(0, 0, 1)], _uniforms(seed, n))
    w = wt.astype(np.float64)
    return w.mean(axis=0), w.std(axis=0) / np.sqrt(w.shape[0])


def albedo_quadrature(device, grid, mat, c):
    ev, _, _ = probe(device, mat, direction(c, 0.7)[None], grid, [(0, 0, 0)])
    return np.sum(ev[:, :3].astype(np.float64) * np.maximum(grid[:, 2:3], 0), axis=0) * 4 * np.pi / QUAD


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_directional_albedo_sampling_agrees_with_quadrature_and_never_exceeds_one(device, grid, case):
    """White furnace of one bounce: the sampler's estimate of the directional albedo (f cos / pdf, which is only
    right if samples really have density pdf) agrees with the quadrature of f cos, and a white surface never
    reflects more than it receives. Standard error at 2^19 samples: below 3e-4; measured differences below 4
    sigma; allow 5 sigma plus 2e-3 (quadrature of the roughness-0.2 lobe)."""
    mat = _mat(case)
    for k, c in enumerate(COSINES):
        mean, err = albedo_mc(device, mat, c, 20 + k)
        quad = albedo_quadrature(device, grid, mat, c)
        assert np.all(np.abs(mean - quad) < 5 * err + 2e-3), (case[0], c, mean, quad, err)
        assert np.all(mean <= 1.0 + 5 * err + 1e-4), (case[0], c, mean)


def test_conductor_loses_only_single_scattering_energy(device, grid):
    """A conductor with F0 = 1: nothing is absorbed, so all that is lost is what single-scattering GGX loses
    (light that would scatter between microfacets). Smooth surfaces keep almost everything, rougher ones less,
    and the loss matches the float64 quadrature of the reference BSDF. Measured (cos_o = 1 / 0.2): roughness 0.05
    1.0000 / 0.9999, 0.2 0.9984 / 0.9750, 0.5 0.9165 / 0.8485, 0.9 0.4202 / 0.6978 (Kulla and Conty 2017 show
    the same single-scattering loss: up to about 60% for alpha near 1 at normal incidence)."""
    up = grid[grid[:, 2] > 0]
    for roughness, low in ((0.05, 0.999), (0.2, 0.97), (0.5, 0.84), (0.9, 0.41)):
        mat = material((1, 1, 1), 1.0, roughness)
        for k, c in enumerate((1.0, 0.2)):
            mean, err = albedo_mc(device, mat, c, 40 + k)
            assert low <= mean[0] <= 1.0 + 5 * err[0] + 1e-4, (roughness, c, mean[0])
            if roughness >= 0.2:
                wo = np.broadcast_to(direction(c, 0.7), up.shape)
                ref = reference_eval((1, 1, 1), 1.0, roughness, 1.5, 0.5, wo, up)[:, 0]
                expect = np.sum(ref * up[:, 2]) * 4 * np.pi / QUAD
                assert mean[0] == pytest.approx(expect, abs=5 * err[0] + 2e-3), (roughness, c)
    # Energy falls with roughness at normal incidence.
    means = [albedo_mc(device, material((1, 1, 1), 1.0, r), 1.0, 50)[0][0] for r in (0.1, 0.3, 0.6, 0.9)]
    assert all(a > b for a, b in zip(means, means[1:]))


@pytest.mark.parametrize("metallic, roughness", [(1.0, 0.05), (1.0, 0.3), (1.0, 0.7), (0.0, 0.05), (0.0, 0.3),
                                                 (0.0, 0.8)])
def test_render_furnace_of_a_white_sphere(device, metallic, roughness):
    """A convex sphere with base colour 1 (a conductor with F0 = 1, or a white Lambert base under the IOR 1.5
    dielectric layer) in a uniform world of radiance L = 1: every bounce escapes, so each pixel shows L times the
    directional albedo at its view angle, found by NEE of the world and by BSDF sampling (MIS). The expectation
    per pixel interpolates the sampled albedo over cos_o (from the analytic sphere; the mesh has 48 x 96
    smooth-shaded faces). The albedo over cos_o is the float64 quadrature (2^19 directions) of the numpy reference
    BSDF, independent of the kernel (1 for roughness 0.05, below what the quadrature resolves). Measured at 32
    samples, seed 4: metal 0.05 / 0.3 / 0.7 +0.02 / -0.25 / -0.32%, dielectric 0.05 / 0.3 / 0.8 -0.05 / -0.11 /
    +0.00%; allow 1%. Single pixels are noisy (NEE of the world by cosine against a sharp lobe): the
    brightest measured 1.15 at roughness 0.3; allow L + 0.2. Nothing gains energy: the mean over the sphere stays
    below L + 0.5% (noise: the smooth metal's measured 1.0004)."""
    tris, normals = uv_sphere((0, 0, 0), 1.0, 48, 96)
    cam_pos = np.array([0.0, -4.0, 0.0])
    cam = Camera(matrix_world=look_at(cam_pos, (0, 0, 0)), lens=50)
    scene = SceneArrays(triangles=tris, normals=normals, material_albedo=[[1, 1, 1]], material_emission=[[0, 0, 0]],
                        material_metallic=[metallic], material_roughness=[roughness],
                        material_specular_ior_level=[0.5],
                        camera=cam, world_color=np.ones(3, np.float32))
    res = 48
    img = render(scene, res, res, 32, seed=4, max_bounces=4, filter_width=1e-4)[..., 0]
    # Camera rays through pixel centres (36 mm sensor, 50 mm lens, looking along +y, row 0 on top).
    half = 18.0 / 50.0
    s = ((np.arange(res) + 0.5) / res * 2 - 1) * half
    x, z = np.meshgrid(s, -s)
    d = np.stack([x, np.ones_like(x), z], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    b = d @ cam_pos
    disc = b * b - (cam_pos @ cam_pos - 1.0)
    hit = disc > 0
    t = -b - np.sqrt(np.maximum(disc, 0))
    n = cam_pos + t[..., None] * d
    mu = np.sum(n * -d, axis=-1)
    inside = hit & (mu > 0.15)  # away from the silhouette, where the faceted mesh and the sphere disagree
    mus = np.linspace(0.1, 1.0, 10)
    if roughness < 0.2:  # too sharp a lobe for the quadrature; near-smooth, a white conductor (F0 = 1) or a
        table = np.ones_like(mus)  # dielectric over a white base (1 - F(cos_o) of it) reflects everything
    else:  # float64 quadrature of the independent numpy reference (bsdf_probe.reference_eval), not the kernel
        up = fibonacci_sphere(1 << 19)
        up = up[up[:, 2] > 0]
        table = np.array([np.sum(reference_eval((1, 1, 1), metallic, roughness, 1.5, 0.5,
                                                np.broadcast_to(direction(m, 0.7), up.shape), up)[:, 0] * up[:, 2])
                          * 4 * np.pi / (1 << 19) for m in mus])
    expect = np.interp(mu[inside], mus, table)
    print(f"\nfurnace metallic {metallic} roughness {roughness}: rendered {img[inside].mean():.5f}, albedo {expect.mean():.5f}, "
          f"max {img[hit].max():.4f}")
    assert img[inside].mean() == pytest.approx(expect.mean(), rel=0.01)
    assert img[hit].max() <= 1.0 + 0.2
    assert img[hit].mean() <= 1.0 + 0.005
