"""Tests with a real Blender binary: $BLENDER, else the one scripts/provision_blender.sh provides.

Outside CI they skip when no Blender can be provisioned; under CI=true that is a failure."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _ci():
    return os.environ.get("CI", "").lower() == "true"


def _unavailable(reason):
    if _ci():
        pytest.fail(f"CI=true but no Blender binary: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def blender():
    path = os.environ.get("BLENDER")
    if not path:
        try:
            proc = subprocess.run(["bash", str(ROOT / "scripts" / "provision_blender.sh")], capture_output=True,
                                  text=True, timeout=900)
        except (OSError, subprocess.TimeoutExpired) as exc:
            _unavailable(f"provisioning Blender failed: {exc}")
        lines = proc.stdout.strip().splitlines()
        if proc.returncode != 0 or not lines:
            _unavailable(f"provisioning Blender failed (exit {proc.returncode}): {proc.stderr[-2000:]}")
        path = lines[-1]
    if not os.access(path, os.X_OK):
        _unavailable(f"{path} is not executable")
    return path


@pytest.fixture(scope="session")
def extension_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist") / "clrt.zip"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "build_extension.py"), "--out", str(out)], check=True)
    return out


class Blender:
    """Runs the Blender binary with a throw-away user directory that has the extension installed."""

    def __init__(self, binary, user_resources):
        self.binary = binary
        self.env = dict(os.environ, BLENDER_USER_RESOURCES=str(user_resources), PYTHONUNBUFFERED="1")
        self.env.pop("CLRT_DEVICE", None)

    def run(self, *args, env=None, check=True, timeout=300):
        proc = subprocess.run([self.binary, *map(str, args)], capture_output=True, text=True, timeout=timeout,
                              env=dict(self.env, **(env or {})))
        log = proc.stdout + proc.stderr
        if check and proc.returncode != 0:
            raise AssertionError(f"blender {' '.join(map(str, args))} exited {proc.returncode}:\n{log[-4000:]}")
        return proc.returncode, log

    def script(self, blend, expr):
        """`blender -b blend --python-expr expr` failing on a Python error (Blender exits 0 without the flag)."""
        return self.run("-b", blend, "--python-exit-code", "1", "--python-expr", expr)


@pytest.fixture(scope="session")
def installed(blender, extension_zip, tmp_path_factory):
    user = tmp_path_factory.mktemp("blender_user")  # a clean BLENDER_USER_RESOURCES, not ~/.config/blender
    b = Blender(blender, user)
    _, log = b.run("--command", "extension", "install-file", "-r", "user_default", "-e", extension_zip)
    assert "Installed" in log, log
    return b
