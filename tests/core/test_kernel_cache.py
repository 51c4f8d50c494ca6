"""The kernel binary cache against broken, foreign and planted entries and directories others control: every bad
entry is deleted and compiled again before the driver sees it (a truncated PoCL binary given to the driver aborts
the process), and a directory someone else may write is refused with one warning."""

import os
import subprocess
import sys
import textwrap
import warnings

import pytest

from addon.core import Device
from addon.core import kernel_cache
from addon.core.kernel_cache import KernelCache, KernelCacheWarning, parse_entry, verified_binary

RENDER_DEFINES = {"BVH_STACK_SIZE": 24, "TLAS_STACK_SIZE": 8}  # as test_device's: PoCL's own cache has it
CONSTANT_PROGRAM = "constant_program.cl"
OTHER_UID = 54321  # no user of the test machine


def only_entry(folder):
    entries = list(folder.glob("*.bin"))
    assert len(entries) == 1, entries
    return entries[0]


def watched_device(info):
    """A fresh Device (a new session) that records every binary handed to the driver."""
    dev = Device(info)
    dev.driver_saw = []
    load = dev._load_binary

    def recording(binary, *args):
        dev.driver_saw.append(bytes(binary))
        return load(binary, *args)
    dev._load_binary = recording
    return dev


def fresh_entry(folder, device, **program):
    Device(device.info).program(**program)
    entry = only_entry(folder)
    header, binary = parse_entry(entry.read_bytes())
    assert header is not None
    return entry, header, binary


def assert_rebuilt(entry, header, dev):
    """The bad entry gave way to a compile, and a good entry for the same inputs replaced it."""
    assert dev.last_build_source == "compiler" and dev.compile_count == 1
    binary, reason = verified_binary(entry.read_bytes(), header["inputs"])
    assert binary is not None, reason
    assert not list(entry.parent.glob("*.tmp"))


@pytest.mark.parametrize("damage", ["truncated", "garbage", "wrong hash"])
def test_a_damaged_entry_never_reaches_the_driver_and_is_rebuilt(damage, tmp_path, monkeypatch, device):
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path))
    entry, header, binary = fresh_entry(tmp_path, device, main=CONSTANT_PROGRAM)
    data = entry.read_bytes()
    if damage == "truncated":  # a full disk or a copy cut short: the header is whole, the binary is not
        entry.write_bytes(data[:len(data) - len(binary) // 2])
    elif damage == "garbage":
        entry.write_bytes(os.urandom(len(data)))
    else:  # a planted binary: same length, one byte of native code changed, the header left as it was
        planted = bytearray(data)
        planted[len(data) - len(binary) // 2] ^= 0xFF
        entry.write_bytes(bytes(planted))
    dev = watched_device(device.info)
    dev.program(main=CONSTANT_PROGRAM)
    assert dev.driver_saw == []
    assert_rebuilt(entry, header, dev)
    # ...and the next session loads the rebuilt entry.
    again = watched_device(device.info)
    again.program(main=CONSTANT_PROGRAM)
    assert again.last_build_source == "disk cache" and len(again.driver_saw) == 1


def test_another_programs_binary_under_the_key_is_rebuilt_not_a_missing_kernel(tmp_path, monkeypatch, device):
    # The render program's entry, then the constant evaluator's binary stored under its key with a header that
    # passes every check (its own hash, the render program's inputs): only the kernels tell them apart.
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path / "render"))
    entry, header, _ = fresh_entry(tmp_path / "render", device, defines=RENDER_DEFINES)
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path / "constant"))
    _, _, other = fresh_entry(tmp_path / "constant", device, main=CONSTANT_PROGRAM)
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path / "render"))
    for foreign in (kernel_cache.entry_bytes(header["inputs"], other), other):  # with a header and bare
        entry.write_bytes(foreign)
        dev = watched_device(device.info)
        program = dev.program(RENDER_DEFINES)
        assert "trace_shadow_rays" in dev.kernels(program)
        assert_rebuilt(entry, header, dev)


def test_the_kernels_a_source_declares():
    source = "/* __kernel void commented(int a) */\n__kernel void a(int x) {}\n// kernel void b(\nkernel  void c (int y) {}"
    from addon.core.device import declared_kernels
    assert declared_kernels(source) == {"a", "c"}


@pytest.mark.parametrize("how", ["another owner", "world-writable", "group-writable", "under an open folder"])
def test_a_directory_others_control_is_refused_with_one_warning(how, tmp_path, monkeypatch, device):
    folder = tmp_path / "shared" / "cache"
    folder.mkdir(parents=True)
    monkeypatch.setenv("CLRT_CACHE_DIR", str(folder))
    Device(device.info).program(main=CONSTANT_PROGRAM)  # a good entry, which must not be read once refused
    entry = only_entry(folder)
    before = entry.read_bytes()
    if how == "another owner":
        os.chown(folder, OTHER_UID, OTHER_UID)
        expected = f"owned by user id {OTHER_UID}"
    elif how == "world-writable":
        os.chmod(folder, 0o777)
        expected = "others may write"
    elif how == "group-writable":
        os.chmod(folder, 0o770)
        expected = "others may write"
    else:  # anyone may rename the cache folder away and put theirs in its place
        os.chmod(folder.parent, 0o777)
        expected = "writable by everyone without the sticky bit"
    dev = watched_device(device.info)
    with pytest.warns(KernelCacheWarning, match=expected) as caught:
        dev.program(main=CONSTANT_PROGRAM)
        dev.program(main=CONSTANT_PROGRAM, extra_source="\n")  # a second program: no second warning
    assert len([w for w in caught if issubclass(w.category, KernelCacheWarning)]) == 1
    assert str(folder) in str(caught[0].message)
    assert dev.driver_saw == [] and dev.compile_count == 2
    assert only_entry(folder).read_bytes() == before  # nothing read, written or deleted there


def test_a_sticky_world_writable_ancestor_is_allowed(tmp_path, monkeypatch):
    # /tmp itself: others may write it, but the sticky bit stops them renaming what is ours.
    os.chmod(tmp_path, 0o1777)
    with warnings.catch_warnings():
        warnings.simplefilter("error", KernelCacheWarning)
        assert KernelCache.open(tmp_path / "cache") is not None


def test_a_new_directory_is_private_whatever_the_umask(tmp_path):
    old = os.umask(0)
    try:
        cache = KernelCache.open(tmp_path / "a" / "kernels")
    finally:
        os.umask(old)
    assert cache is not None
    assert (tmp_path / "a" / "kernels").stat().st_mode & 0o777 == 0o700


def test_an_entry_of_another_owner_is_not_read(tmp_path):
    cache = KernelCache.open(tmp_path / "cache")
    inputs = {"source_and_options": "x"}
    key = kernel_cache.entry_key(inputs)
    assert cache.write(key, inputs, b"native code") and cache.read(key, inputs) == b"native code"
    os.chown(cache.path(key), OTHER_UID, OTHER_UID)
    assert cache.read(key, inputs) is None and not cache.path(key).exists()


def test_a_failed_write_leaves_no_temporary_file(tmp_path):
    # A real write failure: a file size limit (RLIMIT_FSIZE) below the entry's size makes write() fail with
    # EFBIG, as a full disk fails with ENOSPC, after part of the entry reached the temporary file.
    folder = tmp_path / "cache"
    script = textwrap.dedent(f"""
        import resource, signal, sys
        sys.path.insert(0, {os.getcwd()!r})
        from addon.core.kernel_cache import KernelCache, entry_key
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        cache = KernelCache.open({str(folder)!r})
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, resource.RLIM_INFINITY))
        inputs = {{"source_and_options": "x"}}
        print(cache.write(entry_key(inputs), inputs, b"x" * 100000))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
    assert folder.is_dir() and list(folder.iterdir()) == []


def test_a_temporary_file_of_a_killed_writer_is_removed_later(tmp_path):
    cache = KernelCache.open(tmp_path / "cache")
    stale = cache.directory / "0123.4567.tmp"
    stale.write_bytes(b"partial")
    recent = cache.directory / "89ab.cdef.tmp"
    recent.write_bytes(b"being written")
    old = stale.stat().st_mtime - kernel_cache.STALE_TMP_SECONDS - 10
    os.utime(stale, (old, old))
    inputs = {"source_and_options": "y"}
    assert cache.write(kernel_cache.entry_key(inputs), inputs, b"binary")
    assert not stale.exists() and recent.exists()
