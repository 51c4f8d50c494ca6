"""Host side of the `bsdf_probe` test kernel (kernels/bsdf_probe.cl), and a float64 numpy reference of the same
BSDF written from the formulas in kernels/bsdf.cl's header, for tests/core/test_bsdf.py."""

import numpy as np

from addon.core.materials import Closure


def material(base=(1.0, 1.0, 1.0), metallic=0.0, roughness=0.5, ior=1.5, level=0.5, **closure):
    """The Closure record (as a 1-element array) the probe kernel evaluates; extra keywords go to Closure."""
    c = Closure(base_color=tuple(np.broadcast_to(base, 3)), metallic=metallic, roughness=roughness, ior=ior,
                specular_ior_level=level, **closure)
    return c.record().reshape(1)


def _f4(v):
    v = np.asarray(v, np.float32).reshape(-1, 3)
    return np.concatenate([v, np.zeros((v.shape[0], 1), np.float32)], axis=1)


_programs = {}


def probe(device, mat, wo, wi, u):
    """(eval (N, 4): rgb f and pdf, sample (N, 4): xyz wi and pdf (0: lost), weight (N, 3)) for N rows."""
    prog = _programs.get(id(device))
    if prog is None:
        prog = _programs[id(device)] = device.program({"BVH_STACK_SIZE": 8})
    kernel = device.kernels(prog)["bsdf_probe"]
    n = max(len(wo), len(wi), len(u))
    wo, wi, u = (np.broadcast_to(np.asarray(a, np.float32), (n, 3)) for a in (wo, wi, u))
    bufs = [device.upload(mat), device.upload(_f4(wo)), device.upload(_f4(wi)), device.upload(_f4(u))]
    outs = [device.empty(n * 16) for _ in range(3)]
    local = 64
    kernel(device.queue, ((n + local - 1) // local * local,), (local,), *bufs, *outs, np.int32(n))
    res = [np.empty((n, 4), np.float32) for _ in range(3)]
    for host, buf in zip(res, outs):
        device.cl.enqueue_copy(device.queue, host, buf)
    return res[0], res[1], res[2][:, :3]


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
    a = (g - c) / (g + c)
    b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
    return np.where(g2 > 0, 0.5 * a * a * (1.0 + b * b), 1.0)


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
    fd_o = fresnel_dielectric(co, eta) if eta > 1 else 0
    diffuse = (1 - metallic) * (1 - fd_o) * base / np.pi
    return np.where(ci > 0, diffuse + spec, 0.0)
