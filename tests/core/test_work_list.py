"""kernels/work_list.cl: which list position each work item of a launch serves. Every position must be served by
exactly one work item (else a live path or a shadow ray is dropped or traced twice), and on PoCL a short list
must be spread over the launch so that every thread of the driver gets its share of it."""

import numpy as np
import pytest

from addon.core.kernel_launch import LOCAL_SIZE
from tests.core.probes import probe_kernel

GROUP_COUNTS = (1, 2, 3, 5, 64, 97, 300, 1024, 1500)


def positions(device, groups):
    cl = device.cl
    n = groups * LOCAL_SIZE
    out = np.full(n, -1, np.int32)
    buf = cl.Buffer(device.context, cl.mem_flags.WRITE_ONLY, out.nbytes)
    probe_kernel(device, "work_list_position_probe")(device.queue, (n,), (LOCAL_SIZE,), buf)
    cl.enqueue_copy(device.queue, out, buf)
    return out


@pytest.mark.parametrize("groups", GROUP_COUNTS)
def test_every_list_position_is_served_once(device, groups):
    """For launches of 1 to 1500 work groups (powers of two and not): the positions are a permutation of the
    launch's indices, and each work group serves one contiguous block of LOCAL_SIZE positions (so a GPU's
    warps stay full)."""
    out = positions(device, groups)
    np.testing.assert_array_equal(np.sort(out), np.arange(groups * LOCAL_SIZE))
    blocks = out.reshape(groups, LOCAL_SIZE)
    np.testing.assert_array_equal(blocks - blocks[:, :1], np.broadcast_to(np.arange(LOCAL_SIZE), blocks.shape))


def test_a_short_list_is_spread_over_the_launch_on_pocl(device):
    """PoCL's pthread driver deals a launch's work groups to its threads in chunks of consecutive groups (up to
    32 x threads groups each: 64 on two threads), so the groups that serve a list's first positions must not sit
    together: for the 300 groups of a 19,200-slot frame, the groups serving a list of n = 2048 positions (32
    blocks) are spread so that every run of 64 consecutive groups among the first 256 holds 8 of them, a quarter
    of the list, whatever the thread count.
    On other devices the positions are the work items' own indices (the first groups serve the list)."""
    out = positions(device, 300).reshape(300, LOCAL_SIZE)[:, 0]
    serving = np.flatnonzero(out < 2048)
    if not device.is_pocl:
        np.testing.assert_array_equal(serving, np.arange(32))
        return
    per_chunk = np.bincount(serving // 64, minlength=5)
    np.testing.assert_array_equal(per_chunk[:4], [8, 8, 8, 8])
