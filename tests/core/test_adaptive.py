"""Adaptive sampling (core/adaptive.py, kernels/film.cl adaptive_check / adaptive_filter, kernels/camera.cl).

The scene: a Cornell box seen from far enough back that a black world surrounds it. The world pixels are flat
(every sample is exactly 0), the box's are noisy (indirect light at a few dozen samples), so the flat pixels must
stop at the first check and the box's keep sampling; the image must stay the fixed-sample image within noise;
and the device's convergence flags must be the error estimate's definition computed in float64 from the film's
own sums."""

import numpy as np
import pytest

from addon.core import Renderer, RenderSettings
from addon.core import integrator
from addon.core.adaptive import AdaptiveSampling, automatic_min_samples, sample_is_class_a
from addon.core.camera import Camera, look_at
from addon.core.launch_sizes import LAUNCH_SIZES_ENV
from addon.core.procedural import cornell_box

W, H = 40, 30


def _scene():
    scene = cornell_box()
    scene.camera = Camera(matrix_world=look_at((0, -5.0, 1.0), (0, 0, 1.0)), lens=35.0)
    return scene


def _settings(**kw):
    base = dict(width=W, height=H, samples=128, seed=0, max_bounces=4, use_adaptive_sampling=True,
                adaptive_threshold=0.01, adaptive_min_samples=4)
    base.update(kw)
    return RenderSettings(**base)


@pytest.fixture(scope="module")
def renderer(device):
    return Renderer(_scene(), device)


def test_cycles_rules():
    """Cycles' automatic values and check cadence (scene/integrator.cpp get_adaptive_sampling,
    integrator/adaptive_sampling.cpp need_filter)."""
    assert automatic_min_samples(0.1) == 32 and automatic_min_samples(0.01) == 64
    assert automatic_min_samples(0.001) == 128
    a = AdaptiveSampling.of(RenderSettings(samples=1024, use_adaptive_sampling=True))  # Cycles' defaults
    assert a.min_samples == 64 and a.threshold == pytest.approx(0.05)
    assert a.first_stop() == 80  # the first check follows sample index 79 = (64 + 1) | 15
    assert [d for d in range(1, 129) if a.checks_after(d)] == [80, 96, 112, 128]
    assert a.next_check(80) == 96 and a.next_check(81) == 96
    auto = AdaptiveSampling.of(RenderSettings(samples=200, use_adaptive_sampling=True, adaptive_threshold=0.0))
    assert auto.threshold == pytest.approx(5 * max(0.001, 1 / 200))
    assert AdaptiveSampling.of(RenderSettings(use_adaptive_sampling=True, adaptive_min_samples=2)).min_samples == 4
    assert AdaptiveSampling.of(RenderSettings()) is None  # off in the core unless asked
    # the half-sample split: exactly half of every 4 consecutive sample numbers from 0
    assert sum(sample_is_class_a(s) for s in range(16)) == 8
    assert all(sum(sample_is_class_a(s) for s in range(4 * k, 4 * k + 4)) == 2 for k in range(64))


def test_converged_pixels_stop_and_take_no_camera_rays(renderer, monkeypatch):
    """Flat pixels (the black world, with only world neighbours) stop at the first check (16 samples with Min
    Samples 4); the box's noisy pixels go on; Debug Sample Count is count / max samples; the camera rays of all
    waves (the live lists' lengths at bounce 0, read on the CPU launch sizes) are the counts' sum, so converged
    pixels' slots made none."""
    monkeypatch.setenv(LAUNCH_SIZES_ENV, "lists")
    camera_rays = []
    real = integrator.Wavefront.intersect

    def counting(self, bounce, live_paths):
        if bounce == 0:
            camera_rays.append(live_paths)
        return real(self, bounce, live_paths)

    monkeypatch.setattr(integrator.Wavefront, "intersect", counting)
    settings = _settings(passes=("Depth", "Debug Sample Count"))
    film = renderer.render(settings)
    counts = film.pixel_samples()
    background = film.read("Depth")[..., 0] >= 1e10
    padded = np.pad(background, 1, constant_values=True)
    flat = np.all([padded[1 + dy:1 + dy + H, 1 + dx:1 + dx + W] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
    box = ~background
    print(f"\nflat pixels {flat.sum()}: counts {np.unique(counts[flat])}; box pixels {box.sum()}: counts median "
          f"{np.median(counts[box])}, min {counts[box].min()}, max {counts[box].max()}; mean {counts.mean():.1f} "
          f"of 128")
    assert flat.sum() > 200 and box.sum() > 300
    assert np.all(counts[flat] == 16)
    assert np.median(counts[box]) >= 64 and counts[box].max() == 128
    assert np.all(counts % 16 == 0)  # pixels stop only at checks
    assert np.array_equal(film.read("Debug Sample Count")[..., 0], (counts / 128).astype(np.float32))
    if renderer.device.info.kind == "CPU":
        assert sum(camera_rays) == counts.sum()


def test_the_adaptive_image_is_the_fixed_sample_image_within_noise(renderer):
    """The adaptive render (max 128 samples, seed 0) against a fixed 512-sample render (seed 1): the mean of the
    per-pixel difference over the box, per channel, within 4 standard errors (the difference's spread over the
    pixels / sqrt(pixels)), and the image's mean within 1%."""
    film = renderer.render(_settings(passes=()))
    adaptive = film.read_combined()[..., :3].astype(np.float64)
    counts = film.pixel_samples()
    fixed = renderer.render(RenderSettings(width=W, height=H, samples=512, seed=1, max_bounces=4,
                                           passes=())).read_combined()[..., :3].astype(np.float64)
    box = counts > 16
    diff = (adaptive - fixed)[box]
    mean, se = diff.mean(axis=0), diff.std(axis=0) / np.sqrt(len(diff))
    rel = adaptive.mean() / fixed.mean() - 1
    print(f"\nbox pixels {box.sum()}: mean difference {mean}, standard error {se}, z {mean / se}; image mean "
          f"{rel:+.4%}; samples taken {counts.sum() / counts.size:.1f} of 128 per pixel")
    assert np.all(np.abs(mean) < 4 * se)
    assert abs(rel) < 0.01


def _dilate_unconverged(converged):
    padded = np.pad(converged, 1, constant_values=True)
    h, w = converged.shape
    return np.all([padded[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] for dy in (-1, 0, 1) for dx in (-1, 0, 1)],
                  axis=0)


def test_the_error_estimate_is_its_definition_in_float64(renderer):
    """After the first check (16 samples), the film's half-sample sums are twice the sums of a render of the
    class-A sample numbers alone (bit for bit: scaling by 2 is exact), and its converged flags are the float64
    error estimate of the film's own sums (Combined I, half-sample A, count n: sum|I - A| / n over
    0.0001 + sqrt or identity of sum I / n, below 5 x the threshold) filtered over each pixel's 3x3 neighbours;
    pixels within 1e-5 (relative) of the threshold, where float32 may round either way, are left out."""
    settings = _settings(samples=16, adaptive_threshold=0.02)
    film = renderer.render(settings)
    aux = film.read_adaptive().astype(np.float64)
    combined = film.sums("combined").astype(np.float64)
    n = film.pixel_samples().astype(np.float64)
    assert np.all(n == 16)
    class_a = [s for s in range(16) if sample_is_class_a(s)]
    half = renderer.render(_settings(samples=16, use_adaptive_sampling=False, passes=()), samples=class_a)
    assert np.array_equal(aux[..., :3], 2 * half.sums("combined")[..., :3].astype(np.float64))

    intensity = combined[..., :3].sum(-1) / n
    error = np.abs(combined[..., :3] - aux[..., :3]).sum(-1) / n / (
        0.0001 + np.where(intensity < 1, np.sqrt(intensity), intensity))
    threshold = 5 * 0.02
    converged = error < threshold
    expected = _dilate_unconverged(converged)
    borderline = np.abs(error / threshold - 1) < 1e-5
    near = ~_dilate_unconverged(~borderline)  # pixels whose flag a borderline neighbour decides
    flags = aux[..., 3] != 0
    print(f"\nconverged raw {converged.sum()}, after the filter {expected.sum()} of {converged.size}; borderline "
          f"{borderline.sum()}; errors span {error.min():.3g} .. {error.max():.3g}")
    assert 0 < expected.sum() < expected.size
    assert np.array_equal(flags[~near], expected[~near])


def test_without_adaptive_sampling_the_sample_count_pass_is_one_and_nothing_else_changes(renderer):
    """Asking for Debug Sample Count without adaptive sampling counts every sample (1 everywhere, as Cycles) and
    leaves Combined bit-identical to the render without the pass."""
    plain = _settings(samples=8, use_adaptive_sampling=False, passes=())
    counted = _settings(samples=8, use_adaptive_sampling=False, passes=("Debug Sample Count",))
    a = renderer.render(plain).read_combined()
    film = renderer.render(counted)
    assert np.array_equal(film.read("Debug Sample Count"), np.ones((H, W, 1), np.float32))
    assert np.array_equal(film.read_combined(), a)
