#!/usr/bin/env bash
# Render the bundled demo (demo/demo.blend) with CLRT in a real Blender, from a freshly built extension zip.
#
#   bash scripts/render_demo_blend.sh [OUT_DIR]        # writes OUT_DIR/demo_0001.png (default: out/)
#
# Uses $BLENDER if set, else the Blender that scripts/provision_blender.sh provides. Debian's Blender is built
# without OpenImageDenoise, so for it (and unless $CLRT_OIDN_LIBRARY says otherwise) CLRT's denoiser uses the OIDN
# library of the bpy wheel that setup installed into .venv. The extension is installed
# into a throw-away user directory (BLENDER_USER_RESOURCES), so ~/.config/blender stays untouched. Extra
# arguments for the engine go after OUT_DIR, e.g. `bash scripts/render_demo_blend.sh out -- --clrt-device 0`.
set -euo pipefail
cd "$(dirname "$0")/.."
out_dir=$(realpath -m "${1:-out}")
shift || true
if [ -z "${BLENDER:-}" ]; then
    BLENDER=$(bash scripts/provision_blender.sh | tail -1)
    oidn=$(ls .venv/lib/python3*/site-packages/bpy/lib/libOpenImageDenoise.so.2 2>/dev/null | head -1 || true)
    if [ -z "${CLRT_OIDN_LIBRARY:-}" ] && [ -n "$oidn" ]; then
        export CLRT_OIDN_LIBRARY=$(realpath "$oidn")
    fi
fi
PY=${CLRT_PYTHON:-$( [ -x .venv/bin/python ] && echo .venv/bin/python || echo python3 )}
zip=$("$PY" scripts/build_extension.py --platform linux-x64 --out "$(mktemp -d)/clrt.zip" | tail -1)
user=$(mktemp -d)
trap 'rm -rf "$user" "$(dirname "$zip")"' EXIT
export BLENDER_USER_RESOURCES="$user"
"$BLENDER" --command extension install-file -r user_default -e "$zip" >&2
mkdir -p "$out_dir"
"$BLENDER" -b demo/demo.blend -E CLRT -o "$out_dir/demo_####" -F PNG -f 1 "$@" >&2
echo "$out_dir/demo_0001.png"
