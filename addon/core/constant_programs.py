"""Shader programs that read nothing of the shading point, run once on the device.

A light's node tree (Blackbody into the Emission's Color, Math on its Strength, ...) computes one value for the
whole light when its program has none of svm.CONTEXT_OPCODES. The exporter folds that value into the light's
colour, so the render kernels never run light programs. The value comes from the device's own interpreter
(kernels/svm_run.cl through kernels/constant_program.cl's svm_constant kernel, a program of its own that leaves
the render program untouched): the node definitions exist once, on the device, and the host does not re-implement
them.

Results are memoised by the program's records and the registers read: an unchanged node tree encodes to the same
records, so re-exporting it (the next frame, a viewport edit elsewhere) does not run the device again.
"""

import threading
from collections import OrderedDict

import numpy as np

from . import svm
from .errors import DeviceError

PROGRAM_FILE = "constant_program.cl"
KERNEL = "svm_constant"
_CACHE_SIZE = 256
_cache = OrderedDict()  # (records bytes, registers) -> (R, 4) float32
runs = 0  # device evaluations so far (the cache's misses; the tests count them)
# One evaluation at a time: a final render's export and a viewport's may share a Device, and with it the kernel
# object whose arguments each sets.
_lock = threading.Lock()


def context_instructions(program):
    """Indices (in the builder's order) of the program's instructions that read the shading point."""
    return [k for k, op in enumerate(svm.instruction_opcodes(program.records)) if op in svm.CONTEXT_OPCODES]


def evaluate(program, registers, device=None):
    """(len(registers), 4) float32: those registers after the program ran once on a zero context, on `device`
    (a core.device.Device, or a function returning one, asked only when the memo misses; default
    core.device.get_device()). ValueError for a program that reads the shading point; DeviceError or
    KernelBuildError when the device cannot run it."""
    if context_instructions(program):
        raise ValueError("the program reads the shading point: it has no single value")
    registers = tuple(int(r) for r in registers)
    if not all(0 <= r < svm.SVM_REGISTERS for r in registers):
        raise ValueError(f"registers {registers} out of range")
    key = (np.asarray(program.records, np.float32).tobytes(), registers)
    with _lock:
        found = _cache.get(key)
        if found is not None:
            _cache.move_to_end(key)
            return found.copy()
        return _run(program, registers, key, device)


def _run(program, registers, key, device):
    global runs
    from .device import get_device
    device = get_device() if device is None else device() if callable(device) else device
    out = np.zeros((max(len(registers), 1), 4), np.float32)
    try:
        kernel = device.kernels(device.program(main=PROGRAM_FILE))[KERNEL]
        out_buf = device.empty(out.nbytes)
        regs = device.upload(np.asarray(registers or (0,), np.int32))
        kernel(device.queue, (1,), None, device.upload(np.ascontiguousarray(program.records, np.float32)), regs,
               np.int32(len(registers)), out_buf)
        device.cl.enqueue_copy(device.queue, out, out_buf)
        device.queue.finish()
    except device.cl.Error as e:  # pyopencl's errors are not RuntimeErrors
        raise DeviceError(f"{device.info.label} could not run a shader program: {e}") from e
    runs += 1
    out = out[:len(registers)]
    _cache[key] = out.copy()
    while len(_cache) > _CACHE_SIZE:
        _cache.popitem(last=False)
    return out


def clear_cache():
    _cache.clear()
