"""Viewport denoising (core/viewport.py ViewportSession with ViewportSettings.denoising, as Cycles'
use_preview_denoising): the full-resolution images from Start Sample on are OIDN's output (core/denoise.py) of
the viewport's film, guided by its first hit's albedo (Cycles' viewport default, RGB_ALBEDO, prefilter FAST).

Truth: a REFERENCE_SAMPLES-sample plain render of the same view (the viewport's final image without denoising
is exactly a plain render with its settings: test_viewport), compared away from the lamp (test_denoise's mask).
Measured here (OIDN from the venv's bpy; PoCL, 2 shared cores; 64x64, 8 samples, 4 bounces): RMSE of the
noisy image 0.0155, of the denoised one 0.0053 (ratio 0.34); the bound RATIO_MAX 0.5 leaves room for another
device's or seed's noise. With denoising skipped the ratio would be 1, so the test cannot pass vacuously.
"""

import dataclasses

import numpy as np
import pytest

from addon.core import Renderer, RenderSettings, denoise
from addon.core import viewport as vp
from addon.core.procedural import cornell_box
from addon.core.viewport import GEOMETRY
from tests.core.test_denoise import FOLDERS, _away_from_the_lamp, _error

SIZE = 64
SAMPLES = 8
START = 3
REFERENCE_SAMPLES = 256
RATIO_MAX = 0.5
TIMEOUT = 300.0


def _settings(denoising, start=START, samples=SAMPLES):
    render = RenderSettings(samples=samples, seed=3, max_bounces=4)
    return vp.ViewportSettings(render, pixel_size=1, start_resolution=0, denoising=denoising,
                               denoise_start_sample=start)


def _run(device, settings, scene):
    seen = []
    session = vp.ViewportSession(device, settings, on_image=lambda: seen.append(session._image))
    try:
        session.update(GEOMETRY, scene)
        generation = session.set_view(vp.View(scene.camera, SIZE, SIZE))
        assert session.wait_for(lambda s: (s._image is not None and s._image.generation == generation and
                                           s._image.done) or s.error, TIMEOUT), session.status()
        assert session.error is None, session.error
        return [im for im in seen if im.generation == generation], session.status(), dict(session.stats)
    finally:
        assert session.stop()


@pytest.fixture(scope="module")
def library():
    try:
        return denoise.find_library(FOLDERS)
    except denoise.DenoiseUnavailable as exc:
        pytest.fail(str(exc))


def test_viewport_denoises_from_start_sample_and_gets_closer_to_the_reference(device, library):
    scene = cornell_box()
    denoising = denoise.DenoiseSettings(input_passes="RGB_ALBEDO", prefilter="FAST", quality="BALANCED",
                                        library_folders=FOLDERS)  # Cycles' viewport defaults
    images, status, stats = _run(device, _settings(denoising), scene)
    assert [(im.samples, im.denoised) for im in images] == [(s, s >= START) for s in range(1, SAMPLES + 1)]
    assert stats["denoised_images"] == SAMPLES - START + 1 and status.endswith("| Denoised"), (stats, status)
    opts = RenderSettings(width=SIZE, height=SIZE, samples=REFERENCE_SAMPLES, seed=11, max_bounces=4)
    reference = Renderer(scene, device).render(opts).read_combined()
    noisy = Renderer(scene, device).render(dataclasses.replace(opts, samples=SAMPLES, seed=3)).read_combined()
    np.testing.assert_array_equal(images[START - 2].pixels, Renderer(scene, device).render(
        dataclasses.replace(opts, samples=START - 1, seed=3)).read_combined())  # before Start Sample: as rendered
    noisy_error, denoised_error = _error(noisy, reference), _error(images[-1].pixels, reference)
    print(f"viewport denoising: RMSE noisy {noisy_error:.4f}, denoised {denoised_error:.4f} "
          f"(ratio {denoised_error / noisy_error:.3f}), {int(_away_from_the_lamp(reference).sum())} pixels")
    assert denoised_error < RATIO_MAX * noisy_error
    assert images[-1].pixels.shape == (SIZE, SIZE, 4) and np.all(np.isfinite(images[-1].pixels))


def test_viewport_without_denoising_or_without_a_library_shows_the_noisy_image(device, monkeypatch):
    scene = cornell_box()
    images, _, stats = _run(device, _settings(None, samples=2), scene)
    assert not any(im.denoised for im in images) and stats["denoised_images"] == 0

    def missing(folders=()):
        raise denoise.DenoiseUnavailable("OpenImageDenoise was not found (test)")

    monkeypatch.setattr(denoise, "find_library", missing)
    images, status, stats = _run(device, _settings(denoise.DenoiseSettings(input_passes="RGB"), start=1,
                                                   samples=2), scene)
    assert not any(im.denoised for im in images) and stats["denoised_images"] == 0
    assert "Not denoised: OpenImageDenoise not found" in status, status
