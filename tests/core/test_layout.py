"""kernels/types.h and core/gpu_types.py describe the same structs: ask the OpenCL compiler for every size and
field offset and compare them with the numpy dtypes."""

import numpy as np

from addon.core import gpu_types as gt
from addon.core.device import KERNEL_DIR


def probe_source():
    lines = [(KERNEL_DIR / "types.h").read_text(), "__kernel void layout_probe(__global int *out) {"]
    k = 0
    for name, dtype in gt.ALL_STRUCTS.items():
        lines.append(f"  {{ {name} s; out[{k}] = (int)sizeof({name});")
        k += 1
        for field in dtype.names:
            lines.append(f"    out[{k}] = (int)((__private char *)&s.{field} - (__private char *)&s);")
            k += 1
        lines.append("  }")
    lines.append("}")
    return "\n".join(lines), k


def test_device_structs_match_host_dtypes(device):
    cl = device.cl
    source, count = probe_source()
    prog = cl.Program(device.context, source).build()
    out = device.empty(count * 4)
    cl.Kernel(prog, "layout_probe")(device.queue, (1,), None, out)
    got = np.empty(count, np.int32)
    cl.enqueue_copy(device.queue, got, out)
    k = 0
    for name, dtype in gt.ALL_STRUCTS.items():
        assert got[k] == dtype.itemsize, f"sizeof({name}): device {got[k]}, host {dtype.itemsize}"
        k += 1
        for field in dtype.names:
            assert got[k] == dtype.fields[field][1], f"{name}.{field}: device {got[k]}, host {dtype.fields[field][1]}"
            k += 1
        assert dtype.itemsize % 16 == 0, f"{name} must be a multiple of 16 bytes for float4 alignment"


def test_device_constants_match_the_host():
    """A constant the host and the kernels both compute with (stochastic transparency's seed per sample number):
    the header's value against the host's."""
    import re
    from addon.core import integrator
    header = (KERNEL_DIR / "types.h").read_text()
    value = re.search(r"#define ALPHA_SEED_SAMPLE_STRIDE (\d+)u", header)
    assert value is not None and int(value.group(1)) == integrator.ALPHA_SEED_SAMPLE_STRIDE
