"""How many work items the integrator's per-bounce launches get.

The work lists (kernels/work_list.cl) keep their lengths on the device, so by default every launch after the
camera rays covers all path slots and the host never waits inside a sample: right for a GPU, where the idle
lanes form whole warps that exit at once and a wait would leave the device idle.

A CPU device pays for the idle lanes: PoCL runs every work group of a launch, so a bounce where 300 of 19,200
paths are still alive (an open scene under a sky, from the third bounce on) cost about as much overhead as a
full one. There the host reads the live list's length after each gather and launches only what the list holds
(one wait per bounce, during which the device traces that bounce's shadow rays: their launch is sized by the
paths shaded and queued before the wait); a chunk whose paths have all ended skips its remaining bounces.
Measured in docs/benchmarks.md (2026-12-25).

Either way the image is the same: a work item finds its path's slot in the list, and everything a path
computes is indexed by its slot, not by the work item. $CLRT_LAUNCH_SIZES=slots|lists forces either mode (A/B)."""

import os

import numpy as np

LAUNCH_SIZES_ENV = "CLRT_LAUNCH_SIZES"


def exact_launch_sizes(device):
    """True where launches get the lists' lengths: CPU devices, unless $CLRT_LAUNCH_SIZES says otherwise."""
    mode = os.environ.get(LAUNCH_SIZES_ENV, "")
    if mode in ("slots", "lists"):
        return mode == "lists"
    return device.info.kind == "CPU"


class LaunchSizes:
    """The launch sizes of one chunk's bounces. `listed(k)` after each gather into live list k reads that list's
    length (when exact), and `live()` waits for it: the next closest-hit and shade launches' size. The shadow
    launch of a bounce needs no wait: its list holds at most one entry per path that bounce shaded, so it gets
    that bounce's live size, and runs while the host waits for the next bounce's."""

    def __init__(self, device, live_counts, slots, exact, listed):
        self._device, self._slots, self.exact = device, int(slots), bool(exact)
        self._live_counts = live_counts
        self._count = np.zeros(1, np.int32)
        self._pending = None
        self.listed(listed)  # the gather after the camera rays

    def listed(self, live_list):
        """After a gather into live list `live_list` is queued: read the length it will leave (without waiting
        here)."""
        if self.exact:
            self._pending = self._device.cl.enqueue_copy(self._device.queue, self._count,
                                                         self._live_counts[live_list], is_blocking=False)

    def live(self):
        """Work items for the live paths' launches: the live list's length, or every slot."""
        if not self.exact:
            return self._slots
        if self._pending is not None:
            self._pending.wait()
            self._pending = None
        return int(self._count[0])
