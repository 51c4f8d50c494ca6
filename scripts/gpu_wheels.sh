#!/usr/bin/env bash
# Fetches the wheels that scripts/gpu_run.sh installs on a GPU machine without PyPI (Python 3.12, x86-64 Linux)
# into .whl/ (git-ignored): pyopencl and its small dependencies as pinned in requirements.txt, and the peer,
# Mitsuba 3 with Dr.Jit, whose wheel is repacked without the variants and plugins the peer run never loads
# (spectral/mono/polarized and LLVM variants, volumes, curves, SDFs, sky models) so that everything carried stays
# under the device tool's 64 MiB.
#   bash scripts/gpu_wheels.sh            # then: run gpu_run.sh with carry [".whl", ".bench-meshes"]
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${CLRT_PYTHON:-python3}
pin() { grep -E "^$1==" requirements.txt | head -n 1; }
mkdir -p .whl
fetch() {
    "$PY" -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
        --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
        --platform manylinux2014_x86_64 -d "$1" "${@:2}"
}
fetch .whl "$(pin pyopencl)" "$(pin platformdirs)" "$(pin pytools)" "$(pin siphash24)" "$(pin typing_extensions)"
fetch .whl drjit==1.5.0
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fetch "$tmp" mitsuba==3.9.1
wheel=$(ls "$tmp"/mitsuba-*.whl)
"$PY" - "$wheel" .whl <<'EOF'
import re, sys, zipfile
from pathlib import Path
src, out = Path(sys.argv[1]), Path(sys.argv[2])
drop = re.compile(r"mitsuba/(llvm_ad_|.*(mono|spectral|polarized)[^/]*\.so$|include/|cmake/|pkgconfig/|"
                  r"mitsuba_stubs/|.*\.pyi$|data/srgb\.coeff$|plugins/(ellipsoids|volpath|sdfgrid|sunsky|"
                  r"timed_sunsky|bsplinecurve|linearcurve|hair|measured|ptracer|prb|aov|stokes|moment))")
with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out / src.name, "w", zipfile.ZIP_DEFLATED) as zout:
    for item in zin.infolist():
        if not drop.match(item.filename):
            zout.writestr(item, zin.read(item.filename))
EOF
du -sh .whl
