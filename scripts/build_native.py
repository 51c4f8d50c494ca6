#!/usr/bin/env python3
"""Build the compiled BVH builder (native/bvh_build.c) and package it as a wheel for this platform.

    python scripts/build_native.py [--out DIR] [--cc CC] [--scalar]

The library is plain C without Python's C-API, loaded by addon/core/native_bvh.py through ctypes, so the wheel is
tagged py3-none-<platform>: one build serves every Python version (Blender 4.2-5.0's 3.11, 5.1+'s 3.13). The
wheel holds one package, `clrt_bvh_builder`, whose LIBRARY names the library file beside it. It is written to
.cache/native (or --out) and its path printed; scripts/setup.sh installs it into .venv, scripts/build_extension.py
bundles it into the Blender extension for this platform.

Linux and macOS with a C compiler (cc, gcc or clang) are supported; Windows is not yet (the numpy builder serves
it). The manylinux tag is the newest glibc symbol version the library references, read from the built file, so
the tag states what it really needs. Only the standard library is needed.
"""

import argparse
import base64
import hashlib
import os
import platform
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "native" / "bvh_build.c"
PACKAGE = "clrt_bvh_builder"
VERSION = "1.0.0"  # the C source's ABI (clrt_bvh_abi_version) is checked at load time as well
FLAGS = ["-O3", "-ffp-contract=off", "-fPIC", "-shared", "-fvisibility=hidden", "-std=c99", "-Wall", "-Wextra"]


def library_name():
    return "libclrt_bvh.dylib" if sys.platform == "darwin" else "libclrt_bvh.so"


def compiler(requested=None):
    for cand in ([requested] if requested else []) + [os.environ.get("CC"), "cc", "gcc", "clang"]:
        if cand and shutil.which(cand):
            return cand
    raise SystemExit("build_native: no C compiler found (set CC or pass --cc)")


def compile_library(out_path, cc=None, scalar=False):
    """Compile the library to out_path. scalar: the portable path without SSE (tests compare it with the other)."""
    cmd = [compiler(cc), *FLAGS, *(["-DCLRT_SCALAR"] if scalar else []), "-o", str(out_path), str(SOURCE), "-lm"]
    subprocess.run(cmd, check=True)
    return out_path


def platform_tag(library):
    """The wheel's platform tag: manylinux_2_<glibc>_<arch> on Linux, the interpreter's own tag elsewhere."""
    if sys.platform.startswith("linux"):
        needed = [tuple(map(int, v)) for v in re.findall(rb"GLIBC_(\d+)\.(\d+)", Path(library).read_bytes())]
        major, minor = max(needed, default=(2, 17))
        minor = max(minor, 17) if major == 2 else minor
        return f"manylinux_{major}_{minor}_{platform.machine()}"
    return sysconfig.get_platform().replace("-", "_").replace(".", "_")


def _record_line(name, data):
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def build_wheel(out_dir, cc=None):
    out_dir.mkdir(parents=True, exist_ok=True)
    lib_path = compile_library(out_dir / library_name(), cc)
    tag = platform_tag(lib_path)
    dist_info = f"{PACKAGE}-{VERSION}.dist-info"
    files = {
        f"{PACKAGE}/__init__.py": (
            '"""CLRT\'s compiled BVH builder (a ctypes library; see addon/core/native_bvh.py)."""\n'
            "import os\n\n"
            f"LIBRARY = os.path.join(os.path.dirname(os.path.abspath(__file__)), {library_name()!r})\n").encode(),
        f"{PACKAGE}/{library_name()}": lib_path.read_bytes(),
        f"{dist_info}/METADATA": (f"Metadata-Version: 2.1\nName: {PACKAGE}\nVersion: {VERSION}\n"
                                  "Summary: CLRT's compiled binned-SAH BVH builder (ctypes library)\n").encode(),
        f"{dist_info}/WHEEL": (f"Wheel-Version: 1.0\nGenerator: clrt-build-native\nRoot-Is-Purelib: false\n"
                               f"Tag: py3-none-{tag}\n").encode(),
    }
    record = [_record_line(name, data) for name, data in files.items()] + [f"{dist_info}/RECORD,,"]
    files[f"{dist_info}/RECORD"] = ("\n".join(record) + "\n").encode()
    wheel = out_dir / f"{PACKAGE}-{VERSION}-py3-none-{tag}.whl"
    for old in out_dir.glob(f"{PACKAGE}-*.whl"):
        old.unlink()
    with zipfile.ZipFile(wheel, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))  # fixed: the same source, the same file
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)
    return wheel


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / ".cache" / "native")
    ap.add_argument("--cc", help="C compiler (default: $CC, cc, gcc or clang)")
    ap.add_argument("--library-only", type=Path, metavar="PATH",
                    help="only compile the library to PATH (no wheel)")
    ap.add_argument("--scalar", action="store_true", help="with --library-only: the portable path without SSE")
    args = ap.parse_args(argv)
    if args.library_only:
        print(compile_library(args.library_only, args.cc, args.scalar))
    else:
        print(build_wheel(args.out, args.cc))


if __name__ == "__main__":
    main()
