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
