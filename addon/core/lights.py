"""Constructors for the light table (gpu_types.LIGHT records), in physical units.

The core speaks radiometry: a point or spot light has a radiant intensity (W/sr), a sun an irradiance (W/m^2) at
normal incidence, an area light an emitted radiance (W/m^2/sr). Converting Blender's watts and strengths into
these, with Cycles' factors, is the exporter's job, not the core's.
"""

import numpy as np

from . import gpu_types as gt


def _unit(v, what):
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    if not np.isfinite(n) or n == 0:
        raise ValueError(f"{what} must be a finite non-zero vector")
    return v / n


def _record(kind, position, direction, color):
    rec = np.zeros((), dtype=gt.LIGHT)
    rec["position"][:3] = position
    rec["position"][3] = gt.int_bits_as_float([kind])[0]
    rec["direction"][:3] = direction
    rec["color"][:3] = color
    return rec


def visible_to_camera(record, visible=True):
    """The light record with camera visibility set: camera rays see a light with a size (an area light, a point
    or spot light with a radius, a sun with an angle) as Cycles shows it; delta lights stay invisible."""
    rec = np.array(record, dtype=gt.LIGHT)
    bits = rec["position"][..., 3:4].view(np.int32)
    bits[...] = (bits & ~gt.LIGHT_VISIBLE_TO_CAMERA) | (gt.LIGHT_VISIBLE_TO_CAMERA if visible else 0)
    return rec


def soft_falloff(record, soft=True):
    """The point or spot light record as Blender's Soft Falloff (on by default) makes Cycles render it: its radius a
    disk facing each shading point, not a sphere (kernels/lights.cl). The same far away; near the light a disk
    gives I / (d^2 + r^2) on its axis where a sphere gives I / d^2, and lights a surface it cuts smoothly."""
    rec = np.array(record, dtype=gt.LIGHT)
    bits = rec["position"][..., 3:4].view(np.int32)
    bits[...] = (bits & ~gt.LIGHT_SOFT_FALLOFF) | (gt.LIGHT_SOFT_FALLOFF if soft else 0)
    return rec


def point_light(position, intensity, radius=0.0, soft=False):
    """A point light of `intensity` W/sr; with a radius > 0 a sphere of that radius, sampled within the cone it
    subtends, or with `soft` (Blender's Soft Falloff) a disk of that radius facing the shading point."""
    rec = _record(gt.LIGHT_POINT, position, (0.0, 0.0, -1.0), intensity)
    rec["direction"][3] = max(float(radius), 0.0)
    return soft_falloff(rec, soft)


def sun_light(direction, irradiance, angle=0.0):
    """A distant light shining along `direction`; `angle` is the full angular diameter (radians), as Blender's."""
    direction = np.asarray(_unit(direction, "sun direction"), dtype=np.float64)
    towards = -direction
    rec = _record(gt.LIGHT_SUN, (0.0, 0.0, 0.0), direction, irradiance)
    half = 0.5 * max(float(angle), 0.0)
    rec["direction"][3] = half
    # The disk the kernels sample and hit (kernels/lights.cl), set up once instead of per sample: its radius
    # tan(half angle) at unit distance and two perpendicular radii spanning it.
    radius = float(np.tan(min(half, 0.5 * np.pi - 1e-6))) if half > 0.0 else 0.0
    helper = np.array([1.0, 0.0, 0.0]) if abs(towards[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t = np.cross(towards, helper)
    t /= np.linalg.norm(t)
    rec["axis_u"][:3] = t * radius
    rec["axis_u"][3] = radius
    rec["axis_v"][:3] = np.cross(towards, t) * radius
    return rec


def spot_light(position, direction, intensity, spot_size, spot_blend=0.0, radius=0.0, soft=False):
    """A spot light: `spot_size` is the full cone angle (radians), `spot_blend` the soft-edge fraction (0..1);
    its radius as point_light's."""
    rec = _record(gt.LIGHT_SPOT, position, _unit(direction, "spot direction"), intensity)
    rec["direction"][3] = max(float(radius), 0.0)
    cos_half = float(np.cos(0.5 * min(max(spot_size, 0.0), np.pi)))
    rec["color"][3] = cos_half
    rec["axis_u"][3] = (1.0 - cos_half) * float(np.clip(spot_blend, 0.0, 1.0))
    return soft_falloff(rec, soft)


def area_light(position, direction, axis_u, size_u, size_v, radiance, shape="RECTANGLE"):
    """A one-sided area light centred at `position`, emitting along `direction`; `axis_u` orients its first side
    (made perpendicular to `direction`), `size_u` x `size_v` its full extents; shape RECTANGLE or ELLIPSE."""
    n = _unit(direction, "area light direction")
    u = np.asarray(axis_u, dtype=np.float64)
    u = _unit(u - np.dot(u, n) * n, "area light axis")
    v = np.cross(n, u)
    rec = _record(gt.LIGHT_AREA, position, n, radiance)
    rec["axis_u"][:3] = u * 0.5 * float(size_u)
    rec["axis_v"][:3] = v * 0.5 * float(size_v)
    shapes = {"RECTANGLE": gt.AREA_RECTANGLE, "ELLIPSE": gt.AREA_ELLIPSE}
    if shape not in shapes:
        raise ValueError(f"area light shape must be one of {sorted(shapes)}, not {shape!r}")
    rec["axis_v"][3] = gt.int_bits_as_float([shapes[shape]])[0]
    return rec


def light_table(records):
    """Stack light records into the (L,) table SceneArrays holds."""
    table = np.zeros(len(records), dtype=gt.LIGHT)
    for i, rec in enumerate(records):
        table[i] = rec
    return table
