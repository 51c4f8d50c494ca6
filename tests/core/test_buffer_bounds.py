"""Every kernel stays inside its buffers and reads only memory that was written.

scripts/buffer_guard_probe.py gives each allocation guard bytes past its end, all filled with one byte pattern:
a changed guard byte is a write past the end; an image that changes with the pattern (0x00 against 0xFF, which
is NaN as a float and -1 as an int) is a read past an end or of memory nobody wrote. On a GPU such an access
faults only when it happens to leave mapped memory (the intermittent INVALID_COMMAND_QUEUE of issue 10); here it
shows every time. The truth is exact: the images must be bit-identical and the guards untouched."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load(name):
    if name not in sys.modules:
        sys.path.insert(0, str(ROOT / "scripts"))
        spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


probe = _load("buffer_guard_probe")


def test_the_guards_see_a_write_and_a_read_past_the_end(device):
    cl = device.cl
    program = cl.Program(device.context, """
        __kernel void stray(__global int *a, __global const int *b, __global int *out)
        { a[16] = 5; out[0] = b[20]; }""").build()
    with probe.Guards(0xFF) as guards:
        a, out = device.empty(64), device.empty(16)
        b = device.upload(np.arange(16, dtype=np.int32))
        program.stray(device.queue, (1,), None, a, b, out)
        read = np.empty(4, np.int32)
        cl.enqueue_copy(device.queue, read, out)
        damaged = guards.damaged(device)
    assert read[0] == -1  # b[20] lies in b's guard: the pattern's bytes
    assert [(nbytes, offset, count) for nbytes, _, offset, count in damaged] == [(64, 0, 4)]


def _cases():
    determinism = _load("determinism")
    small = dict(width=40, height=24, samples=2)
    yield "cornell", determinism.SCENES["cornell"]
    yield "materials_clamped", determinism.SCENES["materials_clamped"]  # border, transparent film, clamps
    # a film of two passes: the other first-hit and film buffers are one-element stand-ins the kernels must not touch
    make_cornell, cornell_opts = determinism.SCENES["cornell"]
    yield "cornell-mist-and-normal-only", (make_cornell, dict(cornell_opts, passes=("Mist", "Normal")))
    make_instances = lambda: _load("benchmark").sphere_instance_scene(300)  # noqa: E731
    yield "instances-direct-after-16x16", (make_instances, dict(small, max_bounces=0, warm_up=True))
    yield "instances-4-bounces", (make_instances, dict(small, max_bounces=4))


@pytest.mark.parametrize("name", [name for name, _ in _cases()])
def test_a_render_touches_only_its_own_written_memory(device, name):
    make, opts = dict(_cases())[name]
    images = []
    for pattern in probe.PATTERNS:
        with probe.Guards(pattern) as guards:
            images.append(probe.render(device, make, dict(opts)))
            damaged = guards.damaged(device)
        assert guards.parents, "the renderer allocated nothing through Device._allocate: the probe saw nothing"
        assert not damaged, f"writes past the end of buffers (bytes, caller, offset, count): {damaged}"
    for pass_name, image in images[0].items():
        assert image.tobytes() == images[1][pass_name].tobytes(), \
            f"{pass_name} depends on the contents of unwritten memory"
