"""Point and spot lights (LIGHT_POINT, LIGHT_SPOT): radiant intensity I, with an optional radius (a sphere, or
with Soft Falloff a disk facing the shading point), a spot's cone and blend; their light-tree bounds.
kernels/lights/point.cl samples and hits them. The module-level declarations make it a kind module
(core/lights/__init__.py says what each means)."""

import numpy as np

from .record import TREE, _record, _unit, soft_falloff

DEVICE_KINDS = {"LIGHT_POINT": 0, "LIGHT_SPOT": 2}  # stored in light records: keep the numbers
DEVICE_SAMPLE = "sample_point_like"  # both kinds: a spot is a point light times its cone (point.cl)
DEVICE_HIT = "hit_point_like"
GROUP = TREE
POINT, SPOT = DEVICE_KINDS["LIGHT_POINT"], DEVICE_KINDS["LIGHT_SPOT"]

__all__ = ["point_light", "spot_light"]


def point_light(position, intensity, radius=0.0, soft=False):
    """A point light of `intensity` W/sr; with a radius > 0 a sphere of that radius, sampled within the cone it
    subtends, or with `soft` (Blender's Soft Falloff) a disk of that radius facing the shading point."""
    rec = _record(POINT, position, (0.0, 0.0, -1.0), intensity)
    rec["direction"][3] = max(float(radius), 0.0)
    return soft_falloff(rec, soft)


def spot_light(position, direction, intensity, spot_size, spot_blend=0.0, radius=0.0, soft=False):
    """A spot light: `spot_size` is the full cone angle (radians), `spot_blend` the soft-edge fraction (0..1);
    its radius as point_light's."""
    rec = _record(SPOT, position, _unit(direction, "spot direction"), intensity)
    rec["direction"][3] = max(float(radius), 0.0)
    cos_half = float(np.cos(0.5 * min(max(spot_size, 0.0), np.pi)))
    rec["color"][3] = cos_half
    rec["axis_u"][3] = (1.0 - cos_half) * float(np.clip(spot_blend, 0.0, 1.0))
    return soft_falloff(rec, soft)


def tree_bounds(lights, kind, direction, lo, hi, axis, theta_o, theta_e, energy):
    """Point and spot lights' part of the light tree's bounds (core/light_sampling.py), in place: the box grows by
    the radius; a spot's emission cone is its axis with its cone's half-angle as theta_e."""
    point_like = (kind == POINT) | (kind == SPOT)
    radius = np.where(point_like, lights["direction"][:, 3], 0.0)[:, None]
    lo -= radius
    hi += radius
    spot = kind == SPOT
    axis[spot] = direction[spot]
    theta_o[spot] = 0.0
    # A spot with a radius tests its cone along the direction to the sampled point: the cone's apex may sit
    # anywhere in the sphere, which the box (and theta_u) already covers.
    theta_e[spot] = np.arccos(np.clip(lights["color"][spot, 3], -1.0, 1.0))
