"""Blender lights -> the core's light table, in Cycles' units.

Cycles' conventions (measured against Cycles in tests/blender/test_lights.py):
- point and spot: power P watts -> radiant intensity P / (4 pi) W/sr (a spot is a point light masked by its cone,
  not brighter for a narrower cone); radius = shadow_soft_size, a disk facing the shading point with Soft Falloff
  (the default), else a sphere; with "normalize" off (Blender 4.x) the power is
  no longer divided by the sphere's area 4 pi r^2, so the intensity grows with it: P / (4 pi) * 4 pi r^2;
- sun: strength is the irradiance in W/m^2; angle is the full angular diameter;
- area: power P -> one-sided radiance P / (pi A) (A including object scale) when "normalize" is on (default),
  else radiance P / pi; emits along the object's -Z.
Every value is multiplied by the light colour, and by the emission of the light's node tree where it has one
(export/light_nodes.py: Cycles multiplies colour x power by the tree's Emission, Color x Strength, for every
type alike). A tree that emits nothing leaves the light out, as Cycles does.
"""

import math

import numpy as np

from ..core import lights as L
from .light_nodes import emission_factor


def _axes(matrix):
    m = np.asarray(matrix, np.float64)
    return m[:3, 3], m[:3, 0], m[:3, 1], m[:3, 2]


def light_record(light, matrix, warn, device=None, factors=None):
    """The core record of one light datablock under its object's world matrix, or None to skip it. `device`
    runs the light's node tree (light_nodes.emission_factor); `factors`, a dict kept for one export, holds each
    light datablock's factor, so that instances of one light compile its tree once."""
    position, x_axis, y_axis, z_axis = _axes(matrix)
    color = np.asarray(light.color[:3], np.float64)
    key = light.as_pointer()
    if factors is not None and key in factors:
        factor = factors[key]
    else:
        factor = emission_factor(light, warn, device)
        if factors is not None:
            factors[key] = factor
    if factor is not None:
        if not factor.any():
            return None
        color = color * factor
    power = float(light.energy)
    if light.type in {"POINT", "SPOT"}:
        intensity = color * power / (4.0 * math.pi)
        radius = float(light.shadow_soft_size)
        if radius > 0 and not getattr(light, "normalize", True):
            intensity = intensity * (4.0 * math.pi * radius * radius)
        soft = bool(getattr(light, "use_soft_falloff", True))  # Cycles: a sphere only with Soft Falloff off
        if light.type == "POINT":
            return L.point_light(position, intensity, radius, soft)
        if np.linalg.norm(z_axis) == 0:
            return None
        return L.spot_light(position, -z_axis, intensity, float(light.spot_size), float(light.spot_blend), radius,
                            soft)
    if light.type == "SUN":
        if np.linalg.norm(z_axis) == 0:
            return None
        return L.sun_light(-z_axis, color * float(light.energy), float(light.angle))
    if light.type == "AREA":
        shape = light.shape
        size_x = float(light.size)
        size_y = float(light.size_y) if shape in {"RECTANGLE", "ELLIPSE"} else size_x
        size_u, size_v = size_x * np.linalg.norm(x_axis), size_y * np.linalg.norm(y_axis)
        round_shape = shape in {"DISK", "ELLIPSE"}
        area = size_u * size_v * (math.pi / 4.0 if round_shape else 1.0)
        if area <= 0 or np.linalg.norm(z_axis) == 0:
            return None
        normalize = getattr(light, "normalize", True)
        radiance = color * power / (math.pi * (area if normalize else 1.0))
        spread = getattr(light, "spread", math.pi)
        if spread < math.pi - 1e-4:
            warn(f"Area light {light.name!r}: spread below 180 degrees is not supported yet; rendered as 180")
        return L.area_light(position, -z_axis, x_axis, size_u, size_v, radiance,
                            "ELLIPSE" if round_shape else "RECTANGLE")
    warn(f"Light {light.name!r} of type {light.type} is not supported; skipped")
    return None
