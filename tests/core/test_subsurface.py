"""Subsurface scattering's random walk (kernels/subsurface.cl) against physics: energy conservation of a white
medium in a white furnace, and the total diffuse reflectance of a semi-infinite medium against an independent
float64 random walk.

Both scenes are a pure subsurface closure (Subsurface Weight 1, no specular layer: Specular IOR Level 0) in a
uniform white world of radiance 1, seen by an orthographic camera, so a pixel is the chance that a walk entering
there comes out again times its weight (the exit's Lambertian surface sees radiance 1 in every direction)."""

import numpy as np
import pytest

from addon.core import Camera, SceneArrays, look_at, render
from addon.core.materials import Closure
from addon.core.procedural import uv_sphere
from addon.core.scene import instance_table

from .test_volume import box


def furnace(closure, triangles, normals=None, instances=None, half=1.2):
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 8), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * half,
                 clip_start=0.1, clip_end=100)
    meshes = None if instances is None else [[0, len(triangles)]]
    return SceneArrays(triangles=triangles, normals=normals, meshes=meshes, instances=instances,
                       material_albedo=[[1, 1, 1]], material_emission=[[0, 0, 0]], closures=[[closure]], camera=cam,
                       world_color=np.ones(3, np.float32))


@pytest.mark.parametrize("radius", [(1.0, 1.0, 1.0), (1.0, 0.5, 0.25)], ids=["grey", "chromatic"])
def test_a_white_medium_in_a_white_furnace_conserves_energy(device, radius):
    """A sphere of base colour 1 (single-scattering albedo 0.999999) whose walk runs in an instance scaled to an
    ellipsoid (1 x 0.6 x 1, moved and turned, so the walk crosses object and world space), Random Walk with mean
    free paths of 0.32 (grey) or 0.32, 0.16 and 0.08 (chromatic; Radius x Scale / 4 pi): every walk comes out
    (the medium's absorption over a walk of n steps loses n 1e-6; a walk still inside after 256 steps is lost), so
    the pixels inside its outline average 1. Grey, each step weighs the albedo exactly: measured 0.9990 (one
    pixel of 64 at 0.937 held a walk lost to the step limit). Chromatic, the channel pick's MIS weights vary per
    sample with mean 1 (16 samples: 0.987-1.019, standard errors 0.02-0.03), rendered at 256 samples. Allowed 5
    standard errors of the pixels' mean (the pixels are independent) plus 0.5%."""
    tris, normals = uv_sphere((0, 0, 0), 1.0, 16, 32)
    turn = np.array([[0.8, -0.6, 0, 0], [0.6, 0.8, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], np.float64)
    matrix = turn @ np.diag([1.0, 0.6, 1.0, 1.0])
    matrix[:3, 3] = (0.1, -0.05, 0.0)
    closure = Closure(base_color=(1, 1, 1), specular_ior_level=0.0, roughness=0.5, subsurface_weight=1.0,
                      subsurface_radius=radius, subsurface_scale=4.0)
    scene = furnace(closure, tris, normals, instances=instance_table([0], [matrix]))
    img = render(scene, 24, 24, 16 if radius[1] == radius[0] else 256, max_bounces=4)[..., :3].astype(np.float64)
    inside = img[8:16, 8:16].reshape(-1, 3)  # well inside the ellipsoid's outline
    mean, err = inside.mean(axis=0), inside.std(axis=0) / np.sqrt(inside.shape[0])
    assert np.all(np.abs(mean - 1.0) < 5 * err + 0.005), (mean, err)


# --- the semi-infinite medium -----------------------------------------------------------------------------------
def albedo_inversion(A, g):
    """The single-scattering albedo of kernels/subsurface.cl's subsurface_albedo_inversion, in float64 (Wrenninge
    et al. 2017's fit)."""
    def poly(c):
        return sum(ci * g ** i for i, ci in enumerate(c))
    a1 = poly([1.8260523782, -1.28451056436, -1.79904629312, 9.19393289202, -22.8215585862, 32.0234874259,
               -23.6264803333, 7.21067002658])
    b1 = 4.98511194385 + 0.127355959438 * np.exp(poly([0, 31.1491581433, -201.847017512, 841.576016723,
                                                       -2018.09288505, 2731.71560286, -1935.41424244,
                                                       559.009054474]))
    c1 = poly([1.09686102424, -0.394704063468, 1.05258115941, -8.83963712726, 28.8643230661, -46.8802913581,
               38.5402837518, -12.7181042538])
    a2 = poly([0.496310210422, 0.360146581622, -2.15139309747, 17.8896899217, -55.2984010333, 82.065982243,
               -58.5106008578, 15.8478295021])
    b2 = 4.23190299701 + 0.00310603949088 * np.exp(poly([0, 76.7316253952, -594.356773233, 2448.8834203,
                                                         -5576.68528998, 7116.60171912, -4763.54467887,
                                                         1303.5318055]))
    c2 = poly([2.40602999408, -2.51814844609, 9.18494908356, -79.2191708682, 259.082868209, -403.613804597,
               302.85712436, -87.4370473567])
    blend = A ** 0.25
    return np.clip((1 - blend) * a1 * np.arctan(b1 * A) ** c1 + blend * a2 * np.arctan(b2 * A) ** c2, 0, 0.999999)


def reference_reflectance(A, g, alpha_ggx, ior, n=30_000, steps=256, seed=7):
    """float64 Monte Carlo of one channel: a walk entering the half-space z < 0 at normal incidence through a GGX
    microfacet (alpha_ggx, sampled by its visible normals: at normal incidence D(h) cos) refracted at `ior`, in a
    medium of mean free path 1 (distances scale out of a half-space) with the single-scattering albedo of the fit
    (raised to 0.2 with the weight scaled, as the kernel), Henyey-Greenstein g for 9 scatterings and the similar
    isotropic medium (sigma_s (1 - g)) after, at most `steps` steps. Returns the mean weight of the walks that come
    out and its standard error."""
    rng = np.random.default_rng(seed)
    alpha = albedo_inversion(A, g)
    weight = np.full(n, 1.0 if alpha >= 0.2 else alpha / 0.2)
    alpha = max(alpha, 0.2)
    sigma_t = 1.0 / (1.0 - g)
    # entry: microfacet normal from D(h) cos(h), refraction of the view (0, 0, 1) about it
    u1, u2 = rng.random(n), rng.random(n)
    cos2 = (1 - u1) / (1 + (alpha_ggx ** 2 - 1) * u1)
    ch, sh = np.sqrt(cos2), np.sqrt(1 - cos2)
    h = np.stack([sh * np.cos(2 * np.pi * u2), sh * np.sin(2 * np.pi * u2), ch], axis=1)
    wo = np.array([0.0, 0.0, 1.0])
    eta = 1.0 / ior
    cos_h = h @ wo
    cos_t = np.sqrt(1 - eta ** 2 * (1 - cos_h ** 2))
    d = -eta * wo + (eta * cos_h - cos_t)[:, None] * h
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    z = np.zeros(n)
    alive = d[:, 2] < 0
    out = np.zeros(n)
    for step in range(steps):
        s_t, s_s, gg = (sigma_t, sigma_t * alpha, g) if step <= 9 else \
            (sigma_t - sigma_t * alpha * g, sigma_t * alpha * (1 - g), 0.0)
        if step > 0:  # Henyey-Greenstein about the current direction
            k = np.flatnonzero(alive)
            ua, ub = rng.random(k.size), rng.random(k.size)
            if abs(gg) < 1e-3:
                cos_s = 1 - 2 * ua
            else:
                q = (1 - gg * gg) / (1 - gg + 2 * gg * ua)
                cos_s = np.clip((1 + gg * gg - q * q) / (2 * gg), -1, 1)
            sin_s = np.sqrt(np.maximum(1 - cos_s ** 2, 0))
            dk = d[k]
            a = np.where(np.abs(dk[:, 2:3]) < 0.9, [[0, 0, 1.0]], [[1.0, 0, 0]])
            t1 = np.cross(dk, a)
            t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
            t2 = np.cross(dk, t1)
            phi = 2 * np.pi * ub
            d[k] = (t1 * (sin_s * np.cos(phi))[:, None] + t2 * (sin_s * np.sin(phi))[:, None]
                    + dk * cos_s[:, None])
        k = np.flatnonzero(alive)
        t = -np.log(1 - rng.random(k.size)) / s_t
        exit_t = np.where(d[k, 2] > 0, -z[k] / np.where(d[k, 2] > 0, d[k, 2], 1), np.inf)
        leaves = t >= exit_t
        out[k[leaves]] = weight[k[leaves]]
        alive[k[leaves]] = False
        stay = k[~leaves]
        z[stay] += t[~leaves] * d[stay, 2]
        weight[stay] *= s_s / s_t
        if not alive.any():
            break
    return out.mean(), out.std() / np.sqrt(n)


# (base colour, anisotropy, roughness, IOR): Random Walk's refracting entry
SLAB_CASES = [((0.8, 0.5, 0.2), 0.0, 0.5, 1.5), ((0.9, 0.6, 0.3), 0.7, 0.3, 1.33)]


@pytest.mark.parametrize("base, g, roughness, ior", SLAB_CASES, ids=["isotropic", "anisotropic g0.7"])
def test_a_semi_infinite_medium_reflects_what_a_float64_walk_does(device, base, g, roughness, ior):
    """The top of a box 100 x 100 x 10 whose mean free paths (0.016-0.04) make it a half-space, seen from
    straight above (Random Walk: entry at normal incidence through GGX of the closure's roughness, each channel's
    own mean free path): the image's mean per channel against reference_reflectance (3e4 walks, standard error
    about 2e-3) for the same medium, within 5 of both standard errors (CLRT's from its pixels, which are
    independent: 2-6e-3 at 24 x 24 pixels x 32 samples) plus 0.5%. Measured: differences at most 0.0058 (R,
    anisotropic: 0.8963 against 0.9021, one CLRT standard error), 0.0034 in the isotropic case. The reference without
    the similarity step reflects 0.815 in R for the anisotropic case instead of 0.902: a walk that kept g past 9
    steps would fail."""
    radius = np.array([1.0, 0.7, 0.4])
    closure = Closure(base_color=base, specular_ior_level=0.0, roughness=roughness, ior=ior,
                      subsurface_weight=1.0, subsurface_radius=tuple(radius), subsurface_scale=0.5,
                      subsurface_anisotropy=g, subsurface_method="random_walk")
    scene = furnace(closure, box((-50, -50, -10), (50, 50, 0)), half=0.5)
    img = render(scene, 24, 24, 32, max_bounces=2)[..., :3].astype(np.float64).reshape(-1, 3)
    mean, clrt_err = img.mean(axis=0), img.std(axis=0) / np.sqrt(img.shape[0])
    for ch in range(3):
        expect, err = reference_reflectance(base[ch], g, roughness ** 2, ior)
        bound = 5 * np.hypot(err, clrt_err[ch]) + 0.005 * expect
        assert abs(mean[ch] - expect) < bound, (ch, mean[ch], expect, bound)
