# The body of the `clrt-chroot` runner that scripts/provision_blender.sh writes to BASE/bin/clrt-chroot, after a
# generated header that sets CLRT_CHROOT_ROOT. Not run from here: see provision_blender.sh's header for how the
# runner works (a private mount namespace per call, host paths bound at the same paths, then chroot).
set -u
ROOT=$CLRT_CHROOT_ROOT
die() { printf 'clrt-chroot: %s\n' "$*" >&2; exit 125; }
[ $# -ge 1 ] || die "usage: clrt-chroot CMD [ARGS...]"
[ "$(id -u)" = 0 ] || die "must run as root (chroot + mount namespace)"
[ -f "$ROOT/.clrt-provisioned" ] || die "$ROOT is not provisioned; run scripts/provision_blender.sh"

# Step 1: re-exec ourselves in a private mount namespace.
if [ "${_CLRT_CHROOT_NS:-}" != "$ROOT" ]; then
    export _CLRT_CHROOT_NS=$ROOT
    self=$(readlink -f -- "${BASH_SOURCE[0]}") || die "cannot resolve own path"
    exec unshare --mount --propagation private -- "$BASH" "$self" "$@"
    die "unshare --mount failed"
fi
unset _CLRT_CHROOT_NS

# Step 2 (inside the namespace): mount the pseudo filesystems and bind the host paths.
mount -t proc proc "$ROOT/proc" || die "mount proc failed"
mount --rbind /sys "$ROOT/sys" || die "bind /sys failed"
mount --rbind /dev "$ROOT/dev" || die "bind /dev failed"

BOUND=()
covered() {
    local b
    for b in ${BOUND[@]+"${BOUND[@]}"}; do
        [ "$1" = "$b" ] && return 0
        case $1 in "$b"/*) return 0 ;; esac
    done
    return 1
}
# Succeeds if no existing component of ROOT/$1 is a symlink, so that mkdir/mount can't escape the chroot.
safe_target() {
    local rest=${1#/} cur=$ROOT comp
    while [ -n "$rest" ]; do
        comp=${rest%%/*}
        [ "$comp" = "$rest" ] && rest= || rest=${rest#*/}
        cur=$cur/$comp
        [ -L "$cur" ] && return 1
        [ -e "$cur" ] || return 0
        [ -d "$cur" ] || return 1
    done
    return 0
}
bind_dir() { # host dir -> same path in the chroot
    local d=$1
    covered "$d" && return 0
    [ -d "$d" ] || return 0
    safe_target "$d" || { printf 'clrt-chroot: warning: not exposing %s (symlink in chroot path)\n' "$d" >&2; return 0; }
    mkdir -p -- "$ROOT$d" || return 0
    if mount --bind -- "$d" "$ROOT$d"; then BOUND+=("$d"); else
        printf 'clrt-chroot: warning: could not bind %s\n' "$d" >&2; fi
}
expose() { # make host path $1 (file or dir, may not exist yet) visible at the same path
    local p rest top d g
    case $1 in /*) ;; *) return 0 ;; esac
    p=$(realpath -m -s -- "$1" 2>/dev/null) || return 0
    [ "$p" = / ] && return 0
    case $p/ in "$ROOT"/*) return 0 ;; esac
    covered "$p" && return 0
    rest=${p#/}; top=/${rest%%/*}
    case $top in
        /bin|/boot|/dev|/etc|/lib|/lib32|/lib64|/libx32|/proc|/run|/sbin|/sys|/usr|/var)
            # System tree: bind only the nearest existing directory (its git top level if in a repo), and only
            # if the chroot doesn't already have it (or has it empty).
            d=$p
            while [ ! -d "$d" ]; do d=$(dirname -- "$d"); done
            if g=$(git -C "$d" rev-parse --show-toplevel 2>/dev/null) && [ -n "$g" ]; then
                case $d/ in "$g"/*) d=$g ;; esac
            fi
            case $d in /|/bin|/boot|/dev|/etc|/lib|/lib32|/lib64|/libx32|/proc|/run|/sbin|/sys|/usr|/var) return 0 ;; esac
            case $ROOT/ in "$d"/*) return 0 ;; esac   # never bind an ancestor of the chroot
            if [ -e "$ROOT$d" ] || [ -L "$ROOT$d" ]; then
                [ -d "$ROOT$d" ] && [ ! -L "$ROOT$d" ] && [ -z "$(ls -A -- "$ROOT$d" 2>/dev/null)" ] || return 0
            fi
            bind_dir "$d" ;;
        *)
            bind_dir "$top" ;;
    esac
}

expose /tmp
expose /work
expose "${HOME:-/root}"
expose "${TMPDIR:-/tmp}"
expose "$PWD"
phys_pwd=$(pwd -P 2>/dev/null) && expose "$phys_pwd"
if [ -n "${CLRT_CHROOT_BINDS:-}" ]; then
    IFS=: read -r -a _extra <<<"$CLRT_CHROOT_BINDS"
    for _p in ${_extra[@]+"${_extra[@]}"}; do expose "$_p"; done
fi
for _a in "$@"; do
    case $_a in
        /*) expose "$_a" ;;
        -*=/*) expose "${_a#*=}" ;;
    esac
done

cwd=${PWD:-}
[ -n "$cwd" ] || die "cannot determine the current directory (was it deleted?)"
if [ ! -d "$ROOT$cwd" ]; then
    if [ -n "${phys_pwd:-}" ] && [ -d "$ROOT$phys_pwd" ]; then cwd=$phys_pwd; else
        die "current directory $PWD is not visible inside the chroot"; fi
fi

# Step 3: clean the host-specific environment and exec the command in the chroot.
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
unset LD_PRELOAD LD_LIBRARY_PATH PYTHONHOME PYTHONPATH PYTHONSTARTUP PYTHONUSERBASE VIRTUAL_ENV \
      CONDA_PREFIX CONDA_DEFAULT_ENV CONDA_SHLVL CONDA_EXE CONDA_PYTHON_EXE
for _v in $(compgen -e); do case $_v in PYENV_*) unset "$_v" ;; esac; done
# Keep PoCL's kernel cache apart from a host PoCL (e.g. a pip-installed one) that uses the same $HOME.
export POCL_CACHE_DIR=${POCL_CACHE_DIR:-${XDG_CACHE_HOME:-${HOME:-/root}/.cache}/pocl-clrt-chroot}
unset _v _a _p _extra phys_pwd
exec chroot "$ROOT" /bin/sh -c 'cd "$1" || exit 125; shift; exec "$@"' clrt-chroot "$cwd" "$@"
