"""Host side of the MWC64X generator: deterministic per-slot seeds, and a big-integer reference of the
generator that the tests compare the device against."""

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


def _hash_u32(x):
    """kernels/rng.cl's hash_u32 on uint32 values held in uint64 arrays (the "lowbias32" integer hash)."""
    m = np.uint64(_MASK)
    x = np.asarray(x, np.uint64) & m
    x ^= x >> np.uint64(16)
    x = (x * np.uint64(0x7FEB352D)) & m
    x ^= x >> np.uint64(15)
    x = (x * np.uint64(0x846CA68B)) & m
    x ^= x >> np.uint64(16)
    return x


def path_rng_state(seed, sample, pixel):
    """(N, 2) uint32: kernels/rng.cl's path_rng_state for arrays of frame pixels, the host's copy for tests."""
    u = np.uint64
    h = _hash_u32(_hash_u32(_hash_u32(u(seed & _MASK) ^ u(0x2545F491)) ^ u((sample + 0x632BE5AB) & _MASK))
                  ^ np.asarray(pixel, u))
    x = _hash_u32(h ^ u(0xA511E9B3))
    c = _hash_u32(h ^ u(0x68E31DA4))
    return np.stack([np.clip(x, u(1), u(_MASK - 1)), u(1) + c % u(MWC64X_A - 2)], axis=-1).astype(np.uint32)
