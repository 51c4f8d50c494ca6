#!/usr/bin/env bash
# Rebuild the bundled demo scene, demo/demo.blend, with Blender 4.3 (so Blender 4.2+ opens it) and the CLRT
# extension installed (so the scene's CLRT settings -- samples, adaptive sampling, denoising -- are saved in it).
#
#   bash scripts/make_demo_blend.sh [OUT.blend] [ARGS for make_demo_blend.py, e.g. --size 320 180 --samples 8]
#
# Uses $BLENDER if set, else the Blender that scripts/provision_blender.sh provides; the extension goes into a
# throw-away user directory, as in scripts/render_demo_blend.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(realpath -m "${1:-demo/demo.blend}")
shift || true
BLENDER=${BLENDER:-$(bash scripts/provision_blender.sh | tail -1)}
PY=${CLRT_PYTHON:-$( [ -x .venv/bin/python ] && echo .venv/bin/python || echo python3 )}
zip=$("$PY" scripts/build_extension.py --platform linux-x64 --out "$(mktemp -d)/clrt.zip" | tail -1)
user=$(mktemp -d)
trap 'rm -rf "$user" "$(dirname "$zip")"' EXIT
export BLENDER_USER_RESOURCES="$user"
"$BLENDER" --command extension install-file -r user_default -e "$zip" >&2
"$BLENDER" -b --python-exit-code 1 --python scripts/make_demo_blend.py -- "$out" "$@" >&2
echo "$out"
