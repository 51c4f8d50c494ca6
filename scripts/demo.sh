#!/usr/bin/env bash
# Sets everything up on a fresh machine and renders the bundled demo scene (demo/demo.blend) with CLRT in a real
# Blender: builds the extension zip, installs it into a throw-away Blender user directory, runs
# `blender -b demo/demo.blend -E CLRT -f 1`, and writes out/demo_0001.png.
# Blender is $BLENDER, else Debian's Blender 4.3 that scripts/provision_blender.sh provides (root; about a
# minute the first time). Arguments after the script go to Blender, e.g. `bash scripts/demo.sh -- --clrt-device 0`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec bash scripts/render_demo_blend.sh out "$@"
