"""OpenCL devices: discovery, choice, program builds with a binary cache, and errors a user can act on."""

import hashlib
import os
import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import constant_tables, kernel_cache
from .errors import DeviceError, DeviceMemoryError, DeviceSpecError, KernelBuildError, KernelNotCached
from .kernel_cache import CACHE_ENV

KERNEL_DIR = Path(__file__).resolve().parent.parent / "kernels"
MAIN_KERNEL = "clrt.cl"
DEVICE_ENV = "CLRT_DEVICE"  # "0:1" (platform:device), a device index "1", or part of a device/platform name
KERNEL_DIR_ENV = "CLRT_KERNEL_DIR"  # kernel development: compile the .cl files of this folder instead
# Kernel development: "1" keeps the shader interpreter out of line (kernels/svm_run.cl); a candidate against
# NVIDIA's build time and registers, off by default until it is measured on a GPU (docs/benchmarks.md).
SVM_OUTLINED_ENV = "CLRT_SVM_OUTLINED"
# Programs are built with the floating-point freedoms of Cycles' kernels (-ffast-math on the CPU, --use_fast_math
# on CUDA): reassociation, fused multiply-adds, reciprocals, no signed zeros. Not -cl-finite-math-only
# (-cl-fast-relaxed-math): the film's NaN guard and the texture lookups test isfinite, which that option folds to
# true, and the slab tests may overflow to infinity. 7-15% less time per sample on PoCL, 1.2x the samples/s on an
# H100 (docs/benchmarks.md).
MATH_OPTIONS = ["-cl-unsafe-math-optimizations"]
STRICT_MATH_ENV = "CLRT_STRICT_MATH"  # "1": build without MATH_OPTIONS (A/B measurements, float32-exact tests)
# Kernel development: more build options for every program, e.g. "-cl-nv-verbose" (NVIDIA's register and spill
# report in the build log, scripts/gpu_profile.py) or a math option to measure on a GPU.
BUILD_OPTIONS_ENV = "CLRT_BUILD_OPTIONS"

_INSTALL_HINT = (
    "Install an OpenCL driver: your GPU vendor's driver (NVIDIA, AMD ROCm/Adrenalin, Intel compute runtime), or "
    "the PoCL CPU driver (`pip install pocl-binary-distribution`, or Debian/Ubuntu `apt install pocl-opencl-icd`).")


def _cl():
    try:
        import pyopencl as cl
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise DeviceError(f"pyopencl is not installed ({exc}): reinstall the CLRT extension, which bundles it, "
                          f"or `pip install pyopencl`. {_INSTALL_HINT}") from exc
    return cl


@dataclass(frozen=True)
class DeviceInfo:
    platform_index: int
    device_index: int
    platform: str
    name: str
    kind: str  # "GPU", "CPU", "ACCELERATOR" or "OTHER"
    global_memory: int
    compute_units: int
    sub_device: tuple = None  # (compute units per part, part index) of an EQUALLY partition of the device

    @property
    def key(self):
        base = f"{self.platform_index}:{self.device_index}"
        return base if self.sub_device is None else f"{base}/{self.sub_device[0]}.{self.sub_device[1]}"

    @property
    def label(self):
        part = "" if self.sub_device is None else \
            f", sub-device {self.sub_device[1] + 1}, {self.sub_device[0]} compute unit(s)"
        return f"{self.name} ({self.kind}, {self.platform}{part})"


def split_device(info, units=1):
    """DeviceInfos of the parts of `info` split EQUALLY into sub-devices of `units` compute units each
    (clCreateSubDevices): on a 2-core PoCL CPU, units=1 gives two 1-core devices, each usable on its own, which
    is how the multi-device code is tested without several GPUs."""
    cl = _cl()
    parent = cl.get_platforms()[info.platform_index].get_devices()[info.device_index]
    try:
        parts = parent.create_sub_devices([cl.device_partition_property.EQUALLY, int(units)])
    except cl.Error as exc:
        raise DeviceError(f"{info.label} cannot be split into parts of {units} compute units: {exc}") from exc
    return [DeviceInfo(info.platform_index, info.device_index, info.platform, info.name, info.kind,
                       info.global_memory, int(units), (int(units), i)) for i in range(len(parts))]


def _platforms(cl):
    try:
        return cl.get_platforms()
    except cl.Error:  # "no platforms found" is an error in the ICD loader
        return []


def list_devices():
    """Every OpenCL device of every platform; an empty list when there is no driver at all."""
    cl = _cl()
    found = []
    for pi, platform in enumerate(_platforms(cl)):
        try:
            devices = platform.get_devices()
        except cl.Error:
            continue
        for di, dev in enumerate(devices):
            t = dev.type
            kind = ("GPU" if t & cl.device_type.GPU else "CPU" if t & cl.device_type.CPU
                    else "ACCELERATOR" if t & cl.device_type.ACCELERATOR else "OTHER")
            found.append(DeviceInfo(pi, di, platform.name.strip(), dev.name.strip(), kind,
                                    int(dev.global_mem_size), int(dev.max_compute_units)))
    return found


def no_device_message(devices=None):
    """Why CLRT cannot render on this machine (no pyopencl, no OpenCL platform, platforms without devices), with
    what to install; None when there is a device. The engine's error and the preferences show the same text."""
    try:
        cl = _cl()
    except DeviceError as exc:
        return str(exc)
    devices = list_devices() if devices is None else devices
    if devices:
        return None
    platforms = _platforms(cl)
    if not platforms:
        return f"No OpenCL platform found. {_INSTALL_HINT}"
    names = ", ".join(p.name.strip() for p in platforms)
    return f"No OpenCL device found (platforms: {names}). {_INSTALL_HINT}"


DEVICE_SPEC_GRAMMAR = (
    '"all", or a comma-separated list of: P:D (platform and device numbers, as listed), N (the N-th device of '
    'all platforms), P:D/U (every sub-device of U compute units of device P:D), P:D/U.I (the I-th of those), or '
    'part of a device or platform name; numbers in the digits 0-9')
# ASCII digits only: Python's \d and str.isdigit accept every script's digits ("\u0660", Arabic-Indic zero), which
# int() reads but the C++ below pyopencl does not.
_KEY = r"[0-9]+:[0-9]+"
_INDEX = r"[0-9]+"
_SPLIT = rf"({_KEY}|{_INDEX})/([0-9]+)(?:\.([0-9]+))?"


def _spec_error(spec, why):
    return DeviceSpecError(f"The device spec {spec!r} {why}. Accepted: {DEVICE_SPEC_GRAMMAR}.")


def _check_spec_part(spec, part):
    """Reject what can only be a mistyped number: non-ASCII digits, or digits and separators off the grammar
    ("0:", "1.5", "0:0/1.2.3"), which would otherwise be looked up as a device name and fail less clearly."""
    odd = [ch for ch in part if ch.isdigit() and not ch.isascii()]
    if odd:
        raise _spec_error(spec, f"has the non-ASCII digit {odd[0]!r} (in {part!r})")
    if re.fullmatch(r"[0-9:/.]+", part) and not re.fullmatch(rf"{_KEY}|{_INDEX}|{_SPLIT}", part):
        raise _spec_error(spec, f"has {part!r}, which is none of the forms")


def choose_device(spec=None):
    """Pick a device: `spec` (or $CLRT_DEVICE) as "platform:device", a flat index, or a name substring; without
    one, the first GPU, else the first device."""
    devices = list_devices()
    if not devices:
        raise DeviceError(no_device_message(devices))
    spec = spec if spec not in (None, "") else os.environ.get(DEVICE_ENV, "")
    spec = str(spec).strip()
    if spec:
        if not spec.strip(", "):
            raise _spec_error(spec, "names no device")
        _check_spec_part(spec, spec)
        if re.fullmatch(_KEY, spec):
            match = [d for d in devices if d.key == spec]
        elif re.fullmatch(_INDEX, spec):
            match = [devices[int(spec)]] if int(spec) < len(devices) else []
        else:
            low = spec.lower()
            match = [d for d in devices if low in d.name.lower() or low in d.platform.lower()]
        if not match:
            listed = "; ".join(f"{d.key} {d.label}" for d in devices)
            raise DeviceError(f"No OpenCL device matches {spec!r}. Available: {listed}")
        return match[0]
    gpus = [d for d in devices if d.kind == "GPU"]
    return (gpus or devices)[0]


def choose_devices(spec=None):
    """The devices of a multi-device render: `spec` (or $CLRT_DEVICE) as a comma-separated list of what
    choose_device takes, "all" for every device, a name that selects every device it matches ("nvidia"), or
    "P:D/U" for the sub-devices of U compute units of device P:D ("P:D/U.I" for the I-th alone); without one,
    every GPU, else the first device. Duplicates are dropped, the order kept. A spec off this grammar (see
    DEVICE_SPEC_GRAMMAR), or one that names nothing (","), raises a DeviceSpecError quoting it."""
    devices = list_devices()
    if not devices:
        raise DeviceError(no_device_message(devices))
    spec = spec if spec not in (None, "") else os.environ.get(DEVICE_ENV, "")
    spec = str(spec).strip()
    if not spec:
        return [d for d in devices if d.kind == "GPU"] or [devices[0]]
    if spec.lower() == "all":
        return devices
    parts = [p.strip() for p in spec.split(",") if p.strip()]
    if not parts:
        raise _spec_error(spec, "names no device")
    for part in parts:
        _check_spec_part(spec, part)
    chosen = []
    for part in parts:
        split = re.fullmatch(_SPLIT, part)
        if split:  # "0:0/1": every 1-compute-unit sub-device of device 0:0; "0:0/1.0": the first of them
            base, units = choose_device(split.group(1)), int(split.group(2))
            if units < 1:
                raise _spec_error(spec, f"splits {split.group(1)} into parts of {units} compute unit(s)")
            pieces = split_device(base, units)
            if split.group(3) is None:
                found = pieces
            elif int(split.group(3)) < len(pieces):
                found = [pieces[int(split.group(3))]]
            else:
                raise _spec_error(spec, f"asks for part {split.group(3)} of {base.key} ({base.name}) split into "
                                        f"parts of {units} compute unit(s), which has parts 0-{len(pieces) - 1}")
        elif re.fullmatch(rf"{_KEY}|{_INDEX}", part):
            found = [choose_device(part)]
        else:
            low = part.lower()
            found = [d for d in devices if low in d.name.lower() or low in d.platform.lower()] or \
                [choose_device(part)]  # raises, listing what there is
        chosen.extend(d for d in found if d not in chosen)
    return chosen


def kernel_dir():
    """Where the kernel sources are read from: $CLRT_KERNEL_DIR (kernel development), else the package's."""
    env = os.environ.get(KERNEL_DIR_ENV)
    return Path(env) if env else KERNEL_DIR


def kernel_source(main=MAIN_KERNEL):
    """The kernel program as one string: clrt.cl (or another top-level file of kernels/, `main`) with its local
    #include "..." lines inlined, so the text that is hashed for the cache is exactly the text that is compiled.

    Each kernel file includes what it uses, behind an include guard. A file is inlined once, where an include
    first reaches it (depth first, in the order of the include lines); later includes of it inline nothing, so the
    guards are never needed here and a file included by many still compiles once. An include is looked up beside
    the including file, then in the kernel folder (so kernels/lights/x.cl may include "types.h")."""
    seen = set()
    folder = kernel_dir()

    def expand(path, included_from):
        key = path.resolve()
        if key in seen:
            return ""
        seen.add(key)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise FileNotFoundError(f"kernel file {path.name} (included by {included_from}) is not in {folder}") \
                from None
        out = []
        for line in text.splitlines():
            m = re.match(r'\s*#include\s+"([^"]+)"', line)
            if m:
                beside = path.parent / m.group(1)
                out.append(expand(beside if beside.exists() else folder / m.group(1), path.name))
            else:
                out.append(line)
        return "\n".join(out) + "\n"

    return expand(folder / main, "the host")


def host_available_bytes():
    """Host memory available to a new allocation (Linux MemAvailable, else free physical pages); None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def declared_kernels(source):
    """The names of the kernels `source` declares (comments stripped): a program loaded from the disk cache must
    have every one of them, or it is another program's binary."""
    text = re.sub(r"/\*.*?\*/|//[^\n]*", " ", source, flags=re.S)
    return set(re.findall(r"(?:__kernel|\bkernel)\s+void\s+(\w+)\s*\(", text))


class Device:
    """An OpenCL context and queue on one device, with memoised program builds."""

    def __init__(self, info=None, profiling=False):
        cl = _cl()
        self.cl = cl
        self.info = info if isinstance(info, DeviceInfo) else choose_device(info)
        platform = cl.get_platforms()[self.info.platform_index]
        self.device = platform.get_devices()[self.info.device_index]
        if self.info.sub_device is not None:
            units, index = self.info.sub_device
            self.device = self.device.create_sub_devices([cl.device_partition_property.EQUALLY, units])[index]
        try:
            self.context = cl.Context([self.device])
            props = cl.command_queue_properties.PROFILING_ENABLE if profiling else 0
            self.queue = cl.CommandQueue(self.context, self.device, properties=props)
        except cl.Error as exc:
            raise DeviceError(f"Could not open OpenCL device {self.info.label}: {exc}") from exc
        self.profiling = profiling
        self._programs = {}
        self._kernels = {}
        self._lock = threading.Lock()
        self.last_build_seconds = 0.0
        self.last_build_cached = False
        self.last_build_source = None  # "memory", "disk cache" or "compiler"
        self.compile_count = 0  # programs this Device compiled from source (not from memory or the disk cache)
        # perf_counter() when the compile from source now running began, None when none runs: the session shows
        # the build's time in the status line, so that a first render's long driver build does not look frozen
        self.compiling_since = None
        self.last_table_note = None  # what the last program() left out to fit the device (core/constant_tables.py)
        # True: a program that would need the compiler raises KernelNotCached instead (core/preview.py: a
        # preview must never wait for a cold build). Set only on a Device the caller holds alone.
        self.cached_only = False

    @property
    def name(self):
        return self.info.name

    @property
    def max_constant_bytes(self):
        """The __constant memory a program may hold (NVIDIA: 64 KiB; core/constant_tables.py)."""
        try:
            return int(self.device.max_constant_buffer_size)
        except Exception:  # a driver that does not say: the least OpenCL guarantees
            return 64 * 1024

    @property
    def is_pocl(self):
        """PoCL, the CPU driver, which calls builtins and non-forced inline functions out of line."""
        return "portable computing language" in self.device.platform.name.lower()

    def __repr__(self):
        return f"Device({self.info.label})"

    def program(self, defines=None, extra_source="", main=MAIN_KERNEL):
        """The kernel program built with -D defines (dict), from memory, the disk cache, or the compiler.
        `extra_source` is appended to CLRT's program (the tests' probe kernels, which users never compile);
        `main` names another top-level kernel file (kernels/constant_program.cl, the constant-graph evaluator).

        Programs are memoised by source text and options, so an edited kernel (or $CLRT_KERNEL_DIR) is rebuilt,
        and only successful builds are kept: after a KernelBuildError the next call compiles again."""
        # every build within the device's __constant memory (core/constant_tables.py): what that leaves out of it is
        # last_table_note, for the caller's render report
        defines, self.last_table_note = constant_tables.fit_tables(dict(defines or {}), self.max_constant_bytes)
        if self.is_pocl:
            defines["CLRT_POCL"] = 1  # kernels/pocl_builtins.cl: inline functions and builtins on PoCL
        if os.environ.get(SVM_OUTLINED_ENV) == "1":
            defines["CLRT_SVM_OUTLINED"] = 1  # kernels/svm_run.cl: the interpreter as one function, not inlined
        options = [f"-D{k}={v}" for k, v in sorted(defines.items())]
        if os.environ.get(STRICT_MATH_ENV) != "1":
            options += MATH_OPTIONS
        options += os.environ.get(BUILD_OPTIONS_ENV, "").split()
        opt_text = " ".join(options)
        source = kernel_source(main) + extra_source
        memo = hashlib.sha256(f"{opt_text}\0{source}".encode()).hexdigest()
        with self._lock:
            if memo in self._programs:
                self.last_build_cached = True
                self.last_build_source = "memory"
                return self._programs[memo]
            start = time.perf_counter()
            # The disk entry's inputs extend the source/options digest with what makes a binary device-specific;
            # the cache stores them in the entry's header and checks them, with the binary's hash, before loading.
            inputs = {"source_and_options": memo, "options": opt_text, "device": self.device.name,
                      "platform": self.device.platform.name, "platform_version": self.device.platform.version,
                      "driver": self.device.driver_version, "pyopencl": self.cl.VERSION_TEXT}
            key = kernel_cache.entry_key(inputs)
            cache = kernel_cache.KernelCache.open()  # None (after one warning) for a directory others control
            prog = None
            binary = cache.read(key, inputs) if cache is not None else None
            if binary is not None:
                prog = self._load_binary(binary, options, declared_kernels(source))
                if prog is None:
                    cache.discard(key)  # the driver rejected it, or it lacks a kernel: compiled and stored again
            self.last_build_cached = prog is not None
            self.last_build_source = "disk cache" if prog is not None else "compiler"
            if prog is None and self.cached_only:
                raise KernelNotCached(f"the kernels for {self.info.label} with {opt_text} are not cached yet",
                                      lambda: self.program(defines, extra_source, main))
            if prog is None:
                self.compiling_since = time.perf_counter()
                try:
                    prog = self._compile(source, options)
                finally:
                    self.compiling_since = None
                self.compile_count += 1
                if cache is not None:
                    self._save_binary(cache, key, inputs, prog)
            self.last_build_seconds = time.perf_counter() - start
            self._programs[memo] = prog
            return prog

    def kernels(self, program):
        """Every kernel of a program by name, created once per program (each retrieval costs a kernel object)."""
        with self._lock:
            cached = self._kernels.get(id(program))
            if cached is None or cached[0] is not program:
                cached = (program, {k.function_name: k for k in program.all_kernels()})
                self._kernels[id(program)] = cached
            return cached[1]

    def _compile(self, source, options):
        cl = self.cl
        prog = cl.Program(self.context, source)
        try:
            # cache_dir=False: pyopencl's own cache is bypassed; ours is keyed on driver and device as well.
            prog.build(options=options, devices=[self.device], cache_dir=False)
        except cl.RuntimeError as exc:
            try:
                log = prog.get_build_info(self.device, cl.program_build_info.LOG)
            except cl.Error:
                log = ""
            raise KernelBuildError(self.info.label, " ".join(options), log or str(exc)) from exc
        return prog

    def _load_binary(self, binary, options, kernel_names):
        """The program of a verified cache binary, or None when the driver rejects it or it lacks one of
        `kernel_names`."""
        cl = self.cl
        try:
            prog = cl.Program(self.context, [self.device], [binary])
            prog.build(options=options, devices=[self.device])
            have = set(prog.get_info(cl.program_info.KERNEL_NAMES).split(";"))
        except (cl.Error, cl.RuntimeError, ValueError):
            return None  # a stale binary: compile from source instead
        return prog if kernel_names <= have else None

    def _save_binary(self, cache, key, inputs, prog):
        try:
            binary = prog.get_info(self.cl.program_info.BINARIES)[0]
        except self.cl.Error:
            return  # the cache is an optimisation; a driver that cannot give binaries must not stop a render
        cache.write(key, inputs, binary)

    # --- buffers --------------------------------------------------------------------------------------------
    def upload(self, array, writable=False):
        """A device copy of `array` (empty arrays get a 16-byte placeholder: OpenCL has no 0-size buffers)."""
        cl = self.cl
        arr = np.ascontiguousarray(array)
        flags = (cl.mem_flags.READ_WRITE if writable else cl.mem_flags.READ_ONLY) | cl.mem_flags.COPY_HOST_PTR
        if arr.nbytes == 0:
            arr = np.zeros(16, np.uint8)
        return self._allocate(flags, arr.nbytes, hostbuf=arr)

    def check_memory(self, what, total, largest, host_extra=0, host=True):
        """Raise a DeviceError before allocating when `total` bytes (largest single buffer `largest`) cannot fit:
        a buffer beyond the device's largest allocation, or more than its global memory. A CPU device's memory is
        the host's, so there the host's available memory counts as well, with `host_extra` bytes the host needs
        beside the device buffers (reading the film back, Blender's own result); host=False skips that check
        (once the scene is uploaded, the host's available memory already excludes it)."""
        mib = 2 ** 20
        max_alloc, global_mem = int(self.device.max_mem_alloc_size), int(self.device.global_mem_size)
        if largest > max_alloc:
            raise DeviceMemoryError(
                f"{what} needs a {largest / mib:.1f} MiB buffer, but {self.info.name}'s largest allocation is "
                f"{max_alloc / mib:.0f} MiB ({total / mib:.1f} MiB in all); lower the resolution, turn on tiling "
                f"or lower the tile size, or simplify the scene.")
        if total > global_mem:
            raise DeviceMemoryError(
                f"{what} needs {total / mib:.1f} MiB of device memory, but {self.info.name} has "
                f"{global_mem / mib:.0f} MiB; lower the resolution, turn on tiling or lower the tile size, or "
                f"simplify the scene.")
        host = host_available_bytes() if host and self.info.kind == "CPU" else None
        if host is not None and total + host_extra > host:
            raise DeviceMemoryError(
                f"{what} needs {(total + host_extra) / mib:.1f} MiB of host memory ({total / mib:.1f} MiB for the "
                f"CPU device {self.info.name}), but {host / mib:.0f} MiB are available; lower the resolution, turn "
                f"on tiling or lower the tile size, or simplify the scene.")

    def empty(self, nbytes):
        return self._allocate(self.cl.mem_flags.READ_WRITE, max(int(nbytes), 16))

    def _allocate(self, flags, nbytes, hostbuf=None):
        cl = self.cl
        if nbytes > self.device.max_mem_alloc_size:
            raise DeviceError(
                f"A {nbytes / 2**20:.1f} MiB buffer exceeds {self.info.name}'s largest allocation "
                f"({self.device.max_mem_alloc_size / 2**20:.0f} MiB); lower the resolution or simplify the scene.")
        try:
            return cl.Buffer(self.context, flags, size=nbytes, hostbuf=hostbuf)
        except cl.Error as exc:
            raise DeviceError(f"Could not allocate {nbytes / 2**20:.1f} MiB on {self.info.name}: {exc}") from exc


_default_devices = {}


def fallback_order(devices, chosen):
    """The devices to try, in order, when `chosen` lacks the memory for a render: the others, GPUs and
    accelerators before CPUs, the larger memory first."""
    others = [d for d in devices if d.key != chosen.key]
    return sorted(others, key=lambda d: (d.kind == "CPU", -d.global_memory, d.key))


def get_device(spec=None, profiling=False):
    """A shared Device per (device, profiling): a second render reuses the context and its built programs."""
    info = spec if isinstance(spec, DeviceInfo) else choose_device(spec)
    key = (info.key, profiling)
    if key not in _default_devices:
        _default_devices[key] = Device(info, profiling=profiling)
    return _default_devices[key]
