"""Host side of the `bsdf_probe` test kernel (tests/core/kernels/probes.cl), and a float64 numpy reference of the same
BSDF written from the formulas in kernels/bsdf.cl's header, for tests/core/test_bsdf.py."""

import numpy as np

from addon.core.materials import Closure
from tests.core.probes import probe_program


def material(base=(1.0, 1.0, 1.0), metallic=0.0, roughness=0.5, ior=1.5, level=0.5, **closure):
    """The Closure record (as a 1-element array) the probe kernel evaluates; extra keywords go to Closure."""
    c = Closure(base_color=tuple(np.broadcast_to(base, 3)), metallic=metallic, roughness=roughness, ior=ior,
                specular_ior_level=level, **closure)
    return c.record().reshape(1)


def _f4(v):
    v = np.asarray(v, np.float32).reshape(-1, 3)
    return np.concatenate([v, np.zeros((v.shape[0], 1), np.float32)], axis=1)


_programs = {}


def _program(device, defines=None):
    key = (id(device), tuple(sorted((defines or {}).items())))
    prog = _programs.get(key)
    if prog is None:
        prog = _programs[key] = probe_program(device, defines)
    return prog


def probe(device, mat, wo, wi, u, backface=False, lobes=False, defines=None, blur=0.0, cut=0):
    """(eval (N, 4): rgb f and pdf, sample (N, 4): xyz wi and pdf (0: lost), weight (N, 3)) for N rows, and with
    lobes=True the sampled lobe (N,) as a fourth item (LOBE_*, -1 when lost). backface: the ray leaves the object
    (relative IOR 1 / IOR), as shade.cl sets it up. defines: extra -D options for the program. blur, cut: Light
    Paths > Caustics' Filter Glossy alpha and the CAUSTICS_* lobes cut (kernels/bsdf.cl)."""
    kernel = device.kernels(_program(device, defines))["bsdf_probe"]
    n = max(len(wo), len(wi), len(u))
    wo, wi, u = (np.broadcast_to(np.asarray(a, np.float32), (n, 3)) for a in (wo, wi, u))
    bufs = [device.upload(mat), device.upload(_f4(wo)), device.upload(_f4(wi)), device.upload(_f4(u))]
    outs = [device.empty(n * 16) for _ in range(3)]
    local = 64
    kernel(device.queue, ((n + local - 1) // local * local,), (local,), *bufs, *outs, np.int32(n),
           np.int32(1 if backface else 0), np.float32(blur), np.int32(cut))
    res = [np.empty((n, 4), np.float32) for _ in range(3)]
    for host, buf in zip(res, outs):
        device.cl.enqueue_copy(device.queue, host, buf)
    if lobes:
        return res[0], res[1], res[2][:, :3], res[2][:, 3].astype(np.int32)
    return res[0], res[1], res[2][:, :3]


def filter_glossy_probe(device, k, min_pdf):
    """filter_glossy_blur(k, min_pdf) of kernels/bsdf.cl for an array of min_pdf values (float32)."""
    kernel = device.kernels(_program(device))["filter_glossy_probe"]
    min_pdf = np.ascontiguousarray(min_pdf, np.float32)
    n = min_pdf.size
    out = device.empty(n * 4)
    local = 64
    kernel(device.queue, ((n + local - 1) // local * local,), (local,), device.upload(min_pdf), out,
           np.float32(k), np.int32(n))
    res = np.empty(n, np.float32)
    device.cl.enqueue_copy(device.queue, res, out)
    return res


def fibonacci_sphere(n):
    """n nearly uniform unit directions over the sphere (each stands for 4 pi / n sr)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def direction(cos_theta, phi=0.0):
    s = np.sqrt(1.0 - cos_theta ** 2)
    return np.array([s * np.cos(phi), s * np.sin(phi), cos_theta])


# --- float64 reference -----------------------------------------------------------------------------------------
def fresnel_dielectric(c, eta):
    c = np.abs(c)
    g2 = eta * eta - 1.0 + c * c
    g = np.sqrt(np.maximum(g2, 0.0))
    a = (g - c) / np.maximum(g + c, 1e-300)  # g = c = 0 only where g2 <= 0, which returns 1 below
    b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
    return np.where(g2 > 0, 0.5 * a * a * (1.0 + b * b), 1.0)


# The diffuse base under a dielectric layer keeps 1 - A(cos_o), A the layer's albedo from the view direction (the
# layer's Fresnel averaged over its lobe: bsdf.cl's header). The kernel reads the average from a 16^3 table
# (kernels/ggx_tables.cl GGX_LAYER_S); the reference integrates it in float64, independently: over microfacet
# normals drawn from D cos (not the generator's visible normals), on a midpoint grid. The table's interpolation
# error in (1 - F0) S / E, against this reference at 1024^2 points (roughness 0.03-1, IOR 1.33-2): at most 0.0053
# for cos_o >= 0.05; 0.011 for cos_o in [0.02, 0.05) (a near-smooth lobe, roughness 0.05 at cos 0.02: the table
# is low there, the generator's visible-normal rule resolving a sharp lobe at grazing less well than this one),
# and 0.105 below 0.02, where the table holds its cos 0.02 entry (a view within 1.1 degrees of the horizon;
# roughness 0.2, IOR 1.33, cos 0.002). The tests allow layer_share_error(cos_o) of what the layers' k factors
# multiply.
LAYER_SHARE_ERROR = 0.008           # cos_o >= 0.05
LAYER_SHARE_ERROR_LOW = 0.015       # 0.02 <= cos_o < 0.05
LAYER_SHARE_ERROR_GRAZING = 0.12    # cos_o < 0.02


def layer_share_error(co):
    co = np.asarray(co)
    return np.where(co < 0.02, LAYER_SHARE_ERROR_GRAZING, np.where(co < 0.05, LAYER_SHARE_ERROR_LOW,
                                                                     LAYER_SHARE_ERROR))


def _share_at(co, alpha, eta, n=384):
    """S / E at one cos_o: the exact Fresnel remapped to 0..1, s = (F(wo.h) - F0) / (1 - F0), averaged over the
    single-scattering GGX reflection lobe (F = 1) with weights f cos_i."""
    u = (np.arange(n) + 0.5) / n
    uu, pp = np.meshgrid(u, u * 2 * np.pi, indexing="ij")
    tan2 = alpha * alpha * uu / (1 - uu)  # GGX's D cos_h dw_h = du dphi / 2 pi
    ch = 1 / np.sqrt(1 + tan2)
    sh = np.sqrt(np.maximum(1 - ch * ch, 0))
    h = np.stack([sh * np.cos(pp), sh * np.sin(pp), ch], -1).reshape(-1, 3)
    wo = np.array([np.sqrt(max(1 - co * co, 0)), 0.0, co])
    woh = h @ wo
    wi = 2 * woh[:, None] * h - wo
    ok = (woh > 0) & (wi[:, 2] > 0)
    g2 = 1 / (1 + _ggx_lambda(co, alpha) + _ggx_lambda(np.maximum(wi[:, 2], 1e-300), alpha))
    w = np.where(ok, g2 * woh / h[:, 2], 0.0)  # f cos_i / (D cos_h), up to the constant 1 / cos_o
    f0 = _f0(eta)
    s = np.clip((fresnel_dielectric(woh, eta) - f0) / (1 - f0), 0, 1)
    return float(np.sum(w * s) / np.sum(w))


_SHARE_CACHE = {}


def layer_fresnel_share(co, alpha, eta):
    """S / E for each cos_o of co (any shape), interpolated from 96 float64 integrals uniform in sqrt(cos_o) over
    [0.01, 1]."""
    key = (float(alpha), float(eta))
    if key not in _SHARE_CACHE:
        x = np.linspace(0.1, 1.0, 96)
        _SHARE_CACHE[key] = (x, np.array([_share_at(c * c, alpha, eta) for c in x]))
    x, v = _SHARE_CACHE[key]
    return np.interp(np.sqrt(np.clip(co, 0.01, 1.0)), x, v)


def layer_albedo(co, alpha, eta, tint=1.0):
    """The single-scattering layer's reflectance from the view direction, mix(F0 tint, 1, S / E)."""
    t0 = _f0(eta) * np.asarray(tint, np.float64)
    return t0 + (1 - t0) * layer_fresnel_share(co, alpha, eta)


def reference_eval(base, metallic, roughness, ior, level, wo, wi):
    """f(wo, wi) (N, 3) for local unit directions with wo.z > 0, in float64."""
    base = np.asarray(base, np.float64)
    alpha = max(roughness ** 2, 1e-3)
    r = (ior - 1) / (ior + 1)
    s = np.sqrt(np.clip(r * r * 2 * level, 0.0, 0.99))
    eta = (1 + s) / (1 - s)
    co, ci = wo[:, 2:3], wi[:, 2:3]
    h = wo + wi
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    woh = np.sum(wo * h, axis=1, keepdims=True)
    a2 = alpha * alpha
    d = a2 / (np.pi * (h[:, 2:3] ** 2 * (a2 - 1) + 1) ** 2)
    lam = lambda c: 0.5 * (np.sqrt(1 + a2 * (1 - c * c) / (c * c)) - 1)
    g2 = 1 / (1 + lam(co) + lam(np.maximum(ci, 1e-12)))
    fr = (1 - metallic) * (fresnel_dielectric(woh, eta) if eta > 1 else 0) \
        + metallic * (base + (1 - base) * (1 - woh) ** 5)
    spec = fr * d * g2 / (4 * co * np.maximum(ci, 1e-12))
    fd_o = layer_albedo(co, alpha, eta) if eta > 1 else 0
    diffuse = (1 - metallic) * (1 - fd_o) * base / np.pi
    return np.where(ci > 0, diffuse + spec, 0.0)


# --- float64 reference of the whole model (transmission, coat, Refraction BSDF), from kernels/bsdf.cl's header ---
def _dot(a, b):
    return np.sum(a * b, axis=1, keepdims=True)


def _ggx_d(cos_h, alpha):
    a2 = alpha * alpha
    return a2 / (np.pi * (cos_h ** 2 * (a2 - 1) + 1) ** 2)


def _ggx_lambda(c, alpha):
    c2 = np.maximum(c * c, 1e-300)
    return 0.5 * (np.sqrt(1 + alpha * alpha * np.maximum(1 - c2, 0) / c2) - 1)


def _alpha(roughness):
    return max(min(max(roughness, 0.0), 1.0) ** 2, 1e-3)


def _f0(eta):
    return ((eta - 1) / (eta + 1)) ** 2


def _tinted(c, eta, tint):
    """mix(F0 * tint, 1, s) with s the exact Fresnel's place between F0 and 1."""
    f0 = _f0(eta)
    s = np.clip((fresnel_dielectric(c, eta) - f0) / (1 - f0), 0, 1)
    return f0 * tint + (1 - f0 * tint) * s


def principled_reference(wo, wi, base=(1, 1, 1), metallic=0.0, roughness=0.5, ior=1.5, level=0.5,
                         tint=(1, 1, 1), transmission=0.0, coat=0.0, coat_roughness=0.03, coat_ior=1.5,
                         backface=False, refraction_only=False, glass_bsdf=False, slack=False, layering=None):
    """f(wo, wi) (N, 3) for local unit directions, wo.z > 0, wi anywhere on the sphere, in float64.
    glass_bsdf: Cycles' Glass BSDF (exact Fresnel, both lobes tinted by base; the other layers absent).
    slack: return (f, how much f may differ for the kernel's tabulated layer albedos), the second being
    LAYER_SHARE_ERROR times what the coat's and the layer's k factors multiply.
    layering: {"roughness": r, "coat_roughness": c}, the roughness the k factors' layer albedos use where it is
    not the lobes' (Filter Glossy blurs the lobes, not the layering: tests/core/test_caustics.py)."""
    layering = layering or {}
    base = np.asarray(base, np.float64)
    tint = np.asarray(tint, np.float64)
    wo = np.asarray(wo, np.float64)
    wi = np.asarray(wi, np.float64)
    co, ci = wo[:, 2:3], wi[:, 2:3]
    alpha = _alpha(roughness)
    eta_t = 1.0 / ior if backface else ior
    if abs(eta_t - 1) < 1e-3:
        eta_t = 1.001 if eta_t >= 1 else 1 / 1.001
    # Refraction (wi below): the generalized half vector, Walter et al.'s BTDF without radiance scaling.
    ht = -(wo + eta_t * wi)
    ht *= np.where(ht[:, 2:3] < 0, -1.0, 1.0)
    ht /= np.maximum(np.linalg.norm(ht, axis=1, keepdims=True), 1e-300)
    woh_t, wih_t = _dot(wo, ht), _dot(wi, ht)
    ok_t = (ci < 0) & (woh_t > 0) & (wih_t < 0)
    g2_t = 1 / (1 + _ggx_lambda(co, alpha) + _ggx_lambda(ci, alpha))
    btdf = _ggx_d(ht[:, 2:3], alpha) * g2_t * eta_t ** 2 * np.abs(wih_t) * woh_t \
        / (co * np.abs(ci) * (woh_t + eta_t * wih_t) ** 2)
    if refraction_only:
        no_tir = fresnel_dielectric(woh_t, eta_t) < 1
        f = np.where(ok_t & no_tir, btdf * base, 0.0)
        return (f, np.zeros_like(f)) if slack else f
    # Reflection (wi above).
    h = wo + wi
    h /= np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-300)
    woh = _dot(wo, h)
    ok_r = (ci > 0) & (woh > 0)
    cip = np.maximum(ci, 1e-300)

    def brdf(a):
        return _ggx_d(h[:, 2:3], a) / ((1 + _ggx_lambda(co, a) + _ggx_lambda(cip, a)) * 4 * co * cip)

    coat_ior = max(coat_ior, 1.0)
    has_coat = coat > 0 and coat_ior > 1
    k_coat = (1 - coat * layer_albedo(co, _alpha(layering.get("coat_roughness", coat_roughness)), coat_ior)
              if has_coat else np.ones_like(co))
    f_coat = coat * fresnel_dielectric(woh, coat_ior) * brdf(_alpha(coat_roughness)) if has_coat else 0.0
    r = (ior - 1) / (ior + 1)
    s = np.sqrt(np.clip(r * r * 2 * level, 0.0, 0.99))
    eta_layer = (1 + s) / (1 - s)
    has_layer = eta_layer > 1
    layer_f = _tinted(woh, eta_layer, tint) if has_layer else 0.0
    layer_alpha = _alpha(layering.get("roughness", roughness))
    k_layer = 1 - np.max(layer_albedo(co, layer_alpha, eta_layer, tint), axis=1, keepdims=True) if has_layer else 1.0
    metal = base + (1 - base) * np.clip(1 - woh, 0, 1) ** 5
    if glass_bsdf:
        glass_r = fresnel_dielectric(woh, eta_t) * base
        glass_t = (1 - fresnel_dielectric(woh_t, eta_t)) * base
        f = np.where(ok_r, brdf(alpha) * glass_r, 0.0) + np.where(ok_t, btdf * glass_t, 0.0)
        return (f, np.zeros_like(f)) if slack else f
    glass_r = _tinted(woh, eta_t, tint)
    glass_t = (1 - _tinted(woh_t, eta_t, tint)) * np.sqrt(base)
    m, t = metallic, transmission
    below = brdf(alpha) * (m * metal + (1 - m) * (t * glass_r + (1 - t) * layer_f))
    reflect = f_coat + k_coat * below
    diffuse = k_coat * (1 - m) * (1 - t) * k_layer * base / np.pi
    refract = k_coat * (1 - m) * t * glass_t * btdf
    f = np.where(ok_r, reflect, 0.0) + np.where(ci > 0, diffuse, 0.0) + np.where(ok_t, refract, 0.0)
    if not slack:
        return f
    under_coat = np.where(ok_r, below, 0.0) + np.where(ci > 0, diffuse / k_coat, 0.0) \
        + np.where(ok_t, refract / k_coat, 0.0)
    d_layer = k_coat * (1 - m) * (1 - t) * base / np.pi if has_layer else 0.0
    return f, layer_share_error(co) * (np.where(ci > 0, d_layer, 0.0) + (coat * under_coat if has_coat else 0.0))


def assert_near_reference(actual, ref, slack, rtol, atol):
    """|actual - ref| <= rtol |ref| + atol + slack, elementwise (slack: principled_reference's, for the kernel's
    tabulated layer albedos)."""
    bad = np.abs(actual - ref) > rtol * np.abs(ref) + atol + slack
    assert not bad.any(), (f"{np.count_nonzero(bad)} of {bad.size} beyond the tolerance; worst excess "
                           f"{np.max(np.abs(actual - ref) - rtol * np.abs(ref) - atol - slack):.3g}")
