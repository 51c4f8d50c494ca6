"""kernels/pocl_builtins.cl: on PoCL, CLRT routes fmax, fmin, clamp, dot, cross and normalize to inline definitions
that must give PoCL's own builtins' results bit for bit (so that rendering on PoCL is as fast as it can be without
changing an image). Each is compared with the builtin it replaces, called by PoCL's own name for it (its headers
rename fmax to _cl_fmax, and so on), on ordinary, huge, tiny, signed-zero, infinite and NaN inputs."""

import numpy as np
import pytest

from addon.core.device import STRICT_MATH_ENV
from tests.core.probes import PROBES

# Each replaced builtin, with its arguments' types; the probe writes (builtin, replacement) pairs.
CASES = [
    ("fmax", "float", "float"), ("fmax", "float3", "float3"), ("fmax", "float3", "float"),
    ("fmin", "float", "float"), ("fmin", "float4", "float4"), ("fmin", "float2", "float"),
    ("dot", "float3", "float3"), ("dot", "float2", "float2"), ("dot", "float4", "float4"),
    ("cross", "float3", "float3"), ("normalize", "float3", None), ("normalize", "float2", None),
    ("clamp", "float", "float"), ("clamp", "float3", "float"),
    ("sqrt", "float", None), ("sqrt", "float3", None), ("sqrt", "float4", None),
    ("rint", "float", None), ("rint", "float3", None), ("rsqrt", "float", None),
]


def _probe_source():
    """One kernel per case: out[i] = (builtin(a, b), clrt_builtin(a, b)) as float4s."""
    lines = []
    for n, (name, ta, tb) in enumerate(CASES):
        a = f"({ta})(" + ", ".join(f"a[i].s{k}" for k in range(int(ta[5:] or 1))) + ")"
        b = None if tb is None else f"({tb})(" + ", ".join(f"b[i].s{k}" for k in range(int(tb[5:] or 1))) + ")"
        if name == "clamp":
            lo, hi = ("b[i].x", "b[i].x + fabs(b[i].y)") if tb == "float" else (None, None)
            args = f"{a}, {lo}, {hi}"
        else:
            args = a if b is None else f"{a}, {b}"
        width = 1 if name == "dot" else int(ta[5:] or 1)
        pad = "" if width == 4 else ", " + ", ".join(["0.0f"] * (4 - width))
        lines.append(f"""
__kernel void probe_builtin_{n}(__global const float4 *a, __global const float4 *b, __global float4 *out, int n)
{{
    int i = get_global_id(0);
    if (i >= n) return;
    out[2 * i] = (float4)(_cl_{name}({args}){pad});
    out[2 * i + 1] = (float4)(clrt_{name}({args}){pad});
}}""")
    return "\n".join(lines)


def _inputs(n, seed):
    """(a, b): float4 rows over 40 decades; in the first half, each component is one of the special values with
    probability 0.3; some rows with b = a (fmax and fmin then return b) and b = -a."""
    rng = np.random.default_rng(seed)
    a = (rng.normal(size=(n, 4)) * 10.0 ** rng.uniform(-20, 20, (n, 1))).astype(np.float32)
    b = (rng.normal(size=(n, 4)) * 10.0 ** rng.uniform(-20, 20, (n, 1))).astype(np.float32)
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 1e-45, -1e-38, 3e38], np.float32)
    half = n // 2
    for x in (a, b):
        x[:half] = np.where(rng.random((half, 4)) < 0.3, rng.choice(special, (half, 4)), x[:half])
    b[half:half + 200] = a[half:half + 200]
    b[half + 200:half + 400] = -a[half + 200:half + 400]
    return a, b


@pytest.mark.parametrize("case", range(len(CASES)), ids=["{}({},{})".format(*c) for c in CASES])
def test_inline_builtin_matches_pocl_bit_for_bit(device, case, monkeypatch):
    """Under strict math (CLRT_STRICT_MATH=1: what the inline definitions are written against). The default PoCL
    build adds -cl-unsafe-math-optimizations (core/device.py), under which the compiler may approximate the inline
    1/sqrt of normalize or reassociate a dot, as Cycles' -ffast-math kernels do; the images' agreement with
    Cycles and the analytic tests check that build."""
    if not device.is_pocl:
        pytest.skip("the inline builtins are compiled on PoCL only")
    monkeypatch.setenv(STRICT_MATH_ENV, "1")
    program = device.program({"BVH_STACK_SIZE": 8, "TLAS_STACK_SIZE": 8},
                             extra_source=PROBES + _probe_source())
    kernel = device.kernels(program)[f"probe_builtin_{case}"]
    n = 1 << 15
    a, b = _inputs(n, case)
    out = np.empty((n, 2, 4), np.float32)
    a_buf, b_buf, out_buf = device.upload(a), device.upload(b), device.empty(out.nbytes)
    kernel(device.queue, (n,), None, a_buf, b_buf, out_buf, np.int32(n))
    device.cl.enqueue_copy(device.queue, out, out_buf)
    builtin, ours = out[:, 0].view(np.uint32), out[:, 1].view(np.uint32)
    # NaN payloads may differ; any NaN matches any NaN, every other value bit for bit (so +0 is not -0).
    both_nan = np.isnan(out[:, 0]) & np.isnan(out[:, 1])
    differ = (builtin != ours) & ~both_nan
    assert not differ.any(), (f"{CASES[case]}: {int(differ.sum())} of {differ.size} components differ, e.g. "
                              f"builtin {out[:, 0][differ][:4]} inline {out[:, 1][differ][:4]}")
