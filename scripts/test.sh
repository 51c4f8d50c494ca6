#!/usr/bin/env bash
# Sets everything up on a fresh machine (pinned Python dependencies into .venv) and runs the whole test suite.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh tests/core -x`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python -m pytest "$@"
