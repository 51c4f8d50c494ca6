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


def test_every_header_constant_is_the_compiler_s_value(device):
    """The host reads the constants of types.h and light_kinds.h with its own parser (core/header_constants.py:
    gpu_types, svm, the integrator's alpha seed stride); the OpenCL compiler evaluates the same defines in a probe
    kernel, every integer as a long and the float3 components as floats, and each must equal the host's."""
    from addon.core.header_constants import HEADERS, header_constants
    constants = header_constants()
    ints = [k for k, v in constants.items() if type(v) is int]
    floats = [(k, i) for k, v in constants.items() if isinstance(v, tuple) for i in range(len(v))]
    assert len(ints) > 250 and ("CLRT_LUMINANCE", 0) in floats
    body = [f"  ints[{j}] = (long)({name});" for j, name in enumerate(ints)]
    body += [f"  floats[{j}] = ({name}).s{i};" for j, (name, i) in enumerate(floats)]
    source = "\n".join([*(path.read_text() for path in HEADERS),
                         "__kernel void constants_probe(__global long *ints, __global float *floats) {", *body, "}"])
    cl = device.cl
    prog = cl.Program(device.context, source).build()
    ints_buf, floats_buf = device.empty(len(ints) * 8), device.empty(len(floats) * 4)
    cl.Kernel(prog, "constants_probe")(device.queue, (1,), None, ints_buf, floats_buf)
    got_ints, got_floats = np.empty(len(ints), np.int64), np.empty(len(floats), np.float32)
    cl.enqueue_copy(device.queue, got_ints, ints_buf)
    cl.enqueue_copy(device.queue, got_floats, floats_buf)
    for name, value in zip(ints, got_ints):
        assert value == constants[name], f"{name}: device {value}, host {constants[name]}"
    for (name, i), value in zip(floats, got_floats):
        assert value == np.float32(constants[name][i]), f"{name}.s{i}: device {value}, host {constants[name][i]}"


def test_the_parser_reads_expressions_and_refuses_two_definitions():
    """What the header uses: hex with a u suffix, negative values in parentheses, names combined with |, float3;
    a function-like macro is no constant; one name defined twice with different values is an error."""
    import pytest
    from addon.core.header_constants import HeaderError, parse_defines
    text = """
    #define A 0x10u /* a flag */
    #define B (-1)
    #define C (A | 4)
    #define D(x) ((x) + 1)
    #define E (float3)(0.5f, 1.0f, 2e-1f)
    #define F 1e30f
    #define G (int)A
    """
    assert parse_defines(text) == {"A": 16, "B": -1, "C": 20, "E": (0.5, 1.0, 0.2), "F": 1e30}
    with pytest.raises(HeaderError, match="defined twice"):
        parse_defines("#define A 1\n#define A 2\n")
