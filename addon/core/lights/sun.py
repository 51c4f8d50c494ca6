"""Sun lights (LIGHT_SUN): irradiance at normal incidence and an angular diameter. Suns are the distant group
of light sampling (core/light_sampling.py: by their irradiance, with the cone that holds them), not in the light
tree. kernels/lights/sun.cl samples and hits them."""

import numpy as np

from .record import DISTANT, _record, _unit

DEVICE_KINDS = {"LIGHT_SUN": 1}  # stored in light records: keep the number
DEVICE_SAMPLE = "sample_sun"
DEVICE_HIT = "hit_sun"
GROUP = DISTANT
SUN = DEVICE_KINDS["LIGHT_SUN"]

__all__ = ["sun_light"]


def sun_light(direction, irradiance, angle=0.0):
    """A distant light shining along `direction`; `angle` is the full angular diameter (radians), as Blender's."""
    direction = np.asarray(_unit(direction, "sun direction"), dtype=np.float64)
    towards = -direction
    rec = _record(SUN, (0.0, 0.0, 0.0), direction, irradiance)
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
