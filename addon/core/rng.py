"""Host side of the MWC64X generator: deterministic per-slot seeds, the sampler's per-slot states, and a
big-integer reference of the generator that the tests compare the device against."""

import numpy as np

MWC64X_A = 4294883355
_MASK = 0xFFFFFFFF


def seed_states(count, seed):
    """(count, 2) uint32 MWC64X states (x, c) for `count` path slots, a pure function of `seed`.

    Valid states avoid the two fixed points of the recurrence, (0, 0) and (2^32 - 1, A - 1); drawing x in
    [1, 2^32 - 1) and c in [1, A - 1) does that.
    """
    rng = np.random.Generator(np.random.PCG64(np.uint64(seed) if np.ndim(seed) == 0 else seed))
    states = np.empty((count, 2), np.uint32)
    states[:, 0] = rng.integers(1, _MASK, size=count, dtype=np.uint64)
    states[:, 1] = rng.integers(1, MWC64X_A - 1, size=count, dtype=np.uint64)
    return states


def mwc64x_reference(x, c, steps):
    """The generator's outputs for `steps` steps from state (x, c), with Python integers: the state is the
    number x + c * 2^32 and one step replaces it by A * x + c."""
    out = []
    for _ in range(steps):
        out.append((x ^ c) & _MASK)
        value = MWC64X_A * x + c
        x, c = value & _MASK, value >> 32
    return out
