"""Every exception the core raises on purpose, in one place: the Blender layer and the export catch these."""


class DeviceError(RuntimeError):
    """No usable OpenCL platform/device, or a device that failed us; the message says what to do."""


class DeviceSpecError(DeviceError):
    """A device spec ($CLRT_DEVICE, --clrt-device, a script's argument) that is not of the accepted grammar, or
    names a sub-device that does not exist; the message quotes the spec and the grammar."""


class DeviceMemoryError(DeviceError):
    """A render that cannot fit a device's memory (Device.check_memory, before anything is allocated)."""


class KernelBuildError(RuntimeError):
    """A kernel failed to compile; `log` holds the compiler's output."""

    def __init__(self, device_name, options, log):
        self.device_name, self.options, self.log = device_name, options, log
        super().__init__(f"OpenCL kernel build failed on {device_name} (options: {options}):\n{log.strip()}"
                         + build_failure_hint(log))


def build_failure_hint(log):
    """What a user can do about a build failure whose cause is known, as a sentence to append (or "")."""
    if "unknown target CPU" in log:
        # PoCL asks its LLVM for the host CPU's name; an LLVM older than the CPU answers 'generic', which its
        # own compiler then rejects (the PoCL 3.0 wheel's LLVM 14 on AMD Zen 5, for one).
        return ("\nThis PoCL's compiler does not know this CPU (its LLVM is older than the processor). Install a "
                "newer PoCL, e.g. your distribution's (apt install pocl-opencl-icd), or choose another OpenCL "
                "device in CLRT's preferences.")
    return ""


class KernelNotCached(RuntimeError):
    """A Device in cached-only mode (Device.cached_only: material previews) was asked for a program that is
    neither in memory nor in the disk cache, so it would have to compile it. `build()` compiles that program
    (and stores it in the cache), for a caller that does so where nobody waits for it."""

    def __init__(self, message, build):
        super().__init__(message)
        self.build = build


class SceneError(ValueError):
    """Scene data that cannot be rendered, with a message that says what and where."""


class RenderCancelled(Exception):
    """Raised by a progress callback to stop an export or a build; rendering stops through on_sample returning
    False."""
