"""Add-on preferences: the OpenCL device, chosen from what pyopencl finds."""

import bpy
from bpy.props import BoolProperty, EnumProperty

from .. import engine

_items_cache = []  # Blender needs the enum item strings to stay alive while it shows them


def _devices():
    """(devices, problem): what pyopencl finds, and why nothing can render (None when a device exists)."""
    from ..core.device import list_devices, no_device_message
    try:
        devices = list_devices()
    except Exception:  # no pyopencl or a broken driver: no_device_message says which
        devices = []
    try:
        return devices, no_device_message(devices)
    except Exception as exc:  # a driver that fails even to list its platforms
        return devices, f"OpenCL is not usable: {exc}"


def device_items(self, context):
    items = [("AUTO", "Automatic", "The first GPU, else the first OpenCL device (CPU)")]
    devices, problem = _devices()
    if problem:
        items[0] = ("AUTO", "No OpenCL device", problem)
    for d in devices:
        items.append((d.key, d.label, f"OpenCL platform {d.platform_index}, device {d.device_index}: "
                      f"{d.global_memory / 2**30:.1f} GiB, {d.compute_units} compute units"))
    _items_cache[:] = items
    return _items_cache


def problem_lines(problem, width=72):
    """The message a render would report, cut into label-sized lines."""
    import textwrap
    return textwrap.wrap(problem, width)


class CLRTPreferences(bpy.types.AddonPreferences):
    bl_idname = engine.ADDON_NAME

    device: EnumProperty(name="OpenCL Device", items=device_items,
                         description="Device CLRT renders on. Overridden by $CLRT_DEVICE or by "
                                     "`blender ... -- --clrt-device <platform:device | index | name>`")
    fall_back_on_memory: BoolProperty(name="Fall Back When Out of Memory", default=True,
                                      description="When a render does not fit the chosen device's memory, render "
                                                  "on another OpenCL device that has room (GPUs first), with a "
                                                  "warning, instead of failing")

    def draw(self, context):
        layout = self.layout
        _, problem = _devices()
        if problem:  # the same message a render reports, instead of a device list with nothing in it
            box = layout.box()
            for i, line in enumerate(problem_lines(problem)):
                box.label(text=line, icon='ERROR' if i == 0 else 'BLANK1')
            return
        layout.prop(self, "device")
        layout.prop(self, "fall_back_on_memory")
        override = engine.device_from_argv() or __import__("os").environ.get("CLRT_DEVICE")
        if override:
            layout.label(text=f"Overridden by the command line or $CLRT_DEVICE: {override}", icon='INFO')


def register():
    bpy.utils.register_class(CLRTPreferences)


def unregister():
    bpy.utils.unregister_class(CLRTPreferences)
