"""Add-on preferences: the OpenCL device, chosen from what pyopencl finds."""

import bpy
from bpy.props import EnumProperty

from .. import engine

_items_cache = []  # Blender needs the enum item strings to stay alive while it shows them


def device_items(self, context):
    items = [("AUTO", "Automatic", "The first GPU, else the first OpenCL device (CPU)")]
    try:
        from ..core import list_devices
        devices = list_devices()
    except Exception as exc:  # no pyopencl or a broken driver: say so in the list
        devices = []
        items.append(("NONE", f"No OpenCL: {exc}"[:120], str(exc)))
    for d in devices:
        items.append((d.key, d.label, f"OpenCL platform {d.platform_index}, device {d.device_index}: "
                      f"{d.global_memory / 2**30:.1f} GiB, {d.compute_units} compute units"))
    _items_cache[:] = items
    return _items_cache


class CLRTPreferences(bpy.types.AddonPreferences):
    bl_idname = engine.ADDON_NAME

    device: EnumProperty(name="OpenCL Device", items=device_items,
                         description="Device CLRT renders on. Overridden by $CLRT_DEVICE or by "
                                     "`blender ... -- --clrt-device <platform:device | index | name>`")

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "device")
        override = engine.device_from_argv() or __import__("os").environ.get("CLRT_DEVICE")
        if override:
            layout.label(text=f"Overridden by the command line or $CLRT_DEVICE: {override}", icon='INFO')


def register():
    bpy.utils.register_class(CLRTPreferences)


def unregister():
    bpy.utils.unregister_class(CLRTPreferences)
