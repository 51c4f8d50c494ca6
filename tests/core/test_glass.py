"""Transmission, the Refraction BSDF and the coat of the Principled BSDF (kernels/bsdf.cl), probed on the device
through the `bsdf_probe` kernel about the normal +z: against the float64 numpy reference of bsdf_probe.py, numerical
integration over the whole sphere, the exact Fresnel equations and Snell's law, and white-furnace renders whose
expected radiance is the reference's directional albedo.

As in test_bsdf.py: integrals over directions use a Fibonacci sphere of QUAD points, Monte Carlo estimates use the
sampler with numpy's random numbers, sums are taken in float64, and roughness 0.3 is the sharpest lobe quadrature
is asked to resolve (a refracted lobe entering IOR 1.5 is narrower than the reflected one). "leaving" cases are
the back face: the ray goes from the glass (IOR 1.5) out to the air, relative IOR 1 / 1.5, with total internal
reflection beyond cos = sqrt(1 - 1 / 1.5^2) = 0.745.
"""

import numpy as np
import pytest

from addon.core import Camera, SceneArrays, look_at, render
from addon.core.materials import Closure
from addon.core.procedural import quad, uv_sphere

from .bsdf_probe import (assert_near_reference, direction, fibonacci_sphere, fresnel_dielectric, material,
                         principled_reference, probe)

QUAD = 1 << 20
SAMPLES = 1 << 19
IOR = 1.5
COS_CRITICAL = np.sqrt(1 - 1 / IOR ** 2)
LOBE_DIFFUSE, LOBE_GLOSSY, LOBE_TRANSMISSION = 0, 1, 2

# (label, Closure keywords, back face)
CASES = [
    ("glass r0.3", dict(roughness=0.3, transmission=1.0), False),
    ("glass r0.3 leaving", dict(roughness=0.3, transmission=1.0), True),
    ("glass r0.7", dict(roughness=0.7, transmission=1.0), False),
    ("glass r0.7 leaving", dict(roughness=0.7, transmission=1.0), True),
    ("tinted glass r0.4", dict(base=(0.9, 0.5, 0.2), specular_tint=(0.8, 0.9, 1.0), roughness=0.4,
                               transmission=1.0), False),
    ("coated half glass, metal r0.4", dict(base=(0.9, 0.5, 0.2), specular_tint=(0.8, 0.9, 1.0), roughness=0.4,
                                           transmission=0.6, metallic=0.2, coat_weight=0.5, coat_roughness=0.3),
     False),
    ("coat over diffuse", dict(base=(0.5, 0.5, 0.5), roughness=0.5, coat_weight=1.0, coat_roughness=0.3,
                               coat_ior=1.6), False),
    ("coat over metal", dict(base=(1, 1, 1), metallic=1.0, roughness=0.4, coat_weight=0.8, coat_roughness=0.3),
     False),
    ("coat over glass leaving", dict(roughness=0.4, transmission=1.0, coat_weight=1.0, coat_roughness=0.3), True),
    ("refraction bsdf r0.4", dict(kind="refraction", base=(0.8, 0.6, 0.4), roughness=0.4), False),
    ("refraction bsdf r0.4 leaving", dict(kind="refraction", base=(0.8, 0.6, 0.4), roughness=0.4), True),
]
IDS = [c[0] for c in CASES]
COSINES = (1.0, 0.6, 0.2)
WHITE = [c for c in CASES if "base" not in c[1] or np.all(np.asarray(c[1]["base"]) == 1)]


def _mat(kw):
    return material(**kw)


def _reference(kw, backface, wo, wi, slack=False):
    """The float64 reference; with slack, also how far the kernel's tabulated layer albedos may move f
    (bsdf_probe.LAYER_SHARE_ERROR)."""
    keys = dict(base="base", metallic="metallic", roughness="roughness", specular_tint="tint",
                transmission="transmission", coat_weight="coat", coat_roughness="coat_roughness",
                coat_ior="coat_ior")
    args = {keys[k]: v for k, v in kw.items() if k in keys}
    return principled_reference(wo, wi, ior=IOR, level=0.5, backface=backface,
                                refraction_only=kw.get("kind") == "refraction", slack=slack, **args)



@pytest.fixture(scope="module")
def grid():
    return fibonacci_sphere(QUAD)


@pytest.fixture(scope="module")
def table_grid():
    """The quadrature for the furnace renders' albedo tables: 2^18 points resolve lobes of roughness 0.3 and up
    to 3e-5 of the albedo (measured against 2^20 points), and keep the float64 reference quick."""
    return fibonacci_sphere(1 << 18)


def _uniforms(seed, n=SAMPLES):
    return np.random.default_rng(seed).random((n, 3))


def sphere_pairs(seed, n=1 << 15, min_cos=0.02):
    """Random pairs: wo above the surface, wi anywhere on the sphere, both at least min_cos off the horizon."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 3))
    b = rng.normal(size=(n, 3))
    a[:, 2] = np.abs(a[:, 2])
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    keep = (a[:, 2] > min_cos) & (np.abs(b[:, 2]) > min_cos)
    return a[keep], b[keep]


def mirror(v):
    """The direction seen from the other side of the surface (the frame shade.cl builds there)."""
    return v * np.array([1.0, 1.0, -1.0])


@pytest.mark.parametrize("label, kw, backface", CASES, ids=IDS)
def test_eval_matches_the_float64_reference(device, label, kw, backface):
    """The kernel's f against the float64 reference over the whole sphere (reflection, refraction with Walter's
    half vector, the remapped Fresnel, coat attenuation), for random pairs about half below the surface.
    Measured worst relative difference 8.6e-5 (float32 near lobe peaks); allow 2e-3, and the slack of the
    tabulated layer albedos (bsdf_probe.LAYER_SHARE_ERROR)."""
    wo, wi = sphere_pairs(11)
    ev, _, _ = probe(device, _mat(kw), wo, wi, [(0, 0, 0)], backface=backface)
    ref, slack = _reference(kw, backface, wo, wi, slack=True)
    assert np.count_nonzero(ref[wi[:, 2] < 0]) > 1000 or "coat over" in label and "glass" not in label
    assert_near_reference(ev[:, :3], ref, slack, 2e-3, 1e-6 * max(ref.max(), 1e-3))


@pytest.mark.parametrize("label, kw, backface", CASES, ids=IDS)
def test_pdf_integrates_over_the_sphere_to_the_chance_of_a_sample(device, grid, label, kw, backface):
    """The pdf, over the whole sphere now that directions refract, integrates to the probability that sampling
    returns a direction: 1 less what reflects below or refracts above the horizon, and what the Refraction BSDF
    loses to total internal reflection (leaving at cos 0.2 only 2.7% of its samples survive). Measured: quadrature
    and sampling agree within 9.5e-4, at most 2.1 sigma of the binomial noise at 2^19 samples; allow 5 sigma
    plus 1e-3 for the quadrature."""
    mat = _mat(kw)
    for k, c in enumerate(COSINES):
        wo = direction(c, 0.3)
        ev, _, _ = probe(device, mat, wo[None], grid, [(0, 0, 0)], backface=backface)
        integral = float(np.sum(ev[:, 3], dtype=np.float64) * 4 * np.pi / QUAD)
        _, sm, _ = probe(device, mat, wo[None], [(0, 0, 1)], _uniforms(k), backface=backface)
        valid = float(np.mean(sm[:, 3] > 0))
        sigma = np.sqrt(max(valid * (1 - valid), 1e-6) / SAMPLES)
        assert integral <= 1.0 + 1e-3, (label, c, integral)
        assert abs(integral - valid) < 5 * sigma + 1e-3, (label, c, integral, valid)


SHARP = [("smooth glass", dict(roughness=0.0, transmission=1.0), False),
         ("smooth glass leaving", dict(roughness=0.0, transmission=1.0), True),
         ("glass r0.05", dict(roughness=0.05, transmission=1.0), False),
         ("smooth refraction bsdf", dict(kind="refraction", base=(0.8, 0.6, 0.4), roughness=0.0), False),
         ("smooth coat over glass", dict(roughness=0.2, transmission=1.0, coat_weight=1.0, coat_roughness=0.0),
          False)]


@pytest.mark.parametrize("label, kw, backface", CASES + SHARP, ids=IDS + [c[0] for c in SHARP])
def test_sampled_pdf_and_weight_agree_with_eval(device, label, kw, backface):
    """sample() returns the pdf that eval() gives at the direction it chose, and the weight f |cos| / pdf with f
    from eval; for the cases quadrature resolves, also with f from the float64 reference. Only float32 rounding
    of the sampled direction separates them, which the sharpest lobes amplify: measured at most 7.9e-5 relative
    against eval and 4.6e-4 against the reference (rough), 6.7e-4 for the smooth (alpha 1e-3) lobes, where a
    rounding of 1e-7 in the direction is 1e-4 of the lobe's width; allow 2e-3 and 5e-3."""
    mat = _mat(kw)
    rtol = 5e-3 if label in [c[0] for c in SHARP] else 2e-3
    for k, c in enumerate(COSINES):
        wo = direction(c, 1.1)
        _, sm, wt = probe(device, mat, wo[None], [(0, 0, 1)], _uniforms(10 + k, 1 << 16), backface=backface)
        ok = sm[:, 3] > 0
        assert np.all(np.isfinite(sm)) and np.all(np.isfinite(wt)), (label, c)
        wi = sm[ok, :3]
        ev, _, _ = probe(device, mat, wo[None], wi, [(0, 0, 0)], backface=backface)
        np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=rtol)
        cos_i = np.abs(wi[:, 2:3].astype(np.float64))
        np.testing.assert_allclose(wt[ok], ev[:, :3] * cos_i / sm[ok, 3:4], rtol=rtol, atol=1e-6)
        if rtol < 5e-3:
            ref, slack = _reference(kw, backface, np.broadcast_to(wo, wi.shape), wi.astype(np.float64), slack=True)
            scale = cos_i / sm[ok, 3:4]
            assert_near_reference(wt[ok], ref * scale, slack * scale, rtol, 1e-6)


def albedo_mc(device, mat, c, seed, backface=False, n=SAMPLES, phi=0.7):
    """(mean, standard error) of f |cos| / pdf over sampled directions: the directional albedo, per channel."""
    _, _, wt = probe(device, mat, direction(c, phi)[None], [(0, 0, 1)], _uniforms(seed, n), backface=backface)
    w = wt.astype(np.float64)
    return w.mean(axis=0), w.std(axis=0) / np.sqrt(w.shape[0])


def albedo_reference(grid, kw, backface, c, phi=0.7):
    """The float64 quadrature of the reference f |cos| over the whole sphere."""
    wo = np.broadcast_to(direction(c, phi), grid.shape)
    ref = _reference(kw, backface, wo, grid)
    return np.sum(ref * np.abs(grid[:, 2:3]), axis=0) * 4 * np.pi / grid.shape[0]


@pytest.mark.parametrize("label, kw, backface", CASES, ids=IDS)
def test_directional_albedo_is_the_references_and_never_exceeds_one(device, grid, label, kw, backface):
    """White furnace of one scattering event: the sampler's albedo estimate (only right if the samples have
    density pdf and weights f |cos| / pdf) equals the float64 quadrature of the reference, so the surface loses
    exactly what single-scattering GGX loses (measured for white glass at cos 1 / 0.6 / 0.2: roughness 0.3
    0.9991 / 0.9960 / 0.9567 entering, 0.9911 / 0.9753 / 0.9055 leaving), and a white surface never gives more
    than it receives. Standard error at 2^19 samples: below 6e-4; measured differences below 2.6 sigma; allow 5
    sigma plus 2e-3 (quadrature)."""
    mat = _mat(kw)
    for k, c in enumerate(COSINES):
        mean, err = albedo_mc(device, mat, c, 20 + k, backface)
        expect = albedo_reference(grid, kw, backface, c)
        assert np.all(np.abs(mean - expect) < 5 * err + 2e-3), (label, c, mean, expect, err)
        assert np.all(mean <= 1.0 + 5 * err + 1e-4), (label, c, mean)


@pytest.mark.parametrize("label, kw", [("glass r0.3", CASES[0][1]), ("tinted glass r0.4", CASES[4][1]),
                                       ("coat over black", dict(base=(0, 0, 0), level=0.0, coat_weight=1.0,
                                                                coat_roughness=0.3, coat_ior=1.8))])
def test_reflection_lobes_are_reciprocal(device, label, kw):
    """Glass reflection and the coat alone (over a black base without a specular layer): f(wo, wi) = f(wi, wo),
    as D, G2 and the Fresnel of wo.h = wi.h are symmetric. (Layers below a coat are scaled by 1 - F(cos_o) and
    are not reciprocal, as the diffuse base under the specular layer.) Measured at most 2e-5 relative (float32);
    allow 2e-4."""
    a, b = sphere_pairs(3)
    b[:, 2] = np.abs(b[:, 2])
    mat = _mat(kw)
    ab, _, _ = probe(device, mat, a, b, [(0, 0, 0)])
    ba, _, _ = probe(device, mat, b, a, [(0, 0, 0)])
    assert np.count_nonzero(ab[:, 0] > 1e-3) > 1000
    np.testing.assert_allclose(ab[:, :3], ba[:, :3], rtol=2e-4, atol=1e-7 * ab[:, :3].max())


@pytest.mark.parametrize("label, kw", [("glass r0.3", CASES[0][1]), ("glass r0.7", CASES[2][1]),
                                       ("tinted glass r0.4", CASES[4][1]), ("refraction bsdf r0.4", CASES[9][1])])
def test_refraction_obeys_the_generalized_reciprocity_of_its_convention(device, label, kw):
    """Refraction without radiance scaling (Cycles' convention, the adjoint of the radiance BTDF): entering from
    air into IOR 1.5, f(wo, wi) = eta^2 f(wi, wo), the reverse pair evaluated from inside (back face, relative IOR
    1 / 1.5). (The radiance BTDF would satisfy f(wo, wi) / n_wi^2 = f(wi, wo) / n_wo^2; dropping its 1 / eta^2 turns
    that into this.) The Fresnel transmittance 1 - R is the same from both sides of a refraction pair (Snell).
    Measured at most 8e-5 relative; allow 1e-3."""
    wo, wi = sphere_pairs(5)
    wi[:, 2] = -np.abs(wi[:, 2])
    mat = _mat(kw)
    # Pairs whose microfacet is seen at grazing from outside are refracted near the critical angle inside, where
    # the Fresnel transmittance is steeper than float32 resolves (measured: 7 of 94k pairs off by up to 70%).
    h = -(wo + IOR * wi)
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    keep = np.sum(wo * h, axis=1) > 0.05
    wo, wi = wo[keep], wi[keep]
    front, _, _ = probe(device, mat, wo, wi, [(0, 0, 0)])
    back, _, _ = probe(device, mat, mirror(wi), mirror(wo), [(0, 0, 0)], backface=True)
    assert np.count_nonzero(front[:, 0] > 1e-3) > 1000
    np.testing.assert_allclose(front[:, :3], IOR ** 2 * back[:, :3], rtol=1e-3, atol=1e-7 * front[:, :3].max())


def angle(a, b):
    """Angles (rad) between the rows of a and the direction b."""
    return np.arccos(np.clip(a @ b, -1, 1))


def snell(wo, eta):
    """The refracted direction of wo through the plane z = 0 (normal +z), relative IOR eta, or None under TIR."""
    sin2 = (1 - wo[2] ** 2) / eta ** 2
    if sin2 >= 1:
        return None
    return np.array([-wo[0] / eta, -wo[1] / eta, -np.sqrt(1 - sin2)])


@pytest.mark.parametrize("backface", [False, True], ids=["entering", "leaving"])
def test_smooth_glass_splits_by_exact_fresnel_with_weight_one(device, backface):
    """Smooth white glass (roughness 0, alpha clamped to 1e-3): samples survive with weight 1 (NaN-free; measured
    1 of 65536 lost, a microfacet from the VNDF's edge, u = 1 - 7e-8: allow 1e-4),
    reflections go to the mirror direction as LOBE_GLOSSY, refractions along Snell's law as LOBE_TRANSMISSION,
    and the refracted fraction is 1 - F of the exact Fresnel equations; leaving beyond the critical angle
    (cos < 0.745) everything reflects (TIR, but for GGX's long tail of steep microfacets: measured 6e-5 of the
    samples 4 degrees past it), and f integrates to almost nothing below the surface (measured 6e-6, allow
    1e-3). Measured:
    weights within 1.5e-5 of 1 (5e-4 at cos 0.75, where refractions graze: G2 / G1 < 1, not tested here);
    reflected directions' median / 99th percentile angle from the mirror direction 1.9e-3 / 0.018 rad (GGX at
    alpha 1e-3 has a tail: P(theta_h > x) ~ alpha^2 / x^2); allow 2e-3 on weights, 0.005 / 0.05 rad, 1e-3 of
    samples refracting under TIR, and 5 sigma of the binomial noise on the refracted fraction."""
    mat = _mat(dict(roughness=0.0, transmission=1.0))
    eta = 1 / IOR if backface else IOR
    for k, c in enumerate((1.0, 0.9, 0.8, 0.6, 0.3)):
        wo = direction(c, 0.4)
        n = 1 << 16
        _, sm, wt, lobe = probe(device, mat, wo[None], [(0, 0, 1)], _uniforms(30 + k, n), backface=backface,
                                lobes=True)
        ok = sm[:, 3] > 0
        assert ok.mean() >= 1 - 1e-4, (backface, c)
        sm, wt, lobe = sm[ok], wt[ok], lobe[ok]
        np.testing.assert_allclose(wt, 1.0, atol=2e-3)
        refracted = sm[:, 2] < 0
        assert np.array_equal(lobe == LOBE_TRANSMISSION, refracted)
        assert np.all(lobe[~refracted] == LOBE_GLOSSY)
        assert np.all(np.quantile(angle(sm[~refracted, :3], mirror(-wo)), [0.5, 0.99]) < [0.005, 0.05])
        t = snell(wo, eta)
        f = fresnel_dielectric(c, eta)
        if t is None:
            assert refracted.mean() < 1e-3, c
            below = fibonacci_sphere(1 << 14)
            below = below[below[:, 2] < 0]
            ev, _, _ = probe(device, mat, wo[None], below, [(0, 0, 0)], backface=backface)
            transmitted = np.sum(ev[:, 0] * np.abs(below[:, 2]), dtype=np.float64) * 4 * np.pi / below.shape[0] * 0.5
            print(f"\nsmooth glass leaving at cos {c}: TIR transmits {transmitted:.2e}")
            assert transmitted < 1e-3, (c, transmitted)
        else:
            assert np.all(np.quantile(angle(sm[refracted, :3], t), [0.5, 0.99]) < [0.005, 0.05])
            share = refracted.mean()
            sigma = np.sqrt(f * (1 - f) / n)
            assert abs(share - (1 - f)) < 5 * sigma + 1e-6, (backface, c, share, 1 - f)


def test_refraction_bsdf_has_no_fresnel_and_nothing_under_tir(device):
    """Cycles' Refraction BSDF: its colour times the refraction lobe, no Fresnel factor (a smooth one transmits its
    colour exactly, at any angle), and no reflection: leaving beyond the critical angle every sample is lost
    (but for GGX's tail of steep microfacets at alpha 1e-3: measured 1 in 16384 at cos 0.7; allow 1e-3).
    Weights are within float32 rounding of the colour (measured 1e-6); allow 1e-3."""
    colour = np.array([0.8, 0.6, 0.4])
    mat = _mat(dict(kind="refraction", base=tuple(colour), roughness=0.0))
    for c in (1.0, 0.5, 0.1):
        _, sm, wt, lobe = probe(device, mat, direction(c, 0.2)[None], [(0, 0, 1)], _uniforms(40, 1 << 14),
                                lobes=True)
        assert np.all(sm[:, 3] > 0) and np.all(sm[:, 2] < 0) and np.all(lobe == LOBE_TRANSMISSION)
        np.testing.assert_allclose(wt, np.broadcast_to(colour, wt.shape), atol=1e-3)
    for c in (0.7, 0.4):
        _, sm, _, lobe = probe(device, mat, direction(c, 0.2)[None], [(0, 0, 1)], _uniforms(41, 1 << 14),
                               backface=True, lobes=True)
        ok = sm[:, 3] > 0
        assert ok.mean() < 1e-3 and np.all(lobe[ok] == LOBE_TRANSMISSION) and np.all(lobe[~ok] == -1), c


def test_sampled_lobes_name_the_scattering(device):
    """bsdf_sample reports LOBE_TRANSMISSION exactly for directions below the surface, LOBE_DIFFUSE only where a
    diffuse base exists, LOBE_GLOSSY for the coat, metal, specular layer and glass reflection; a surface with all
    of them reports all three."""
    u = _uniforms(50, 1 << 15)
    wo = direction(0.7, 0.3)[None]
    cases = [(dict(base=(0.8, 0.8, 0.8), level=0.0), {LOBE_DIFFUSE}),
             (dict(base=(1, 1, 1), metallic=1.0, coat_weight=1.0), {LOBE_GLOSSY}),
             (dict(base=(0, 0, 0), level=0.0, coat_weight=1.0), {LOBE_GLOSSY}),
             (dict(roughness=0.3, transmission=1.0), {LOBE_GLOSSY, LOBE_TRANSMISSION}),
             (CASES[5][1], {LOBE_DIFFUSE, LOBE_GLOSSY, LOBE_TRANSMISSION})]
    for kw, kinds in cases:
        _, sm, _, lobe = probe(device, _mat(kw), wo, [(0, 0, 1)], u, lobes=True)
        ok = sm[:, 3] > 0
        assert set(np.unique(lobe[ok])) == kinds, (kw, np.unique(lobe[ok]))
        assert np.array_equal(lobe[ok] == LOBE_TRANSMISSION, sm[ok, 2] < 0), kw


def test_coat_never_creates_energy(device):
    """A coat of any roughness and IOR over white metal, a white diffuse base under its specular layer, or smooth
    white glass (both sides) reflects at most what arrives: the layers below are scaled by 1 - A_coat(cos_o), the
    coat's tabulated albedo (its Fresnel averaged over its lobe), which is at least one minus the coat's directional
    albedo. Measured: the largest albedo 1.0000009 (0.3 standard errors above 1, smooth coat over smooth glass);
    allow 5 standard errors plus 1e-5."""
    u = _uniforms(60, 1 << 17)
    unders = [(dict(metallic=1.0, roughness=0.05), False), (dict(metallic=1.0, roughness=0.5), False),
              (dict(roughness=0.5), False), (dict(roughness=0.0, transmission=1.0), False),
              (dict(roughness=0.0, transmission=1.0), True)]
    for under, backface in unders:
        for coat_roughness in (0.0, 0.3, 1.0):
            for coat_ior in (1.5, 2.5):
                mat = material(base=(1, 1, 1), coat_weight=1.0, coat_roughness=coat_roughness, coat_ior=coat_ior,
                               **under)
                for c in (1.0, 0.5, 0.1, 0.02):
                    _, _, wt = probe(device, mat, direction(c, 0.2)[None], [(0, 0, 1)], u, backface=backface)
                    w = wt[:, 0].astype(np.float64)
                    mean, err = w.mean(), w.std() / np.sqrt(w.size)
                    assert mean <= 1.0 + 5 * err + 1e-5, (under, backface, coat_roughness, coat_ior, c, mean)


# --- white furnace renders ---------------------------------------------------------------------------------------
RES = 32
HALF_SENSOR = 18.0 / 50.0  # 36 mm sensor, 50 mm lens


def camera_rays(matrix):
    """Unit directions (RES, RES, 3) through the pixel centres of a square image (row 0 on top)."""
    s = ((np.arange(RES) + 0.5) / RES * 2 - 1) * HALF_SENSOR
    x, y = np.meshgrid(s, -s)
    right, up, back = matrix[:3, 0], matrix[:3, 1], matrix[:3, 2]
    d = x[..., None] * right + y[..., None] * up - back
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def furnace(closure, tris, normals, cam_matrix, samples, seed, max_bounces):
    scene = SceneArrays(triangles=tris, normals=normals, material_albedo=[[1, 1, 1]],
                        material_emission=[[0, 0, 0]], closures=[[closure]],
                        camera=Camera(matrix_world=cam_matrix, lens=50), world_color=np.ones(3, np.float32))
    return render(scene, RES, RES, samples, seed=seed, max_bounces=max_bounces, filter_width=1e-4)[..., 0]


GLASS_PLANE_NOISE = 2e-3  # standard error of the glass plane furnace's mean at 32 samples (measured, rounded up)


@pytest.mark.parametrize("roughness", [0.0, 0.4, 0.8])
@pytest.mark.parametrize("backface", [False, True], ids=["entering", "leaving"])
def test_render_furnace_of_a_glass_plane_is_the_reference_albedo(device, table_grid, roughness, backface):
    """One large glass quad (an open surface: whatever refracts or reflects escapes) in a uniform world of
    radiance 1, seen from above (entering) or below (leaving, with TIR for the pixels that look flatter than
    cos 0.745): each pixel shows the directional albedo of one scattering event at its view angle, which the
    float64 reference gives by quadrature (smooth glass: 1). This runs transmission through shade.cl's sidedness,
    NEE and MIS. Measured at 32 samples, rendered against expected mean: entering 0.99985 / 0.97743 / 0.85518
    against 1 / 0.97860 / 0.85746 (roughness 0 / 0.4 / 0.8), leaving 0.99967 / 0.90797 / 0.60292 against
    1 / 0.90980 / 0.60616, all within 1.7 standard errors of the mean (the pixels' spread about their
    expectation: 1.4e-3 .. 1.9e-3; at 128 samples the worst gap falls to 8e-4, 0.8 of them); allow 5 x
    GLASS_PLANE_NOISE plus 1e-3 for interpolating the albedo over cos_o. The brightest pixel (noise: up to 1.08)
    stays below 1 + 0.2."""
    tris = np.concatenate([quad((-30, -30, 0), (60, 0, 0), (0, 60, 0))])
    eye = np.array([0.0, -3.0, -2.0 if backface else 2.0])
    m = look_at(eye, (0, 0, 0))
    closure = Closure(base_color=(1, 1, 1), roughness=roughness, transmission=1.0, specular_ior_level=0.5)
    img = furnace(closure, tris, None, m, 32, 7, 4)
    d = camera_rays(m)
    mu = np.abs(d[..., 2])
    t = -eye[2] / d[..., 2]
    p = eye + t[..., None] * d
    on = (t > 0) & (np.abs(p[..., 0]) < 29) & (np.abs(p[..., 1]) < 29)
    mus = np.linspace(0.15, 1.0, 18)
    if roughness == 0.0:
        table = np.ones_like(mus)
    else:
        kw = dict(roughness=roughness, transmission=1.0)
        table = np.array([albedo_reference(table_grid, kw, backface, c)[0] for c in mus])
    assert mu[on].min() > mus[0] and on.sum() > RES * RES // 2
    expect = np.interp(mu[on], mus, table)
    print(f"\nglass plane r{roughness} {'leaving' if backface else 'entering'}: rendered {img[on].mean():.5f}, "
          f"expected {expect.mean():.5f}, max {img[on].max():.4f}")
    # A fixed noise model, not the spread of this image (which would widen the bound as the noise grows): the
    # standard error of the mean measured at 32 samples, seed 7, was at most 1.94e-3 (rough glass; 1-2e-4
    # for smooth glass); the noise must stay below 1.5x that, and the mean within 5 x 2e-3
    # (the measured value rounded up) plus 1e-3 for interpolating the albedo over cos_o.
    standard_error = np.std(img[on] - expect) / np.sqrt(on.sum())
    print(f"standard error of the mean {standard_error:.2e}")
    assert standard_error < 1.5 * GLASS_PLANE_NOISE, standard_error
    assert abs(img[on].mean() - expect.mean()) < 5 * GLASS_PLANE_NOISE + 1e-3, standard_error
    assert img[on].max() <= 1.2


def sphere_view():
    tris, normals = uv_sphere((0, 0, 0), 1.0, 48, 96)
    eye = np.array([0.0, -4.0, 0.0])
    m = look_at(eye, (0, 0, 0))
    d = camera_rays(m)
    b = d @ eye
    disc = b * b - (eye @ eye - 1.0)
    hit = disc > 0
    t = -b - np.sqrt(np.maximum(disc, 0))
    n = eye + t[..., None] * d
    mu = np.sum(n * -d, axis=-1)
    return tris, normals, m, hit, hit & (mu > 0.15), mu


def test_render_furnace_of_a_smooth_glass_sphere_is_one(device):
    """A smooth glass sphere in a uniform world of radiance 1 keeps all energy: every pixel ~1 however many
    times the path reflects inside (a sphere never traps light by TIR). Measured at 32 samples, 16 bounces: mean
    0.99987 over the sphere away from the silhouette, single pixels 0.969 .. 1.016 (paths the faceted mesh's
    interpolated normals turn back at a facet); allow 0.5% on the mean, 0.1 per pixel."""
    tris, normals, m, hit, inside, _ = sphere_view()
    closure = Closure(base_color=(1, 1, 1), roughness=0.0, transmission=1.0, specular_ior_level=0.5)
    img = furnace(closure, tris, normals, m, 32, 4, 16)
    print(f"\nsmooth glass sphere: mean {img[inside].mean():.5f}, range {img[inside].min():.4f} .. "
          f"{img[hit].max():.4f}")
    assert np.all(np.isfinite(img))
    assert img[inside].mean() == pytest.approx(1.0, abs=5e-3)
    assert np.all(np.abs(img[inside] - 1.0) < 0.1)


def test_render_furnace_of_rough_glass_spheres_never_gains(device, table_grid):
    """Rough glass spheres: every crossing loses what single-scattering GGX loses, so a pixel gets at most the
    first crossing's directional albedo (the float64 reference), and rougher glass keeps less. Measured at 32
    samples: roughness 0.3 0.9410 against the first-crossing bound 0.9938, 0.7 0.5711 against 0.9244; allow the
    bound plus 0.5% (noise of the mean: below 0.3%)."""
    tris, normals, m, hit, inside, mu = sphere_view()
    means = []
    for roughness in (0.3, 0.7):
        closure = Closure(base_color=(1, 1, 1), roughness=roughness, transmission=1.0, specular_ior_level=0.5)
        img = furnace(closure, tris, normals, m, 32, 4, 16)
        mus = np.linspace(0.1, 1.0, 10)
        table = np.array([albedo_reference(table_grid, dict(roughness=roughness, transmission=1.0), False, c)[0]
                          for c in mus])
        bound = np.interp(mu[inside], mus, table).mean()
        print(f"\nrough glass sphere r{roughness}: mean {img[inside].mean():.5f}, first-crossing bound {bound:.5f}")
        assert np.all(np.isfinite(img))
        assert img[inside].mean() <= bound + 5e-3
        means.append(img[inside].mean())
    assert means[0] > means[1] + 0.1


@pytest.mark.parametrize("label, closure", [
    ("coat over white metal", Closure(base_color=(1, 1, 1), metallic=1.0, roughness=0.3, coat_weight=1.0,
                                      coat_roughness=0.3)),
    ("coat over white diffuse", Closure(base_color=(1, 1, 1), roughness=0.5, specular_ior_level=0.5,
                                        coat_weight=1.0, coat_roughness=0.4, coat_ior=1.8))])
def test_render_furnace_of_a_coated_sphere_is_the_reference_albedo(device, table_grid, label, closure):
    """An opaque coated sphere in a uniform world of radiance 1: every bounce escapes, so each pixel shows the
    directional albedo at its view angle, from the float64 reference's quadrature (coat, attenuation, base).
    Measured at 32 samples: coat over metal 0.97262 rendered against 0.97393, coat over diffuse 0.96511 against
    0.96419 (within 0.14%); allow 1%. Nothing gains: the mean stays below 1 + 0.5%."""
    tris, normals, m, hit, inside, mu = sphere_view()
    img = furnace(closure, tris, normals, m, 32, 4, 4)
    kw = dict(base=closure.base_color, metallic=closure.metallic, roughness=closure.roughness,
              coat_weight=closure.coat_weight, coat_roughness=closure.coat_roughness, coat_ior=closure.coat_ior)
    mus = np.linspace(0.1, 1.0, 10)
    keys = dict(base="base", metallic="metallic", roughness="roughness", coat_weight="coat",
                coat_roughness="coat_roughness", coat_ior="coat_ior")
    args = {keys[k]: v for k, v in kw.items()}
    level = closure.specular_ior_level

    def albedo(c):
        wo = np.broadcast_to(direction(c, 0.7), table_grid.shape)
        ref = principled_reference(wo, table_grid, ior=IOR, level=level, **args)
        return np.sum(ref[:, 0] * np.abs(table_grid[:, 2])) * 4 * np.pi / table_grid.shape[0]

    expect = np.interp(mu[inside], mus, [albedo(c) for c in mus]).mean()
    print(f"\n{label}: rendered {img[inside].mean():.5f}, reference {expect:.5f}")
    assert img[inside].mean() == pytest.approx(expect, rel=0.01)
    assert img[hit].mean() <= 1.005


# --- the Glass BSDF as a closure kind of its own -----------------------------------------------------------------
def glass_kind():
    """(kind value, extra program defines): types.h's CLOSURE_GLASS once it has one, else 3 defined for the test."""
    from addon.core import gpu_types as gt
    value = getattr(gt, "CLOSURE_GLASS", None)
    return (value, None) if value is not None else (3, {"CLOSURE_GLASS": 3})


def glass_bsdf_record(colour, roughness):
    rec = material(base=colour, roughness=roughness)
    value, _ = glass_kind()
    rec["tint"].view(np.int32)[:, 3] = value
    return rec


@pytest.mark.parametrize("roughness", [0.3, 0.6])
@pytest.mark.parametrize("backface", [False, True], ids=["entering", "leaving"])
def test_glass_bsdf_kind_tints_both_lobes_with_exact_fresnel(device, grid, roughness, backface):
    """A CLOSURE_GLASS closure is Cycles' Glass BSDF: R = F * Color, T = (1 - F) * Color with the exact Fresnel,
    whatever the record's other fields say. Against the float64 reference: f for random pairs (measured 3.9e-4
    relative; allow 2e-3), the pdf over the sphere integrating to the sampled fraction and the sampled albedo
    equal to the reference's quadrature (as in the tests above: 5 sigma plus 1e-3 / 2e-3). The Principled stand-in
    (transmission 1, base = tint = Color) differs from it by 59-89% of the lobe's peak for this coloured glass
    (checked here against 10%, so the reason for the kind stays visible)."""
    _, defines = glass_kind()
    colour = (0.9, 0.5, 0.2)
    rec = glass_bsdf_record(colour, roughness)
    rec["base"][:, 3] = 0.7   # metallic, coat and transmission are ignored by the Glass BSDF
    rec["coat"][:, 0] = 1.0
    wo, wi = sphere_pairs(13)
    ev, _, _ = probe(device, rec, wo, wi, [(0, 0, 0)], backface=backface, defines=defines)
    ref = principled_reference(wo, wi, base=colour, roughness=roughness, ior=IOR, backface=backface,
                               glass_bsdf=True)
    np.testing.assert_allclose(ev[:, :3], ref, rtol=2e-3, atol=1e-6 * ref.max())
    stand_in = principled_reference(wo, wi, base=colour, tint=colour, roughness=roughness, ior=IOR,
                                    transmission=1.0, backface=backface)
    assert np.max(np.abs(stand_in - ref)) > 0.1 * ref.max()
    for k, c in enumerate(COSINES):
        wo1 = direction(c, 0.7)
        ev, _, _ = probe(device, rec, wo1[None], grid, [(0, 0, 0)], backface=backface, defines=defines)
        integral = float(np.sum(ev[:, 3], dtype=np.float64) * 4 * np.pi / QUAD)
        _, sm, wt = probe(device, rec, wo1[None], [(0, 0, 1)], _uniforms(70 + k), backface=backface,
                          defines=defines)
        valid = float(np.mean(sm[:, 3] > 0))
        sigma = np.sqrt(max(valid * (1 - valid), 1e-6) / SAMPLES)
        assert abs(integral - valid) < 5 * sigma + 1e-3, (c, integral, valid)
        w = wt.astype(np.float64)
        mean, err = w.mean(axis=0), w.std(axis=0) / np.sqrt(w.shape[0])
        refq = principled_reference(np.broadcast_to(wo1, grid.shape), grid, base=colour, roughness=roughness,
                                    ior=IOR, backface=backface, glass_bsdf=True)
        expect = np.sum(refq * np.abs(grid[:, 2:3]), axis=0) * 4 * np.pi / QUAD
        assert np.all(np.abs(mean - expect) < 5 * err + 2e-3), (c, mean, expect, err)
