"""Generate addon/kernels/ggx_tables.cl: the directional albedos of CLRT's own single-scattering GGX lobes, for the
Multiscatter GGX energy compensation in kernels/multiscatter.cl (Blender 4.x / Cycles: each lobe is scaled by 1 / E
at the view angle, with a multi-bounce Fresnel colour term; see multiscatter.cl's header).

Tables (float32, row-major, every axis sampled at its end points so lookups interpolate bilinearly):

  GGX_E[r][m]          reflection with F = 1: E(cos_o, alpha) = integral of f cos_i over the hemisphere
  GGX_EAVG[r]          its cosine-weighted average 2 * integral of E(mu) mu dmu
  GGX_GLASS_E[r][m][z] the glass lobe (exact dielectric Fresnel: reflection F, refraction 1 - F, both untinted,
                       refraction in CLRT's importance form, without 1 / eta^2), entering (eta > 1)
  GGX_GLASS_INV_E      the same leaving the denser side (eta < 1: index by 1 / eta)
  GGX_GLASS_EAVG[r][z], GGX_GLASS_INV_EAVG[r][z]  their cosine-weighted averages
  GGX_LAYER_S[r][l][z] the dielectric layer's Fresnel share S / E at cos_o (layer_fresnel_share) less the smooth
                       surface's s(cos_o): the reflection lobe's albedo is E mix(F0 * tint, 1, S / E), which is
                       what the Principled specular layer and the coat take from the layers below them (bsdf.cl's
                       surface_lobes). Stored as the difference so that a smooth layer (where the difference is 0)
                       takes exactly the Fresnel reflectance: the share itself, interpolated, let a smooth coat
                       over white metal reflect 1.0015 at cos 0.1

Axes: r = roughness = sqrt(alpha) in [0, 1] (alpha clamped to GGX_MIN_ALPHA as the kernel does; GGX_LAYER_S's from
sqrt(GGX_MIN_ALPHA)), m = cos_o in
[MU_LO, 1] (the lookup clamps below: at grazing angles the albedo changes too fast for a coarse axis, and a
grazing view sees little of the surface; GGX_LAYER_S's axis l = sqrt(cos_o) in [sqrt(MU_LO), 1] instead, since the
share changes fastest at grazing angles: measured on 300 random points, the largest error of the layer albedo
(1 - F0) S / E is 0.0053 on the sqrt axis and 0.019 on a linear one), z = sqrt((eta - 1) / (eta + 1)) in [0, GLASS_Z_MAX] for eta >= 1 (eta
within 1e-3 of 1 is moved there, as bsdf.cl's refraction_eta).

Each albedo is a deterministic midpoint-rule integral over the visible-normal parameterisation (Heitz 2018) of
STRATA x STRATA cells: a visible normal h of wo reflects with weight F(h) G2 / G1 and refracts with (1 - F(h))
G2 / G1, which is f |cos_i| / pdf of bsdf.cl's own sampler (so the tables describe exactly the lobes they correct).

Usage: .venv/bin/python scripts/ggx_tables.py [output path]   (default: addon/kernels/ggx_tables.cl)
"""

import sys
from pathlib import Path

import numpy as np

N_ROUGH = 32
N_MU = 32
N_GLASS_ROUGH = 16
N_GLASS_MU = 16
N_GLASS_Z = 16
GLASS_Z_MAX = 0.72  # eta = (1 + z^2) / (1 - z^2) = 3.15 at the last entry (beyond it the lookup clamps): the
# common IORs get a fine axis, since the albedo of leaving glass curves sharply in eta (TIR)
N_LAYER = 16      # GGX_LAYER_S: 16 x 16 x 16 (16 KiB of __constant memory; the tables total 55 KiB of the 64 KiB
#                   an OpenCL device guarantees)
MIN_ALPHA = 1e-3   # GGX_MIN_ALPHA in bsdf.cl
MU_LO = 0.02
ETA_MIN_OFFSET = 1e-3
STRATA = 64

OUTPUT = Path(__file__).resolve().parents[1] / "addon" / "kernels" / "ggx_tables.cl"


def rough_axis(n):
    return np.linspace(0.0, 1.0, n)


def mu_axis(n):
    return np.linspace(MU_LO, 1.0, n)


def z_axis(n=None):
    return np.linspace(0.0, GLASS_Z_MAX, N_GLASS_Z if n is None else n)


def layer_rough_axis():
    """sqrt(alpha) of GGX_LAYER_S's entries, from the smallest alpha the kernel uses (GGX_MIN_ALPHA): the share
    changes fast near smooth, and an axis from 0 put alpha 1e-3 halfway to the next entry (a smooth coat then
    reflected 1.0007 at cos 0.1)."""
    return np.linspace(np.sqrt(MIN_ALPHA), 1.0, N_LAYER)


def layer_mu_axis():
    """cos_o of GGX_LAYER_S's entries: uniform in sqrt(cos_o)."""
    return np.linspace(np.sqrt(MU_LO), 1.0, N_LAYER) ** 2


def eta_of_z(z):
    return max((1 + z * z) / (1 - z * z), 1.0 + ETA_MIN_OFFSET)


def _alpha(r):
    return max(r * r, MIN_ALPHA)


def _lambda(c, alpha):
    c2 = np.maximum(c * c, 1e-300)
    return 0.5 * (np.sqrt(1 + alpha * alpha * np.maximum(1 - c2, 0) / c2) - 1)


def _fresnel(c, eta):
    c = np.abs(c)
    g2 = eta * eta - 1.0 + c * c
    g = np.sqrt(np.maximum(g2, 0.0))
    a = (g - c) / np.maximum(g + c, 1e-300)
    b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
    return np.where(g2 > 0, 0.5 * a * a * (1.0 + b * b), 1.0)


def _strata():
    """(u1, u2, weights) of the midpoint rule, u1 = 1 - (1 - s)^2 for uniform s: the visible normal's height
    sqrt(1 - u1) becomes 1 - s, so the rule sees no square-root edge where microfacets turn sideways (uniform u1
    left 0.7% of a sharp lobe's albedo at normal incidence); the weights are du1 / ds, averaging to 1."""
    s = (np.arange(STRATA) + 0.5) / STRATA
    u1 = 1 - (1 - s) ** 2
    w1 = 2 * (1 - s)
    u1, u2 = np.meshgrid(u1, s, indexing="ij")
    w = np.broadcast_to(w1[:, None], u1.shape)
    return u1.ravel(), u2.ravel(), w.ravel()


def visible_normals(mu, alpha, u1, u2):
    """Heitz 2018's visible-normal sample for wo = (sin, 0, cos): unit normals (N, 3)."""
    s = np.sqrt(max(1 - mu * mu, 0.0))
    vh = np.array([alpha * s, 0.0, mu])
    vh /= np.linalg.norm(vh)
    len2 = vh[0] ** 2 + vh[1] ** 2
    t1 = np.array([-vh[1], vh[0], 0.0]) / np.sqrt(len2) if len2 > 0 else np.array([1.0, 0.0, 0.0])
    t2 = np.cross(vh, t1)
    r = np.sqrt(u1)
    phi = 2 * np.pi * u2
    p1 = r * np.cos(phi)
    p2 = r * np.sin(phi)
    k = 0.5 * (1 + vh[2])
    p2 = (1 - k) * np.sqrt(np.maximum(1 - p1 * p1, 0)) + k * p2
    p3 = np.sqrt(np.maximum(1 - p1 * p1 - p2 * p2, 0))
    nh = p1[:, None] * t1 + p2[:, None] * t2 + p3[:, None] * vh
    h = np.stack([alpha * nh[:, 0], alpha * nh[:, 1], np.maximum(nh[:, 2], 0)], axis=1)
    return h / np.linalg.norm(h, axis=1, keepdims=True), np.array([s, 0.0, mu])


def albedo(mu, alpha, eta=None):
    """Directional albedo of the reflection lobe (F = 1; eta None) or of the glass lobe at relative IOR eta."""
    u1, u2, cell = _strata()
    h, wo = visible_normals(mu, alpha, u1, u2)
    woh = h @ wo
    g1 = 1 / (1 + _lambda(mu, alpha))
    wr = 2 * woh[:, None] * h - wo
    ok_r = wr[:, 2] > 0
    weight_r = np.where(ok_r, 1 / (1 + _lambda(mu, alpha) + _lambda(wr[:, 2], alpha)) / g1, 0.0)
    if eta is None:
        return float(np.mean(cell * weight_r))
    f = _fresnel(woh, eta)
    sin2_t = (1 - woh * woh) / (eta * eta)
    cos_t = np.sqrt(np.maximum(1 - sin2_t, 0))
    wt = (woh / eta - cos_t)[:, None] * h - wo / eta
    ok_t = (sin2_t < 1) & (wt[:, 2] < 0)
    weight_t = np.where(ok_t, 1 / (1 + _lambda(mu, alpha) + _lambda(wt[:, 2], alpha)) / g1, 0.0)
    return float(np.mean(cell * (f * weight_r + (1 - f) * weight_t)))


def layer_fresnel_share(mu, alpha, eta):
    """The dielectric layer's Fresnel share at cos_o = mu: S / E, where E is the reflection lobe's albedo with F = 1
    and S the same integral weighted by s(h) = (F_exact(wo.h, eta) - F0) / (1 - F0), the real Fresnel remapped to
    0..1 (bsdf.cl's fresnel_tinted is mix(F0 * tint, 1, s)). So the lobe's albedo is E mix(F0 * tint, 1, S / E) for
    any tint: what the layer takes from the diffuse base below it (Cycles' bsdf_microfacet_estimate_albedo)."""
    u1, u2, cell = _strata()
    h, wo = visible_normals(mu, alpha, u1, u2)
    woh = h @ wo
    lo = _lambda(mu, alpha)
    wr = 2 * woh[:, None] * h - wo
    weight = cell * np.where(wr[:, 2] > 0, (1 + lo) / (1 + lo + _lambda(wr[:, 2], alpha)), 0.0)
    f0 = ((eta - 1) / (eta + 1)) ** 2
    s = (_fresnel(woh, eta) - f0) / (1 - f0)
    return float(np.sum(weight * s) / np.sum(weight))


def smooth_share(mu, eta):
    """s(cos_o) = (F_exact(cos_o) - F0) / (1 - F0): the share of a smooth layer."""
    f0 = ((eta - 1) / (eta + 1)) ** 2
    return float((_fresnel(np.array(mu), eta) - f0) / (1 - f0))


# numpy 2.0 renamed trapz to trapezoid and 2.4 removed trapz; Blender ships 1.26 (trapz only) or 2.x.
_trapezoid = getattr(np, "trapezoid", None) or np.trapz


def cosine_average(e, mu):
    """2 * integral of E(mu) mu dmu by the trapezoid rule over the table's own mu axis (the last axis), E held
    at its first entry below MU_LO."""
    return 2 * _trapezoid(e * mu, mu, axis=-1) + e[..., 0] * mu[0] ** 2


def tables():
    """Every table as a float64 array, by name."""
    mu = mu_axis(N_MU)
    e = np.array([[albedo(m, _alpha(r)) for m in mu] for r in rough_axis(N_ROUGH)])
    out = {"GGX_E": e, "GGX_EAVG": cosine_average(e, mu)}
    gmu = mu_axis(N_GLASS_MU)
    for name, invert in (("GGX_GLASS", False), ("GGX_GLASS_INV", True)):
        g = np.empty((N_GLASS_ROUGH, N_GLASS_MU, N_GLASS_Z))
        for i, r in enumerate(rough_axis(N_GLASS_ROUGH)):
            for k, z in enumerate(z_axis()):
                eta = eta_of_z(z)
                eta = 1 / eta if invert else eta
                g[i, :, k] = [albedo(m, _alpha(r), eta) for m in gmu]
        out[name + "_E"] = g
        out[name + "_EAVG"] = cosine_average(np.moveaxis(g, 1, 2), gmu)  # [r][z]
    out["GGX_LAYER_S"] = np.array([[[layer_fresnel_share(m, r * r, eta_of_z(z)) - smooth_share(m, eta_of_z(z))
                                     for z in z_axis(N_LAYER)] for m in layer_mu_axis()]
                                   for r in layer_rough_axis()])
    return out


def _c_float(v):
    """A float32 as a C float literal that reads back exactly (9 significant digits)."""
    text = f"{float(v):.9g}"
    return text + ("f" if any(c in text for c in ".e") else ".0f")


def _c_array(name, values):
    flat = np.asarray(values, np.float32).ravel()
    lines = []
    for start in range(0, flat.size, 8):
        lines.append("    " + ", ".join(_c_float(v) for v in flat[start:start + 8]) + ",")
    return f"__constant float {name}[{flat.size}] = {{\n" + "\n".join(lines) + "\n};\n"


def source():
    t = tables()
    head = f"""/* GENERATED by scripts/ggx_tables.py; do not edit (tests/core/test_multiscatter.py checks it is current).
 * Directional albedos of the single-scattering GGX lobes (kernels/microfacet.cl, composed in kernels/bsdf.cl)
 * for the Multiscatter GGX energy compensation: see the generator's docstring for the integrals and axes.
 * Lookups: kernels/multiscatter.cl (ggx_table_*). */
#ifndef CLRT_GGX_TABLES_CL
#define CLRT_GGX_TABLES_CL

#define GGX_TABLE_ROUGH {N_ROUGH}
#define GGX_TABLE_MU {N_MU}
#define GGX_GLASS_TABLE_ROUGH {N_GLASS_ROUGH}
#define GGX_GLASS_TABLE_MU {N_GLASS_MU}
#define GGX_GLASS_TABLE_Z {N_GLASS_Z}
#define GGX_GLASS_TABLE_Z_MAX {_c_float(GLASS_Z_MAX)}
#define GGX_TABLE_MU_LO {_c_float(MU_LO)}
#define GGX_LAYER_TABLE {N_LAYER}
#define GGX_LAYER_ROUGH_LO {_c_float(np.sqrt(MIN_ALPHA))}

"""
    # The glass tables (34 KiB) only in builds with CLRT_FEATURE_GLASS_TABLES (core/constant_tables.py: the host
    # leaves them out where a device's 64 KiB of __constant memory cannot hold them beside the others)
    glass = "\n".join(_c_array(name, t[name]) for name in
                      ("GGX_GLASS_E", "GGX_GLASS_EAVG", "GGX_GLASS_INV_E", "GGX_GLASS_INV_EAVG"))
    body = "\n".join(_c_array(name, t[name]) for name in ("GGX_E", "GGX_EAVG")) + \
        "\n#if CLRT_FEATURE_GLASS_TABLES\n" + glass + "#endif\n\n" + _c_array("GGX_LAYER_S", t["GGX_LAYER_S"])
    return head + body + "\n#endif\n"


def parse(text):
    """{name: float32 array} of a generated file's tables (for the test that the committed file is current)."""
    import re
    out = {}
    for m in re.finditer(r"__constant float (\w+)\[(\d+)\] = \{([^}]*)\};", text):
        vals = np.array([float(v.rstrip("f")) for v in m.group(3).replace("\n", " ").split(",") if v.strip()],
                        np.float32)
        assert vals.size == int(m.group(2))
        out[m.group(1)] = vals
    return out


if __name__ == "__main__":
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else OUTPUT
    path.write_text(source())
    print(f"wrote {path}")
