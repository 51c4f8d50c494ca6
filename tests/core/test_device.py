"""OpenCL device choice, build errors with the compiler's log, and the binary cache."""

import os
import subprocess
import sys
import textwrap

import pytest

from addon.core import Device, DeviceError, KernelBuildError, choose_device, list_devices
from addon.core import device as device_module
from addon.core.device import DEVICE_SPEC_GRAMMAR, choose_devices
from addon.core.errors import DeviceSpecError


def test_build_failure_carries_the_compiler_log(device):
    # Without BVH_STACK_SIZE the traversal source stops at its #error: a real compiler error and log.
    with pytest.raises(KernelBuildError) as err:
        device.program({"CLRT_TEST_PROBE": 1})
    assert "BVH_STACK_SIZE must be defined" in err.value.log
    assert "BVH_STACK_SIZE must be defined" in str(err.value)


def test_binary_cache_is_reused_across_devices(tmp_path, monkeypatch, device):
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path))
    first = Device(device.info)
    first.program({"BVH_STACK_SIZE": 24, "TLAS_STACK_SIZE": 8})
    assert not first.last_build_cached
    assert len(list(tmp_path.glob("*.bin"))) == 1
    second = Device(device.info)  # a fresh context, as in a new Blender session
    program = second.program({"BVH_STACK_SIZE": 24, "TLAS_STACK_SIZE": 8})
    assert second.last_build_cached and second.last_build_source == "disk cache"
    # In memory, a second request neither compiles nor reads the disk cache: the same program object comes back,
    # even with the cache files gone.
    for f in tmp_path.glob("*.bin"):
        f.unlink()
    assert second.program({"BVH_STACK_SIZE": 24, "TLAS_STACK_SIZE": 8}) is program
    assert second.last_build_source == "memory" and second.compile_count == 0


def test_corrupt_cache_entry_falls_back_to_compiling(tmp_path, monkeypatch, device):
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path))
    Device(device.info).program({"BVH_STACK_SIZE": 32, "TLAS_STACK_SIZE": 8})
    for f in tmp_path.glob("*.bin"):
        f.write_bytes(b"not a binary")
    again = Device(device.info)
    prog = again.program({"BVH_STACK_SIZE": 32, "TLAS_STACK_SIZE": 8})
    assert not again.last_build_cached and prog is not None


def test_choose_by_index_name_and_environment(monkeypatch):
    devices = list_devices()
    assert devices, "the test machine has an OpenCL driver (PoCL at least)"
    first = devices[0]
    assert choose_device(first.key) == first
    assert choose_device("0") == first
    assert choose_device(first.name[:6].lower()) == first
    monkeypatch.setenv("CLRT_DEVICE", first.key)
    assert choose_device() == first
    with pytest.raises(DeviceError, match="No OpenCL device matches 'no-such-device'.*Available"):
        choose_device("no-such-device")


@pytest.mark.parametrize("spec, why", [
    (",", "names no device"),
    (" , ,", "names no device"),
    ("0:0/1.999999", "asks for part 999999 of 0:0"),  # more parts than any device has compute units
    ("0:0/0", "parts of 0 compute unit"),
    ("\u0660", "non-ASCII digit '\u0660'"),  # Arabic-Indic zero: str.isdigit and int() accept it
    ("0:\u0661", "non-ASCII digit"),
    ("0:", "none of the forms"),
    ("1.5", "none of the forms"),
    ("0:0/1.2.3", "none of the forms"),
])
@pytest.mark.parametrize("chooser", [choose_devices, device_module.choose_device])
def test_a_malformed_device_spec_names_itself_and_the_grammar(spec, why, chooser, monkeypatch):
    if chooser is device_module.choose_device and "/" in spec and "none" not in why:
        pytest.skip("one device: sub-device specs are choose_devices' grammar, looked up as names here")
    for given in (spec, None):  # as an argument, and as $CLRT_DEVICE
        monkeypatch.setenv("CLRT_DEVICE", spec)
        with pytest.raises(DeviceError) as err:
            chooser(given)
        if "cannot be split" in str(err.value):
            pytest.skip("this device cannot be split into sub-devices (a GPU driver)")
        assert isinstance(err.value, DeviceSpecError)
        message = str(err.value)
        assert repr(spec.strip()) in message and why in message and DEVICE_SPEC_GRAMMAR in message


def test_sub_device_specs_within_range_still_choose(device):
    units = list_devices()[0].compute_units
    last = choose_devices(f"0:0/1.{units - 1}")
    assert len(last) == 1 and last[0].sub_device == (1, units - 1)
    assert len(choose_devices("0:0/1")) == units


def test_no_platform_is_a_clear_error():
    """With the ICD loader pointed at an empty vendor directory there is no OpenCL at all."""
    code = textwrap.dedent("""
        from addon.core import DeviceError, choose_device, list_devices
        assert list_devices() == []
        try:
            choose_device()
        except DeviceError as e:
            print("ERROR:", e)
    """)
    env = dict(os.environ, OCL_ICD_VENDORS=os.path.join(os.path.dirname(__file__), "no-vendors-here"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))), timeout=60)
    assert out.returncode == 0, out.stderr
    assert "No OpenCL platform found" in out.stdout and "pocl" in out.stdout.lower()


def test_oversized_allocation_is_reported_with_sizes(device):
    too_big = device.device.max_mem_alloc_size + 1
    with pytest.raises(DeviceError, match="MiB"):
        device.empty(too_big)


def test_kernel_source_inlines_every_include():
    src = device_module.kernel_source()
    assert "#include" not in src
    for name in ("generate_camera_rays", "gather_work_lists", "intersect_closest", "intersect_any", "shade",
                 "accumulate_samples"):
        assert f"__kernel void {name}" in src


def test_fallback_order_puts_gpus_first_and_larger_memory_first(device):
    """Which devices a render too big for the chosen one tries next: never the chosen one, GPUs and accelerators
    before CPUs, larger memory first. The real device list and plain DeviceInfo records (descriptions, not
    devices) of a machine with more kinds of device."""
    from addon.core import fallback_order, list_devices
    from addon.core.device import DeviceInfo
    real = list_devices()
    assert all(d.key != real[0].key for d in fallback_order(real, real[0]))
    assert len(fallback_order(real, real[0])) == len(real) - 1
    cpu = DeviceInfo(0, 0, "PoCL", "CPU", "CPU", 64 << 30, 16)
    small_gpu = DeviceInfo(1, 0, "NVIDIA", "small", "GPU", 8 << 30, 40)
    big_gpu = DeviceInfo(1, 1, "NVIDIA", "big", "GPU", 80 << 30, 132)
    npu = DeviceInfo(2, 0, "Other", "accel", "ACCELERATOR", 16 << 30, 8)
    assert fallback_order([cpu, small_gpu, big_gpu, npu], small_gpu) == [big_gpu, npu, cpu]


def test_build_error_names_an_unknown_cpu_and_what_to_do():
    """PoCL whose LLVM predates the CPU reports it as 'generic' and rejects it (seen: the PoCL 3.0 wheel on AMD
    Zen 5); the error must then say what to install, while other build errors carry only the compiler's log."""
    from addon.core.errors import KernelBuildError
    cpu = KernelBuildError("pthread-AMD EPYC", "-DX=1", "error: unknown target CPU 'generic'\n")
    assert "unknown target CPU 'generic'" in str(cpu)
    assert "apt install pocl-opencl-icd" in str(cpu)
    other = KernelBuildError("GPU", "-DX=1", "error: use of undeclared identifier 'x'")
    assert "pocl-opencl-icd" not in str(other) and "undeclared identifier" in str(other)
