"""kernels/work_list.cl: which list position each work item of a launch serves. Every position must be served by
exactly one work item (else a live path or a shadow ray is dropped or traced twice), and on PoCL a short list
must be spread over the launch so that every thread of the driver gets its share of it."""

import numpy as np
import pytest

from addon.core import RenderSettings, Renderer
from addon.core.kernel_interface import KernelArgs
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


def gather(device, active, shadow_active, served=None, work_items=None):
    """Run gather_work_lists once: over every slot (`served` None, as after the camera rays) or over the slots of
    the list `served` (as after a shade) with `work_items` work items. Returns (live list, shadow list, the shadow
    flags after)."""
    cl, ctx, q = device.cl, device.context, device.queue
    mf = cl.mem_flags
    slots = len(active)

    def buf(a):
        return cl.Buffer(ctx, mf.READ_WRITE | mf.COPY_HOST_PTR, hostbuf=np.ascontiguousarray(a, np.int32))

    # The served list's buffer is longer than its count and the rest holds flagged slots that are not in it:
    # reading past the count would list them.
    flagged = np.flatnonzero(np.asarray(active) | np.asarray(shadow_active))
    served_list = np.zeros(slots + LOCAL_SIZE, np.int32) if served is None else \
        np.concatenate([served, np.setdiff1d(flagged, served)[:LOCAL_SIZE]]).astype(np.int32)
    from_buf, from_count = buf(served_list), buf([0 if served is None else len(served)])
    active_buf, shadow_buf = buf(active), buf(shadow_active)
    live, shadow_list = buf(np.full(slots, -1)), buf(np.full(slots, -1))
    live_count, shadow_count = buf([0]), buf([0])
    n = slots if served is None else work_items
    groups = max(1, -(-n // LOCAL_SIZE))
    kernel = KernelArgs(probe_kernel(device, "gather_work_lists")).set(
        active=active_buf, shadow_active=shadow_buf, slot_count=slots, from_list=served is not None,
        served=from_buf, served_count=from_count, live=live, live_count=live_count, shadow_list=shadow_list,
        shadow_count=shadow_count).check()
    cl.enqueue_nd_range_kernel(q, kernel, (groups * LOCAL_SIZE,), (LOCAL_SIZE,))
    out = {}
    for name, b, size in (("live", live, slots), ("shadow", shadow_list, slots), ("flags", shadow_buf, slots),
                          ("live_count", live_count, 1), ("shadow_count", shadow_count, 1)):
        out[name] = np.empty(size, np.int32)
        cl.enqueue_copy(q, out[name], b)
    return (out["live"][:out["live_count"][0]], out["shadow"][:out["shadow_count"][0]], out["flags"])


@pytest.mark.parametrize("mode", ["every slot", "served list, its length", "served list, every slot"])
def test_gather_lists_exactly_the_flagged_slots(device, mode):
    """gather_work_lists against numpy: 5,000 slots (not a whole number of groups), about 40% live and 30% with
    shadow rays. After the camera rays it looks at every slot; after a shade only at the 1,500 slots (in random
    order) of the list that shade served, launched over the list's length (a CPU) or every slot (a GPU). Each
    list must hold each flagged slot once and nothing else, and only the listed shadow flags are cleared."""
    rng = np.random.default_rng(5)
    slots = 5000
    active = (rng.random(slots) < 0.4).astype(np.int32)
    shadow_active = (rng.random(slots) < 0.3).astype(np.int32)
    if mode == "every slot":
        served, looked_at, work_items = None, np.arange(slots), None
    else:
        served = rng.permutation(slots)[:1500].astype(np.int32)
        # a shade only flags the paths it served: flags elsewhere are left from nothing
        others = np.setdiff1d(np.arange(slots), served)
        active[others[: len(others) // 2]] = 0
        looked_at, work_items = served, (len(served) if mode.endswith("its length") else slots)
    live, shadow, flags = gather(device, active, shadow_active, served, work_items)
    np.testing.assert_array_equal(np.sort(live), np.sort(looked_at[active[looked_at] == 1]))
    np.testing.assert_array_equal(np.sort(shadow), np.sort(looked_at[shadow_active[looked_at] == 1]))
    expect_flags = shadow_active.copy()
    expect_flags[shadow] = 0
    np.testing.assert_array_equal(flags, expect_flags)


@pytest.mark.parametrize("launch_sizes", ["slots", "lists"])
def test_paths_end_early_in_either_launch_mode(device, monkeypatch, launch_sizes):
    """A diffuse plane (albedo 0.5) under a constant white world, 8 bounces allowed: every camera ray hits the
    plane and every bounce leaves it for the sky, so each pixel is exactly albedo x world (cosine sampling of a
    Lambertian BSDF under a constant world has no variance), and every path has ended after the second bounce,
    so with launches sized by the lists (a CPU's mode, core/launch_sizes.py) the remaining bounces are skipped.
    Chunked (97 slots for 48 x 48 pixels). A dropped or twice-shaded path would show as a pixel off 0.5."""
    from tests.core.test_physics import RES, plane_scene
    monkeypatch.setenv("CLRT_LAUNCH_SIZES", launch_sizes)
    scene = plane_scene([])
    scene.world_color = np.ones(3, np.float32)
    film = Renderer(scene, device).render(RenderSettings(width=RES, height=RES, samples=3, max_bounces=8,
                                                         filter_width=1e-4, max_slots=97))
    np.testing.assert_allclose(film.read_combined()[..., :3], 0.5, rtol=1e-5)
