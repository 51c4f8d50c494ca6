#!/usr/bin/env bash
# Sets everything up on a fresh machine (pinned Python dependencies into .venv) and runs the whole test suite.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh tests/core -x`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# Where a C compiler exists setup.sh built the compiled BVH builder: its tests must then run, not skip.
if command -v cc >/dev/null || command -v gcc >/dev/null || command -v clang >/dev/null; then
  export CLRT_REQUIRE_COMPILED_BVH=${CLRT_REQUIRE_COMPILED_BVH-1}
fi
exec .venv/bin/python -m pytest "$@"
