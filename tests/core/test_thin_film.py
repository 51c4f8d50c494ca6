"""Thin Film (issue #24): kernels/fresnel.cl's thin-film Fresnel, Belcour and Barla's truncated Airy series summed
against the Fourier table of the Rec.709 colour matching functions (kernels/thin_film_table.cl), as Cycles 4.2+.

Truth, in float64 from the paper's formulas: per polarisation, with R12, R23 the reflectances of the film's top
and bottom interfaces (from the amplitude coefficients r12, r23 of the Fresnel equations), T121 = 1 - R12 and
exp(i phi) = -r12 r23 / |r12 r23| the phase of a round trip, the film reflects at wavelength lambda (eq. 10)
    R = C0 + 2 sum_{m=1..3} C_m cos(m (delta + phi)),  C0 = R12 + Rs,  Rs = T121^2 R23 / (1 - R12 R23),
    C_m = (Rs - T121) sqrt(R12 R23)^m,   delta = 2 pi OPD / lambda,  OPD = 2 n_f d cos_f,
truncated after 3 orders as Cycles; that is integrated over wavelength against each Rec.709 colour matching
function (the CIE 1931 observer that scripts/thin_film_table.py interpolates, taken to Rec.709) at 0.5 nm and
divided by the function's own integral; the two polarisations are averaged and clamped to [0, 1] as Cycles.
Below 1 nm the film IOR blends to the outside's (Cycles' smoothstep), so a film of thickness 0 is the plain
Fresnel reflectance. Over a metal the bottom interface is Cycles' F82 metal: R23 from the F82 curve of the metal
relative to the film, phi from the complex IOR that Gulbrandsen's mapping gives F0 and F82.

What separates the kernel from the truth: the table (an OPD axis of 18.7 nm, interpolated linearly) and float32.
The truncation itself is Cycles' (and the paper's): against the untruncated closed form |(r12 + r23 e^(i delta))
/ (1 + r12 r23 e^(i delta))|^2 (spectral(..., orders=None)) it leaves up to 2e-3 over a dielectric near total
internal reflection and 0.04-0.08 over a metal at grazing angles (R12 R23 near 1) in this grid."""

import sys
from pathlib import Path

import numpy as np
import pytest

from tests.core.probes import probe_kernel

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import thin_film_table  # noqa: E402

THICKNESSES = (0.0, 100.0, 300.0, 600.0, 1000.0)
FILM_IORS = (1.33, 1.8)
COS = np.linspace(1.0, 0.05, 96)


def run_probe(device, mode, cos_i, eta=1.5, f0=(1.0, 1.0, 1.0), thickness=0.0, film_ior=1.33):
    kernel = probe_kernel(device, "thin_film_probe")
    cos_i = np.ascontiguousarray(cos_i, np.float32)
    n = cos_i.size
    out = device.empty(n * 16)
    local = 64
    kernel(device.queue, ((n + local - 1) // local * local,), (local,), device.upload(cos_i), out, np.int32(mode),
           np.float32(eta), np.array([*f0, 0.0], np.float32), np.float32(thickness), np.float32(film_ior),
           np.int32(n))
    res = np.empty((n, 4), np.float32)
    device.cl.enqueue_copy(device.queue, res, out)
    return res


# --- float64 truth ------------------------------------------------------------------------------------------------
_NM, _S = thin_film_table.rec709_sensitivities(step=0.5)


def amplitudes(cos_i, n_i, n_t):
    """(r_s, r_p, n_t cos_t) of a boundary n_i -> n_t (n_t may be complex), complex arrays; p as (n_t cos_i -
    n_i cos_t) / (n_t cos_i + n_i cos_t)."""
    cos_i = np.asarray(cos_i, np.complex128)
    w = np.sqrt(n_t * n_t - n_i * n_i * (1.0 - cos_i * cos_i) + 0j)  # n_t cos_t, Im >= 0: decaying
    r_s = (n_i * cos_i - w) / (n_i * cos_i + w)
    r_p = (n_t * n_t * cos_i - n_i * w) / (n_t * n_t * cos_i + n_i * w)
    return r_s, r_p, w


def spectral(r12, r23, opd, orders=3):
    """Rec.709 of the film reflectance of one polarisation for amplitude coefficients r12, r23 ((n,) complex) and
    opd (n,) nm: the Airy series truncated after `orders` (None: the closed form)."""
    e = np.exp(2j * np.pi * opd[:, None] / _NM[None, :])
    if orders is None:
        r = (r12[:, None] + r23[:, None] * e) / (1.0 + r12[:, None] * r23[:, None] * e)
        return (np.abs(r) ** 2) @ _S / _S.sum(axis=0)
    big_r12, big_r23 = np.abs(r12) ** 2, np.abs(r23) ** 2
    t121 = 1.0 - big_r12
    rs = t121 ** 2 * big_r23 / (1.0 - big_r12 * big_r23)
    product = r12 * r23
    phasor = -product / np.maximum(np.abs(product), 1e-300)
    phasor = np.where(np.abs(product) > 0, phasor, 1.0)
    spectrum = (big_r12 + rs)[:, None] + 0 * e.real
    for m in range(1, orders + 1):
        cm = (rs - t121) * np.sqrt(big_r12 * big_r23) ** m
        spectrum = spectrum + 2.0 * cm[:, None] * (phasor[:, None] ** m * e ** m).real
    return spectrum @ _S / _S.sum(axis=0)


def blended(thickness, film_ior):
    """Cycles' film IOR below 1 nm: mix(1, film_ior, smoothstep(0, 1, d))."""
    t = min(max(thickness, 0.0), 1.0)
    return 1.0 + (film_ior - 1.0) * t * t * (3.0 - 2.0 * t)


def film_over_dielectric(cos_i, eta, thickness, film_ior, orders=3):
    film_ior = blended(thickness, film_ior)
    r12s, r12p, w2 = amplitudes(cos_i, 1.0, film_ior)
    cos_2 = w2 / film_ior
    r23s, r23p, _ = amplitudes(cos_2, film_ior, eta)
    opd = (2.0 * thickness * w2).real
    rgb = 0.5 * (spectral(r12s, r23s, opd, orders) + spectral(r12p, r23p, opd, orders))
    tir = np.abs(r23s) > 1.0 - 1e-12  # total internal reflection at the bottom: everything reflects
    return np.clip(np.where(tir[:, None], 1.0, rgb), 0.0, 1.0)


def f82(cos_i, f0, f82_value):
    """The F82 curve: Schlick less b cos (1 - cos)^6, b such that it is f82_value at cos 1 / 7."""
    f = 6.0 / 7.0
    b = (f0 + (1.0 - f0) * f ** 5 - f82_value) / (f / 7.0 * f ** 5)
    m = 1.0 - cos_i
    return np.clip(f0 + (1.0 - f0) * m ** 5 - b * cos_i * m ** 6, 0.0, 1.0)


def film_over_f82_metal(cos_i, f0, thickness, film_ior, orders=3):
    """(n, 3): per channel the bottom interface of metal colour f0 (white F82 tint)."""
    film_ior = blended(thickness, film_ior)
    r12s, r12p, w2 = amplitudes(cos_i, 1.0, film_ior)
    cos_2 = (w2 / film_ior).real
    opd = (2.0 * thickness * w2).real
    out = np.zeros((len(cos_i), 3))
    for c, r in enumerate(np.minimum(f0, 0.999)):
        g = r + (1.0 - r) * (6.0 / 7.0) ** 5  # Schlick at cos 1 / 7
        n = g * (1.0 - r) / (1.0 + r) + (1.0 - g) * (1.0 + np.sqrt(r)) / (1.0 - np.sqrt(r))
        k = np.sqrt(max(((n + 1.0) ** 2 * r - (n - 1.0) ** 2) / (1.0 - r), 0.0))
        rel = (n + 1j * k) / film_ior
        f0_rel = abs((rel - 1.0) / (rel + 1.0)) ** 2
        magnitude = np.sqrt(f82(cos_2, f0_rel, g))
        r23s, r23p, _ = amplitudes(cos_2, film_ior, n + 1j * k)
        phase = lambda a: a / np.maximum(np.abs(a), 1e-300)
        rgb = 0.5 * (spectral(r12s, magnitude * phase(r23s), opd, orders)
                     + spectral(r12p, magnitude * phase(r23p), opd, orders))
        out[:, c] = np.clip(rgb[:, c], 0.0, 1.0)
    return out


def plain_fresnel(cos_i, eta):
    r_s, r_p, _ = amplitudes(cos_i, 1.0, eta)
    return 0.5 * (np.abs(r_s) ** 2 + np.abs(r_p) ** 2)


# --- tests ----------------------------------------------------------------------------------------------------------
def test_the_table_is_current():
    text = (Path(thin_film_table.KERNELS) / "thin_film_table.cl").read_text(encoding="utf-8")
    assert text == thin_film_table.render(thin_film_table.table()), "run scripts/thin_film_table.py"


# Measured worst differences, kernel against the truth (absolute reflectance, over every case below): 1.2e-3
# over a dielectric (300 nm of IOR 1.8 over a substrate of relative IOR 1 / 1.5, cos 0.98, green), 1.7e-3 over the
# metal (300 nm of 1.8, cos 0.93): the table's linear interpolation over its 18.7 nm OPD steps, which Cycles' table
# shares. Allowed: 2.5e-3 (a film's colour swings are 0.05-0.5 of white). Thickness 0 against the plain Fresnel
# curve: 1e-7 (allowed 1e-5).
TOLERANCE = 2.5e-3


@pytest.mark.parametrize("film_ior", FILM_IORS)
@pytest.mark.parametrize("thickness", THICKNESSES)
@pytest.mark.parametrize("eta", (1.5, 1.0 / 1.5), ids=("entering", "leaving"))
def test_film_over_a_dielectric_matches_the_spectral_airy_reflectance(device, thickness, film_ior, eta):
    got = run_probe(device, 0, COS, eta=eta, thickness=thickness, film_ior=film_ior)
    truth = film_over_dielectric(COS.astype(np.float64), eta, thickness, film_ior)
    err = np.abs(got[:, :3] - truth).max()
    assert err < TOLERANCE, f"worst {err:.2e}"
    if thickness == 0.0:  # no film: the plain Fresnel reflectance
        plain = plain_fresnel(COS.astype(np.float64), eta)
        assert np.abs(got[:, :3] - plain[:, None]).max() < 1e-5
        assert np.abs(got[:, :3] - got[:, 3:4]).max() < 1e-5
    else:  # the film colours the reflection: the channels part by more than the tolerance somewhere
        assert np.ptp(truth, axis=1).max() > 0.01


@pytest.mark.parametrize("film_ior", FILM_IORS)
@pytest.mark.parametrize("thickness", THICKNESSES)
def test_film_over_the_f82_metal_matches_the_spectral_airy_reflectance(device, thickness, film_ior):
    f0 = np.array([0.95, 0.64, 0.54])  # copper-like
    got = run_probe(device, 1, COS, f0=f0, thickness=thickness, film_ior=film_ior)
    truth = film_over_f82_metal(COS.astype(np.float64), f0, thickness, film_ior)
    err = np.abs(got[:, :3] - truth).max()
    assert err < TOLERANCE, f"worst {err:.2e}"


def test_specular_tint_scales_the_film_towards_tint_times_f0(device):
    """The Principled layer and glass colour a film's reflectance F as Cycles colours its generalized Schlick with
    a film: F mix(1, min(F0 tint, 1) / F0, s) per channel, s = clamp((F - 1) / (F0 - 1), 0, 1), F0 the substrate's
    normal reflectance (so an F near F0 takes the tint, one near 1 keeps its own colour). Measured 6e-8."""
    tint = (1.0, 0.5, 0.2)
    got = run_probe(device, 2, COS, eta=1.5, f0=tint, thickness=500.0, film_ior=1.33)
    film = run_probe(device, 0, COS, eta=1.5, thickness=500.0, film_ior=1.33)[:, :3].astype(np.float64)
    f0 = ((1.5 - 1.0) / (1.5 + 1.0)) ** 2
    s = np.clip((film - 1.0) / (f0 - 1.0), 0.0, 1.0)
    expected = film * (1.0 + (np.minimum(f0 * np.asarray(tint), 1.0) / f0 - 1.0) * s)
    assert np.abs(got[:, :3] - expected).max() < 1e-5
    assert np.abs(got[:, 2] - film[:, 2]).max() > 0.01  # the tint does something
