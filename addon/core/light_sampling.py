"""The distribution next-event estimation draws lights from: every analytic light, every emissive triangle and the
world, each picked with probability proportional to an estimate of the power it sends into the scene.

Power estimates (luminance-weighted, only their ratios matter): point and spot 4 pi I; area pi L A (one-sided);
emissive triangle 2 pi L A (two-sided); sun E pi R^2 and world 4 pi^2 R^2 L for the scene's bounding sphere of
radius R, the flux they send through it (L: an environment map's solid-angle mean luminance x its strength).
"""

import numpy as np

from . import gpu_types as gt
from .environment import mean_color


def _luminance(rgb):
    return np.maximum(np.asarray(rgb, np.float64) @ gt.LUMINANCE, 0.0)


def analytic_light_power(lights, scene_radius):
    kind = (lights["position"][:, 3].view(np.int32) & gt.LIGHT_TYPE_MASK) if len(lights) else np.zeros(0, np.int32)
    lum = _luminance(lights["color"][:, :3]) if len(lights) else np.zeros(0)
    power = np.zeros(len(lights))
    point_like = (kind == gt.LIGHT_POINT) | (kind == gt.LIGHT_SPOT)
    power[point_like] = 4 * np.pi * lum[point_like]
    sun = kind == gt.LIGHT_SUN
    power[sun] = np.pi * scene_radius ** 2 * lum[sun]
    area = kind == gt.LIGHT_AREA
    if area.any():
        u = np.linalg.norm(lights["axis_u"][area, :3], axis=1)
        v = np.linalg.norm(lights["axis_v"][area, :3], axis=1)
        ellipse = lights["axis_v"][area, 3].view(np.int32) == gt.AREA_ELLIPSE
        power[area] = np.pi * lum[area] * np.where(ellipse, np.pi * u * v, 4 * u * v)
    return power


def build_emitters(scene):
    """(emitters (K,) gpu_types.EMITTER, per-triangle pick probability (N,), world pick probability)."""
    tris = scene.triangles
    n = tris.shape[0]
    lo = tris.reshape(-1, 3).min(axis=0) if n else np.zeros(3)
    hi = tris.reshape(-1, 3).max(axis=0) if n else np.zeros(3)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)

    light_power = analytic_light_power(scene.lights, radius)
    emission = scene.material_emission[scene.material_ids] if n else np.zeros((0, 3))
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1) if n else \
        np.zeros(0)
    tri_power = 2 * np.pi * _luminance(emission) * area
    emissive = np.flatnonzero(tri_power > 0)
    world_radiance = np.asarray(scene.world_color, np.float64)
    if scene.world_texture >= 0:  # an environment map: its solid-angle mean radiance x the multiplier
        world_radiance = world_radiance * mean_color(scene.textures[scene.world_texture])
    world_power = 4 * np.pi ** 2 * radius ** 2 * float(_luminance(world_radiance))

    power = np.concatenate([light_power, tri_power[emissive], [world_power] if world_power > 0 else []])
    k = power.size
    emitters = np.zeros(k, gt.EMITTER)
    tri_pick = np.zeros(n, np.float32)
    if k == 0:
        return emitters, tri_pick, 0.0
    total = power.sum()
    # A light whose estimate is 0 (black, or zero-sized) can still be picked rarely, never with probability 0
    # where it does emit, so sampling stays unbiased.
    prob = power / total if total > 0 else np.full(k, 1.0 / k)
    nl, ne = len(light_power), emissive.size
    kind = np.concatenate([np.full(nl, gt.EMITTER_LIGHT), np.full(ne, gt.EMITTER_TRIANGLE),
                           np.full(k - nl - ne, gt.EMITTER_WORLD)]).astype(np.int32)
    index = np.concatenate([np.arange(nl), emissive, np.zeros(k - nl - ne, np.int64)]).astype(np.int32)
    raw = emitters.view(np.float32).reshape(k, 12)
    raw.view(np.int32)[:, 3] = kind
    raw.view(np.int32)[:, 7] = index
    raw[:, 11] = prob
    if ne:
        t = tris[emissive]
        raw[nl:nl + ne, 0:3] = t[:, 0]
        raw[nl:nl + ne, 4:7] = t[:, 1] - t[:, 0]
        raw[nl:nl + ne, 8:11] = t[:, 2] - t[:, 0]
        tri_pick[emissive] = prob[nl:nl + ne]
    world_pick = float(prob[-1]) if k > nl + ne else 0.0
    return emitters, tri_pick, world_pick


def cumulative(emitters):
    """The CDF (K + 1 floats, last exactly 1) the kernel searches to pick an emitter."""
    prob = emitters["e2"][:, 3].astype(np.float64)
    cdf = np.concatenate([[0.0], np.cumsum(prob)])
    if cdf[-1] > 0:
        cdf /= cdf[-1]
    cdf[-1] = 1.0
    return cdf.astype(np.float32)
