"""The light record (gpu_types.LIGHT) that every kind fills, its flags, and the light table.

The core speaks radiometry: a point or spot light has a radiant intensity (W/sr), a sun an irradiance (W/m^2) at
normal incidence, an area light an emitted radiance (W/m^2/sr). Converting Blender's watts and strengths into
these, with Cycles' factors, is the exporter's job, not the core's. Each kind's constructor and light-tree bounds
are in its own module (point.py: point and spot lights; sun.py; area.py); kernels/lights/<kind>.cl samples and hits
it.
"""

import numpy as np

from .. import gpu_types as gt

# A kind module's GROUP (core/lights/__init__.py): the light tree holds it, or it is distant (with the world).
TREE = "tree"
DISTANT = "distant"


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


def light_table(records):
    """Stack light records into the (L,) table SceneArrays holds."""
    table = np.zeros(len(records), dtype=gt.LIGHT)
    for i, rec in enumerate(records):
        table[i] = rec
    return table
