"""In-process Blender tests: bpy (Blender as a Python module) renders with CLRT and with Cycles in one process.

Outside CI these skip when bpy is missing; under CI=true a missing bpy fails, because CI must prove this path."""

import os

import pytest

pytestmark = pytest.mark.blender

try:
    import bpy as _bpy  # noqa: F401
except ImportError:
    if os.environ.get("CI", "").lower() != "true":
        collect_ignore_glob = ["test_*.py"]  # the test modules import bpy; outside CI, leave them out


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
    addon.register()
    yield bpy
    addon.unregister()


@pytest.fixture
def fresh(bpy_clrt):
    """An empty scene, set up for quick deterministic renders with either engine."""
    from . import scenes
    return scenes.empty_scene()
