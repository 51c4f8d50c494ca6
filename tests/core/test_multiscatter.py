"""Multiscatter GGX energy compensation (kernels/multiscatter.cl, tables in kernels/ggx_tables.cl from scripts/ggx_tables.py),
probed on the device through the `bsdf_probe` kernel about the normal +z.

As Cycles 4.x/5.x (bsdf_microfacet.h, microfacet_ggx_preserve_energy), a compensated lobe is its single-scattering
lobe times 1 + F_ms (1 - E) / E, E its directional albedo at the view angle, F_ms = Fss E_avg / (1 - Fss (1 -
E_avg)): the shape and the sampler stay the single-scattering ones, only the weight changes. So the truths here are
float64 integrals of the single-scattering lobes (the generator's integrator, evaluated at each exact view angle
rather than read from the tables; the generator is the code that writes the shipped tables, so it is itself checked
against an independent half-vector quadrature written here for the reflection lobe), the white furnace (albedo 1),
and the kernel's own sampler and pdf (eval and sample must agree: a consistency check, not a truth). The
compensation depends on the view direction only, so it is not reciprocal (as Cycles'); closures without the flag are
unchanged (tests/core/test_bsdf.py and test_glass.py, reciprocity included).
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from .bsdf_probe import LAYER_SHARE_ERROR, direction, material, probe

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = 1 << 18


def _generator():
    spec = importlib.util.spec_from_file_location("ggx_tables", ROOT / "scripts" / "ggx_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


gen = _generator()


def test_committed_tables_equal_the_generator_output():
    """addon/kernels/ggx_tables.cl is what scripts/ggx_tables.py computes now (float32, printed with 9 digits so
    it reads back exactly; 1e-6 relative allows for a last-bit float64 difference between machines), and the
    tables stay under the 64 KiB of __constant memory every OpenCL device offers (CL_DEVICE_MAX_CONSTANT_BUFFER_SIZE
    is at least 64 KiB), with room for the kernels' other __constant data (the CIE table: 972 bytes)."""
    committed = gen.parse((ROOT / "addon" / "kernels" / "ggx_tables.cl").read_text())
    fresh = gen.tables()
    assert sorted(committed) == sorted(fresh)
    for name, values in fresh.items():
        np.testing.assert_allclose(committed[name], np.asarray(values, np.float32).ravel(), rtol=1e-6, atol=1e-7,
                                   err_msg=name)
    total = sum(v.nbytes for v in committed.values())
    assert total < 60 * 1024, total


def independent_albedo(mu, alpha, n_s=1024, n_phi=256):
    """Float64 directional albedo of the single-scattering GGX reflection lobe with F = 1, by a quadrature that
    shares nothing with the generator (which integrates over Heitz's visible normals): over half vectors h,
    E = integral of D(h) G2(wo, wi) (wo.h) / cos_o dh with wi = reflect(wo, h) above the surface (the Jacobian
    d wi = 4 (wo.h) dh cancels the BRDF's 1 / (4 cos_o cos_i) against cos_i). theta_h = atan(alpha tan s) for
    uniform s concentrates the points where D is, midpoint rule in s and phi."""
    s = (np.arange(n_s) + 0.5) / n_s * (np.pi / 2)
    theta = np.arctan(alpha * np.tan(s))
    d_theta = alpha / np.cos(s) ** 2 / (1 + (alpha * np.tan(s)) ** 2) * (np.pi / 2 / n_s)
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    h = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    wo = np.array([np.sqrt(1 - mu * mu), 0.0, mu])
    woh = h @ wo
    cos_i = (2 * woh[..., None] * h - wo)[..., 2]
    a2 = alpha * alpha
    d = a2 / (np.pi * (np.cos(t) ** 2 * (a2 - 1) + 1) ** 2)

    def lam(c):
        c2 = np.maximum(c * c, 1e-300)
        return 0.5 * (np.sqrt(1 + a2 * np.maximum(1 - c2, 0) / c2) - 1)

    g2 = 1 / (1 + lam(mu) + lam(np.maximum(cos_i, 1e-12)))
    f = np.where((cos_i > 0) & (woh > 0), d * g2 * woh / mu, 0.0)
    return float(np.sum(f * np.sin(t) * d_theta[:, None]) * (2 * np.pi / n_phi))


def test_the_generators_albedo_and_average_are_an_independent_quadrature_of_ggx():
    """The truths below use the generator's integrator (scripts/ggx_tables.py, which also writes the shipped
    tables); this checks it, and the committed E_avg table, against independent_albedo: E at roughness 0.3 / 0.6
    / 1 and cos 1 / 0.6 / 0.2 / 0.05 (measured: within 2e-4), and E_avg = 2 integral E mu dmu at three table
    roughness nodes (midpoint over 32 mu; measured within 4e-4). Allow 1e-3 and 2e-3. The glass tables are
    checked only against the generator's own integrator and the white furnace (no independent quadrature here)."""
    for r in (0.3, 0.6, 1.0):
        for mu in (1.0, 0.6, 0.2, 0.05):
            ours, theirs = independent_albedo(mu, gen._alpha(r)), gen.albedo(mu, gen._alpha(r))
            assert abs(ours - theirs) < 1e-3, (r, mu, ours, theirs)
    committed = gen.parse((ROOT / "addon" / "kernels" / "ggx_tables.cl").read_text())["GGX_EAVG"]
    axis = gen.rough_axis(gen.N_ROUGH)
    mus = (np.arange(32) + 0.5) / 32
    for k in (len(axis) // 3, 2 * len(axis) // 3, len(axis) - 1):
        e = np.array([independent_albedo(m, gen._alpha(axis[k]), 512, 128) for m in mus])
        e_avg = 2 * np.mean(e * mus)
        print(f"roughness {axis[k]:.3f}: E_avg {e_avg:.5f}, committed {committed[k]:.5f}")
        assert abs(e_avg - committed[k]) < 2e-3, (axis[k], e_avg, committed[k])


def _uniforms(seed, n=SAMPLES):
    return np.random.default_rng(seed).random((n, 3))


def sampled_albedo(device, mat, cos_o, seed=0, backface=False):
    """(mean of f |cos| / pdf over SAMPLES samples (rgb), its standard error): the directional albedo."""
    _, sm, w = probe(device, mat, direction(cos_o, 0.3)[None], [(0, 0, 1)], _uniforms(seed), backface=backface)
    w = np.where(sm[:, 3:4] > 0, w, 0.0).astype(np.float64)
    return w.mean(axis=0), w.std(axis=0) / np.sqrt(len(w))


WHITE = [("metal", dict(metallic=1.0), r, False) for r in (0.3, 0.6, 1.0)]
WHITE += [("glass entering", dict(kind="glass", transmission=1.0), r, False) for r in (0.3, 0.6, 1.0)]
WHITE += [("glass leaving", dict(kind="glass", transmission=1.0), r, True) for r in (0.3, 0.6, 1.0)]
WHITE += [("Principled glass", dict(transmission=1.0), 0.7, False)]


@pytest.mark.parametrize("label, kw, roughness, backface", WHITE,
                         ids=[f"{w[0]} r{w[2]}" for w in WHITE])
def test_white_furnace_albedo_is_one(device, label, kw, roughness, backface):
    """White rough metal and white rough glass (IOR 1.5, from either side) keep all their energy with the
    compensation, as Cycles' Multiscatter GGX (its furnace renders: tests/blender/test_multiscatter.py), where
    single scattering loses up to 69% (metal roughness 1 at normal incidence). Measured at cos 1 / 0.6 / 0.2:
    within 0.45% of 1, the worst above 1 being metal roughness 1 at normal incidence, 1.0043 +- 0.0023 (noise),
    the worst below glass leaving at roughness 1, cos 0.2, 0.9960 +- 0.0014 (table interpolation across IOR);
    allow 1.5% and at most 5 sigma + 0.6% above 1. The uncompensated lobe is checked to lose at least 4% at the
    roughest setting, so the test can tell the two apart."""
    for k, c in enumerate((1.0, 0.6, 0.2)):
        ms, se = sampled_albedo(device, material((1, 1, 1), roughness=roughness, multiscatter=True, **kw), c, k,
                                backface)
        print(f"{label} r{roughness} cos {c}: albedo {ms[0]:.4f} +- {se[0]:.4f}")
        assert abs(ms[0] - 1) < 0.015, (label, roughness, c, ms)
        assert ms[0] <= 1 + 5 * se[0] + 6e-3, (label, roughness, c, ms, se)
    if roughness == 1.0:
        ss, _ = sampled_albedo(device, material((1, 1, 1), roughness=roughness, **kw), 1.0, 9, backface)
        assert ss[0] < 0.96, (label, ss)


def _schlick_albedo(mu, alpha, f0):
    """Float64 directional albedo of the single-scattering Schlick conductor (rgb f0), by the generator's
    midpoint rule over visible normals: F(wo.h) G2 / G1 per visible normal."""
    u1, u2, cell = gen._strata()
    h, wo = gen.visible_normals(mu, alpha, u1, u2)
    woh = h @ wo
    wr = 2 * woh[:, None] * h - wo
    g = np.where(wr[:, 2] > 0, (1 + gen._lambda(mu, alpha)) / (1 + gen._lambda(mu, alpha)
                                                                 + gen._lambda(wr[:, 2], alpha)), 0.0)
    f = f0 + (1 - f0) * np.clip(1 - woh, 0, 1)[:, None] ** 5
    return np.mean(cell[:, None] * f * g[:, None], axis=0)


def reference_factor(mu, roughness, fss, e_avg):
    """1 + F_ms (1 - E) / E with E the float64 integral at this exact view angle (not the tables')."""
    e = gen.albedo(mu, gen._alpha(roughness))
    fss = np.asarray(fss, np.float64)
    fms = fss * e_avg / (1 - fss * (1 - e_avg))
    return 1 + fms * (1 - e) / e


@pytest.mark.parametrize("base, roughness", [((1, 1, 1), 0.6), ((0.9, 0.7, 0.5), 0.3), ((0.9, 0.7, 0.5), 0.6),
                                             ((0.95, 0.45, 0.3), 1.0)])
def test_coloured_metal_albedo_matches_the_multi_bounce_fresnel_reference(device, base, roughness):
    """A coloured rough metal's compensated albedo against float64: its single-scattering albedo (Schlick,
    integrated) times 1 + F_ms (1 - E) / E, Fss = F0 + (1 - F0) / 21 (Schlick's cosine-weighted mean), E the
    float64 F = 1 albedo at the exact view angle, E_avg the generator's. The colour term keeps rough gold
    saturated (a plain 1 / E would brighten blue most). Measured: within 0.12% per channel (copper roughness 1,
    cos 0.6: 0.8883 against 0.8893; noise ~1e-3); allow 5 sigma + 1%."""
    base = np.asarray(base, np.float64)
    e_avg = float(np.interp(roughness, gen.rough_axis(gen.N_ROUGH), gen.tables()["GGX_EAVG"]))
    for k, c in enumerate((1.0, 0.6, 0.2)):
        ms, se = sampled_albedo(device, material(base, 1.0, roughness, multiscatter=True), c, 20 + k)
        ref = _schlick_albedo(c, gen._alpha(roughness), base) * reference_factor(c, roughness, base + (1 - base) / 21,
                                                                                 e_avg)
        print(f"base {base} r{roughness} cos {c}: kernel {ms.round(4)}, reference {ref.round(4)}")
        np.testing.assert_array_less(np.abs(ms - ref), 5 * se + 0.01 * ref)


def upper_pairs(seed, n=1 << 12):
    rng = np.random.default_rng(seed)
    wi = rng.normal(size=(n, 3))
    wi[:, 2] = np.abs(wi[:, 2])
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    return wi[wi[:, 2] > 0.02]


@pytest.mark.parametrize("base, roughness", [((1, 1, 1), 0.3), ((1, 1, 1), 1.0), ((0.9, 0.7, 0.5), 0.6)])
def test_compensated_eval_is_the_single_scattering_lobe_times_a_view_factor(device, base, roughness):
    """f_ms(wo, wi) = factor(wo) f_ss(wo, wi) for every wi (only the weight changes, as Cycles' energy_scale),
    the factor against the float64 reference_factor at each view angle, and the pdf unchanged (the sampler is
    the single-scattering one). Measured: factor within 0.09% of the reference (bilinear table interpolation;
    worst at cos 0.15); allow 1%. Ratio spread over wi: float32 rounding (< 1e-5); allow 1e-4. The pdf: the same
    code in two programs, which a GPU compiler may contract into different fused multiply-adds: equal on PoCL,
    2.2e-6 apart at cos 0.15 on an H200 and above 1e-6 on an H100 (2026-12-24/25); allow 1e-5 (about 80
    float32 ulps), far below what any other sampler would give."""
    base = np.asarray(base, np.float64)
    e_avg = float(np.interp(roughness, gen.rough_axis(gen.N_ROUGH), gen.tables()["GGX_EAVG"]))
    wi = upper_pairs(3)
    for c in (1.0, 0.7, 0.4, 0.15):
        wo = direction(c, 1.1)[None]
        ss, _, _ = probe(device, material(base, 1.0, roughness), wo, wi, [(0, 0, 0)])
        ms, _, _ = probe(device, material(base, 1.0, roughness, multiscatter=True), wo, wi, [(0, 0, 0)])
        ok = ss[:, 0] > 1e-6
        ratio = ms[ok, :3] / ss[ok, :3]
        print(f"cos {c}: pdf max relative difference {np.max(np.abs(ms[:, 3] / ss[:, 3] - 1)):.2e}")
        np.testing.assert_allclose(ms[:, 3], ss[:, 3], rtol=1e-5)
        assert np.all(np.ptp(ratio, axis=0) < 1e-4 * ratio.mean(axis=0)), (c, np.ptp(ratio, axis=0))
        ref = reference_factor(c, roughness, base + (1 - base) / 21, e_avg)
        print(f"base {base} r{roughness} cos {c}: factor {ratio.mean(axis=0).round(4)}, reference {ref.round(4)}")
        np.testing.assert_allclose(ratio.mean(axis=0), ref, rtol=0.01)


SAMPLED = [("gold", dict(base=(0.9, 0.7, 0.5), metallic=1.0, roughness=0.6), False),
           ("glass entering", dict(kind="glass", transmission=1.0, roughness=0.7), False),
           ("glass leaving", dict(kind="glass", transmission=1.0, roughness=0.7), True),
           ("Principled glass tinted", dict(base=(0.7, 0.85, 1.0), transmission=1.0, roughness=0.5), False),
           ("dielectric", dict(base=(0.3, 0.5, 0.8), roughness=0.8), False),
           ("coated", dict(base=(0.7, 0.1, 0.1), roughness=0.6, coat_weight=1.0, coat_roughness=0.5), False)]


@pytest.mark.parametrize("label, kw, backface", SAMPLED, ids=[s[0] for s in SAMPLED])
def test_sampled_weight_and_pdf_agree_with_eval(device, label, kw, backface):
    """For compensated closures, every sample's weight is f |cos| / pdf of eval at the sampled direction, and
    its pdf is eval's pdf there: eval and sample agree. Measured worst relative difference 1.6e-4 (float32: the
    sampled direction is re-normalised before eval); allow 1e-3."""
    kw = dict(kw)
    base = kw.pop("base", (1, 1, 1))
    mat = material(base, multiscatter=True, **kw)
    u = _uniforms(5, 1 << 14)
    for c in (0.9, 0.4):
        wo = direction(c, 0.2)[None]
        _, sm, w = probe(device, mat, wo, [(0, 0, 1)], u, backface=backface)
        ok = sm[:, 3] > 1e-3
        ev, _, _ = probe(device, mat, wo, sm[ok, :3], [(0, 0, 0)], backface=backface)
        np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=1e-3, err_msg=label)
        expect = ev[:, :3] * np.abs(sm[ok, 2:3]) / ev[:, 3:4]
        np.testing.assert_allclose(w[ok], expect, rtol=1e-3, atol=1e-6, err_msg=label)


@pytest.mark.parametrize("roughness", [0.05, 0.3, 0.6, 1.0])
def test_compensated_dielectric_and_coat_are_a_white_furnace(device, roughness):
    """A white dielectric (base 1, Specular IOR Level 0.5, IOR 1.5 and 1.33) and the same under a coat of the same
    roughness: with the compensation each layer takes from what lies below exactly the compensated lobe's albedo
    (its Fresnel averaged over the lobe times e (1 + F_ms (1 - e) / e), as Cycles' layering), so the white
    furnace is 1 at every view angle, and the compensated albedo is at least the single-scattering one. Measured:
    0.9969-1.0064 (the largest departures at cos 0.05: 1.0051 for the smooth dielectric, 1.0064 under a smooth
    coat), within the tables' interpolation error. Allow 5 sigma plus LAYER_SHARE_ERROR per layer. (With the
    Fresnel at the view angle for the layering, before 12-25, the coat over the dielectric at roughness 1, cos
    0.15 reflected 0.56.)"""
    for kw, layers in ((dict(), 1), (dict(ior=1.33), 1), (dict(coat_weight=1.0, coat_roughness=roughness), 2)):
        for k, c in enumerate((1.0, 0.5, 0.15, 0.05)):
            ms, se = sampled_albedo(device, material((1, 1, 1), 0.0, roughness, multiscatter=True, **kw), c, 30 + k)
            ss, se2 = sampled_albedo(device, material((1, 1, 1), 0.0, roughness, **kw), c, 30 + k)
            print(f"dielectric {kw} r{roughness} cos {c}: compensated {ms[0]:.4f}, single {ss[0]:.4f}")
            assert abs(ms[0] - 1) <= 5 * se[0] + layers * LAYER_SHARE_ERROR, (kw, c, ms, se)
            assert ms[0] >= ss[0] - 5 * np.hypot(se[0], se2[0]), (kw, c, ms, ss)
