"""MWC64X on the device against a big-integer reference of the recurrence, and the host's seeding."""

import numpy as np

from addon.core.rng import MWC64X_A, mwc64x_reference, seed_states
from tests.core.probes import probe_program


def run_device_sequence(device, states, steps):
    cl = device.cl
    prog = probe_program(device, {"BVH_STACK_SIZE": 2})
    buf = device.upload(states, writable=True)
    out = device.empty(states.shape[0] * steps * 4)
    device.kernels(prog)["rng_sequence"](device.queue, (states.shape[0],), None, buf, out, np.int32(steps),
                                         np.int32(states.shape[0]))
    result = np.empty((states.shape[0], steps), np.uint32)
    cl.enqueue_copy(device.queue, result, out)
    return result


def test_device_generator_matches_big_integer_reference(device):
    states = seed_states(8, seed=1234)
    # Include the extreme valid states: carries at their largest, x at its largest.
    states[0] = (0xFFFFFFFE, MWC64X_A - 2)
    states[1] = (1, 1)
    steps = 4096
    got = run_device_sequence(device, states, steps)
    for i, (x, c) in enumerate(states.tolist()):
        assert got[i].tolist() == mwc64x_reference(x, c, steps), f"stream {i} diverges"


def test_seeding_is_deterministic_and_valid():
    a, b = seed_states(10000, 7), seed_states(10000, 7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, seed_states(10000, 8))
    x, c = a[:, 0].astype(np.uint64), a[:, 1].astype(np.uint64)
    assert ((x > 0) & (x < 0xFFFFFFFF)).all() and ((c > 0) & (c < MWC64X_A - 1)).all()
    # Distinct slots get distinct states (a repeat would make two pixels render the same noise).
    assert np.unique(a.view(np.uint64)).size == a.shape[0]


def test_uniform_floats_are_uniform(device):
    """The kernel's rng_uniform takes the top 24 bits: check those bits' histogram over many outputs."""
    got = run_device_sequence(device, seed_states(256, 3), 1024).ravel()
    u = (got >> 8).astype(np.float64) / 2 ** 24
    hist, _ = np.histogram(u, bins=32, range=(0, 1))
    expected = u.size / 32
    chi2 = float(((hist - expected) ** 2 / expected).sum())
    assert chi2 < 70, chi2  # 31 degrees of freedom: p(chi2 > 70) < 1e-4
