"""One frame on several OpenCL devices (core/multi_device.py through core/session.py): the split image equals the
one-device image up to float summation order, a device that fails mid-frame is dropped and its samples redone,
shares follow speed, Esc stops every device. The devices are real: the CPU device split into sub-devices
(clCreateSubDevices, two 1-core devices on a 2-core PoCL machine), or, where no CPU device can be split (a GPU
machine), two contexts of the test device."""

import numpy as np
import pytest

from addon.core import Device, DeviceError, RenderSettings, list_devices, session
from addon.core.device import choose_devices, split_device
from addon.core.procedural import cornell_box
from tests.core.test_session import RecordingHost


@pytest.fixture(scope="module")
def two_devices(device):
    cpus = [d for d in list_devices() if d.kind == "CPU" and d.compute_units >= 2]
    if cpus:
        parts = split_device(cpus[0], max(cpus[0].compute_units // 2, 1))[:2]
        assert len(parts) == 2
        return [Device(p) for p in parts]
    return [Device(device.info), Device(device.info)]


class PassHost(RecordingHost):
    """Keeps every pass of the tile."""

    def write_tile(self, handle, passes, final):
        super().write_tile(handle, passes, final)
        self.passes = passes


def render(devices, samples=8, host=None, **kw):
    host = host or PassHost()
    settings = RenderSettings(width=32, height=24, samples=samples, seed=5, max_bounces=3, **kw)
    report = session.render_frame(cornell_box(), settings, [(0, 0, 32, 24)], ["Combined", "Depth", "Normal",
                                                                               "Denoising Albedo"], devices, host)
    return report, host


# Float32 sums of the same samples in another order. Measured max |difference| / value, PoCL, two 1-core
# sub-devices against one: Combined 2.3e-7, Depth 2.3e-7, Albedo 2.0e-7, Normal 2.2e-6 (renormalised after the
# sum); allow 1e-5 on every pass.
SUMMATION = 1e-5


def assert_same_image(a, b):
    for name in a:
        x, y = a[name].astype(np.float64), b[name].astype(np.float64)
        np.testing.assert_allclose(x, y, rtol=SUMMATION, atol=SUMMATION * max(np.abs(y).max(), 1e-30), err_msg=name)


def test_the_two_devices_are_separate_opencl_devices(two_devices):
    a, b = two_devices
    assert a.context is not b.context and a.queue is not b.queue
    if a.info.sub_device is not None:
        assert a.info.key != b.info.key and a.device.int_ptr != b.device.int_ptr


def test_the_split_frame_is_the_one_device_frame(two_devices):
    one, one_host = render([two_devices[0]])
    both, both_host = render(two_devices)
    assert one.samples == both.samples == 8 and sum(both.shares.values()) == 8
    assert len(both.shares) == 2, both.shares  # one entry per device, also for two of one model
    if two_devices[0].info.sub_device is not None:
        # Both sub-devices did part of it. Not asserted for two contexts of one GPU: there a 32x24 sample takes
        # well under a millisecond, so the first context may take all 8 before the second has its buffers.
        assert all(n > 0 for n in both.shares.values()), both.shares
    assert_same_image(both_host.passes, one_host.passes)
    assert not np.array_equal(both_host.passes["Combined"], render([two_devices[0]], samples=7)[1].passes["Combined"])


def test_a_device_failing_mid_frame_is_dropped_and_its_samples_redone(two_devices, monkeypatch):
    one, one_host = render([two_devices[0]])
    failing = two_devices[1]
    real = session.Renderer

    class FailsAfterTwo(real):
        def render(self, settings, on_sample=None, should_stop=None, samples=None):
            if self.device is not failing:
                return super().render(settings, on_sample, should_stop, samples)

            def breaking(done, total, film):
                if done == 2:
                    raise DeviceError("the device was lost (test)")
                return on_sample(done, total, film)
            return super().render(settings, breaking, should_stop, samples)

    monkeypatch.setattr(session, "Renderer", FailsAfterTwo)
    both, host = render(two_devices)
    assert both.samples == 8 and any("failed during the render" in w for w in host.warnings), host.warnings
    assert_same_image(host.passes, one_host.passes)


def test_a_device_whose_kernels_fail_to_build_is_left_out(two_devices, monkeypatch):
    from addon.core import KernelBuildError
    one, one_host = render([two_devices[0]])
    real = session.Renderer

    def build(scene, device, bvh=None):
        if device is two_devices[1]:
            raise KernelBuildError(device.name, "-DTEST", "error: a driver that rejects the program (test)")
        return real(scene, device, bvh=bvh)

    monkeypatch.setattr(session, "Renderer", build)
    report, host = render(two_devices)
    assert report.devices == [two_devices[0]] and report.samples == 8
    assert any("left out of this render" in w for w in host.warnings), host.warnings
    assert_same_image(host.passes, one_host.passes)


def test_every_device_failing_fails_the_render_with_the_reasons(two_devices, monkeypatch):
    class Broken(session.Renderer):
        def render(self, *a, **k):
            raise DeviceError("out of resources (test)")

    monkeypatch.setattr(session, "Renderer", Broken)
    with pytest.raises(DeviceError, match="Every device failed.*out of resources"):
        render(two_devices)


def test_shares_follow_speed(two_devices, monkeypatch):
    """One device made ten times slower per sample (its samples wait): it renders far fewer of them."""
    import time
    slow = two_devices[1]

    class Slowed(session.Renderer):
        def render(self, settings, on_sample=None, should_stop=None, samples=None):
            if self.device is not slow:
                return super().render(settings, on_sample, should_stop, samples)
            fast_sample = []

            def waiting(done, total, film):
                start = time.perf_counter()
                keep = on_sample(done, total, film)
                time.sleep(0.3)
                fast_sample.append(time.perf_counter() - start)
                return keep
            return super().render(settings, waiting, should_stop, samples)

    monkeypatch.setattr(session, "Renderer", Slowed)
    report, _ = render(two_devices, samples=24)
    shares = list(report.shares.values())
    assert sum(shares) == 24 and shares[1] * 3 < shares[0], report.shares


def test_esc_stops_every_device_after_its_sample(two_devices):
    polls = []
    host = PassHost(lambda h: (polls.append(1), h.phases[-1] == "sampling" and len(polls) > 3)[1])
    report, host = render(two_devices, samples=100000, host=host)
    assert 0 < report.samples < 100000 and host.tiles[0][1]
    assert host.passes["Combined"][..., :3].mean() > 0.01


def test_device_lists(monkeypatch):
    monkeypatch.delenv("CLRT_DEVICE", raising=False)
    devices = list_devices()
    assert choose_devices("all") == devices
    first = devices[0]
    assert choose_devices(f"{first.key},{first.key}") == [first]  # duplicates dropped
    assert choose_devices(first.name[:4]) == [d for d in devices if first.name[:4].lower() in d.name.lower()
                                              or first.name[:4].lower() in d.platform.lower()]
    gpus = [d for d in devices if d.kind == "GPU"]
    assert choose_devices(None) == (gpus or devices[:1])  # every GPU, else the first device
    cpus = [d for d in devices if d.kind == "CPU" and d.compute_units >= 2]
    if cpus:  # sub-devices by key: all parts, or one
        parts = choose_devices(f"{cpus[0].key}/1")
        assert len(parts) == cpus[0].compute_units and all(p.sub_device[0] == 1 for p in parts)
        assert choose_devices(f"{cpus[0].key}/1.1") == [parts[1]]
    with pytest.raises(DeviceError, match="No OpenCL device matches"):
        choose_devices("0,no-such-device-xyz")
