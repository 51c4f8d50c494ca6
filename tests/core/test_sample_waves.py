"""Several samples of a small image in one wave of path slots (core/sample_waves.py).

Every sample draws the same random numbers whichever wave holds it (the sampler is keyed on pixel and sample
number, stochastic transparency on the sample number and the ray's place within its sample) and the film adds
a pixel's samples in sample order, so a render in waves of several samples must be bit for bit the render with
one sample per wave: on a scene that reaches every per-sample path of the kernels (textures, transparency, glass,
both light groups with two shadow rays per vertex, data passes, a render region, transparent film), with a first
wave shorter than the others, and with the sample numbers a device of a multi-device frame gets (any order)."""

import numpy as np
import pytest

from addon.core import Renderer, RenderSettings
from addon.core import integrator
from addon.core.sample_waves import WAVE_SLOTS_ENV, wave_shape
from tests.core.test_buffer_bounds import _load

determinism = _load("determinism")


def test_wave_shape():
    """Small images take as many samples per wave as fit the target (never more than asked for); an image at
    least as large as the target keeps one sample per wave, in chunks of at most max_slots pixels."""
    assert wave_shape(1000, 100, 1 << 21, "CPU") == (65000, 65)  # 2^16 // 1000 = 65 samples
    assert wave_shape(1000, 8, 1 << 21, "CPU") == (8000, 8)
    assert wave_shape(1000, 64, 1 << 21, "GPU") == (64000, 64)
    assert wave_shape(1000, 64, 4000, "GPU") == (4000, 4)  # max_slots bounds the wave
    assert wave_shape(1920 * 1080, 16, 1 << 21, "GPU") == (1920 * 1080, 1)
    assert wave_shape(3000, 16, 97, "CPU") == (97, 1)  # chunks
    assert wave_shape(40000, 16, 1 << 21, "CPU") == (40000, 1)  # 2^16 // 40000 = 1


def test_the_target_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv(WAVE_SLOTS_ENV, "1")
    assert wave_shape(10, 64, 1 << 21, "GPU") == (10, 1)
    monkeypatch.setenv(WAVE_SLOTS_ENV, "35")
    assert wave_shape(10, 64, 1 << 21, "CPU") == (30, 3)


def _camera_launches(monkeypatch):
    launches = []
    real = integrator.enqueue

    def counting(device, kernel, count):
        if kernel.function_name == "generate_camera_rays":
            launches.append(count)
        return real(device, kernel, count)

    monkeypatch.setattr(integrator, "enqueue", counting)
    return launches


def _passes(film):
    return {"combined": film.read_combined(), "albedo": film.read_albedo(), "normal": film.read_normal(),
            "depth": film.read_depth(1e10)}


@pytest.mark.parametrize("numbers", [None, [6, 1, 4, 0, 9]], ids=["samples 0-4", "samples 6,1,4,0,9"])
def test_waves_of_several_samples_render_the_image_of_one_sample_per_wave(device, monkeypatch, numbers):
    scene = determinism.materials_scene()
    region = (3, 2, 27, 19)  # 24 x 17 pixels of a 30 x 20 frame
    pixels = (region[2] - region[0]) * (region[3] - region[1])
    settings = RenderSettings(width=30, height=20, samples=5, seed=4, max_bounces=4, filter_width=1.5,
                              transparent_film=True, region=region)
    renderer = Renderer(scene, device)
    assert renderer.on_device.split_light_groups and renderer.on_device.has_transparency
    launches = _camera_launches(monkeypatch)
    monkeypatch.setenv(WAVE_SLOTS_ENV, "1")
    one = _passes(renderer.render(settings, samples=numbers))
    assert launches == [pixels] * 5
    launches.clear()
    monkeypatch.setenv(WAVE_SLOTS_ENV, str(2 * pixels))  # waves of 1, 2 and 2 samples
    film = renderer.render(settings, samples=numbers)
    assert film.samples == 5
    assert launches == [2 * pixels] * 3  # the first wave's slots past its one sample stay idle
    for name, image in _passes(film).items():
        assert image.tobytes() == one[name].tobytes(), f"{name} differs between waves of 1 and 2 samples"
    assert np.isfinite(one["combined"]).all() and one["combined"][..., :3].max() > 0


def test_on_sample_reports_each_wave(device, monkeypatch):
    """Waves of 1, 2, 4, then 4 samples (twice as many each time, up to what the target fits): on_sample runs
    once per wave with the samples done so far, and stopping there keeps those samples."""
    scene = determinism.materials_scene()
    monkeypatch.setenv(WAVE_SLOTS_ENV, str(4 * 16 * 12))
    seen = []
    film = Renderer(scene, device).render(RenderSettings(width=16, height=12, samples=16, max_bounces=2),
                                          lambda done, total, film: seen.append((done, total)) or done < 9)
    assert seen == [(1, 16), (3, 16), (7, 16), (11, 16)] and film.samples == 11
