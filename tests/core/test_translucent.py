"""Cycles' Translucent BSDF (closure kind "translucent", kernels/bsdf.cl's translucent surface): Lambertian
transmission, f = Color / pi for light from the other side of the surface and nothing on the side it is seen from,
sampled by the cosine below the surface.

Truths: the closed form Color / pi and its pdf |cos_i| / pi (float64), the pdf's integral over the sphere by
quadrature, and a chi-square of sampled directions against the pdf in bins of cos_i."""

import numpy as np
import pytest

from .bsdf_probe import direction, fibonacci_sphere, material, probe

COLOR = (0.9, 0.4, 0.1)


def translucent(color=COLOR):
    return material(color, 0.0, 0.5, level=0.0, kind="translucent")


def test_translucent_eval_is_its_colour_over_pi_below_the_surface_only(device):
    """f and pdf over the whole sphere for three view angles against Color / pi and |cos_i| / pi below, 0 above.
    Float32 only: allow 1e-5 relative."""
    wi = fibonacci_sphere(1 << 12)
    below = wi[:, 2] < 0
    for c in (1.0, 0.4, 0.05):
        ev, _, _ = probe(device, translucent(), direction(c, 0.7)[None], wi, [(0, 0, 0)])
        ref_f = np.where(below[:, None], np.asarray(COLOR) / np.pi, 0.0)
        ref_pdf = np.where(below, -wi[:, 2] / np.pi, 0.0)
        np.testing.assert_allclose(ev[:, :3], ref_f, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(ev[:, 3], ref_pdf, rtol=1e-5, atol=1e-7)


def test_translucent_pdf_integrates_to_one(device):
    """The pdf over the sphere by quadrature (2^16 Fibonacci directions): 1 within the quadrature's error, measured
    2e-5; allow 1e-3."""
    n = 1 << 16
    ev, _, _ = probe(device, translucent(), direction(0.6, 0.2)[None], fibonacci_sphere(n), [(0, 0, 0)])
    assert float(np.sum(ev[:, 3], dtype=np.float64) * 4 * np.pi / n) == pytest.approx(1.0, abs=1e-3)


def test_translucent_samples_follow_the_cosine_below_the_surface(device):
    """Sampled directions: all below the surface, the lobe LOBE_TRANSMISSION (Cycles counts it a transmission
    bounce), weight = f |cos| / pdf = Color exactly, pdf as eval's, and the directions' cos_i and azimuth
    distributed as the pdf says: chi-square over 10 x 8 equal-probability bins (cos^2 uniform, azimuth uniform)
    below the 0.999 quantile of chi-square with 79 degrees of freedom (118.2), so a correct sampler fails one run
    in a thousand; fixed seed."""
    n = 1 << 16
    u = np.random.default_rng(3).random((n, 3)).astype(np.float32)
    _, sm, wt, lobe = probe(device, translucent(), direction(0.5, 1.0)[None], [(0, 0, 1)], u, lobes=True)
    assert (sm[:, 3] > 0).all()
    assert (sm[:, 2] < 0).all()
    assert (lobe == 2).all()  # LOBE_TRANSMISSION
    np.testing.assert_allclose(wt, np.broadcast_to(COLOR, wt.shape), rtol=2e-5)
    np.testing.assert_allclose(sm[:, 3], -sm[:, 2] / np.pi, rtol=1e-4)
    c2 = np.clip(sm[:, 2].astype(np.float64) ** 2, 0, 1 - 1e-12)  # cosine-weighted: cos^2 is uniform
    phi = np.mod(np.arctan2(sm[:, 1], sm[:, 0]), 2 * np.pi) / (2 * np.pi)
    counts = np.histogram2d(c2, phi, bins=(10, 8), range=((0, 1), (0, 1)))[0]
    expected = n / 80
    chi2 = float(np.sum((counts - expected) ** 2 / expected))
    assert chi2 < 118.2, chi2


def test_translucent_black_scatters_nothing(device):
    """A black Translucent BSDF ends its paths (no sample), as a black Diffuse BSDF does."""
    u = np.random.default_rng(4).random((64, 3)).astype(np.float32)
    _, sm, _ = probe(device, translucent((0, 0, 0)), direction(0.5)[None], [(0, 0, 1)], u)
    assert (sm[:, 3] == 0).all()
