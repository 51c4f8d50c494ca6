"""Lights, one module per kind: its record constructor and, for the kinds in the light tree, its bounds
(point.py: point and spot lights, sun.py, area.py); record.py holds the shared record, its flags and the table.
kernels/lights/<kind>.cl samples and hits each kind on the device."""

from . import area, point, sun
from .area import area_light
from .point import point_light, spot_light
from .record import light_table, soft_falloff, visible_to_camera
from .sun import sun_light

# The kinds that the light tree holds, each adding its part of the tree's bounds (core/light_sampling.py);
# suns are the distant group.
TREE_KINDS = (point, area)

__all__ = ["TREE_KINDS", "area_light", "light_table", "point_light", "soft_falloff", "spot_light", "sun_light",
           "visible_to_camera"]
