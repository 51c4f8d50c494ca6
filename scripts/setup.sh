#!/usr/bin/env bash
# Creates ./.venv with the pinned dependencies (requirements.txt). Idempotent: a second run only checks.
# Needs python3.11 (Blender 4.2-5.0's Python; bpy 5.0.1 exists for it alone) with venv support.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${CLRT_PYTHON:-}
if [ -z "$PY" ]; then
  for cand in python3.11 python3; do
    if command -v "$cand" >/dev/null && "$cand" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
      PY=$cand; break
    fi
  done
fi
if [ -z "$PY" ]; then
  echo "CLRT setup: Python 3.11 is required (bpy 5.0.1 is built for it). Set CLRT_PYTHON to its path." >&2
  exit 1
fi
stamp=.venv/.requirements.sha256
want=$(sha256sum requirements.txt | cut -d' ' -f1)
if ! [ -x .venv/bin/python ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "CLRT setup: installing pinned dependencies into .venv (first run downloads ~400 MB, mostly bpy)" >&2
  "$PY" -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip==24.3.1 >&2
  .venv/bin/python -m pip install -q -r requirements.txt >&2
  echo "$want" > "$stamp"
fi

# The compiled BVH builder (native/bvh_build.c): built into a wheel and installed whenever its source changes.
# Without a C compiler it is left out and the numpy builder serves (core.bvh chooses by itself).
native_stamp=.venv/.native.sha256
native_want=$(cat native/bvh_build.c scripts/build_native.py | sha256sum | cut -d' ' -f1)
if [ "$(cat "$native_stamp" 2>/dev/null)" != "$native_want" ]; then
  if wheel=$(.venv/bin/python scripts/build_native.py); then
    .venv/bin/python -m pip install -q --no-deps --no-index --force-reinstall "$wheel" >&2
    echo "$native_want" > "$native_stamp"
  else
    echo "CLRT setup: the compiled BVH builder was not built (no C compiler?); the numpy builder serves" >&2
  fi
fi

# An OpenCL device that compiles: the PoCL wheel (3.0, LLVM 14) fails on CPUs newer than its LLVM ("unknown target
# CPU 'generic'", e.g. AMD Zen 5). There, Debian's PoCL (3.1 on LLVM 15 in Debian 12, whose packaging picks a
# known CPU target itself) is installed from apt when this runs as root; the ICD loader then lists it first.
if ! .venv/bin/python scripts/check_opencl.py >/tmp/clrt-opencl-check.txt 2>&1; then
  cat /tmp/clrt-opencl-check.txt >&2
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    # Pinned where Debian 12 offers the version this was tested with; another release gets its own candidate.
    pkg=pocl-opencl-icd
    if apt-cache madison pocl-opencl-icd 2>/dev/null | grep -q "3.1-3+deb12u1"; then pkg="pocl-opencl-icd=3.1-3+deb12u1"; fi
    echo "CLRT setup: no OpenCL device here compiles kernels; installing Debian's PoCL ($pkg)" >&2
    { DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$pkg" || { apt-get update -q && \
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$pkg"; }; } >&2 </dev/null
    .venv/bin/python scripts/check_opencl.py >&2 || {
      echo "CLRT setup: still no OpenCL device that compiles kernels (see above)" >&2; exit 1; }
  else
    echo "CLRT setup: no OpenCL device compiles kernels here; install an OpenCL driver (e.g. apt install pocl-opencl-icd)" >&2
    exit 1
  fi
fi
