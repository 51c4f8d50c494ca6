"""The disk cache of compiled kernel binaries, which must never crash or hijack the program that loads them.

A PoCL or GPU binary carries native code that the driver deserialises with few checks of its own (a truncated PoCL
binary trips an assertion and aborts the process), so nothing reaches the driver that this module has not checked:

- the directory is per user: created 0700, and refused (one warning, then programs are compiled in memory only)
  when another user owns it, when group or others may write it, or when an ancestor lets someone else replace it
  (an ancestor owned by another user than root, or writable by others without the sticky bit);
- every entry is a header and the binary: the header names the format, the SHA-256 and length of the binary, and
  the inputs of the entry's key (source digest, options, device, driver); the bytes go to the driver only when
  all of them match what the caller asks for;
- an entry that fails the check is deleted (the caller compiles and stores a good one); so is one the driver then
  rejects or that lacks a kernel, through `discard`;
- entries are written to a private temporary file that is renamed into place, and removed on every failure (a
  full disk leaves no partial file behind, and a partial file could never pass the length and hash check anyway).
"""

import hashlib
import json
import os
import stat
import tempfile
import time
import warnings
from pathlib import Path

CACHE_ENV = "CLRT_CACHE_DIR"
MAGIC = b"CLRT kernel binary v1\n"
SUFFIX = ".bin"
HEADER_LIMIT = 1 << 16  # bytes; a header line longer than this is garbage, not a header
STALE_TMP_SECONDS = 3600.0  # a temporary file this old was left by a killed process, never by a running write

_warned = set()  # (directory, reason) pairs already warned about: one warning per directory and reason


class KernelCacheWarning(RuntimeWarning):
    """The kernel cache directory was refused: programs are compiled in memory, nothing is read from the disk."""


def default_directory():
    """$CLRT_CACHE_DIR, else $XDG_CACHE_HOME/clrt/kernels, else ~/.cache/clrt/kernels."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "clrt" / "kernels"


def entry_key(inputs):
    """The file name stem of the entry for `inputs` (a dict of strings)."""
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:32]


def entry_bytes(inputs, binary):
    """The stored form of `binary`: the magic line, a JSON header line, then the binary's bytes."""
    binary = bytes(binary)
    header = {"sha256": hashlib.sha256(binary).hexdigest(), "length": len(binary), "inputs": inputs}
    return MAGIC + json.dumps(header, sort_keys=True).encode() + b"\n" + binary


def parse_entry(data):
    """(header dict, binary bytes) of a stored entry, or (None, reason) when it is not one."""
    if not data.startswith(MAGIC):
        return None, "not a CLRT cache entry"
    end = data.find(b"\n", len(MAGIC), len(MAGIC) + HEADER_LIMIT)
    if end < 0:
        return None, "no header"
    try:
        header = json.loads(data[len(MAGIC):end])
    except (ValueError, UnicodeDecodeError):
        return None, "an unreadable header"
    if not isinstance(header, dict) or not isinstance(header.get("inputs"), dict):
        return None, "an unreadable header"
    return header, data[end + 1:]


def verified_binary(data, inputs):
    """The binary of entry `data` if its header matches `inputs` and the binary's length and SHA-256; else
    (None, reason)."""
    header, binary = parse_entry(data)
    if header is None:
        return None, binary
    if header["inputs"] != inputs:
        return None, "the key's inputs differ"
    if header.get("length") != len(binary):
        return None, f"{len(binary)} bytes where the header says {header.get('length')} (truncated or extended)"
    if header.get("sha256") != hashlib.sha256(binary).hexdigest():
        return None, "the binary's SHA-256 differs from the header's"
    return binary, None


def _euid():
    return os.geteuid() if hasattr(os, "geteuid") else None  # Windows: per-user profile folders, no POSIX owners


def directory_refusal(path):
    """Why `path` (an existing directory) cannot hold binaries this process runs, or None when it can."""
    uid = _euid()
    try:
        st = os.stat(path)
    except OSError as exc:
        return f"it cannot be read ({exc.strerror})"
    if not stat.S_ISDIR(st.st_mode):
        return "it is not a directory"
    if uid is None:
        return None
    if st.st_uid != uid:
        return f"it is owned by user id {st.st_uid}, not this user ({uid})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"group or others may write to it (mode {stat.S_IMODE(st.st_mode):o}; chmod 700 fixes it)"
    # An ancestor that someone else may write (without the sticky bit that stops them renaming our entries, as
    # /tmp has) or owns lets them replace the directory. Group-writable ancestors are allowed: a home folder
    # shared with one's own user-private group is common.
    for parent in Path(os.path.abspath(path)).parents:
        try:
            pst = os.stat(parent)
        except OSError:
            continue
        if pst.st_uid not in (uid, 0):
            return f"its ancestor {parent} is owned by user id {pst.st_uid}"
        if pst.st_mode & stat.S_IWOTH and not pst.st_mode & stat.S_ISVTX:
            return f"its ancestor {parent} is writable by everyone without the sticky bit"
    return None


class KernelCache:
    """The cache in one directory; `open()` gives None (after one warning) when the directory is refused."""

    def __init__(self, directory):
        self.directory = Path(directory)

    @classmethod
    def open(cls, directory=None):
        directory = Path(directory) if directory is not None else default_directory()
        try:
            # Every folder this creates is private (~/.cache included, as XDG asks): made 0700 whatever the
            # umask, which masks mkdir's mode and can never narrow what a umask of 0 would leave open.
            for folder in reversed([p for p in (directory, *directory.parents) if not p.exists()]):
                os.mkdir(folder, 0o700)
                os.chmod(folder, 0o700)
        except FileExistsError:
            pass  # another process created it meanwhile: checked below like any existing directory
        except OSError as exc:
            _warn_once(directory, f"it cannot be created ({exc.strerror})")
            return None
        reason = directory_refusal(directory)
        if reason is not None:
            _warn_once(directory, reason)
            return None
        return cls(directory)

    def path(self, key):
        return self.directory / f"{key}{SUFFIX}"

    def read(self, key, inputs):
        """The verified binary stored under `key` for `inputs`, or None (a missing entry, or a bad one, which
        is deleted)."""
        path = self.path(key)
        try:
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0))
        except FileNotFoundError:
            return None
        except OSError:  # a symbolic link (O_NOFOLLOW), a directory, no permission: not an entry of ours
            self.discard(key)
            return None
        try:
            st = os.fstat(fd)
            uid = _euid()
            if not stat.S_ISREG(st.st_mode) or (uid is not None and (
                    st.st_uid != uid or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH))):
                binary = None
            else:
                with os.fdopen(fd, "rb", closefd=False) as f:
                    binary, _ = verified_binary(f.read(), inputs)
        except OSError:
            binary = None
        finally:
            os.close(fd)
        if binary is None:
            self.discard(key)
        return binary

    def write(self, key, inputs, binary):
        """Store `binary` under `key`; False (and nothing left behind) when the disk refuses it."""
        data = entry_bytes(inputs, binary)
        tmp = None
        try:
            fd, tmp = tempfile.mkstemp(prefix=f"{key}.", suffix=".tmp", dir=self.directory)  # mode 0600
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(tmp, self.path(key))
            tmp = None
            return True
        except OSError:
            return False  # the cache is an optimisation: a full or read-only disk must not stop a render
        finally:
            if tmp is not None:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
            self._remove_stale_temporaries()

    def discard(self, key):
        try:
            os.unlink(self.path(key))
        except FileNotFoundError:
            pass
        except OSError:
            pass  # a read-only directory: the entry fails its check again next time, and is compiled again

    def _remove_stale_temporaries(self):
        """Temporary files of processes killed while writing (SIGKILL runs no clean-up)."""
        now = time.time()
        try:
            for tmp in self.directory.glob("*.tmp"):
                try:
                    if now - tmp.lstat().st_mtime > STALE_TMP_SECONDS:
                        tmp.unlink()
                except OSError:
                    pass
        except OSError:
            pass


def _warn_once(directory, reason):
    if (str(directory), reason) in _warned:
        return
    _warned.add((str(directory), reason))
    warnings.warn(f"CLRT: not using the kernel cache {directory}: {reason}. Kernels are compiled in memory for "
                  f"this session only; point ${CACHE_ENV} at a folder of your own to cache them.",
                  KernelCacheWarning, stacklevel=3)
