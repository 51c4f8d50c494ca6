"""The penumbra of a sun with a size, rendered: an occluder's straight edge above a Lambertian floor lets each floor
point see part of the sun's disk, and each pixel must be the irradiance from that visible part, integrated in
float64 over the disk (the convention of kernels/lights.cl: a disk of radius tan(half-angle) at unit distance, of
uniform radiance). A disk sampled twice as wide doubles the penumbra's width, which this sees in every column of
it; before this test, only a 17-minute Cycles comparison's noise guard noticed (issue 32)."""

import numpy as np

from addon.core import Camera, SceneArrays, look_at, render, sun_light
from addon.core.lights import light_table
from addon.core.materials import Closure

ALBEDO = 0.5
HALF_ANGLE = np.radians(10.0)
HEIGHT = 0.5  # the occluder's height above the floor
VIEW = 0.5  # the camera sees [-VIEW / 2, VIEW / 2]^2 of the floor; the penumbra spans 2 HEIGHT tan(10 deg) = 0.18
RES = 48
SAMPLES = 256


def scene():
    """Floor z = 0 (normal +z), an occluder z = HEIGHT over x < 0 (a large quad), the sun straight down; the
    orthographic camera sits between the two, at HEIGHT / 2 looking down, so it sees the floor only."""
    floor = np.array([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]], np.float32)
    blocker = np.array([[-10, -10, HEIGHT], [0, -10, HEIGHT], [0, 10, HEIGHT], [-10, 10, HEIGHT]], np.float32)
    quads = [floor, blocker]
    tris = np.concatenate([q[[[0, 1, 2], [0, 2, 3]]] for q in quads])
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, HEIGHT / 2), (0, 0, 0), up=(0, 1, 0)),
                 ortho_scale=VIEW, clip_start=0.01, clip_end=10)
    return SceneArrays(triangles=tris, material_ids=np.array([0, 0, 1, 1], np.int32),
                       material_albedo=[[ALBEDO] * 3, [0.0] * 3], material_emission=[[0, 0, 0]] * 2,
                       closures=[[Closure(base_color=(ALBEDO,) * 3)], [Closure(base_color=(0.0,) * 3)]],
                       lights=light_table([sun_light((0, 0, -1), (3.0, 3.0, 3.0), angle=2 * HALF_ANGLE)]),
                       camera=cam)


def visible_irradiance(x, color=3.0, rings=400, sectors=720):
    """Float64 irradiance at floor point (x, y, 0) from the part of the sun's disk the occluder (x' < 0 at
    HEIGHT) leaves visible: the disk point q = (qx, qy, 1) at unit distance (radius r = tan(half-angle)) is seen
    along q / |q|, which passes the occluder's plane at x + HEIGHT qx: blocked where that is < 0. Radiance
    color / (pi r^2) per unit disk area, dA cos(n) / d^2 ... = dA / |q|^4 (midpoint rule in polar cells)."""
    r = np.tan(HALF_ANGLE)
    rho = (np.arange(rings) + 0.5) / rings * r
    phi = (np.arange(sectors) + 0.5) / sectors * 2 * np.pi
    rr, pp = np.meshgrid(rho, phi, indexing="ij")
    qx = rr * np.cos(pp)
    area = rr * (r / rings) * (2 * np.pi / sectors)
    weight = area / (1 + rr * rr) ** 2
    out = []
    for xi in np.atleast_1d(x):
        seen = xi + HEIGHT * qx >= 0
        out.append(color / (np.pi * r * r) * (weight * seen).sum())
    return np.array(out)


def test_sun_penumbra_follows_the_visible_part_of_its_disk(device):
    """Each column of the image is one distance from the edge's shadow line: its mean over the 48 rows and two
    seeds against albedo / pi x the visible irradiance (float64). Bound: 5 sigma of the column mean (sigma from
    the two seeds' difference) plus 1e-3 relative (the quadrature, 400 x 720 cells, and float32). The columns
    in full light, in the penumbra and in full shadow are all checked; the penumbra spans about 17 of the 48."""
    a, b = (render(scene(), RES, RES, SAMPLES, seed=s, max_bounces=0, filter_width=1e-4)[..., :3].mean(-1)
            for s in (1, 2))
    x = ((np.arange(RES) + 0.5) / RES - 0.5) * VIEW  # pixel centre columns (image x = world x here)
    expect = ALBEDO / np.pi * visible_irradiance(x)
    full = ALBEDO / np.pi * visible_irradiance(1.0)[0]
    penumbra = (expect > 0.02 * full) & (expect < 0.98 * full)
    assert penumbra.sum() >= 12 and (expect < 1e-9).sum() >= 5 and (expect > 0.999 * full).sum() >= 5
    mean = (a + b).mean(axis=0) / 2
    sigma = np.sqrt(((a - b) ** 2).mean(axis=0) / 4 / RES)
    bound = 5 * sigma + 1e-3 * full
    err = np.abs(mean - expect)
    print(f"penumbra: worst column {err.max():.3g} ({(err / bound).max():.2f} of its bound); full light {full:.4f}")
    assert (err <= bound).all(), np.round(np.stack([x, mean, expect, bound]), 5)
