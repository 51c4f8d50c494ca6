"""What the overlay adds to the stock adaptor's data, bpy-free (the adaptor process and Blender both read it)."""

ENGINE = "clrt"  # the init data's render_engine (the job template's RenderEngine)
BLENDER_ENGINE = "CLRT"  # bpy's scene.render.engine (the add-on's bl_idname)
# The stock job template's GPUDevice takes Cycles' device types; CLRT picks OpenCL devices by a name that is part of
# a device's or platform's name (README: Devices). The platform names of the vendors' OpenCL drivers: "amd" alone
# would also pick PoCL's CPU device on an AMD processor ("cpu-...-AMD EPYC").
CYCLES_DEVICE_TYPES = {
    "OPTIX": "NVIDIA CUDA",
    "CUDA": "NVIDIA CUDA",
    "HIP": "AMD Accelerated Parallel Processing",
    "ONEAPI": "Intel(R) OpenCL Graphics",
    "METAL": "Apple",
}
# Where the Blender side finds the adaptor's Python packages: the Blender wrapper of a chroot or container may
# clear PYTHONPATH (scripts/provision_blender.sh does) but passes CLRT_* through.
PYTHONPATH_ENV = "CLRT_DEADLINE_PYTHONPATH"


def clrt_device_spec(gpu_device):
    """The CLRT_DEVICE for the init data's gpu_device: None (keep the worker's $CLRT_DEVICE, else CLRT's default:
    every GPU, else the first device) for "NONE" or nothing; a Cycles device type as its vendor's OpenCL platform;
    anything else is a CLRT device spec as it is ("0", "0:1,1:0", "all", "nvidia")."""
    value = (gpu_device or "").strip()
    if not value or value.upper() == "NONE":
        return None
    return CYCLES_DEVICE_TYPES.get(value.upper(), value)
