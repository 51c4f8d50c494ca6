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


def device_path_states(device, seed, sample, pixels):
    pixels = np.asarray(pixels, np.uint32)
    out = device.empty(pixels.size * 8)
    kernel = device.kernels(probe_program(device, {"BVH_STACK_SIZE": 2}))["rng_path_states"]
    kernel(device.queue, (pixels.size,), None, np.uint32(seed), np.uint32(sample), device.upload(pixels), out,
           np.int32(pixels.size))
    got = np.empty((pixels.size, 2), np.uint32)
    device.cl.enqueue_copy(device.queue, got, out)
    return got


def test_path_states_are_valid_distinct_and_decorrelated(device):
    """Each path's state is a pure function of (seed, sample, frame pixel): the device agrees with the host's
    copy bit for bit, every state avoids the recurrence's fixed points, 64 samples x 4096 neighbouring pixels
    give distinct states, and the first uniform of a path is uncorrelated with its neighbour pixel's and with
    the next sample's (|r| < 4 / sqrt(N): about 4 sigma of a sample correlation under independence)."""
    from addon.core.rng import path_rng_state
    pixels = np.arange(4096)
    states = np.stack([device_path_states(device, 9, s, pixels) for s in range(64)])
    assert np.array_equal(states[5], path_rng_state(9, 5, pixels))
    assert np.array_equal(device_path_states(device, 0xFFFFFFFF, 7, pixels), path_rng_state(0xFFFFFFFF, 7, pixels))
    x, c = states[..., 0].astype(np.uint64), states[..., 1].astype(np.uint64)
    assert ((x > 0) & (x < 0xFFFFFFFF)).all() and ((c > 0) & (c < MWC64X_A - 1)).all()
    assert np.unique(states.reshape(-1, 2).view(np.uint64)).size == 64 * 4096
    assert not np.array_equal(device_path_states(device, 10, 0, pixels), states[0])  # the seed matters
    first = ((x ^ c) >> 8).astype(np.float64) / 2 ** 24  # rng_uniform's first value of each path
    bound = 4 / np.sqrt(first[:, :-1].size)
    assert abs(np.corrcoef(first[:, :-1].ravel(), first[:, 1:].ravel())[0, 1]) < bound  # neighbour pixels
    assert abs(np.corrcoef(first[:-1].ravel(), first[1:].ravel())[0, 1]) < bound  # consecutive samples
    hist, _ = np.histogram(first, bins=32, range=(0, 1))
    expected = first.size / 32
    assert float(((hist - expected) ** 2 / expected).sum()) < 70  # chi-square, 31 dof: p < 1e-4 to fail
