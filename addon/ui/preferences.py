"""Add-on preferences: the OpenCL devices to render on, ticked in a list of what pyopencl finds."""

import bpy
from bpy.props import BoolProperty, CollectionProperty, StringProperty

from .. import settings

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


def problem_lines(problem, width=72):
    """The message a render would report, cut into label-sized lines."""
    import textwrap
    return textwrap.wrap(problem, width)


class CLRTDeviceEntry(bpy.types.PropertyGroup):
    """One OpenCL device in the preferences' list, ticked to render on it (Cycles' Render Devices)."""
    key: StringProperty()  # DeviceInfo.key: "platform:device"
    label: StringProperty()
    kind: StringProperty()
    use: BoolProperty(name="Use", default=False, description="Render on this device; several ticked devices "
                      "share each frame's samples")


class CLRTPreferences(bpy.types.AddonPreferences):
    bl_idname = settings.ADDON_NAME

    devices: CollectionProperty(type=CLRTDeviceEntry)
    fall_back_on_memory: BoolProperty(name="Fall Back When Out of Memory", default=True,
                                      description="When a render does not fit the chosen devices' memory, render "
                                                  "on another OpenCL device that has room (GPUs first), with a "
                                                  "warning, instead of failing")

    def refresh_devices(self, devices):
        """Add the devices pyopencl finds that the list lacks; a first list ticks every GPU, else the first
        device (the default choice)."""
        first = len(self.devices) == 0
        known = {e.key for e in self.devices}
        gpus = [d for d in devices if d.kind == "GPU"]
        default = {d.key for d in (gpus or devices[:1])}
        for d in devices:
            if d.key not in known:
                entry = self.devices.add()
                entry.key, entry.label, entry.kind = d.key, d.label, d.kind
                entry.use = first and d.key in default

    def draw(self, context):
        layout = self.layout
        devices, problem = _devices()
        if problem:  # the same message a render reports, instead of a device list with nothing in it
            box = layout.box()
            for i, line in enumerate(problem_lines(problem)):
                box.label(text=line, icon='ERROR' if i == 0 else 'BLANK1')
            return
        self.refresh_devices(devices)
        present = {d.key for d in devices}
        box = layout.box()
        box.label(text="Render Devices")
        for entry in self.devices:
            if entry.key in present:
                box.prop(entry, "use", text=entry.label)
        layout.prop(self, "fall_back_on_memory")
        override = settings.device_from_argv() or __import__("os").environ.get("CLRT_DEVICE")
        if override:
            layout.label(text=f"Overridden by the command line or $CLRT_DEVICE: {override}", icon='INFO')


def register():
    bpy.utils.register_class(CLRTDeviceEntry)
    bpy.utils.register_class(CLRTPreferences)


def unregister():
    bpy.utils.unregister_class(CLRTPreferences)
    bpy.utils.unregister_class(CLRTDeviceEntry)
