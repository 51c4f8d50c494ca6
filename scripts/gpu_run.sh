#!/usr/bin/env bash
# The core test suite and the benchmark on a GPU machine without PyPI access (such as the device machine):
# installs wheels carried in .whl/ (pyopencl and its small dependencies for that machine's Python), registers
# NVIDIA's OpenCL driver with the ICD loader if no ICD file names it, then runs both, logging to $OUT.
#   OUT=out/gpu CLRT_DEVICE=NVIDIA bash scripts/gpu_run.sh [--meshes DIR]
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
if compgen -G ".whl/*.whl" >/dev/null; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/clrt-site .whl/*.whl || exit 1
  export PYTHONPATH=/tmp/clrt-site${PYTHONPATH:+:$PYTHONPATH}
fi
if ! grep -qs nvidia /etc/OpenCL/vendors/*.icd; then
  lib=$(ldconfig -p | awk '/libnvidia-opencl\.so\.1/ {print $NF; exit}')
  [ -n "$lib" ] || lib=$(find / -xdev -name 'libnvidia-opencl.so.1' 2>/dev/null | head -n 1)
  mkdir -p /tmp/clrt-icd && echo "${lib:-libnvidia-opencl.so.1}" > /tmp/clrt-icd/nvidia.icd
  export OCL_ICD_VENDORS=/tmp/clrt-icd
fi
nvidia-smi -L 2>/dev/null || true
export CLRT_DEVICE=${CLRT_DEVICE:-NVIDIA}
export CLRT_CACHE_DIR=${CLRT_CACHE_DIR:-/tmp/clrt-kernel-cache}
python3 -c 'import sys; sys.path.insert(0, "."); from addon.core import list_devices; print(*list_devices(), sep="\n")'
python3 -m pytest tests/core -q -p no:cacheprovider 2>&1 | tee "$OUT/tests.log"
tests_rc=${PIPESTATUS[0]}
python3 scripts/benchmark.py --json "$OUT/bench.json" "$@" 2>&1 | tee "$OUT/bench.log"
exit "$tests_rc"
