"""Every exception the core raises on purpose, in one place: the Blender layer and the export catch these."""


class DeviceError(RuntimeError):
    """No usable OpenCL platform/device, or a device that failed us; the message says what to do."""


class DeviceMemoryError(DeviceError):
    """A render that cannot fit a device's memory (Device.check_memory, before anything is allocated)."""


class KernelBuildError(RuntimeError):
    """A kernel failed to compile; `log` holds the compiler's output."""

    def __init__(self, device_name, options, log):
        self.device_name, self.options, self.log = device_name, options, log
        super().__init__(f"OpenCL kernel build failed on {device_name} (options: {options}):\n{log.strip()}")


class SceneError(ValueError):
    """Scene data that cannot be rendered, with a message that says what and where."""


class RenderCancelled(Exception):
    """Raised by a progress callback to stop an export or a build; rendering stops through on_sample returning
    False."""
