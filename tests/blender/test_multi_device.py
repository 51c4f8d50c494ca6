"""A Blender render on several OpenCL devices: the preferences list every device with a checkbox (GPUs ticked
by default, else the first device), $CLRT_DEVICE takes a list, and a frame split over two PoCL sub-devices
(clCreateSubDevices of the CPU device) equals the one-device frame up to float summation order, with the log
naming each device and its share of the samples."""

import numpy as np
import pytest

from . import scenes

pytestmark = pytest.mark.blender


def test_preferences_list_every_device_with_the_default_ticked(bpy_clrt, monkeypatch):
    from addon.core import list_devices
    from addon.ui import preferences
    addons = bpy_clrt.context.preferences.addons
    if addons.get("addon") is None:  # the tests register the package directly: give it its preferences entry
        addons.new().module = "addon"
    prefs = addons["addon"].preferences
    prefs.devices.clear()
    devices = list_devices()
    prefs.refresh_devices(devices)
    gpus = [d.key for d in devices if d.kind == "GPU"]
    assert [e.key for e in prefs.devices] == [d.key for d in devices]
    assert [e.key for e in prefs.devices if e.use] == (gpus or [devices[0].key])
    prefs.refresh_devices(devices)  # a second look adds nothing and keeps the user's ticks
    assert len(prefs.devices) == len(devices)
    assert preferences._devices()[1] is None
    from addon import settings
    monkeypatch.delenv("CLRT_DEVICE", raising=False)
    for e in prefs.devices:
        e.use = True
    assert settings.device_spec() == ",".join(d.key for d in devices)  # what the renders use
    for e in prefs.devices:
        e.use = False
    assert settings.device_spec() is None  # nothing ticked: the default choice
    prefs.devices.clear()


def test_a_frame_on_two_sub_devices_is_the_one_device_frame(fresh, bpy_clrt, tmp_path, monkeypatch, capfd):
    from addon.core import list_devices
    cpu = next(d for d in list_devices() if d.kind == "CPU")
    scene = scenes.box_with_area_light(40, 30)
    monkeypatch.setenv("CLRT_DEVICE", cpu.key)
    one = scenes.render(scene, "CLRT", 12, seed=4, path=str(tmp_path / "one.exr"))
    capfd.readouterr()
    monkeypatch.setenv("CLRT_DEVICE", f"{cpu.key}/1")
    split = scenes.render(scene, "CLRT", 12, seed=4, path=str(tmp_path / "split.exr"))
    log = capfd.readouterr().out
    assert log.count("sub-device") == 2 and "samples)" in log, log
    for name in ("Combined", "Depth", "Normal"):
        a, b = one[name].astype(np.float64), split[name].astype(np.float64)
        # Float summation order only (see tests/core/test_multi_device.py: measured 2e-6 at most).
        np.testing.assert_allclose(b, a, rtol=1e-5, atol=1e-5 * np.abs(a).max(), err_msg=name)
