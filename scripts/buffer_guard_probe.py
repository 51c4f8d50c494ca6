#!/usr/bin/env python3
"""Out-of-bounds and uninitialised device memory, found on any OpenCL device (PoCL included).

Every buffer the renderer allocates (core/device.Device._allocate) becomes the first `nbytes` of a larger parent
buffer whose whole extent is first filled with one byte pattern; the kernels get a sub-buffer of exactly the
size asked for. After each render the bytes past every sub-buffer are read back:

- a guard byte that no longer holds the pattern is an out-of-bounds **write** (the buffer is named by its size
  and the allocation's caller);
- an image that differs between two patterns (0x00 and 0xFF, 0xFF being NaN as a float and -1 as an int) is a
  **read** of memory no one wrote: past a buffer's end, or inside it before any write.

A GPU faults (NVIDIA: INVALID_COMMAND_QUEUE) only when such an access leaves mapped memory, which can depend on
where the driver placed the buffers that run; here every such access shows, on every run. Scenes: the
instancing benchmark's spheres (scripts/benchmark.sphere_instance_scene) with and without bounces, and the
determinism scenes. Exit 1 on any finding.

    .venv/bin/python scripts/buffer_guard_probe.py [--instances 10000] [--device 0]
"""

import argparse
import sys
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from addon.core import Renderer, RenderSettings, get_device  # noqa: E402
from addon.core import device as device_module  # noqa: E402

GUARD_BYTES = 4096
PATTERNS = (0x00, 0xFF)


class Guards:
    """Replaces Device._allocate for the duration of a `with`: every allocation gets a guarded parent."""

    def __init__(self, pattern):
        self.pattern = pattern
        self.parents = []  # (parent buffer, nbytes, caller) kept alive until checked

    def __enter__(self):
        original = device_module.Device._allocate
        guards = self

        def allocate(dev, flags, nbytes, hostbuf=None):
            cl = dev.cl
            nbytes = int(nbytes)
            parent = cl.Buffer(dev.context, cl.mem_flags.READ_WRITE, size=nbytes + GUARD_BYTES)
            cl.enqueue_copy(dev.queue, parent, np.full(nbytes + GUARD_BYTES, guards.pattern, np.uint8))
            if hostbuf is not None:
                cl.enqueue_copy(dev.queue, parent, np.ascontiguousarray(hostbuf).view(np.uint8).reshape(-1))
            dev.queue.finish()
            caller = " < ".join(f"{Path(f.filename).name}:{f.lineno} {f.name}"
                                for f in traceback.extract_stack()[-5:-1][::-1])
            guards.parents.append((parent, nbytes, caller))
            return parent.get_sub_region(0, nbytes)

        self._original = original
        device_module.Device._allocate = allocate
        return self

    def __exit__(self, *exc):
        device_module.Device._allocate = self._original
        return False

    def damaged(self, dev):
        """The allocations whose guard bytes changed: (nbytes, caller, first damaged offset past the end)."""
        cl = dev.cl
        dev.queue.finish()
        found = []
        for parent, nbytes, caller in self.parents:
            guard = np.empty(GUARD_BYTES, np.uint8)
            cl.enqueue_copy(dev.queue, guard, parent, src_offset=nbytes)
            dev.queue.finish()
            bad = np.flatnonzero(guard != self.pattern)
            if bad.size:
                found.append((nbytes, caller, int(bad[0]), int(bad.size)))
        return found


def instance_scene(count, bounces):
    from benchmark import sphere_instance_scene
    return (lambda: sphere_instance_scene(count)), dict(width=320, height=180, samples=4, max_bounces=bounces)


def cases(instances):
    import determinism
    out = {f"instances{instances}-bounces{b}": instance_scene(instances, b) for b in (0, 4)}
    make, opts = instance_scene(instances, 0)
    out[f"instances{instances}-bounces0-after-16x16"] = (make, dict(opts, warm_up=True))
    out.update({f"determinism-{k}": v for k, v in determinism.SCENES.items()})
    return out


def render(dev, make, opts):
    renderer = Renderer(make(), dev)
    if opts.pop("warm_up", False):  # as instances_probe.py: a 16x16 frame first, so the frame's buffers regrow
        renderer.render(RenderSettings(width=16, height=16, samples=1))
    film = renderer.render(RenderSettings(**opts))
    if opts.get("passes") is not None:  # a film of some passes: those (and Combined)
        return {name: film.read(name) for name in ("Combined", *opts["passes"])}
    return {"combined": film.read_combined(), "albedo": film.read_albedo(), "normal": film.read_normal(),
            "depth": film.read_depth(1e10)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instances", type=int, default=10000)
    ap.add_argument("--device", default=None)
    ap.add_argument("--only", default=None, help="comma-separated case names")
    args = ap.parse_args()
    dev = get_device(args.device)
    problems = 0
    for name, (make, opts) in cases(args.instances).items():
        if args.only and name not in args.only.split(","):
            continue
        images = []
        for pattern in PATTERNS:
            with Guards(pattern) as guards:
                images.append(render(dev, make, dict(opts)))
                damaged = guards.damaged(dev)
            for nbytes, caller, offset, count in damaged:
                problems += 1
                print(f"{name}: pattern 0x{pattern:02X}: WRITE past the end of a {nbytes}-byte buffer "
                      f"({count} guard bytes changed, the first {offset} bytes past its end), allocated at {caller}")
        for pass_name in images[0]:
            a, b = images[0][pass_name], images[1][pass_name]
            if a.tobytes() != b.tobytes():
                problems += 1
                diff = np.abs(a.astype(np.float64) - b)
                print(f"{name}: {pass_name} differs between patterns (a read of memory nobody wrote): "
                      f"{int(np.count_nonzero(np.nan_to_num(diff, nan=1.0)))} values, "
                      f"NaN in 0x00/0xFF: {int(np.isnan(a).sum())}/{int(np.isnan(b).sum())}")
        print(f"{name}: {len(guards.parents)} allocations checked", flush=True)
    print(f"on {dev.name}: " + ("no out-of-bounds or uninitialised access seen" if not problems
                                else f"{problems} findings"))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
