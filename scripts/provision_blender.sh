#!/usr/bin/env bash
# provision_blender.sh: provide a real Blender 4.3 binary for the CLI tests on a Debian 12 (bookworm) host.
#
# Bookworm ships no Blender 4.x, so this builds a Debian 13 "trixie" chroot with debootstrap and installs
# trixie's `blender` in it (the Debian build uses trixie's system python3.13 and python3-numpy), plus PoCL
# (the CPU OpenCL driver) and clinfo, so an OpenCL add-on can render inside it. It then writes a wrapper
# that runs like `blender` does.
#
# Usage
#   BLENDER=$(bash scripts/provision_blender.sh | tail -1)   # provision if needed; the wrapper path is the last line
#   "$BLENDER" -b scene.blend -E CYCLES -o /tmp/x/out_#### -f 1
#   scripts/provision_blender.sh --check    # also run the smoke tests (version, Cycles render, numpy, OpenCL)
#   scripts/provision_blender.sh --force    # delete the chroot (unmounting first) and provision it again
#   scripts/provision_blender.sh --remove   # delete the chroot and the wrappers, then exit
#   Run as root: it needs debootstrap, chroot and mount namespaces.
#   If $BLENDER is already set to an executable, the script prints it and exits 0 without doing anything.
#   The last line of stdout is the wrapper's path, and nothing else goes to stdout. Progress goes to stderr.
#
# Where things live (BASE = the parent directory of the chroot)
#   ${CLRT_BLENDER_CHROOT:-/var/cache/clrt/trixie}   the chroot. It is outside the repo, so it survives
#                                                   across CI clones on the same machine.
#   BASE/bin/blender       wrapper: `exec BASE/bin/clrt-chroot /usr/bin/blender "$@"`
#   BASE/bin/clrt-chroot   runs any command inside the chroot, e.g. `clrt-chroot python3 -c ...` or `clrt-chroot clinfo -l`
#   ROOT/.clrt-provisioned stamp, written only after a complete install and passing checks. Later runs take
#                          under 0.1 s. If the recipe below changes, the next run updates the chroot with apt.
#   ROOT/.clrt-ui-packages stamp of the UI test packages (UI_PACKAGES, installed after the rest)
#   BASE/.provision.lock   flock, so concurrent CI jobs don't provision at the same time.
#
# How the wrapper works (and why it leaves no mounts behind)
#   Each call runs in its own private mount namespace (`unshare --mount`). Inside it, the wrapper mounts /proc,
#   rbinds /sys and /dev (so /dev/pts and /dev/shm come along), then bind-mounts these host paths at the SAME
#   absolute paths inside the chroot: /tmp, /work, $HOME, $TMPDIR, the current directory (both the logical and
#   the physical path), every directory in $CLRT_CHROOT_BINDS (a colon-separated list), and every absolute path
#   on the command line (for example `-o /srv/out/x_####` or `--python=/opt/t.py`). Then it does chroot, cd "$PWD",
#   and exec. The mounts exist only inside that namespace and disappear when the command exits. So calling the
#   wrapper twice can never stack mounts, the host's mount table never changes, and no live bind of the host's
#   /dev, /work or repo is ever left under the chroot where an `rm -rf` could reach through it.
#   How a path is exposed: if its top-level directory is not a system directory (/tmp, /work, /root, /home,
#   /opt, /srv, /mnt, ...), that whole top-level directory is bound. A path under /usr, /var, /etc, /run, ...
#   is bound only as its own directory (the git top level if the path is in a repo). This happens only when
#   the chroot doesn't already have that directory, so the chroot's /usr, /var, ... are never shadowed. For
#   example, a CI clone in /var/lib/ci/x still works.
#   Blender's exit code, stdout and stderr pass straight through (the final process *is* blender).
#   Environment: passed through (CLRT_*, PYTHONUNBUFFERED, BLENDER_USER_*, POCL_*, ...). Two exceptions:
#   PATH is reset to the chroot's standard PATH, and host-specific loader/Python settings that would make
#   processes in the chroot load host files through the bound /root are unset (LD_PRELOAD,
#   LD_LIBRARY_PATH, PYTHONPATH, PYTHONHOME, PYTHONSTARTUP, PYTHONUSERBASE, VIRTUAL_ENV, PYENV_*, CONDA_*).
#   (Blender ignores PYTHON* variables anyway unless it is given --python-use-system-env.)
#
# HOME: the host's $HOME (root's is /root) is bound at the same path, and HOME is left as it is. Paths under
#   /root (or a CI clone there) then just work. The host's /root/.pyenv is visible inside but never used,
#   because the variables above are cleared and PATH is reset. The catch is that Blender's user directory
#   (~/.config/blender/4.3: preferences and installed extensions) is the host's /root/.config/blender/4.3, and
#   it persists across CI runs. Tests that install the extension should set
#   BLENDER_USER_RESOURCES="$(mktemp -d)" (it passes through) to get a clean, throw-away user directory.
#
# Pinned (what this recipe installed when it was written, from trixie = Debian 13.8, mirror dated 2026-11-21):
#   blender 4.3.2+dfsg-2 ("Blender 4.3.2" is the first line of `blender --version`), python3.13 3.13.5,
#   python3-numpy 1:2.2.4+ds-1, pocl-opencl-icd 6.0-6 (LLVM/clang 18), clinfo 3.0.25.02.14-1; for the UI tests
#   xvfb, xauth, libgl1-mesa-dri (Mesa llvmpipe), x11-apps and imagemagick (`import -window root` screenshots).
#   The script warns if the installed Blender is not 4.3.x. To pin the exact package version, set
#   CLRT_BLENDER_APT_VERSION (e.g. 4.3.2+dfsg-2).
#
# Environment knobs: CLRT_BLENDER_CHROOT (chroot dir), CLRT_DEBIAN_MIRROR (default http://deb.debian.org/debian),
#   CLRT_DEBIAN_SECURITY_MIRROR (default http://deb.debian.org/debian-security), CLRT_BLENDER_APT_VERSION.
#
# Things to know about Debian's Blender build (they are not wrapper problems):
#   * It is built WITHOUT OpenImageDenoise. With Cycles denoising on (the factory default), a render fails with
#     "Failed to denoise, build has no OpenImageDenoise support". Test scenes must set
#     scene.cycles.use_denoising = False (and scene.cycles.use_preview_denoising for the viewport).
#   * Blender exits 0 when a --python script raises. Pass --python-exit-code 1 to make it fail.
#   * Blender uses the system python3.13, and /usr/lib/python3/dist-packages (numpy 2.2.4) is on its sys.path.
#   * PoCL's kernel cache is $POCL_CACHE_DIR, which defaults to ~/.cache/pocl-clrt-chroot on the host.
#
# Timing on a 2-core VM (deb.debian.org at about 25 MB/s): a fresh provision takes about 75 s (debootstrap 25 s,
# apt 45 s for 392 MB of downloads, 1.8 GB installed). When already provisioned it takes under 0.1 s.
# After an interrupted run, the next one resumes the apt step (about 15 s) or starts over.
set -euo pipefail

SUITE=trixie
MIRROR=${CLRT_DEBIAN_MIRROR:-http://deb.debian.org/debian}
SECURITY_MIRROR=${CLRT_DEBIAN_SECURITY_MIRROR:-http://deb.debian.org/debian-security}
BLENDER_PKG=blender${CLRT_BLENDER_APT_VERSION:+=$CLRT_BLENDER_APT_VERSION}
PACKAGES=("$BLENDER_PKG" python3 python3-numpy pocl-opencl-icd ocl-icd-libopencl1 clinfo)
RECIPE_VERSION=2
RECIPE="v$RECIPE_VERSION $SUITE ${PACKAGES[*]}"
# The UI tests (tests/cli/test_viewport_ui.py) run Blender's full interface on a virtual X server with Mesa's
# software OpenGL and take screenshots of the whole screen (ImageMagick's `import -window root`). These packages
# have a recipe and stamp of their own: adding them to a provisioned chroot is one apt-get install, which neither
# stops the processes running in it nor changes the main recipe.
UI_PACKAGES=(xvfb xauth libgl1-mesa-dri x11-apps imagemagick)
UI_RECIPE="ui-v1 ${UI_PACKAGES[*]}"
EXPECT_BLENDER_SERIES=4.3
STD_PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin

log() { printf '[provision_blender] %s\n' "$*" >&2; }
die() { printf '[provision_blender] ERROR: %s\n' "$*" >&2; exit 1; }

usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0" >&2; }

ACTION=provision
CHECK=0
for arg in "$@"; do
    case $arg in
        --check) CHECK=1 ;;
        --force) ACTION=force ;;
        --remove) ACTION=remove ;;
        -h|--help) usage; exit 0 ;;
        *) usage; die "unknown argument: $arg" ;;
    esac
done

# Use $BLENDER if it is already set to an executable.
if [ "$ACTION" = provision ] && [ -n "${BLENDER:-}" ]; then
    if [ -x "$BLENDER" ] && [ ! -d "$BLENDER" ]; then
        [ "$CHECK" = 1 ] && log "BLENDER is set; --check only applies to the chroot, skipping it"
        log "using BLENDER=$BLENDER from the environment"
        printf '%s\n' "$BLENDER"
        exit 0
    fi
    log "BLENDER=$BLENDER is not an executable; ignoring it and provisioning the chroot"
fi

[ "$(id -u)" = 0 ] || die "must run as root (debootstrap, chroot and mount namespaces need it)"

# ---------------------------------------------------------------------------------------------------------
# Paths and safety guards
ROOT=$(realpath -m -- "${CLRT_BLENDER_CHROOT:-/var/cache/clrt/trixie}")
case $ROOT in
    *[[:space:]]*|*\\*) die "CLRT_BLENDER_CHROOT must not contain whitespace or backslashes: '$ROOT'" ;;
esac
BASE=$(dirname -- "$ROOT")
SCRIPTS=$(cd "$(dirname -- "${BASH_SOURCE[0]}")" && pwd -P)  # this script's folder (the runner's body)
BIN=$BASE/bin
WRAPPER=$BIN/blender
CHROOT_RUNNER=$BIN/clrt-chroot
STAMP=$ROOT/.clrt-provisioned
UI_STAMP=$ROOT/.clrt-ui-packages
STAGE_BOOTSTRAP=$ROOT/.clrt-debootstrap-done
MARKER=$ROOT/.clrt-chroot   # written before debootstrap; we only ever delete a directory that has it

guard_root() {
    local p
    # Not /, not a top-level directory, and never an ancestor of (or equal to) a directory we care about.
    [ "$(printf '%s' "$ROOT" | tr -cd / | wc -c)" -ge 2 ] ||
        die "refusing to use a top-level directory as the chroot: $ROOT"
    for p in "$HOME" "$PWD" "$(pwd -P)" /tmp /work /root /home /usr /etc /var /dev /proc /sys \
             "$(cd "$(dirname -- "$0")" && pwd -P)"; do
        [ -n "$p" ] || continue
        case "$p/" in
            "$ROOT"/*) die "refusing to use $ROOT as the chroot: it contains $p" ;;
        esac
    done
}
guard_root

# Print the mount points at or below $1, deepest first (decoding mountinfo's octal escapes).
mounts_under() {
    awk -v r="$1" '
        function unesc(s,   out, i, c) {
            out = ""
            for (i = 1; i <= length(s); i++) {
                c = substr(s, i, 1)
                if (c == "\\" && substr(s, i + 1, 3) ~ /^[0-7][0-7][0-7]$/) {
                    out = out sprintf("%c", (substr(s, i+1, 1) * 64) + (substr(s, i+2, 1) * 8) + substr(s, i+3, 1))
                    i += 3
                } else out = out c
            }
            return out
        }
        { t = unesc($5); if (t == r || index(t, r "/") == 1) print length(t) "\t" t }
    ' /proc/self/mountinfo | sort -rn -k1,1 | cut -f2-
}

# Unmount everything below the chroot. An interrupted debootstrap leaves proc/sys there (in the host
# namespace), and so could an older wrapper. Fails if anything stays mounted.
unmount_all_under() {
    local pass t left
    for pass in 1 2 3; do
        left=$(mounts_under "$ROOT")
        [ -z "$left" ] && return 0
        while IFS= read -r t; do
            [ -n "$t" ] || continue
            log "unmounting leftover mount $t"
            umount -- "$t" 2>/dev/null || umount -l -- "$t" 2>/dev/null || true
        done <<<"$left"
    done
    left=$(mounts_under "$ROOT")
    [ -z "$left" ] || die "could not unmount under $ROOT: $left"
}

# Print the PIDs of processes whose root directory is the chroot (e.g. a dpkg orphaned by an interrupted
# run; apt starts dpkg in its own session, so killing the provisioner's process group may leave it behind).
chroot_pids() {
    local p r
    for p in /proc/[0-9]*; do
        r=$(readlink "$p/root" 2>/dev/null) || continue
        case $r/ in "$ROOT"/*) printf '%s\n' "${p#/proc/}" ;; esac
    done
}

# Before the chroot is changed or deleted: wait up to 30 s for processes running in it, then stop them.
stop_chroot_procs() {
    local pids i
    pids=$(chroot_pids)
    [ -n "$pids" ] || return 0
    log "waiting for processes still running in $ROOT: $(echo $pids)"
    for i in $(seq 30); do
        sleep 1
        pids=$(chroot_pids)
        [ -n "$pids" ] || return 0
    done
    log "terminating them: $(echo $pids)"
    kill -TERM $pids 2>/dev/null || true
    sleep 5
    pids=$(chroot_pids)
    if [ -n "$pids" ]; then kill -KILL $pids 2>/dev/null || true; sleep 1; fi
    [ -z "$(chroot_pids)" ] || die "processes are still running in $ROOT: $(echo $(chroot_pids))"
}

# Delete the chroot directory safely.
safe_wipe() {
    [ -e "$ROOT" ] || return 0
    [ -d "$ROOT" ] && [ ! -L "$ROOT" ] || die "$ROOT exists and is not a directory; remove it yourself"
    if [ ! -e "$MARKER" ] && [ -n "$(ls -A -- "$ROOT")" ]; then
        die "$ROOT is not empty and was not created by this script (no $(basename "$MARKER")); remove it yourself or set CLRT_BLENDER_CHROOT"
    fi
    stop_chroot_procs
    unmount_all_under
    # Check again right before deleting: nothing at all may be mounted under ROOT. Bind mounts of /tmp,
    # /work or /root are on the same filesystem, so --one-file-system alone would not protect them.
    [ -z "$(mounts_under "$ROOT")" ] || die "mounts appeared under $ROOT; not deleting"
    log "deleting $ROOT"
    rm -rf --one-file-system -- "$ROOT"
    [ ! -e "$ROOT" ] || die "could not delete $ROOT completely"
}

# Run a command inside the chroot for provisioning: a private mount namespace with only proc, sys and dev,
# and a clean environment.
chroot_run() {
    cat /etc/resolv.conf >"$ROOT/etc/resolv.conf" 2>/dev/null || true
    env -i PATH="$STD_PATH" HOME=/root LANG=C.UTF-8 TERM=dumb DEBIAN_FRONTEND=noninteractive \
        ${http_proxy:+http_proxy="$http_proxy"} ${https_proxy:+https_proxy="$https_proxy"} \
        ${no_proxy:+no_proxy="$no_proxy"} \
        unshare --mount --propagation private -- /bin/sh -c '
            set -e
            r=$1; shift
            mount -t proc proc "$r/proc"
            mount --rbind /sys "$r/sys"
            mount --rbind /dev "$r/dev"
            exec chroot "$r" "$@"
        ' chroot_run "$ROOT" "$@"
}

# ---------------------------------------------------------------------------------------------------------
# The wrappers (written on every run and replaced atomically only if their content changed)
write_file_if_changed() { # dest mode < content
    local dest=$1 mode=$2 tmp
    tmp=$(mktemp "$dest.XXXXXX")
    cat >"$tmp"
    chmod "$mode" "$tmp"
    if [ -f "$dest" ] && cmp -s "$tmp" "$dest"; then rm -f "$tmp"; else mv -f "$tmp" "$dest"; fi
}

write_wrappers() {
    mkdir -p "$BIN"
    {
        printf '#!/usr/bin/env bash\n'
        printf '# Generated by scripts/provision_blender.sh (CLRT). Do not edit; re-run the provisioner instead.\n'
        printf '# Usage: clrt-chroot CMD [ARGS...]   runs CMD inside the %s chroot, with the host paths\n' "$SUITE"
        printf '# /tmp, /work, $HOME, $PWD, $TMPDIR, $CLRT_CHROOT_BINDS and absolute-path arguments visible at the\n'
        printf '# same paths. The mounts live in a private mount namespace and vanish when CMD exits.\n'
        printf 'CLRT_CHROOT_ROOT=%q\n' "$ROOT"
        cat "$SCRIPTS/clrt_chroot_runner.sh"
    } | write_file_if_changed "$CHROOT_RUNNER" 0755

    {
        printf '#!/bin/sh\n'
        printf '# Generated by scripts/provision_blender.sh (CLRT): Blender %s from Debian %s, run in a chroot.\n' \
            "$EXPECT_BLENDER_SERIES" "$SUITE"
        printf 'exec %q /usr/bin/blender "$@"\n' "$CHROOT_RUNNER"
    } | write_file_if_changed "$WRAPPER" 0755
}

# ---------------------------------------------------------------------------------------------------------
# Provisioning steps
ensure_host_tools() {
    local t
    for t in unshare chroot flock mount umount realpath; do
        command -v "$t" >/dev/null || die "missing host tool: $t"
    done
    if ! command -v debootstrap >/dev/null; then
        log "installing debootstrap on the host (apt-get)"
        apt-get update -q >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap >&2 ||
            die "could not install debootstrap"
    fi
    [ -e "/usr/share/debootstrap/scripts/$SUITE" ] || die "this debootstrap does not know '$SUITE'"
}

do_debootstrap() {
    safe_wipe
    mkdir -p -- "$ROOT"
    printf 'CLRT Blender chroot, created by scripts/provision_blender.sh on %s\n' "$(date -u +%FT%TZ)" >"$MARKER"
    log "debootstrap --variant=minbase $SUITE $ROOT $MIRROR (a few minutes)"
    local t0=$SECONDS
    # In a private mount namespace, so that an interrupted debootstrap can't leave proc/sys mounted.
    unshare --mount --propagation private -- \
        debootstrap --variant=minbase --components=main --merged-usr "$SUITE" "$ROOT" "$MIRROR" >&2 ||
        die "debootstrap failed (rerun to retry from scratch)"
    log "debootstrap done in $((SECONDS - t0))s"
    date -u +%FT%TZ >"$STAGE_BOOTSTRAP"
}

configure_chroot() {
    cat >"$ROOT/etc/apt/sources.list" <<EOF
deb $MIRROR $SUITE main
deb $MIRROR $SUITE-updates main
deb $SECURITY_MIRROR $SUITE-security main
EOF
    cat >"$ROOT/etc/apt/apt.conf.d/90clrt" <<'EOF'
APT::Install-Recommends "false";
APT::Install-Suggests "false";
Acquire::Retries "3";
Acquire::Languages "none";
EOF
    # No docs/man pages/translations of packages: smaller, a bit faster. (Blender's own files are elsewhere.)
    mkdir -p "$ROOT/etc/dpkg/dpkg.cfg.d"
    cat >"$ROOT/etc/dpkg/dpkg.cfg.d/90clrt-nodoc" <<'EOF'
path-exclude=/usr/share/doc/*
path-include=/usr/share/doc/*/copyright
path-exclude=/usr/share/man/*
path-exclude=/usr/share/info/*
path-exclude=/usr/share/lintian/*
EOF
    # minbase has no /etc/mtab; Blender reads it to list mounted file systems (else it warns).
    [ -e "$ROOT/etc/mtab" ] || ln -sfn ../proc/self/mounts "$ROOT/etc/mtab"
    printf '#!/bin/sh\nexit 101\n' >"$ROOT/usr/sbin/policy-rc.d"
    chmod 755 "$ROOT/usr/sbin/policy-rc.d"
}

install_packages() {
    local t0=$SECONDS
    log "apt-get install ${PACKAGES[*]} (inside the chroot)"
    chroot_run dpkg --configure -a >&2 || true
    chroot_run apt-get update -q >&2 || return 1
    chroot_run apt-get install -y -q --no-install-recommends "${PACKAGES[@]}" >&2 || return 1
    chroot_run apt-get clean >&2 || true
    log "packages installed in $((SECONDS - t0))s"
}

verify() { # quick sanity check; prints the Blender version line on stdout
    local v
    v=$("$WRAPPER" -b --factory-startup --version 2>/dev/null | grep -m1 '^Blender ') ||
        { log "'blender -b --version' failed inside the chroot"; return 1; }
    case $v in
        "Blender $EXPECT_BLENDER_SERIES".*|"Blender $EXPECT_BLENDER_SERIES") ;;
        *) log "WARNING: expected Blender $EXPECT_BLENDER_SERIES.x, got '$v'" ;;
    esac
    "$CHROOT_RUNNER" python3 -c 'import numpy' 2>/dev/null || { log "numpy import failed in the chroot"; return 1; }
    printf '%s\n' "$v"
}

smoke_tests() {
    local dir rc=0
    dir=$(mktemp -d /tmp/clrt-blender-check.XXXXXX)
    log "smoke tests in $dir"
    "$WRAPPER" -b --version >&2 || rc=1
    "$CHROOT_RUNNER" python3 -c 'import sys, numpy; print("python", sys.version.split()[0], "numpy", numpy.__version__)' >&2 || rc=1
    "$CHROOT_RUNNER" clinfo -l >&2 || rc=1
    cat >"$dir/render.py" <<'EOF'
import bpy, sys
out = sys.argv[sys.argv.index("--") + 1]
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 4
scene.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise
scene.render.resolution_x = scene.render.resolution_y = 32
scene.render.resolution_percentage = 100
scene.render.image_settings.file_format = "PNG"
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
print("CLRT_SMOKE_RENDERED", out)
EOF
    "$WRAPPER" -b --factory-startup --python-exit-code 1 --python "$dir/render.py" -- "$dir/out.png" >&2 || rc=1
    if [ -s "$dir/out.png" ]; then log "Cycles render OK: $dir/out.png ($(stat -c %s "$dir/out.png") bytes)"; else
        log "Cycles render FAILED: $dir/out.png missing"; rc=1; fi
    [ $rc = 0 ] && rm -rf -- "$dir"
    return $rc
}

# ---------------------------------------------------------------------------------------------------------
mkdir -p -- "$BASE"
exec 9>"$BASE/.provision.lock"
flock -w 3600 9 || die "timed out waiting for $BASE/.provision.lock"

if [ "$ACTION" = remove ]; then
    safe_wipe
    rm -f -- "$WRAPPER" "$CHROOT_RUNNER"
    log "removed $ROOT and the wrappers in $BIN"
    exit 0
fi
[ "$ACTION" = force ] && safe_wipe

T_START=$SECONDS
write_wrappers
if [ -f "$STAMP" ] && [ "$(sed -n 's/^recipe=//p' "$STAMP")" = "$RECIPE" ] && [ -x "$ROOT/usr/bin/blender" ]; then
    log "already provisioned: $(sed -n 's/^blender=//p' "$STAMP") in $ROOT"
else
    ensure_host_tools
    rm -f -- "$STAMP"
    reused=0
    if [ -f "$STAGE_BOOTSTRAP" ] && [ -e "$MARKER" ] && [ -x "$ROOT/usr/bin/apt-get" ]; then
        log "reusing the existing debootstrap in $ROOT (resuming or updating the install)"
        stop_chroot_procs
        unmount_all_under
        reused=1
    else
        do_debootstrap
    fi
    configure_chroot
    if ! install_packages; then
        # A failed install on a fresh debootstrap is most likely the network: keep the chroot so the next
        # run resumes. On a reused chroot, it may be broken: start from scratch, once.
        [ "$reused" = 1 ] || die "package installation failed (rerun to resume)"
        log "install failed on the reused chroot; redoing it from scratch"
        do_debootstrap
        configure_chroot
        install_packages || die "package installation failed (rerun to resume)"
    fi
    # The wrapper refuses to run without the stamp, so write a provisional one for verify().
    printf 'recipe=pending\n' >"$STAMP"
    if ! version=$(verify); then rm -f -- "$STAMP"; die "verification failed"; fi
    {
        printf 'recipe=%s\n' "$RECIPE"
        printf 'blender=%s\n' "$version"
        printf 'blender_deb=%s\n' "$(chroot_run dpkg-query -W -f '${Version}' blender 2>/dev/null || true)"
        printf 'date=%s\n' "$(date -u +%FT%TZ)"
    } >"$STAMP.tmp"
    mv -f -- "$STAMP.tmp" "$STAMP"
    log "provisioned $version in $ROOT in $((SECONDS - T_START))s"
fi

if [ "$(cat "$UI_STAMP" 2>/dev/null)" != "$UI_RECIPE" ]; then
    log "apt-get install ${UI_PACKAGES[*]} (for the UI tests, inside the chroot)"
    { chroot_run apt-get update -q && chroot_run apt-get install -y -q --no-install-recommends "${UI_PACKAGES[@]}"; } >&2 ||
        die "installing the UI test packages failed (rerun to retry)"
    chroot_run apt-get clean >&2 || true
    printf '%s\n' "$UI_RECIPE" >"$UI_STAMP"
fi

if [ "$CHECK" = 1 ]; then
    smoke_tests || die "smoke tests failed"
    log "smoke tests passed"
fi
printf '%s\n' "$WRAPPER"
