#!/usr/bin/env python3
"""Build the CLRT Blender extension zip: blender_manifest.toml + the addon/ package + bundled wheels.

    python scripts/build_extension.py [--out dist/clrt-<version>.zip] [--platform linux-x64 ...]

The wheels (pyopencl and its small dependencies; not numpy, which Blender ships) are pinned below with their
sha256, downloaded once into a cache (.cache/wheels, or $CLRT_WHEEL_CACHE) with `pip download`, and verified.
They cover CPython 3.11 (Blender 4.2-5.0) and 3.13 (Blender 5.1+) on every platform the manifest declares;
`--platform` builds a smaller zip for some of them (its manifest then declares only those).
Only the standard library is needed (plus pip for the first download).

The compiled BVH builder's wheel (scripts/build_native.py; one py3-none wheel serves every Python) is built here
from native/bvh_build.c for the platform this runs on, when that platform is packaged, and bundled beside them. It
is not in extension_wheels.sha256: that file pins what is downloaded, and this wheel is built from the
repository's own source, not downloaded. Other platforms get no compiled builder and use the numpy one;
`--no-native` leaves it out everywhere.
"""

import argparse
import hashlib
import os
import platform
import re
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYTHONS = ("3.11", "3.13")
# Blender platform -> the pip --platform tag to ask for.
PIP_PLATFORMS = {
    "linux-x64": "manylinux_2_28_x86_64",
    "windows-x64": "win_amd64",
    "macos-arm64": "macosx_11_0_arm64",
    "macos-x64": "macosx_10_15_x86_64",
}
PURE = {"pytools": "2026.1.1", "platformdirs": "4.14.10", "typing_extensions": "4.16.0"}
BINARY = {"pyopencl": "2026.1.4", "siphash24": "1.9"}
WHEEL_RE = re.compile(r"^(?P<name>[^-]+)-(?P<version>[^-]+)-(?P<py>[^-]+)-(?P<abi>[^-]+)-(?P<plat>.+)\.whl$")


def manifest_text():
    return (ROOT / "blender_manifest.toml").read_text(encoding="utf-8")


def manifest_field(text, key):
    m = re.search(rf'^{key}\s*=\s*"([^"]*)"', text, re.M)
    return m.group(1) if m else None


def manifest_platforms(text):
    m = re.search(r"^platforms\s*=\s*\[([^\]]*)\]", text, re.M)
    return re.findall(r'"([^"]+)"', m.group(1)) if m else []


def load_hashes():
    """Pinned sha256 of every wheel file name (scripts/extension_wheels.sha256, `sha256  name` lines)."""
    path = ROOT / "scripts" / "extension_wheels.sha256"
    hashes = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip() and not line.startswith("#"):
                digest, name = line.split()
                hashes[name] = digest
    return hashes


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def pip_download(cache, requirement, python=None, platform=None):
    cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--only-binary=:all:", "--dest",
           str(cache), requirement]
    if python:
        cmd += ["--python-version", python, "--implementation", "cp", "--abi", f"cp{python.replace('.', '')}"]
    if platform:
        cmd += ["--platform", platform]
    subprocess.run(cmd, check=True)


def find_wheel(cache, name, version, python=None, blender_platform=None):
    """The cached wheel file of a pinned package for one Python and platform (pure wheels match any)."""
    for path in sorted(cache.glob("*.whl")):
        m = WHEEL_RE.match(path.name)
        if not m or m["name"].lower().replace("-", "_") != name.lower() or m["version"] != version:
            continue
        if python is None:
            if m["plat"] == "any":
                return path
            continue
        if m["py"] != f"cp{python.replace('.', '')}":
            continue
        plat = m["plat"]
        ok = {"linux-x64": "manylinux" in plat and plat.endswith("x86_64"),
              "windows-x64": plat == "win_amd64",
              "macos-arm64": plat.startswith("macosx") and plat.endswith("arm64"),
              "macos-x64": plat.startswith("macosx") and plat.endswith("x86_64")}[blender_platform]
        if ok:
            return path
    return None


def host_platform():
    """The Blender platform name of this machine, or None for one the manifest does not know."""
    machine = platform.machine().lower()
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64"):
        return "linux-x64"
    if sys.platform == "darwin":
        return "macos-arm64" if machine == "arm64" else "macos-x64"
    if sys.platform == "win32" and machine in ("amd64", "x86_64"):
        return "windows-x64"
    return None


def native_wheel(platforms, out_dir):
    """The compiled BVH builder's wheel for this machine's platform when it is packaged (None otherwise, or where
    build_native cannot build it: Windows for now)."""
    host = host_platform()
    if host not in platforms or host == "windows-x64":
        return None
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import build_native
    finally:
        sys.path.pop(0)
    wheel = build_native.build_wheel(out_dir)
    others = [p for p in platforms if p != host]
    print(f"build_extension: bundled {wheel.name}, built here from native/bvh_build.c for {host}"
          + (f"; {', '.join(others)} use the numpy BVH builder" if others else ""), file=sys.stderr)
    return wheel


def collect_wheels(cache, platforms):
    cache.mkdir(parents=True, exist_ok=True)
    wheels = []
    for name, version in PURE.items():
        path = find_wheel(cache, name, version)
        if path is None:
            pip_download(cache, f"{name}=={version}")
            path = find_wheel(cache, name, version)
        wheels.append(path)
    for platform in platforms:
        for python in PYTHONS:
            for name, version in BINARY.items():
                path = find_wheel(cache, name, version, python, platform)
                if path is None:
                    pip_download(cache, f"{name}=={version}", python, PIP_PLATFORMS[platform])
                    path = find_wheel(cache, name, version, python, platform)
                if path is None:
                    raise SystemExit(f"no {name} {version} wheel for CPython {python} on {platform}")
                wheels.append(path)
    return wheels


def verify(wheels, update):
    hashes = load_hashes()
    missing = []
    for path in wheels:
        digest = sha256(path)
        want = hashes.get(path.name)
        if want is None:
            missing.append(f"{digest}  {path.name}")
        elif want != digest:
            raise SystemExit(f"{path.name}: sha256 {digest} does not match the pinned {want}")
    if missing and update:
        with open(ROOT / "scripts" / "extension_wheels.sha256", "a") as fh:
            fh.write("\n".join(missing) + "\n")
    elif missing:
        raise SystemExit("wheels without a pinned hash (run with --update-hashes after checking them):\n"
                         + "\n".join(missing))


def packaged_manifest(text, wheels, platforms):
    listed = ",\n".join(f'  "./wheels/{p.name}"' for p in wheels)
    text = re.sub(r"^platforms\s*=\s*\[[^\]]*\]", "platforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]",
                  text, flags=re.M)
    return text.replace("\n[permissions]", f"\nwheels = [\n{listed},\n]\n\n[permissions]", 1)


def build(out, platforms, cache, update_hashes=False, native=True):
    text = manifest_text()
    declared = manifest_platforms(text)
    unknown = [p for p in platforms if p not in declared]
    if unknown:
        raise SystemExit(f"platforms {unknown} are not declared in blender_manifest.toml ({declared})")
    wheels = collect_wheels(cache, platforms)
    verify(wheels, update_hashes)
    compiled = native_wheel(platforms, ROOT / ".cache" / "native") if native else None
    if compiled is not None:
        wheels.append(compiled)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("blender_manifest.toml", packaged_manifest(text, wheels, platforms))
        for path in sorted((ROOT / "addon").rglob("*")):
            rel = path.relative_to(ROOT / "addon")
            if path.is_file() and "__pycache__" not in rel.parts and path.suffix != ".pyc":
                z.write(path, rel.as_posix())
        for path in wheels:
            z.write(path, f"wheels/{path.name}", compress_type=zipfile.ZIP_STORED)
    os.replace(tmp, out)
    return out


def main(argv=None):
    text = manifest_text()
    version = manifest_field(text, "version")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "dist" / f"clrt-{version}.zip")
    ap.add_argument("--platform", action="append", choices=sorted(PIP_PLATFORMS),
                    help="only these platforms (repeatable); default: every platform the manifest declares")
    ap.add_argument("--cache", type=Path, default=Path(os.environ.get("CLRT_WHEEL_CACHE", ROOT / ".cache" / "wheels")))
    ap.add_argument("--update-hashes", action="store_true", help="pin the hashes of newly downloaded wheels")
    ap.add_argument("--no-native", action="store_true", help="leave out the compiled BVH builder")
    args = ap.parse_args(argv)
    platforms = args.platform or manifest_platforms(text)
    out = build(args.out, platforms, args.cache, args.update_hashes, native=not args.no_native)
    print(out)


if __name__ == "__main__":
    main()
