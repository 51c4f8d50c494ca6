"""The Principled BSDF's Coat Tint (issue #24), as Cycles' path-length rule: every layer below the coat (metal,
glass, the dielectric layer and the diffuse base) is multiplied by mix(1, Tint ^ (1 / cos_t), Coat Weight), cos_t
the view direction's cosine refracted into the coat (IOR Coat IOR); the coat's own reflection is not tinted.

Truth: that factor in float64 from its definition, applied to the kernel's own untinted closure: with f_coat the
closure's coat alone (a black base without a specular layer under the same coat), the tinted closure must give
f_coat + (f_untinted - f_coat) x factor for every pair of directions. Sampling: the pdf that sample() returns
is eval()'s, and the weight is f |cos| / pdf (the tint changes the strategies' odds)."""

import numpy as np
import pytest

from .bsdf_probe import direction, material, probe
from .test_bsdf import upper_hemisphere_pairs

TINT = (0.9, 0.35, 0.1)
CASES = (  # (label, Principled inputs, coat weight, coat IOR)
    ("diffuse under a full coat", dict(base=(0.8, 0.8, 0.8), roughness=0.5), 1.0, 1.5),
    ("metal under half a coat", dict(base=(0.9, 0.7, 0.5), metallic=1.0, roughness=0.3), 0.5, 1.8),
    ("layered dielectric", dict(base=(0.2, 0.5, 0.8), roughness=0.8, level=1.0), 0.75, 1.3),
)


def coated(inputs, coat, coat_ior, tint=(1.0, 1.0, 1.0)):
    return material(**inputs, coat_weight=coat, coat_roughness=0.2, coat_ior=coat_ior, coat_tint=tint)


def below_tint(cos_o, coat, coat_ior, tint=TINT):
    """mix(1, tint ^ (1 / cos_t), coat) in float64."""
    cos_t = np.sqrt(1.0 - (1.0 - cos_o ** 2) / coat_ior ** 2)
    return 1.0 + (np.asarray(tint, np.float64) ** (1.0 / cos_t[:, None]) - 1.0) * coat


@pytest.mark.parametrize("label, inputs, coat, coat_ior", CASES, ids=[c[0] for c in CASES])
def test_coat_tint_scales_the_layers_below_by_the_path_length_rule(device, label, inputs, coat, coat_ior):
    """Measured: the largest difference 2e-6 relative to f (float32 rounding of the pow); allow 1e-4 relative
    plus 1e-6 of the largest f."""
    wo, wi = upper_hemisphere_pairs(21, n=1 << 13)
    untinted, _, _ = probe(device, coated(inputs, coat, coat_ior), wo, wi, [(0, 0, 0)])
    tinted, _, _ = probe(device, coated(inputs, coat, coat_ior, TINT), wo, wi, [(0, 0, 0)])
    black = dict(inputs, base=(0.0, 0.0, 0.0), metallic=0.0, level=0.0)
    coat_only, _, _ = probe(device, coated(black, coat, coat_ior), wo, wi, [(0, 0, 0)])
    f_u, f_t, f_c = (a[:, :3].astype(np.float64) for a in (untinted, tinted, coat_only))
    expected = f_c + (f_u - f_c) * below_tint(wo[:, 2].astype(np.float64), coat, coat_ior)
    err = np.abs(f_t - expected)
    print(f"{label}: worst relative {np.max(err / np.maximum(expected, 1e-9)):.2g}")
    np.testing.assert_array_less(err, 1e-4 * expected + 1e-6 * expected.max())
    # and the tint does something: the blue channel (tint 0.1) loses more than half the coat weight's share
    assert np.mean(f_t[:, 2] / np.maximum(f_u[:, 2], 1e-12)) < 1.0 - 0.5 * coat


@pytest.mark.parametrize("label, inputs, coat, coat_ior", CASES, ids=[c[0] for c in CASES])
def test_coat_tint_samples_agree_with_eval(device, label, inputs, coat, coat_ior):
    """sample()'s pdf and weight against eval() at the sampled directions; float32 only: allow 2e-3."""
    mat = coated(inputs, coat, coat_ior, TINT)
    u = np.random.default_rng(5).random((1 << 14, 3)).astype(np.float32)
    for c in (0.95, 0.5, 0.15):
        _, sm, wt = probe(device, mat, direction(c, 0.3)[None], [(0, 0, 1)], u)
        ok = sm[:, 3] > 0
        assert ok.mean() > 0.5
        ev, _, _ = probe(device, mat, direction(c, 0.3)[None], sm[ok, :3], [(0, 0, 0)])
        np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=2e-3)
        np.testing.assert_allclose(wt[ok], ev[:, :3] * np.abs(sm[ok, 2:3]) / sm[ok, 3:4], rtol=2e-3, atol=1e-6)
