"""Anisotropic GGX (kernels/microfacet.cl's _aniso functions, kernels/bsdf.cl's aniso_ratio / surface_orient): the
Principled BSDF's Anisotropic and Anisotropic Rotation on its metal and specular layer, and the Glossy BSDF's
Anisotropy and Rotation, probed on the device about the normal +z with the tangent +x (bsdf_probe), against a
float64 anisotropic GGX written here from the formulas (not from the kernel):

    D(h) = 1 / (pi ax ay ((hx / ax)^2 + (hy / ay)^2 + hz^2)^2)
    Lambda(w) = (sqrt(1 + (ax^2 wx^2 + ay^2 wy^2) / wz^2) - 1) / 2,   G2 = 1 / (1 + Lambda(wo) + Lambda(wi))
    f = F D G2 / (4 cos_o cos_i)

with Cycles' alphas: Principled alpha_x = r^2 / sqrt(1 - 0.9 a), alpha_y = r^2 sqrt(1 - 0.9 a); Glossy
alpha_x = r^2 (1 - a), alpha_y = r^2 / (1 - a) (a > 0), r^2 / (1 + a), r^2 (1 + a) (a < 0); the frame's x the
tangent turned about the normal by 2 pi rotation."""

import numpy as np
import pytest

from .bsdf_probe import direction, fibonacci_sphere, material, probe

QUAD = 1 << 20


def alphas(kind, roughness, aniso):
    r2 = max(roughness * roughness, 1e-3)
    if kind == "glossy":
        a = float(np.clip(aniso, -0.99, 0.99))
        ax, ay = (r2 / (1 + a), r2 * (1 + a)) if a < 0 else (r2 * (1 - a), r2 / (1 - a))
    else:
        aspect = np.sqrt(1 - 0.9 * aniso)
        ax, ay = r2 / aspect, r2 * aspect
    return float(np.clip(ax, 1e-3, 1)), float(np.clip(ay, 1e-3, 1))


def d_aniso(h, ax, ay):
    x, y = h[..., 0] / ax, h[..., 1] / ay
    return 1 / (np.pi * ax * ay * (x * x + y * y + h[..., 2] ** 2) ** 2)


def lambda_aniso(w, ax, ay):
    z2 = np.maximum(w[..., 2] ** 2, 1e-300)
    return 0.5 * (np.sqrt(1 + (ax * ax * w[..., 0] ** 2 + ay * ay * w[..., 1] ** 2) / z2) - 1)


def to_frame(w, rotation):
    """Local coordinates in the frame whose x is +x turned by 2 pi rotation about +z."""
    c, s = np.cos(2 * np.pi * rotation), np.sin(2 * np.pi * rotation)
    return np.stack([c * w[:, 0] + s * w[:, 1], -s * w[:, 0] + c * w[:, 1], w[:, 2]], axis=1)


def reference(kind, color, roughness, aniso, rotation, wo, wi):
    """The float64 lobe f (rgb) for rows of wo, wi above the surface: the Glossy BSDF's Color, the Principled
    metal's Schlick Fresnel with F0 = base colour."""
    ax, ay = alphas(kind, roughness, aniso)
    wo, wi = to_frame(wo, rotation), to_frame(wi, rotation)
    h = wo + wi
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    color = np.asarray(color, np.float64)
    if kind == "glossy":
        fresnel = np.broadcast_to(color, (len(h), 3))
    else:
        woh = np.sum(wo * h, axis=1, keepdims=True)
        fresnel = color + (1 - color) * (1 - woh) ** 5
    g2 = 1 / (1 + lambda_aniso(wo, ax, ay) + lambda_aniso(wi, ax, ay))
    return fresnel * (d_aniso(h, ax, ay) * g2 / (4 * wo[:, 2] * wi[:, 2]))[:, None]


def closure(kind, color, roughness, aniso, rotation):
    if kind == "glossy":
        return material(color, 1.0, roughness, level=0.0, kind="glossy", anisotropy=aniso,
                        anisotropic_rotation=rotation)
    return material(color, 1.0, roughness, anisotropy=aniso, anisotropic_rotation=rotation)


# (kind, roughness, anisotropy, rotation)
CASES = [("principled", 0.2, 0.5, 0.0), ("principled", 0.5, 0.9, 0.0), ("principled", 0.5, 0.9, 0.25),
         ("principled", 0.3, 0.9, 0.125), ("glossy", 0.2, 0.5, 0.0), ("glossy", 0.5, 0.9, 0.25),
         ("glossy", 0.4, -0.6, 0.1)]
IDS = [f"{k} r{r} a{a} rot{t}" for k, r, a, t in CASES]


def hemisphere_grid(n):
    """A (cos theta, phi) midpoint grid over the upper hemisphere: directions and the solid angle of each."""
    u = (np.arange(n) + 0.5) / n
    cz, ph = np.meshgrid(u, 2 * np.pi * u, indexing="ij")
    s = np.sqrt(1 - cz * cz)
    return np.stack([s * np.cos(ph), s * np.sin(ph), cz], -1).reshape(-1, 3), 2 * np.pi / (n * n)


@pytest.mark.parametrize("ax, ay", [(0.3, 0.3), (0.57, 0.11), (0.092, 0.0174), (1.0, 0.05)])
def test_anisotropic_d_is_normalised_and_its_lambda_gives_the_projected_area(ax, ay):
    """float64: the integral of D(h) cos_h over the hemisphere is 1, and int G1(wo) max(0, wo.h) D(h) dh =
    cos_o (Smith's Lambda is D's). The first on a 2048^2 (theta, phi) midpoint grid: measured 5e-7 to 1e-6 for alphas
    >= 0.05, 3.1e-5 for alpha_y 0.0174 (the grid resolving the sharp lobe); allow 1e-5 and 1e-4. The second in
    stretched slope coordinates (where D cos_h dh is uniform): measured at most 9e-9; allow 1e-6."""
    n = 2048
    u = (np.arange(n) + 0.5) / n
    uu, pp = np.meshgrid(u, 2 * np.pi * u, indexing="ij")
    # D cos_h dh = du dphi / 2 pi in these coordinates; integrate D cos_h by the plain (theta, phi) grid instead
    theta = 0.5 * np.pi * uu
    h = np.stack([np.sin(theta) * np.cos(pp), np.sin(theta) * np.sin(pp), np.cos(theta)], -1)
    dw = np.sin(theta) * (0.5 * np.pi / n) * (2 * np.pi / n)
    total = float(np.sum(d_aniso(h, ax, ay) * h[..., 2] * dw))
    print(f"ax {ax} ay {ay}: int D cos_h - 1 = {total - 1:.2e}")
    assert abs(total - 1) < (1e-4 if min(ax, ay) < 0.05 else 1e-5), total
    # stretched coordinates: h = normalize(ax t cos phi, ay t sin phi, 1), t^2 = u / (1 - u): D cos_h dh =
    # du dphi / 2 pi; u = 1 - v^2 takes the 1 / cos_h of the horizon out of the midpoint rule
    vv = uu
    t = np.sqrt((1 - vv * vv)) / vv
    hs = np.stack([ax * t * np.cos(pp), ay * t * np.sin(pp), np.ones_like(t)], -1)
    hs /= np.linalg.norm(hs, axis=-1, keepdims=True)
    weight = 2 * vv / (n * n)  # of D cos_h dh: du dphi / 2 pi = 2 v dv dphi / 2 pi
    for c, phi in ((0.9, 0.3), (0.5, 1.2), (0.15, 2.0)):
        wo = direction(c, phi)
        g1 = 1 / (1 + lambda_aniso(wo[None], ax, ay)[0])
        projected = float(np.sum(np.maximum(hs @ wo, 0) / hs[..., 2] * weight) * g1)
        print(f"ax {ax} ay {ay} cos_o {c}: projected area error {projected - c:.2e}")
        assert abs(projected - c) < 1e-6, (c, phi, projected)


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_eval_matches_the_float64_anisotropic_lobe(device, case):
    """f for random pairs above the horizon (cos > 0.02) against the float64 lobe: measured worst relative
    difference 2.5e-5 (the 45 and 36 degree rotations' float32 tangent; 2e-6 otherwise); allow 2e-4."""
    kind, roughness, aniso, rotation = case
    color = (0.9, 0.5, 0.2)
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(1 << 15, 3)), rng.normal(size=(1 << 15, 3))
    a[:, 2], b[:, 2] = np.abs(a[:, 2]), np.abs(b[:, 2])
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    keep = (a[:, 2] > 0.02) & (b[:, 2] > 0.02)
    wo, wi = a[keep], b[keep]
    ev, _, _ = probe(device, closure(kind, color, roughness, aniso, rotation), wo, wi, [(0, 0, 0)])
    ref = reference(kind, color, roughness, aniso, rotation, wo.astype(np.float32).astype(np.float64),
                    wi.astype(np.float32).astype(np.float64))
    rel = np.abs(ev[:, :3] - ref) / np.maximum(ref, 1e-6 * ref.max())
    print(f"{case}: worst relative {rel.max():.2e}")
    np.testing.assert_allclose(ev[:, :3], ref, rtol=2e-4, atol=1e-6 * ref.max())


def test_the_lobe_is_elongated_along_the_larger_alpha():
    """Sanity of the reference the other tests use: the Principled metal's alpha_x > alpha_y stretches the
    highlight along the tangent: at normal view, a direction tilted 0.2 rad along x sees more than one tilted along
    y (and the Glossy BSDF's positive Anisotropy stretches it along the bitangent)."""
    wo = np.array([[0.0, 0.0, 1.0]])
    along_x = np.array([[np.sin(0.2), 0.0, np.cos(0.2)]])
    along_y = np.array([[0.0, np.sin(0.2), np.cos(0.2)]])
    for kind, sign in (("principled", 1), ("glossy", -1)):
        fx = reference(kind, (1, 1, 1), 0.3, 0.8, 0.0, wo, along_x)[0, 0]
        fy = reference(kind, (1, 1, 1), 0.3, 0.8, 0.0, wo, along_y)[0, 0]
        assert (fx - fy) * sign > 0.5 * max(fx, fy), (kind, fx, fy)


def test_rotation_turns_the_lobe_about_the_normal(device):
    """Rotation 0.25 is the lobe of rotation 0 turned by 90 degrees: f_0.25(wo, wi) = f_0(R wo, R wi) with R the
    turn by -90 degrees about +z, bit for bit (the quarter turn is exact: unit_circle(0.25) = (0, 1)); any other
    rotation against the float64 lobe in test_eval_matches_the_float64_anisotropic_lobe. Also a closure with
    rotation but no anisotropy is the isotropic lobe, bit for bit."""
    rng = np.random.default_rng(5)
    wo = rng.normal(size=(4096, 3))
    wi = rng.normal(size=(4096, 3))
    wo[:, 2], wi[:, 2] = np.abs(wo[:, 2]) + 0.05, np.abs(wi[:, 2]) + 0.05
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    wo, wi = wo.astype(np.float32), wi.astype(np.float32)
    turn = lambda w: np.stack([w[:, 1], -w[:, 0], w[:, 2]], axis=1)
    for kind in ("principled", "glossy"):
        ev_rot, _, _ = probe(device, closure(kind, (0.9, 0.5, 0.2), 0.4, 0.7, 0.25), wo, wi, [(0, 0, 0)])
        ev_0, _, _ = probe(device, closure(kind, (0.9, 0.5, 0.2), 0.4, 0.7, 0.0), turn(wo), turn(wi), [(0, 0, 0)])
        np.testing.assert_array_equal(ev_rot, ev_0)
        assert not np.allclose(ev_rot, probe(device, closure(kind, (0.9, 0.5, 0.2), 0.4, 0.7, 0.0), wo, wi,
                                             [(0, 0, 0)])[0], rtol=0.05)
        iso_rot, _, _ = probe(device, closure(kind, (0.9, 0.5, 0.2), 0.4, 0.0, 0.3), wo, wi, [(0, 0, 0)])
        iso, _, _ = probe(device, closure(kind, (0.9, 0.5, 0.2), 0.4, 0.0, 0.0), wo, wi, [(0, 0, 0)])
        np.testing.assert_array_equal(iso_rot, iso)


PDF_CASES = [("principled", 0.5, 0.9, 0.0), ("principled", 0.3, 0.5, 0.125), ("glossy", 0.5, 0.9, 0.25),
             ("glossy", 0.4, -0.6, 0.1)]
PDF_IDS = [f"{k} r{r} a{a} rot{t}" for k, r, a, t in PDF_CASES]
SAMPLES = 1 << 18


@pytest.mark.parametrize("case", PDF_CASES, ids=PDF_IDS)
def test_pdf_integrates_to_the_chance_of_a_sample(device, case):
    """The pdf over the sphere integrates to the fraction of samples that come back (visible normals reflecting
    below the horizon are lost: 0.71-0.99 here), never above 1. Measured within 1.4e-3 of the sampled fraction (its
    binomial sigma at 2^18 samples: up to 9e-4); allow 5 sigma + 1e-3 (quadrature)."""
    mat = closure(case[0], (0.9, 0.5, 0.2), *case[1:])
    grid = fibonacci_sphere(QUAD)
    for k, c in enumerate((1.0, 0.6, 0.2)):
        wo = direction(c, 0.7)
        ev, _, _ = probe(device, mat, wo[None], grid, [(0, 0, 0)])
        integral = float(np.sum(ev[:, 3], dtype=np.float64) * 4 * np.pi / QUAD)
        _, sm, _ = probe(device, mat, wo[None], [(0, 0, 1)], np.random.default_rng(k).random((SAMPLES, 3)))
        valid = float(np.mean(sm[:, 3] > 0))
        sigma = np.sqrt(max(valid * (1 - valid), 1e-6) / SAMPLES)
        print(f"{case} cos {c}: pdf integral {integral:.5f}, sampled fraction {valid:.5f}")
        assert integral <= 1.0 + 1e-3
        assert abs(integral - valid) < 5 * sigma + 1e-3, (c, integral, valid)


def chi_square(counts, expected):
    keep = expected > 5  # thin bins pooled
    c = np.concatenate([counts[keep], [counts[~keep].sum()]])
    e = np.concatenate([expected[keep], [expected[~keep].sum()]])
    if e[-1] <= 5:
        c, e = c[:-1], e[:-1]
    return float(np.sum((c - e) ** 2 / e)), len(c)


@pytest.mark.parametrize("case", PDF_CASES, ids=PDF_IDS)
def test_samples_follow_the_pdf(device, case):
    """Sampled directions binned in (cos theta, phi), 24 x 32 equal-area bins of the upper hemisphere, against
    the evaluated pdf integrated over each bin (a 24 x 24 midpoint grid inside it): chi-square below
    dof + 6 sqrt(2 dof) (as tests/core/test_light_sampling.py). Measured 172-642 over 180-631 bins (all within
    1.3 sqrt(2 dof) of dof). Also each sample's pdf and weight f cos / pdf are eval's at its direction (float32 rounding: 2e-3)."""
    mat = closure(case[0], (0.9, 0.5, 0.2), *case[1:])
    nb_c, nb_p, sub = 24, 32, 24
    for k, c in enumerate((0.9, 0.4)):
        wo = direction(c, 0.7)
        _, sm, wt = probe(device, mat, wo[None], [(0, 0, 1)], np.random.default_rng(20 + k).random((SAMPLES, 3)))
        ok = sm[:, 3] > 0
        d = sm[ok, :3].astype(np.float64)
        ev, _, _ = probe(device, mat, wo[None], sm[ok, :3], [(0, 0, 0)])
        np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=2e-3)
        np.testing.assert_allclose(wt[ok], ev[:, :3] * np.abs(sm[ok, 2:3]) / sm[ok, 3:4], rtol=2e-3, atol=1e-6)
        ic = np.clip((d[:, 2] * nb_c).astype(int), 0, nb_c - 1)
        ip = np.clip((np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi) / (2 * np.pi) * nb_p).astype(int), 0, nb_p - 1)
        counts = np.bincount(ic * nb_p + ip, minlength=nb_c * nb_p).astype(np.float64)
        # the pdf on a fine midpoint grid, summed per bin
        uc = (np.arange(nb_c * sub) + 0.5) / (nb_c * sub)
        up = (np.arange(nb_p * sub) + 0.5) / (nb_p * sub) * 2 * np.pi
        cz, ph = np.meshgrid(uc, up, indexing="ij")
        s = np.sqrt(1 - cz * cz)
        dirs = np.stack([s * np.cos(ph), s * np.sin(ph), cz], -1).reshape(-1, 3)
        pe, _, _ = probe(device, mat, wo[None], dirs, [(0, 0, 0)])
        cell = (1.0 / (nb_c * sub)) * (2 * np.pi / (nb_p * sub))
        pdf = pe[:, 3].astype(np.float64).reshape(nb_c, sub, nb_p, sub).sum(axis=(1, 3)) * cell
        stat, bins = chi_square(counts, pdf.ravel() * SAMPLES)
        dof = bins - 1
        print(f"{case} cos {c}: chi-square {stat:.0f} over {bins} bins")
        assert stat < dof + 6 * np.sqrt(2 * dof), (c, stat, bins)
