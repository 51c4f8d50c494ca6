#!/usr/bin/env bash
# Sets everything up on a fresh machine and renders the bundled demo scene with CLRT to out/demo.png.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python scripts/render_demo.py --out out/demo.png "$@"
