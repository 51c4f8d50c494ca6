"""The microfiber sheen (kernels/sheen.cl): the Sheen BSDF and the Principled BSDF's sheen layer, probed on the device
through the `bsdf_probe` kernel about the normal +z.

Truths: the fit's albedo R, read in float64 from the generated table (kernels/sheen_table.cl) by this file's own
bilinear lookup, against the quadrature of the kernel's f cos over the hemisphere (the LTC is normalised, so the two
agree only if the kernel's lobe and its Jacobian are right); the sampled directions' histogram against the evaluated
pdf (chi-square); and the Principled layering, sheen albedo + (1 - max sheen albedo) x the base's, in a white furnace.
How the table itself matches Cycles: tests/blender/test_sheen.py."""

import re

import numpy as np
import pytest

from addon.core.device import KERNEL_DIR

from .bsdf_probe import direction, fibonacci_sphere, material, probe
from .test_anisotropic import chi_square

QUAD = 1 << 18
SAMPLES = 1 << 17
ROUGHNESS = (0.3, 0.6, 1.0)
COSINES = (0.95, 0.25)


def table_planes():
    """(A, B, R) planes (32, 32) float64 [roughness][cos] parsed from kernels/sheen_table.cl."""
    text = (KERNEL_DIR / "sheen_table.cl").read_text()
    planes = []
    for name in ("SHEEN_LTC_A", "SHEEN_LTC_B", "SHEEN_LTC_ALBEDO"):
        body = re.search(name + r"\[1024\] = \{(.*?)\};", text, re.S).group(1)
        planes.append(np.asarray([float(v) for v in re.findall(r"(-?[0-9.]+)f", body)]).reshape(32, 32))
    return planes


def lookup(plane, cos_o, roughness):
    """Bilinear, clamped axes (as Cycles' lookup_table_read_2D and the authors' code)."""
    x, y = np.clip(cos_o, 0, 1) * 31, np.clip(roughness, 1e-3, 1) * 31
    xi, yi = min(int(x), 31), min(int(y), 31)
    xn, yn = min(xi + 1, 31), min(yi + 1, 31)
    tx, ty = x - xi, y - yi
    lo = plane[yi, xi] * (1 - tx) + plane[yi, xn] * tx
    hi = plane[yn, xi] * (1 - tx) + plane[yn, xn] * tx
    return lo * (1 - ty) + hi * ty


def sheen_bsdf(color, roughness):
    return material(color, 0.0, 0.5, level=0.0, kind="sheen", sheen_roughness=roughness)


@pytest.fixture(scope="module")
def grid():
    return fibonacci_sphere(QUAD)


def test_table_holds_the_published_fit():
    """Spot values of the authors' ltc_table_sheen_volume.cpp (row = roughness index, column = cos index), so a
    regenerated table cannot drift: [31][31] (0.47... at normal incidence, roughness 1), [16][8], [4][0]."""
    a, b, r = table_planes()
    assert r[0, 0] == 0.00001 and a[0, 0] == 0.01415
    assert (a[4, 0], b[4, 0], r[4, 0]) == (0.04118, -0.10668, 0.63273)
    assert np.all(r >= 0) and np.all(r < 1) and np.all(a >= 0)


@pytest.mark.parametrize("roughness", ROUGHNESS)
def test_sheen_bsdf_albedo_is_the_fit_albedo(device, grid, roughness):
    """Quadrature (2^18 Fibonacci points, float64 sums) of the kernel's f cos for a white Sheen BSDF equals the fit's
    R(cos_o, roughness), and nothing goes below the surface. Measured worst relative difference 6e-6 (roughness 0.3
    at cos 0.25, the narrowest lobe); allow 2e-3 (the quadrature of a narrower lobe)."""
    _, _, r = table_planes()
    mat = sheen_bsdf((1, 1, 1), roughness)
    for c in COSINES:
        ev, _, _ = probe(device, mat, direction(c, 0.4)[None], grid, [(0, 0, 0)])
        f = ev[:, :3].astype(np.float64)
        assert not f[grid[:, 2] < 0].any()
        quad = np.sum(f * np.maximum(grid[:, 2:3], 0), axis=0) * 4 * np.pi / QUAD
        expect = lookup(r, c, roughness)
        print(f"roughness {roughness} cos {c}: quadrature {quad[0]:.6f} fit {expect:.6f}")
        np.testing.assert_allclose(quad, expect, rtol=2e-3, atol=1e-6)


@pytest.mark.parametrize("roughness", ROUGHNESS)
def test_sheen_samples_follow_the_pdf(device, roughness):
    """Sampled directions binned in (cos theta, phi), 24 x 32 equal-area bins of the upper hemisphere, against the
    evaluated pdf integrated over each bin (a 16 x 16 midpoint grid inside it): chi-square below dof + 6 sqrt(2 dof)
    (as tests/core/test_anisotropic.py). Also each sample's pdf and weight are eval's (float32: 2e-3), and every
    sample's weight f cos / pdf is the albedo R (the pdf is the lobe itself). Measured chi-square 704-819 over 768
    bins (dof + 6 sqrt(2 dof) = 1002)."""
    _, _, r = table_planes()
    mat = sheen_bsdf((0.9, 0.5, 0.2), roughness)
    nb_c, nb_p, sub = 24, 32, 16
    for k, c in enumerate((0.9, 0.4)):
        wo = direction(c, 0.7)
        _, sm, wt = probe(device, mat, wo[None], [(0, 0, 1)], np.random.default_rng(40 + k).random((SAMPLES, 3)))
        ok = sm[:, 3] > 0
        assert ok.mean() > 0.999
        d = sm[ok, :3].astype(np.float64)
        ev, _, _ = probe(device, mat, wo[None], sm[ok, :3], [(0, 0, 0)])
        np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=2e-3)
        np.testing.assert_allclose(wt[ok], np.broadcast_to(np.array([0.9, 0.5, 0.2]) * lookup(r, c, roughness),
                                                           wt[ok].shape), rtol=2e-3)
        ic = np.clip((d[:, 2] * nb_c).astype(int), 0, nb_c - 1)
        ip = np.clip((np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi) / (2 * np.pi) * nb_p).astype(int), 0, nb_p - 1)
        counts = np.bincount(ic * nb_p + ip, minlength=nb_c * nb_p).astype(np.float64)
        uc = (np.arange(nb_c * sub) + 0.5) / (nb_c * sub)
        up = (np.arange(nb_p * sub) + 0.5) / (nb_p * sub) * 2 * np.pi
        cz, ph = np.meshgrid(uc, up, indexing="ij")
        s = np.sqrt(1 - cz * cz)
        dirs = np.stack([s * np.cos(ph), s * np.sin(ph), cz], -1).reshape(-1, 3)
        pe, _, _ = probe(device, mat, wo[None], dirs, [(0, 0, 0)])
        cell = (1.0 / (nb_c * sub)) * (2 * np.pi / (nb_p * sub))
        pdf = pe[:, 3].astype(np.float64).reshape(nb_c, sub, nb_p, sub).sum(axis=(1, 3)) * cell
        stat, bins = chi_square(counts, pdf.ravel() * ok.sum())
        dof = bins - 1
        print(f"roughness {roughness} cos {c}: chi-square {stat:.0f} over {bins} bins")
        assert stat < dof + 6 * np.sqrt(2 * dof), (c, stat, bins)


@pytest.mark.parametrize("weight, roughness, tint", [(1.0, 0.5, (1, 1, 1)), (0.5, 1.0, (1.0, 0.4, 0.1)),
                                                     (1.0, 0.3, (0.2, 0.6, 1.0))])
def test_principled_sheen_layers_over_the_base(device, grid, weight, roughness, tint):
    """A Principled BSDF with a Lambertian base rho (Specular IOR Level 0) under a sheen reflects
    C R + (1 - max(C R)) rho at cos_o, C = weight x tint (Cycles' closure_layering_weight): quadrature of f cos,
    and the sampler's estimate (f cos / pdf: right only if the mixture's samples have density pdf) within 5 standard
    errors plus 2e-3 of it. Measured: quadrature within 1e-5 of the formula; sampling within 1.4 sigma."""
    _, _, r = table_planes()
    rho = np.array([0.8, 0.5, 0.3])
    mat = material(rho, 0.0, 0.5, level=0.0, sheen_weight=weight, sheen_roughness=roughness, sheen_tint=tint)
    for k, c in enumerate(COSINES):
        wo = direction(c, 0.2)
        ev, _, _ = probe(device, mat, wo[None], grid, [(0, 0, 0)])
        quad = np.sum(ev[:, :3].astype(np.float64) * np.maximum(grid[:, 2:3], 0), axis=0) * 4 * np.pi / QUAD
        sheen = weight * np.asarray(tint, np.float64) * lookup(r, c, roughness)
        expect = sheen + (1 - sheen.max()) * rho
        np.testing.assert_allclose(quad, expect, rtol=2e-3, atol=1e-5)
        _, sm, wt = probe(device, mat, wo[None], [(0, 0, 1)], np.random.default_rng(60 + k).random((SAMPLES, 3)))
        w = wt.astype(np.float64)
        mean, err = w.mean(axis=0), w.std(axis=0) / np.sqrt(len(w))
        print(f"sheen {weight} r{roughness} cos {c}: quadrature {quad.round(5)} formula {expect.round(5)} "
              f"sampled {mean.round(5)} +- {err.max():.1g}")
        assert np.all(np.abs(mean - quad) < 5 * err + 2e-3), (c, mean, quad, err)


def test_sheen_is_compiled_in_only_for_scenes_that_have_one_and_renders_its_lobe(device):
    """CLRT_FEATURE_SHEEN follows the scene (a scene without a sheen builds without it, so its images stay
    bit-identical: scripts/determinism.py), and a Sheen BSDF plane seen straight down under a point light above it
    renders C R a^2 / (pi |M^-1 wi|^4) cos_i I / r^2 per pixel (no bounce: deterministic but for the pixel filter's
    jitter, which the tiny filter width removes), with A, R read at cos_o = 1 from the table here. B at normal
    incidence is below 0.003, so it is left out: it moves the value by under 1e-3. Measured largest relative
    difference 1.2e-4; allow 1%."""
    from addon.core import light_table, point_light, render
    from addon.core.integrator import SceneOnDevice
    from addon.core.materials import Closure
    from .test_physics import RES, pixel_centres, plane_scene
    pos, intensity, colour, roughness = np.array([0.0, 0.0, 1.5]), np.array([10.0, 8.0, 5.0]), (0.9, 0.5, 0.2), 0.8
    plain = plane_scene([point_light(pos, intensity)])
    velvet = plane_scene([point_light(pos, intensity)])
    velvet.closures = [[Closure(kind="sheen", base_color=colour, sheen_roughness=roughness)]]
    assert not plain.normalized().has_sheen and velvet.normalized().has_sheen
    assert SceneOnDevice(device, plain).kernel_program is not SceneOnDevice(device, velvet).kernel_program
    img = render(velvet, RES, RES, 4, max_bounces=0, filter_width=1e-4)[..., :3]
    a_plane, _, r_plane = table_planes()
    a, r = lookup(a_plane, 1.0, roughness), lookup(r_plane, 1.0, roughness)
    x, y = pixel_centres()
    d = np.stack([pos[0] - x, pos[1] - y, np.full_like(x, pos[2])], -1)
    dist2 = np.sum(d * d, -1)
    wi = d / np.sqrt(dist2)[..., None]
    len2 = a * a * (wi[..., 0] ** 2 + wi[..., 1] ** 2) + wi[..., 2] ** 2
    expect = (np.asarray(colour) * r / np.pi * ((a / len2) ** 2 * wi[..., 2] / dist2)[..., None]) * intensity
    print(f"largest relative difference {np.max(np.abs(img / expect - 1)):.2e}")
    np.testing.assert_allclose(img, expect, rtol=1e-2)
