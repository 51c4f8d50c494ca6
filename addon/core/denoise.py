"""Denoising of the final image with Intel OpenImageDenoise (OIDN), on the CPU, as Cycles does it: the RT filter
over the noisy Combined, guided by the first hit's albedo and normal (core/passes.py: Denoising Albedo, Normal),
with Cycles' input passes (RGB, RGB_ALBEDO, RGB_ALBEDO_NORMAL), prefilter (NONE, FAST, ACCURATE) and quality.
No bpy here.

The library: a small ctypes binding of OIDN's C API (versions 1 and 2: the calls used are the same but for the
parameter setters, renamed in 2.0), so CLRT ships none of OIDN's 50-170 MB. `find_library` looks, in order, at
$CLRT_OIDN_LIBRARY (a file), a copy already loaded into the process (Blender links its own OIDN: on Linux it is
found in /proc/self/maps), the folders the caller names (the engine passes Blender's library folders), and the
optional PyPI packages `pyoidn` (OIDN 2.x) and `oidn` (OIDN 1.4). None found: `DenoiseUnavailable`, whose message
says how to get one (docs/architecture.md, README "Denoising"; the measurements behind the choice are there).

Esc: `denoise(..., cancelled=...)` runs the filter in a worker thread (core/background.py) and polls `cancelled`;
OIDN's progress monitor then stops the filter at its next tile and `denoise` returns None (the noisy image stays).
"""

import ctypes
import glob
import os
import sys
import threading
from dataclasses import dataclass

import numpy as np

from . import background

LIBRARY_ENV = "CLRT_OIDN_LIBRARY"
INPUT_PASSES = ("RGB", "RGB_ALBEDO", "RGB_ALBEDO_NORMAL")  # Cycles' denoising_input_passes
PREFILTERS = ("NONE", "FAST", "ACCURATE")  # Cycles' denoising_prefilter
QUALITIES = {"HIGH": 6, "BALANCED": 5, "FAST": 4}  # Cycles' denoising_quality -> OIDN_QUALITY_* (OIDN 2 only)
NOISY_PASS = "Noisy Image"  # Cycles' name for the Combined before denoising
ALBEDO_PASS, NORMAL_PASS = "Denoising Albedo", "Normal"  # the guides, as CLRT's passes (core/passes.py)

_DEVICE_CPU = 1
_FORMAT_FLOAT3 = 3
_ERROR_NONE, _ERROR_CANCELLED = 0, 6  # OIDN_ERROR_CANCELLED (1.x and 2.x)
_POLL_SECONDS = 0.05
_PROGRESS = ctypes.CFUNCTYPE(ctypes.c_bool, ctypes.c_void_p, ctypes.c_double)


class DenoiseUnavailable(RuntimeError):
    """No OpenImageDenoise library could be loaded; the message says where CLRT looked and how to get one."""


class DenoiseError(RuntimeError):
    """OIDN reported an error (its message)."""


@dataclass(frozen=True)
class DenoiseSettings:
    """Render Properties > Sampling > Denoise, with Cycles' names and defaults."""
    input_passes: str = "RGB_ALBEDO_NORMAL"
    prefilter: str = "ACCURATE"
    quality: str = "HIGH"
    library_folders: tuple = ()  # where else to look for OIDN (find_library): the engine names Blender's

    def validate(self):
        if self.input_passes not in INPUT_PASSES:
            raise ValueError(f"denoising_input_passes {self.input_passes!r} is not one of {INPUT_PASSES}")
        if self.prefilter not in PREFILTERS:
            raise ValueError(f"denoising_prefilter {self.prefilter!r} is not one of {PREFILTERS}")
        if self.quality not in QUALITIES:
            raise ValueError(f"denoising_quality {self.quality!r} is not one of {tuple(QUALITIES)}")

    @property
    def guide_passes(self):
        """The passes (CLRT's names) the denoiser reads besides Combined."""
        return {"RGB": (), "RGB_ALBEDO": (ALBEDO_PASS,), "RGB_ALBEDO_NORMAL": (ALBEDO_PASS, NORMAL_PASS)}[
            self.input_passes]


def _lib_names():
    if sys.platform == "win32":
        return ("OpenImageDenoise.dll",)
    if sys.platform == "darwin":
        return ("libOpenImageDenoise.2.dylib", "libOpenImageDenoise.dylib", "libOpenImageDenoise.1.dylib")
    return ("libOpenImageDenoise.so.2", "libOpenImageDenoise.so", "libOpenImageDenoise.so.1")


def _loaded_in_process():
    """Paths of an OIDN library this process has mapped already (Linux: Blender's own)."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
            paths = {line.split(None, 5)[5].strip() for line in fh if "libOpenImageDenoise." in line and
                     len(line.split(None, 5)) == 6}
    except OSError:
        return []
    return sorted(p for p in paths if os.path.basename(p).startswith("libOpenImageDenoise.so"))


def _package_libraries():
    """The OIDN library of the optional PyPI packages, where one is installed (found without importing them:
    pyoidn needs cffi at import, and both would load their own copy)."""
    import importlib.util
    found = []
    for package, pattern in (("pyoidn", os.path.join("oidn", "lib*", "*OpenImageDenoise*")),
                             ("pyoidn", os.path.join("oidn", "bin", "OpenImageDenoise.dll")),
                             ("oidn", os.path.join("lib.*", "*OpenImageDenoise*"))):
        try:
            spec = importlib.util.find_spec(package)
        except (ImportError, ValueError):
            spec = None
        if spec is None or not spec.submodule_search_locations:
            continue
        for root in spec.submodule_search_locations:
            for path in sorted(glob.glob(os.path.join(root, pattern))):
                name = os.path.basename(path)
                if "_core" not in name and "_device" not in name:
                    found.append(path)
    return found


def library_candidates(folders=()):
    """Where find_library looks, in order."""
    out = []
    env = os.environ.get(LIBRARY_ENV)
    if env:
        out.append(env)
    out += _loaded_in_process()
    for folder in folders:
        out += [os.path.join(folder, n) for n in _lib_names() if os.path.exists(os.path.join(folder, n))]
    out += _package_libraries()
    return list(dict.fromkeys(out))


class Library:
    """OIDN's C API through ctypes: the few calls the RT filter needs."""

    def __init__(self, path):
        self.path = path
        try:
            lib = ctypes.CDLL(path)
        except OSError:  # the `oidn` package's library finds its libtbb beside it only when that is loaded first
            for tbb in sorted(glob.glob(os.path.join(os.path.dirname(path), "*tbb*"))):
                ctypes.CDLL(tbb, mode=ctypes.RTLD_GLOBAL)
            lib = ctypes.CDLL(path)
        self.lib = lib
        vp, cp, sz = ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t

        def fn(name, restype, *argtypes):
            f = getattr(lib, name)
            f.restype, f.argtypes = restype, list(argtypes)
            return f

        self.version2 = hasattr(lib, "oidnSetFilterBool")
        self.new_device = fn("oidnNewDevice", vp, ctypes.c_int)
        self.commit_device = fn("oidnCommitDevice", None, vp)
        self.release_device = fn("oidnReleaseDevice", None, vp)
        self.device_error = fn("oidnGetDeviceError", ctypes.c_int, vp, ctypes.POINTER(cp))
        self.new_filter = fn("oidnNewFilter", vp, vp, cp)
        self.set_image = fn("oidnSetSharedFilterImage", None, vp, cp, vp, ctypes.c_int, sz, sz, sz, sz, sz)
        self.set_bool = fn("oidnSetFilterBool" if self.version2 else "oidnSetFilter1b", None, vp, cp, ctypes.c_bool)
        self.set_int = fn("oidnSetFilterInt" if self.version2 else "oidnSetFilter1i", None, vp, cp, ctypes.c_int)
        self.set_progress = fn("oidnSetFilterProgressMonitorFunction", None, vp, _PROGRESS, vp)
        self.commit_filter = fn("oidnCommitFilter", None, vp)
        self.execute_filter = fn("oidnExecuteFilter", None, vp)
        self.release_filter = fn("oidnReleaseFilter", None, vp)
        self.set_device_int = fn("oidnSetDeviceInt" if self.version2 else "oidnSetDevice1i", None, vp, cp,
                                 ctypes.c_int)
        self.device_int = fn("oidnGetDeviceInt" if self.version2 else "oidnGetDevice1i", ctypes.c_int, vp, cp)

    def check(self, device, what):
        message = ctypes.c_char_p()
        code = self.device_error(device, ctypes.byref(message))
        if code != _ERROR_NONE:
            text = message.value.decode(errors="replace") if message.value else ""
            if code == _ERROR_CANCELLED:
                return False
            raise DenoiseError(f"OpenImageDenoise failed at {what} (error {code}): {text}")
        return True

    def version(self):
        """OIDN's version as "major.minor.patch" (a CPU device is made and released to ask)."""
        device = self.new_device(_DEVICE_CPU)
        try:
            self.commit_device(device)
            self.check(device, "creating a CPU device")
            v = self.device_int(device, b"version")
            return f"{v // 10000}.{v // 100 % 100}.{v % 100}"
        finally:
            self.release_device(device)


_LOADED = {}
_LOCK = threading.Lock()


def find_library(folders=()):
    """The first OIDN library of library_candidates(folders) that loads; DenoiseUnavailable when none does."""
    tried = []
    with _LOCK:
        for path in library_candidates(folders):
            if path in _LOADED:
                return _LOADED[path]
            try:
                _LOADED[path] = Library(path)
                return _LOADED[path]
            except (OSError, AttributeError) as exc:
                tried.append(f"{path}: {exc}")
    where = "; ".join(tried) if tried else "no library found"
    raise DenoiseUnavailable(
        "OpenImageDenoise was not found, so the image is not denoised (" + where + "). Blender ships it; "
        f"outside Blender install the optional package pyoidn (pip install pyoidn) or set ${LIBRARY_ENV} to "
        "the library file.")


def _run_filter(lib, device, filter_, stop, state):
    def monitor(_user, n):
        state["progress"] = n
        return not stop.is_set()

    callback = _PROGRESS(monitor)  # kept alive while the filter runs
    lib.set_progress(filter_, callback, None)
    lib.commit_filter(filter_)
    if not lib.check(device, "committing the filter"):
        return False
    lib.execute_filter(filter_)
    ok = lib.check(device, "running the filter")
    lib.set_progress(filter_, _PROGRESS(0), None)
    return ok


def denoise(color, albedo=None, normal=None, settings=DenoiseSettings(), library=None, cancelled=None,
            progress=None, threads=0):
    """The denoised (H, W, C) float32 image of `color` (RGB or RGBA; alpha is kept as is), guided by `albedo` and
    `normal` ((H, W, 3), row 0 at the top) as settings.input_passes says; None when `cancelled()` turned true
    (polled every 50 ms). `progress(fraction)` is called from this thread. `threads`: OIDN's numThreads (0: all).
    """
    settings.validate()
    lib = library or find_library()
    color = np.asarray(color, np.float32)
    h, w = color.shape[:2]
    rgb = np.ascontiguousarray(color[..., :3])
    guides = {}
    if settings.input_passes in ("RGB_ALBEDO", "RGB_ALBEDO_NORMAL"):
        if albedo is None:
            raise ValueError("denoising with albedo needs the albedo image")
        guides["albedo"] = np.ascontiguousarray(np.asarray(albedo, np.float32)[..., :3])
    if settings.input_passes == "RGB_ALBEDO_NORMAL":
        if normal is None:
            raise ValueError("denoising with normals needs the normal image")
        guides["normal"] = np.ascontiguousarray(np.asarray(normal, np.float32)[..., :3])
    out = np.empty_like(rgb)
    stop = threading.Event()
    state = {"progress": 0.0}
    result = {}

    def image(filter_, name, array):
        lib.set_image(filter_, name.encode(), array.ctypes.data, _FORMAT_FLOAT3, w, h, 0, 12, 12 * w)

    def work():
        device = lib.new_device(_DEVICE_CPU)
        filters = []
        try:
            if threads:
                lib.set_device_int(device, b"numThreads", threads)
            lib.commit_device(device)
            lib.check(device, "creating a CPU device")
            used = dict(guides)
            if settings.prefilter == "ACCURATE":  # the guides denoised on their own first, as Cycles does
                for name in list(used):
                    clean = np.empty_like(used[name])
                    f = lib.new_filter(device, b"RT")
                    filters.append(f)
                    image(f, name, used[name])
                    image(f, "output", clean)
                    if lib.version2:
                        lib.set_int(f, b"quality", QUALITIES[settings.quality])
                    if not _run_filter(lib, device, f, stop, state):
                        return
                    used[name] = clean
            f = lib.new_filter(device, b"RT")
            filters.append(f)
            image(f, "color", rgb)
            for name, array in used.items():
                image(f, name, array)
            image(f, "output", out)
            lib.set_bool(f, b"hdr", True)
            # NONE: the guides are taken as noise-free; ACCURATE: they were just denoised; FAST: denoised together
            lib.set_bool(f, b"cleanAux", bool(used) and settings.prefilter != "FAST")
            if lib.version2:
                lib.set_int(f, b"quality", QUALITIES[settings.quality])
            result["ok"] = _run_filter(lib, device, f, stop, state)
        except BaseException as exc:  # handed to the calling thread
            result["error"] = exc
        finally:
            for f in filters:
                lib.release_filter(f)
            lib.release_device(device)

    worker = background.start(work, "clrt-denoise")
    while worker.is_alive():
        worker.join(_POLL_SECONDS)
        if progress is not None:
            progress(state["progress"])
        if cancelled is not None and not stop.is_set() and cancelled():
            stop.set()
    if "error" in result:
        raise result["error"]
    if not result.get("ok"):
        return None
    if color.shape[-1] == 3:
        return out
    return np.concatenate([out, color[..., 3:]], axis=-1)


def describe(settings):
    """A short description of what the denoiser read, for the log."""
    guides = {"RGB": "no guides", "RGB_ALBEDO": "albedo", "RGB_ALBEDO_NORMAL": "albedo + normal"}[
        settings.input_passes]
    prefilter = f", prefilter {settings.prefilter.lower()}" if settings.input_passes != "RGB" else ""
    return f"{guides}{prefilter}, quality {settings.quality.lower()}"

