"""Area lights (LIGHT_AREA): a one-sided rectangle or ellipse of emitted radiance; their light-tree bounds.
kernels/lights/area.cl samples and hits them."""

import numpy as np

from .. import gpu_types as gt
from .record import TREE, _record, _unit

DEVICE_KINDS = {"LIGHT_AREA": 3}  # stored in light records: keep the number
DEVICE_SAMPLE = "sample_area"
DEVICE_HIT = "hit_area"
GROUP = TREE
AREA = DEVICE_KINDS["LIGHT_AREA"]

__all__ = ["area_light"]


def area_light(position, direction, axis_u, size_u, size_v, radiance, shape="RECTANGLE"):
    """A one-sided area light centred at `position`, emitting along `direction`; `axis_u` orients its first side
    (made perpendicular to `direction`), `size_u` x `size_v` its full extents; shape RECTANGLE or ELLIPSE."""
    n = _unit(direction, "area light direction")
    u = np.asarray(axis_u, dtype=np.float64)
    u = _unit(u - np.dot(u, n) * n, "area light axis")
    v = np.cross(n, u)
    rec = _record(AREA, position, n, radiance)
    rec["axis_u"][:3] = u * 0.5 * float(size_u)
    rec["axis_v"][:3] = v * 0.5 * float(size_v)
    shapes = {"RECTANGLE": gt.AREA_RECTANGLE, "ELLIPSE": gt.AREA_ELLIPSE}
    if shape not in shapes:
        raise ValueError(f"area light shape must be one of {sorted(shapes)}, not {shape!r}")
    rec["axis_v"][3] = gt.int_bits_as_float([shapes[shape]])[0]
    return rec


def tree_bounds(lights, kind, direction, lo, hi, axis, theta_o, theta_e, energy):
    """Area lights' part of the light tree's bounds (core/light_sampling.py), in place: the box of the shape's
    corners, the normal as the emission axis, and the energy luminance x area."""
    area = kind == AREA
    if area.any():
        u = lights["axis_u"][area, :3].astype(np.float64)
        v = lights["axis_v"][area, :3].astype(np.float64)
        ellipse = lights["axis_v"][area, 3].view(np.int32) == gt.AREA_ELLIPSE
        extent = np.abs(u) + np.abs(v)
        lo[area] -= extent
        hi[area] += extent
        axis[area] = direction[area]
        theta_o[area] = 0.0
        size = np.where(ellipse, np.pi, 4.0) * np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1)
        energy[area] = energy[area] * size
