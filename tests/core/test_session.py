"""The bpy-free frame session (core/session.py): device fallback on memory, tiles and their seeds, the BVH cache,
cancel in each phase and the time limit, with a recording FrameHost standing in for Blender."""

import dataclasses
import threading

import numpy as np
import pytest

from addon.core import Device, DeviceMemoryError, RenderSettings, point_light, session
from addon.core.device import DeviceInfo
from addon.core.integrator import Renderer, estimate_device_bytes
from tests.core.test_integrator import analytic_plane
from tests.core.test_physics import RES, plane_scene


class RecordingHost(session.FrameHost):
    """Collects what the session shows and writes; `cancel_when(host)` decides when Esc is 'pressed'."""

    def __init__(self, cancel_when=None):
        self.cancel_when = cancel_when or (lambda host: False)
        self.phases, self.warnings, self.tiles, self.looks = [], [], [], []
        self.samples_done = 0
        self.image = None

    def cancelled(self):
        self.looks.append(self.phases[-1] if self.phases else None)
        return self.cancel_when(self)

    def phase(self, name):
        self.phases.append(name)

    def progress(self, fraction, samples_done):
        self.samples_done = samples_done

    def warning(self, message):
        self.warnings.append(message)

    def begin_tile(self, tile, window):
        x0, y0, x1, y1 = window
        if self.image is None:
            self.image = np.zeros((y1 - y0, x1 - x0, 4), np.float32)
        return {"tile": tile, "window": window, "final": False}

    def write_tile(self, handle, passes, final):
        (tx0, ty0, tx1, ty1), (x0, y0, _, _) = handle["tile"], handle["window"]
        self.image[ty0 - y0:ty1 - y0, tx0 - x0:tx1 - x0] = passes["Combined"]
        handle["final"] = handle["final"] or final

    def end_tile(self, handle):
        self.tiles.append((handle["tile"], handle["final"]))


def point_plane():
    pos, intensity = np.array([0.1, 0.2, 1.2]), (3.0, 3.0, 3.0)
    return plane_scene([point_light(pos, intensity)]), analytic_plane(pos, intensity)


def settings(**kw):
    return RenderSettings(**{"width": RES, "height": RES, "samples": 2, "max_bounces": 0, "filter_width": 1e-4, **kw})


def test_a_need_no_device_meets_fails_with_the_sizes_and_the_fallback_finds_another_device(device):
    """The chosen device is real; the other one is a second real OpenCL context on the same device, offered as
    another DeviceInfo, so the move is exercised on any machine (CI has a single PoCL device)."""
    huge = lambda d: d.check_memory("Test render", 1 << 60, 1 << 20)  # noqa: E731
    with pytest.raises(DeviceMemoryError) as off:
        session.device_that_fits(device, huge, fall_back=False)
    assert "Test render needs" in str(off.value) and "fall back" not in str(off.value)
    with pytest.raises(DeviceMemoryError) as alone:
        session.device_that_fits(device, huge, fall_back=True, devices=[device.info])
    assert "There is no other OpenCL device to fall back to." in str(alone.value)

    other_info = dataclasses.replace(device.info, name=device.info.name + " (second context)", device_index=99)
    other = Device(device.info)
    opened = []

    def open_device(info):
        opened.append(info)
        assert info == other_info  # never the chosen device itself
        return other

    with pytest.raises(DeviceMemoryError) as none_fits:
        session.device_that_fits(device, huge, True, devices=[device.info, other_info], open_device=open_device)
    assert "No other OpenCL device has room for it either." in str(none_fits.value) and opened == [other_info]
    fits, note = session.device_that_fits(device, lambda d: d.check_memory("Test render", 1 << 20, 1 << 10), True,
                                          devices=[device.info, other_info], open_device=open_device)
    assert fits is device and note is None
    only_other = lambda d: d.check_memory("Test render", (1 << 60) if d is device else (1 << 20), 1 << 10)  # noqa
    moved, note = session.device_that_fits(device, only_other, True, devices=[device.info, other_info],
                                           open_device=open_device)
    assert moved is other and note.endswith(f"Rendering on {other.name} instead.") and "Test render needs" in note


def test_a_device_that_cannot_be_opened_is_skipped():
    class Small:
        info = DeviceInfo(0, 0, "P", "small", "GPU", 1 << 20, 1)
        name = "small"

        def check_memory(self, *a, **k):
            raise DeviceMemoryError("too small")

    broken = DeviceInfo(0, 1, "P", "broken", "GPU", 1 << 30, 1)
    fine = DeviceInfo(0, 2, "P", "fine", "CPU", 1 << 30, 1)

    class Fine:
        info, name = fine, "fine"

        def check_memory(self, *a, **k):
            pass

    def open_device(info):
        if info is broken:
            raise DeviceMemoryError("cannot open")
        return Fine()

    moved, note = session.device_that_fits(Small(), lambda d: d.check_memory(), True, devices=[broken, fine],
                                           open_device=open_device)
    assert isinstance(moved, Fine) and note == "too small Rendering on fine instead."


def test_tiles_cover_the_window_once_and_seeds_differ():
    window = (3, 2, 43, 26)
    tiles = session.tile_windows(window, 16)
    assert len(tiles) == 3 * 2
    covered = np.zeros((30, 50), int)
    for x0, y0, x1, y1 in tiles:
        assert x1 - x0 <= 16 and y1 - y0 <= 16
        covered[y0:y1, x0:x1] += 1
    assert (covered[2:26, 3:43] == 1).all() and covered.sum() == 40 * 24
    assert session.tile_windows(window, 0) == [window] and session.tile_windows(window, 64) == [window]
    seeds = [session.tile_seed(7, i) for i in range(len(tiles))]
    assert seeds[0] == 7 and len(set(seeds)) == len(seeds) and all(0 <= s < 2 ** 31 for s in seeds)


def test_a_tiled_frame_is_the_analytic_image_in_every_tile(device):
    """The point-light plane is deterministic but for float rounding: 16-px tiles (ragged at the edges) must each
    hold the analytic image of their place, written once as final."""
    scene, expect = point_plane()
    tiles = session.tile_windows((0, 0, RES, RES), 16)
    host = RecordingHost()
    report = session.render_frame(scene, settings(), tiles, ["Combined"], device, host)
    assert report.prepared and report.samples == 2 and report.tiles == len(tiles) > 1
    assert [t for t, final in host.tiles] == tiles and all(final for _, final in host.tiles)
    np.testing.assert_allclose(host.image[..., :3], expect, rtol=2e-4)
    assert host.phases[0] == "bvh" and host.phases[-1] == "sampling"


def test_the_bvh_is_reused_only_for_the_same_triangles(device):
    scene, _ = point_plane()
    session.BLAS_CACHE.clear()
    first = session.render_frame(scene, settings(), [(0, 0, RES, RES)], ["Combined"], device, RecordingHost())
    again = session.render_frame(scene, settings(), [(0, 0, RES, RES)], ["Combined"], device, RecordingHost())
    moved = dataclasses.replace(scene, triangles=scene.triangles + np.float32(0.01))
    third = session.render_frame(moved, settings(), [(0, 0, RES, RES)], ["Combined"], device, RecordingHost())
    assert (first.bvh_reused, again.bvh_reused, third.bvh_reused) == (False, True, False)


@pytest.mark.parametrize("phase", ["bvh", "kernels", "sampling"])
def test_esc_in_each_phase_stops_there(device, phase, monkeypatch):
    """Esc seen in the BVH or kernel phase renders nothing and returns while the worker is still busy; in
    sampling, the render stops after the sample under way and the tile keeps what was rendered. The BVH and
    kernel steps are held until the session has seen Esc (a gate, not a clock), so the phase is always caught
    in the act whatever the machine's speed."""
    scene, expect = point_plane()
    session.BLAS_CACHE.clear()
    gate = threading.Event()
    if phase == "bvh":
        build = session.build_scene_bvh
        monkeypatch.setattr(session, "build_scene_bvh", lambda *a, **k: (gate.wait(30), build(*a, **k))[1])
    elif phase == "kernels":
        monkeypatch.setattr(session, "Renderer", lambda *a, **k: (gate.wait(30), Renderer(*a, **k))[1])

    def cancel_when(host):
        if host.phases and host.phases[-1] == phase:
            gate.set()
            return True
        return False

    host = RecordingHost(cancel_when)
    report = session.render_frame(scene, settings(samples=500), [(0, 0, RES, RES)], ["Combined"], device, host)
    if phase != "sampling":
        assert not report.prepared and host.tiles == [] and "sampling" not in host.phases
        assert host.looks[-1] == phase
    else:
        assert report.prepared and 0 < report.samples < 500 and host.tiles[0][1]
        np.testing.assert_allclose(host.image[..., :3], expect, rtol=2e-4)


def test_a_cold_kernel_build_shows_its_seconds_counting_in_the_status_line(device, monkeypatch, tmp_path):
    """The first render with a scene's features compiles CLRT's kernels (tens of seconds on NVIDIA): the status line
    names the device and counts the seconds instead of standing still. The compile is real (an empty program memo
    and kernel cache); it is held until the status has counted to 1 s (a gate, not a clock)."""
    scene, expect = point_plane()
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(device, "_programs", {})
    statuses = []
    counted = threading.Event()
    compile_ = device._compile

    def held_compile(*args):
        counted.wait(30)
        return compile_(*args)

    class StatusHost(RecordingHost):
        def status(self, text):
            statuses.append(text)
            if text.startswith(f"Compiling kernels for {device.name}: 1 s"):
                counted.set()

    monkeypatch.setattr(device, "_compile", held_compile)
    host = StatusHost()
    report = session.render_frame(scene, settings(), [(0, 0, RES, RES)], ["Combined"], device, host)
    assert counted.is_set() and device.compiling_since is None, statuses
    shown = [t for t in statuses if t.startswith("Compiling kernels")]
    assert shown[:2] == [f"Compiling kernels for {device.name}: {k} s (first render with these features on this "
                         f"device; cached afterwards)" for k in (0, 1)], statuses
    assert report.prepared and host.phases == ["bvh", "kernels", "sampling"]
    np.testing.assert_allclose(host.image[..., :3], expect, rtol=2e-4)


def test_the_time_limit_stops_sampling_with_fewer_samples_and_a_real_image(device):
    scene, expect = point_plane()
    host = RecordingHost()
    report = session.render_frame(scene, settings(samples=100000, time_limit=0.5), [(0, 0, RES, RES)],
                                  ["Combined"], device, host)
    assert 0 < report.samples < 100000
    np.testing.assert_allclose(host.image[..., :3], expect, rtol=2e-4)


@pytest.mark.parametrize("make", ["plane", "materials"])
def test_the_estimate_bounds_the_real_device_memory(device, make):
    """The check made before anything is built must not pass a render that the exact check after the upload
    refuses: total and largest buffer bound the uploaded scene's, for a bare plane and for the determinism
    scene with textures, a world map, closures and every light."""
    import importlib.util
    import pathlib
    if make == "plane":
        scene = point_plane()[0]
    else:
        path = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "determinism.py"
        spec = importlib.util.spec_from_file_location("determinism", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        scene = module.materials_scene()
    s = settings()
    renderer = Renderer(scene, device)
    total, largest = estimate_device_bytes(scene, s)
    assert total >= renderer.device_bytes(s)
    assert largest >= max(b.size for b in renderer.on_device.buffers())
