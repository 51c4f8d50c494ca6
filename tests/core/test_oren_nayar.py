"""Diffuse Roughness (kernels/oren_nayar.cl): Cycles' Oren-Nayar, Fujii's improved form with its multiple
scattering, for the Diffuse BSDF's Roughness and the Principled BSDF's Diffuse Roughness.

Truths: the formulas of oren_nayar.cl's header evaluated in float64; the closed-form single-scattering albedo
E(mu) that the multiple-scattering term is built on, against a float64 quadrature of the single-scattering lobe;
and the kernel's sampled directional albedo of a white surface (a furnace: 1 but for the error of Fujii's fit of
E_avg, computed here in float64)."""

import numpy as np
import pytest

from .bsdf_probe import direction, material, probe
from .test_bsdf import upper_hemisphere_pairs

SIGMAS = (0.25, 0.5, 1.0)


def _ab(sigma):
    a = 1.0 / (np.pi + (np.pi / 2 - 2.0 / 3.0) * sigma)
    return a, sigma * a


def albedo_closed_form(sigma, mu):
    a, b = _ab(sigma)
    mu = np.asarray(mu, np.float64)
    t = np.arccos(mu)
    s = np.sin(t)
    g = s * (t - 2.0 / 3.0 - s * mu) + 2.0 / 3.0 * (s / np.maximum(mu, 1e-12)) * (1.0 - s ** 3)
    return a * np.pi + b * g


def e_avg_fit(sigma):
    a, b = _ab(sigma)
    return a * np.pi + (2 * np.pi - 5.6) / 3.0 * b


def reference(rho, sigma, wo, wi):
    """f (no cosine) in float64 for (N, 3) unit directions above the surface."""
    a, b = _ab(sigma)
    co, ci = wo[:, 2], wi[:, 2]
    s = np.sum(wo * wi, axis=1) - co * ci
    s = np.where(s > 0, s / np.maximum(co, ci), s)
    single = np.maximum(a + b * s, 0.0)
    e_avg = e_avg_fit(sigma)
    lost = (1 - albedo_closed_form(sigma, co)) * (1 - albedo_closed_form(sigma, ci)) / (1 - e_avg)
    rho = np.asarray(rho, np.float64)
    c = np.clip(rho, 0, 1)
    multi = c * c * (e_avg / np.pi * np.maximum(lost, 0.0))[:, None] / (1 - c * (1 - e_avg))
    return rho * (single[:, None] + multi)


def rough_diffuse(rho, sigma):
    return material(rho, 0.0, 0.5, level=0.0, diffuse_roughness=sigma)


@pytest.mark.parametrize("sigma", SIGMAS)
def test_oren_nayar_eval_matches_the_float64_formulas(device, sigma):
    """Random pairs above the horizon (cos > 0.02). Float32 rounding (acos, the divisions): measured worst 4e-7
    (sigma 0.25) to 1.8e-5 (sigma 1) relative; allow 1e-4."""
    rho = (0.9, 0.4, 0.1)
    wo, wi = upper_hemisphere_pairs(31, n=1 << 13)
    ev, _, _ = probe(device, rough_diffuse(rho, sigma), wo, wi, [(0, 0, 0)])
    ref = reference(rho, sigma, wo.astype(np.float64), wi.astype(np.float64))
    np.testing.assert_allclose(ev[:, :3], ref, rtol=1e-4, atol=1e-7)
    # and the roughness does something: it is not Lambert's rho / pi
    assert np.max(np.abs(ev[:, 0] * np.pi / rho[0] - 1)) > 0.1


@pytest.mark.parametrize("sigma", SIGMAS)
def test_closed_form_albedo_is_the_single_scattering_lobes_integral(sigma):
    """E(mu), the closed form the multiple-scattering term uses, against a float64 midpoint quadrature of
    (A + B s) cos_i over the hemisphere (400 x 800 cells: error below 1e-5); allow 2e-4."""
    a, b = _ab(sigma)
    n_t, n_p = 400, 800
    t = (np.arange(n_t) + 0.5) / n_t * (np.pi / 2)
    p = (np.arange(n_p) + 0.5) / n_p * (2 * np.pi)
    T, P = np.meshgrid(t, p, indexing="ij")
    wi = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1)
    d_omega = np.sin(T) * (np.pi / 2 / n_t) * (2 * np.pi / n_p)
    for mu in (1.0, 0.7, 0.3, 0.05):
        wo = direction(mu, 0.0)
        s = wi @ wo - mu * wi[..., 2]
        s = np.where(s > 0, s / np.maximum(mu, wi[..., 2]), s)
        e = float(np.sum((a + b * s) * wi[..., 2] * d_omega))
        assert e == pytest.approx(float(albedo_closed_form(sigma, mu)), abs=2e-4), (mu, e)


@pytest.mark.parametrize("sigma", SIGMAS)
def test_white_rough_diffuse_is_a_furnace(device, sigma):
    """The kernel's directional albedo of a white surface by its own sampling (2^16 samples; weight f cos / pdf)
    is 1 but for Fujii's fit of E_avg: the expected value, computed here in float64, is
    E(mu) + (1 - E(mu)) (1 - E_avg_true) / (1 - E_avg_fit). The fit's own error is below 1e-5 (the expected value
    rounds to 1.0000); measured: the sampled albedo within 2 sigma of it (0.9957-0.99995). Allow 5 sigma + 1e-4."""
    mus = (np.arange(4000) + 0.5) / 4000
    e_true = float(2 * np.mean(albedo_closed_form(sigma, mus) * mus))
    u = np.random.default_rng(8).random((1 << 16, 3)).astype(np.float32)
    for mu in (1.0, 0.5, 0.1):
        _, sm, wt = probe(device, rough_diffuse((1, 1, 1), sigma), direction(mu, 0.4)[None], [(0, 0, 1)], u)
        x = np.where(sm[:, 3:4] > 0, wt, 0.0)[:, 0].astype(np.float64)
        e = float(albedo_closed_form(sigma, mu))
        expected = e + (1 - e) * (1 - e_true) / (1 - e_avg_fit(sigma))
        assert abs(expected - 1) < 0.005
        se = x.std() / np.sqrt(x.size)
        assert abs(x.mean() - expected) < 5 * se + 1e-4, (mu, x.mean(), expected, se)
