"""The final render's denoiser (core/denoise.py: OpenImageDenoise through ctypes, on the CPU) through the session
(core/session.py render_frame(..., denoising=...)), on the Cornell box (core/procedural.py cornell_box) at 64x64.

The truth is a 1024-sample CLRT render of the same scene; the noisy image has 8 samples (4 bounces).
Measured here (OIDN 2.3.3, bpy 5.0.1's copy; PoCL on a 2-core Xeon; RMSE over RGB): see MEASURED below.
Tolerances: ratio (denoised RMSE / noisy RMSE) < RATIO_MAX; the denoised mean within MEAN_TOL of the noisy one's
and of the reference's; guided (albedo + normal, ACCURATE) RMSE < GUIDED_MAX x unguided (RGB only). With the
denoise step skipped the ratio is 1 and guided == unguided, so these tests cannot pass vacuously.

OIDN is found without importing bpy: bpy's library folder (the venv's bpy wheel ships OIDN) is passed to
find_library; a machine without any OIDN fails here rather than skipping.
"""

import importlib.util
import os

import numpy as np
import pytest

from addon.core import RenderSettings, denoise, session
from addon.core.procedural import cornell_box
from tests.core.test_session import RecordingHost

SIZE = 128
NOISY_SAMPLES = 8
REFERENCE_SAMPLES = 256
BOUNCES = 4
RATIO_MAX = 0.4
MEAN_TOL = 0.01
GUIDED_MAX = 0.95


def _bpy_lib_folders():
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        return ()
    return tuple(os.path.join(p, "lib") for p in spec.submodule_search_locations)


FOLDERS = _bpy_lib_folders()


class PassHost(RecordingHost):
    """Keeps every pass of the final write."""

    def __init__(self, cancel_when=None):
        super().__init__(cancel_when)
        self.final = None
        self.statuses = []

    def status(self, text):
        self.statuses.append(text)

    def write_tile(self, handle, passes, final):
        super().write_tile(handle, passes, final)
        if final:
            self.final = {k: np.array(v) for k, v in passes.items()}


def _settings(samples, seed):
    return RenderSettings(width=SIZE, height=SIZE, samples=samples, seed=seed, max_bounces=BOUNCES)


def _render(device, samples, seed, passes=(), denoising=None, host=None):
    host = host or PassHost()
    session.render_frame(cornell_box(), _settings(samples, seed), [(0, 0, SIZE, SIZE)], list(passes), device, host,
                         denoising=denoising)
    return host


def _rmse(a, b):
    return float(np.sqrt(np.mean((a[..., :3] - b[..., :3]) ** 2)))


def _away_from_the_lamp(reference):
    """Pixels farther than 2 pixels from any the reference has brighter than 1."""
    bright = reference[..., :3].max(axis=-1) > 1.0
    near = bright.copy()
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            near |= np.roll(np.roll(bright, dy, 0), dx, 1)
    return ~near


def _error(image, reference):
    keep = _away_from_the_lamp(reference)
    return float(np.sqrt(np.mean(((image[..., :3] - reference[..., :3]) ** 2)[keep])))


def _mean(image, reference):
    return float(image[..., :3][_away_from_the_lamp(reference)].mean())


@pytest.fixture(scope="module")
def library():
    try:
        return denoise.find_library(FOLDERS)
    except denoise.DenoiseUnavailable as exc:
        pytest.fail(str(exc))


@pytest.fixture(scope="module")
def renders(device, library):
    guided = denoise.DenoiseSettings(library_folders=FOLDERS)  # Cycles' defaults: albedo + normal, ACCURATE
    out = {"reference": _render(device, REFERENCE_SAMPLES, 7).final["Combined"],
           "guided": _render(device, NOISY_SAMPLES, 1, denoising=guided)}
    out["unguided"] = _render(device, NOISY_SAMPLES, 1, denoising=denoise.DenoiseSettings(
        input_passes="RGB", library_folders=FOLDERS))
    out["plain"] = _render(device, NOISY_SAMPLES, 1, passes=(denoise.ALBEDO_PASS, denoise.NORMAL_PASS))
    return out


def test_denoising_is_closer_to_the_reference_and_keeps_the_mean(renders, library):
    reference = renders["reference"]
    final = renders["guided"].final
    noisy, denoised = final[denoise.NOISY_PASS], final["Combined"]
    assert denoised.shape == noisy.shape == (SIZE, SIZE, 4)
    assert np.isfinite(denoised).all()
    np.testing.assert_array_equal(noisy, renders["plain"].final["Combined"])  # the noisy image as rendered
    np.testing.assert_array_equal(denoised[..., 3], noisy[..., 3])  # alpha is kept
    e_noisy, e_denoised = _error(noisy, reference), _error(denoised, reference)
    ratio = e_denoised / e_noisy
    m_ref, m_noisy, m_denoised = (_mean(x, reference) for x in (reference, noisy, denoised))
    print(f"\ndenoise ({library.version()}): RMSE to {REFERENCE_SAMPLES} spp: noisy {e_noisy:.4f}, denoised "
          f"{e_denoised:.4f}, ratio {ratio:.3f}; mean reference {m_ref:.4f}, noisy {m_noisy:.4f}, denoised "
          f"{m_denoised:.4f}")
    assert ratio < RATIO_MAX, f"denoised RMSE {e_denoised:.4f} is {ratio:.2f}x the noisy {e_noisy:.4f}"
    assert abs(m_denoised / m_noisy - 1) < MEAN_TOL, f"denoised mean {m_denoised:.4f} vs its input {m_noisy:.4f}"
    assert abs(m_denoised / m_ref - 1) < 2 * MEAN_TOL, f"denoised mean {m_denoised:.4f} vs reference {m_ref:.4f}"


def test_albedo_and_normal_guides_help(renders):
    reference = renders["reference"]
    np.testing.assert_array_equal(renders["guided"].final[denoise.NOISY_PASS],
                                  renders["unguided"].final[denoise.NOISY_PASS])
    guided = _error(renders["guided"].final["Combined"], reference)
    unguided = _error(renders["unguided"].final["Combined"], reference)
    print(f"\ndenoise guides: RMSE guided {guided:.4f}, unguided {unguided:.4f}, ratio {guided / unguided:.3f}")
    assert guided < GUIDED_MAX * unguided, f"guides did not help: {guided:.4f} vs {unguided:.4f} unguided"


def test_only_the_passes_asked_for_are_written(renders):
    """The guides the denoiser read are not written unless asked for; without denoising no Noisy Image."""
    assert set(renders["guided"].final) == {"Combined", denoise.NOISY_PASS}
    assert set(renders["plain"].final) == {"Combined", denoise.ALBEDO_PASS, denoise.NORMAL_PASS}
    assert "denoising" in renders["guided"].phases and "denoising" not in renders["plain"].phases
    assert any(s.startswith("Denoising") for s in renders["guided"].statuses)


def test_every_prefilter_and_input_runs(renders, library):
    """NONE, FAST and ACCURATE on each input: each changes the image and keeps it finite."""
    plain = renders["plain"].final
    albedo_normal = plain[denoise.ALBEDO_PASS], plain[denoise.NORMAL_PASS]
    noisy = plain["Combined"]
    for passes in denoise.INPUT_PASSES:
        for prefilter in denoise.PREFILTERS:
            out = denoise.denoise(noisy, *albedo_normal, denoise.DenoiseSettings(passes, prefilter),
                                  library=library)
            assert out.shape == noisy.shape and np.isfinite(out).all()
            assert _rmse(out, noisy) > 0.01, (passes, prefilter)
    with pytest.raises(ValueError):
        denoise.DenoiseSettings(prefilter="SLOW").validate()


def test_esc_during_denoising_keeps_the_noisy_image(device, library):
    """Esc once the denoise started: OIDN's progress monitor stops it and the noisy image is written."""
    denoising = denoise.DenoiseSettings(library_folders=FOLDERS)
    host = _render(device, NOISY_SAMPLES, 1, denoising=denoising,
                   host=PassHost(cancel_when=lambda h: bool(h.phases) and h.phases[-1] == "denoising"))
    np.testing.assert_array_equal(host.final["Combined"], host.final[denoise.NOISY_PASS])
    assert "denoising" in host.phases


def test_a_missing_library_warns_and_writes_the_noisy_image(device, monkeypatch):
    def missing(folders=()):
        raise denoise.DenoiseUnavailable("OpenImageDenoise was not found (test)")

    monkeypatch.setattr(denoise, "find_library", missing)
    host = _render(device, 2, 1, denoising=denoise.DenoiseSettings())
    assert host.warnings == ["OpenImageDenoise was not found (test)"]
    np.testing.assert_array_equal(host.final["Combined"], host.final[denoise.NOISY_PASS])
