"""Cycles' Glossy BSDF (closure kind "glossy", kernels/bsdf.cl's glossy_bsdf): a GGX reflection lobe whose colour
is its Color at every angle (Cycles gives the Glossy BSDF no Fresnel: the Color is the closure's weight, and Multiscatter
GGX compensates it with Fss = Color, bsdf_microfacet_setup_fresnel_constant). Before 12-25 CLRT rendered it as a
Schlick conductor with F0 = Color, which rises towards white at grazing angles.

Truths: the float64 GGX lobe (D, height-correlated Smith G2) times Color; for Multiscatter GGX, the float64
single-scattering albedo E at the exact view angle times Color times 1 + F_ms (1 - E) / E with Fss = Color."""

import numpy as np
import pytest

from .bsdf_probe import _ggx_d, _ggx_lambda, direction, material, probe
from .test_bsdf import upper_hemisphere_pairs
from .test_multiscatter import gen, reference_factor, sampled_albedo


def glossy(color, roughness, multiscatter=False):
    return material(color, 1.0, roughness, level=0.0, kind="glossy", multiscatter=multiscatter)


def reference(color, roughness, wo, wi):
    alpha = max(roughness ** 2, 1e-3)
    co, ci = wo[:, 2:3], wi[:, 2:3]
    h = wo + wi
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    g2 = 1 / (1 + _ggx_lambda(co, alpha) + _ggx_lambda(ci, alpha))
    return np.asarray(color, np.float64) * _ggx_d(h[:, 2:3], alpha) * g2 / (4 * co * ci)


@pytest.mark.parametrize("color, roughness", [((0.9, 0.3, 0.1), 0.2), ((0.2, 0.5, 0.8), 0.5), ((1, 1, 1), 0.9)])
def test_glossy_eval_is_the_ggx_lobe_times_its_colour(device, color, roughness):
    """f against the float64 lobe for random pairs above the horizon, grazing ones included (cos > 0.02), where a
    Schlick conductor would be near white: measured worst relative difference 3e-4 (float32 near the lobe's
    peak, as the Principled metal's); allow 2e-3."""
    wo, wi = upper_hemisphere_pairs(5)
    ev, _, _ = probe(device, glossy(color, roughness), wo, wi, [(0, 0, 0)])
    ref = reference(color, roughness, wo.astype(np.float64), wi.astype(np.float64))
    np.testing.assert_allclose(ev[:, :3], ref, rtol=2e-3, atol=1e-6 * ref.max())


@pytest.mark.parametrize("color, roughness", [((0.9, 0.3, 0.1), 0.3), ((0.2, 0.5, 0.8), 0.7), ((1, 1, 1), 1.0)])
def test_multiscatter_glossy_albedo_is_its_colour_times_the_compensated_energy(device, color, roughness):
    """The compensated albedo by sampling against Color x E x (1 + F_ms (1 - E) / E), Fss = Color, E the float64
    albedo at the exact view angle; a white Glossy is then a white furnace. Measured: within 0.2% per channel;
    allow 5 sigma + 1%."""
    color = np.asarray(color, np.float64)
    e_avg = float(np.interp(roughness, gen.rough_axis(gen.N_ROUGH), gen.tables()["GGX_EAVG"]))
    for k, c in enumerate((1.0, 0.5, 0.15)):
        ms, se = sampled_albedo(device, glossy(color, roughness, multiscatter=True), c, 40 + k)
        ref = color * gen.albedo(c, gen._alpha(roughness)) * reference_factor(c, roughness, color, e_avg)
        print(f"glossy {color} r{roughness} cos {c}: kernel {ms.round(4)}, reference {ref.round(4)}")
        np.testing.assert_array_less(np.abs(ms - ref), 5 * se + 0.01 * ref)


def test_glossy_samples_follow_its_pdf(device):
    """sample() returns the pdf and the weight f |cos| / pdf that eval() gives at the chosen direction (the
    Principled metal's visible-normal sampler). Float32 rounding only: allow 2e-3."""
    mat = glossy((0.8, 0.6, 0.2), 0.4)
    rng = np.random.default_rng(9)
    u = rng.random((1 << 14, 3)).astype(np.float32)
    for c in (1.0, 0.5, 0.1):
        wo = direction(c, 0.4)[None]
        _, sm, wt = probe(device, mat, wo, [(0, 0, 1)], u)
        ok = sm[:, 3] > 0
        ev, _, _ = probe(device, mat, wo, sm[ok, :3], [(0, 0, 0)])
        np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=2e-3)
        np.testing.assert_allclose(wt[ok], ev[:, :3] * np.abs(sm[ok, 2:3]) / sm[ok, 3:4], rtol=2e-3, atol=1e-6)
