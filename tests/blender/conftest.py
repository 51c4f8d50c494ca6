"""In-process Blender tests: bpy (Blender as a Python module) renders with CLRT and with Cycles in one process.

Outside CI these are left out when bpy is missing, and the end of pytest's summary says so in red (how many
modules and test functions); under CI=true a missing bpy fails, because CI must prove this path."""

import os
import re
from pathlib import Path

import pytest

_LEFT_OUT = None  # (why, modules) when bpy is missing outside CI

try:
    import bpy as _bpy  # noqa: F401
except ImportError as _exc:
    if os.environ.get("CI", "").lower() != "true":
        collect_ignore_glob = ["test_*.py"]  # the test modules import bpy; outside CI, leave them out
        _LEFT_OUT = (str(_exc), sorted(Path(__file__).parent.glob("test_*.py")))


def pytest_collection_modifyitems(config, items):
    """Every test under tests/blender carries the `blender` marker, whether or not its module says so (a
    pytestmark here in conftest.py would not apply to the modules)."""
    here = Path(__file__).resolve().parent
    for item in items:
        if here in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.blender)


def pytest_report_header(config):
    if _LEFT_OUT:
        return f"bpy is not importable ({_LEFT_OUT[0]}): the {len(_LEFT_OUT[1])} tests/blender modules are left out"


def pytest_terminal_summary(terminalreporter):
    if not _LEFT_OUT:
        return
    why, modules = _LEFT_OUT
    functions = sum(len(re.findall(r"^def test_", m.read_text(), re.M)) for m in modules)
    terminalreporter.write_sep(
        "!", f"LEFT OUT: {len(modules)} tests/blender modules ({functions} test functions, more with parameters): "
             f"bpy is not importable ({why}); install bpy, or run with CI=true to make this a failure",
        red=True, bold=True)


def _import_bpy():
    try:
        import bpy  # noqa: F401
    except ImportError as exc:
        if os.environ.get("CI", "").lower() == "true":
            raise RuntimeError(f"CI=true but bpy cannot be imported: {exc}") from exc
        pytest.skip(f"bpy (Blender as a Python module) is not installed: {exc}", allow_module_level=True)
    return bpy


@pytest.fixture(scope="session")
def bpy_clrt():
    """bpy with the CLRT add-on registered from the repository (package `addon`)."""
    bpy = _import_bpy()
    import addon
    from addon.engine import CLRTRenderEngine
    addon.register()
    CLRTRenderEngine.keep_last_export = True  # tests read the export of the render they made
    yield bpy
    CLRTRenderEngine.keep_last_export = False
    addon.unregister()


@pytest.fixture
def fresh(bpy_clrt):
    """An empty scene, set up for quick deterministic renders with either engine."""
    from . import scenes
    return scenes.empty_scene()
