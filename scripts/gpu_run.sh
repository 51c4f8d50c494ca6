#!/usr/bin/env bash
# The whole GPU run in one call on a machine without PyPI access (such as the device machine): installs the
# wheels carried in .whl/ (scripts/gpu_wheels.sh fetches them: pyopencl and its small dependencies, and Mitsuba 3
# for the peer), registers NVIDIA's OpenCL driver with the ICD loader if no ICD file names it, then runs, each
# under its own time limit and logged to $OUT:
#   bench  scripts/benchmark.py (BVH, compile latency, Mrays/s, samples/s, multi-device rows)
#   peer   scripts/peer_mitsuba.py (Mitsuba 3 cuda_ad_rgb on the same scenes, resolution, spp and depth)
#   tests  the core test suite on the GPU (but test_canonical.py: it tests export code, which needs bpy); $GPU_TESTS
#          names other pytest arguments (default "tests/core -x")
#   instances  scripts/benchmark.py --instances --no-bpy (1000 and 10,000 instances, flat against instanced)
#   ab     scripts/ab_render_time.py: time per sample at 1920x1080 of the trees in $GPU_AB_TREES (default "."),
#          alternately (an older commit's tree: `mkdir ab-base && git archive <commit> addon scripts | tar -x -C ab-base`)
#   det    scripts/determinism.py: --save by the first tree of $GPU_AB_TREES, --check by each other one
#   profile  scripts/gpu_profile.py: cold build time, ptxas registers and spills, time per kernel and samples/s of
#          each kernel program variant ($GPU_PROFILE_VARIANTS, default all)
#   probe  scripts/instances_probe.py: the many-instance render case by case ($GPU_PROBE_CASES, default all;
#          $GPU_PROBE_ARGS adds its other options, such as "--repeat 20 --rounds 6")
#   guard  scripts/buffer_guard_probe.py: every buffer guarded, writes past an end and reads of unwritten memory
#   OUT=out/gpu bash scripts/gpu_run.sh [--meshes DIR]   (GPU_RUN_PARTS="bench peer tests instances" by default)
# Each part's limit: GPU_BENCH_S, GPU_PEER_S, GPU_TESTS_S, GPU_INSTANCES_S, GPU_AB_S, GPU_DET_S, GPU_PROFILE_S,
# GPU_PROBE_S, GPU_GUARD_S (seconds).
# One device call may run 10 minutes: GPU_RUN_PARTS="bench peer" and then "tests instances" fit two calls.
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out/gpu}
PARTS=${GPU_RUN_PARTS:-bench peer tests instances}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
# Everything this run installs, builds or caches goes into a private folder (mktemp -d: 0700, a fresh name), not
# fixed /tmp paths: a wheel, library, ICD file or kernel binary that another user of the machine could plant there
# would run as native code in this run. The kernel cache is therefore cold each run unless $CLRT_CACHE_DIR names
# a folder of one's own.
WORK=$(mktemp -d) || exit 1
trap 'rm -rf "$WORK"' EXIT
if compgen -G ".whl/*.whl" >/dev/null; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$WORK/site" .whl/*.whl || exit 1
  export PYTHONPATH=$WORK/site${PYTHONPATH:+:$PYTHONPATH}
fi
# The compiled BVH builder where the machine has a C compiler (numpy's builder otherwise; the log says which).
if python3 scripts/build_native.py --library-only "$WORK/libclrt_bvh.so" >/dev/null 2>"$OUT/native.log"; then
  export CLRT_BVH_LIBRARY="$WORK/libclrt_bvh.so"
fi
if ! grep -qs nvidia /etc/OpenCL/vendors/*.icd; then
  lib=$(ldconfig -p | awk '/libnvidia-opencl\.so\.1/ {print $NF; exit}')
  [ -n "$lib" ] || lib=$(find / -xdev -name 'libnvidia-opencl.so.1' 2>/dev/null | head -n 1)
  mkdir -p "$WORK/icd" && echo "${lib:-libnvidia-opencl.so.1}" > "$WORK/icd/nvidia.icd"
  export OCL_ICD_VENDORS=$WORK/icd
fi
nvidia-smi -L 2>/dev/null | tee "$OUT/gpus.txt" || true
export CLRT_DEVICE=${CLRT_DEVICE:-NVIDIA}
export CLRT_CACHE_DIR=${CLRT_CACHE_DIR:-$WORK/kernel-cache}
python3 -c 'import sys; sys.path.insert(0, "."); from addon.core import list_devices; print(*list_devices(), sep="\n")' \
  | tee "$OUT/devices.txt"
rc=0
for part in $PARTS; do
  case $part in
    bench) timeout "${GPU_BENCH_S:-330}" python3 scripts/benchmark.py --json "$OUT/bench.json" "$@" 2>&1 | tee "$OUT/bench.log" ;;
    peer) timeout "${GPU_PEER_S:-170}" python3 scripts/peer_mitsuba.py --json "$OUT/mitsuba.json" "$@" 2>&1 | tee "$OUT/mitsuba.log" ;;
    tests) timeout "${GPU_TESTS_S:-300}" python3 -m pytest ${GPU_TESTS:-tests/core -x} -q -p no:cacheprovider \
             --ignore=tests/core/test_canonical.py 2>&1 | tee "$OUT/tests.log"
           rc=${PIPESTATUS[0]} ;;
    ab) timeout "${GPU_AB_S:-400}" python3 scripts/ab_render_time.py ${GPU_AB_TREES:-.} --size 1920x1080 --samples 16 \
          --json "$OUT/ab.json" "$@" 2>&1 | tee "$OUT/ab.log" ;;
    det) trees=(${GPU_AB_TREES:-.})
         timeout "${GPU_DET_S:-240}" python3 "${trees[0]}/scripts/determinism.py" --save "$OUT/determinism" \
           > "$OUT/determinism.log" 2>&1 || rc=1
         for tree in "${trees[@]:1}"; do
           timeout "${GPU_DET_S:-240}" python3 "$tree/scripts/determinism.py" --check "$OUT/determinism" \
             >> "$OUT/determinism.log" 2>&1 || rc=1
         done
         cat "$OUT/determinism.log" ;;
    profile) timeout "${GPU_PROFILE_S:-400}" python3 scripts/gpu_profile.py --json "$OUT/profile.json" \
               ${GPU_PROFILE_VARIANTS:+--variants "$GPU_PROFILE_VARIANTS"} "$@" 2>&1 | tee "$OUT/profile.log" ;;
    probe) timeout "${GPU_PROBE_S:-300}" python3 scripts/instances_probe.py ${GPU_PROBE_CASES:+--cases "$GPU_PROBE_CASES"} \
             ${GPU_PROBE_ARGS:-} \
             2>&1 | tee "$OUT/probe.log" ;;
    guard) timeout "${GPU_GUARD_S:-240}" python3 scripts/buffer_guard_probe.py 2>&1 | tee "$OUT/guard.log"
           [ "${PIPESTATUS[0]}" = 0 ] || rc=1 ;;
    instances) timeout "${GPU_INSTANCES_S:-240}" python3 scripts/benchmark.py --instances --no-bpy --json "$OUT/instances.json" "$@" 2>&1 \
                 | tee "$OUT/instances.log" ;;
  esac
done
exit "$rc"
