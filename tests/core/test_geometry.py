"""Small geometry helpers of kernels/geometry.cl on the device against float64."""

import numpy as np

from tests.core.probes import probe_kernel


def _unit_circle(device, u):
    u = np.ascontiguousarray(u, np.float32)
    out = np.empty((len(u), 2), np.float32)
    buf = device.empty(out.nbytes)
    probe_kernel(device, "unit_circle_probe")(device.queue, (len(u),), None, device.upload(u), buf,
                                               np.int32(len(u)))
    device.cl.enqueue_copy(device.queue, out, buf)
    return out.astype(np.float64)


def test_unit_circle_is_cos_and_sin_of_the_turn(device, math_build):
    """(cos, sin) of 2 pi u for the sampled range [0, 1), the ranges the world's sampling feeds it ([-1/2, 1/2],
    [-1/4, 1/4]), the quarter-turn boundaries where the reduction switches quadrant, and large and tiny u. The
    truth is float64 cos and sin of 2 pi times u's exact fraction of a turn. Measured worst 9.1e-8 over 2^20
    uniform u, in both PoCL builds (float32 rounding of a and of the polynomials' sums; the truncation is below
    3e-9); bound 2.5e-7, the kernel's stated accuracy."""
    rng = np.random.default_rng(5)
    quarters = np.arange(-8, 9) / 8.0
    edges = np.concatenate([quarters, np.nextafter(quarters, 2.0), np.nextafter(quarters, -2.0)])
    u = np.concatenate([rng.random(1 << 18), rng.uniform(-0.5, 0.5, 1 << 16), rng.uniform(-3, 3, 1 << 16),
                        edges, [1e-30, -1e-30, 1e-8, 12345.678, -98765.4321, 2.0 ** 30 + 0.5]]).astype(np.float32)
    got = _unit_circle(device, u)
    u64 = u.astype(np.float64)
    angle = 2.0 * np.pi * (u64 - np.rint(u64))  # u's fraction of a turn is exact in float64
    err = np.abs(got - np.stack([np.cos(angle), np.sin(angle)], 1)).max(1)
    worst = int(np.argmax(err))
    assert err[worst] <= 2.5e-7, f"u = {u[worst]!r}: got {got[worst]}, error {err[worst]:.3g}"
    assert np.abs(np.hypot(got[:, 0], got[:, 1]) - 1.0).max() <= 5e-7  # a unit vector, as the samplers assume
