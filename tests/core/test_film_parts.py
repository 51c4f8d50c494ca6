"""A frame's samples in parts (core/film_parts.py, RenderSettings.sample_start): 4 parts rendered apart and merged
equal the 1-part render up to float32 rounding, in one tile and in two; a part that was stopped, overlaps, leaves
a gap or is of another render is refused."""

import dataclasses

import numpy as np
import pytest

from addon.core import RenderSettings, session
from addon.core import film_parts as FP
from addon.core.passes import DEPTH_BACKGROUND, PASSES
from addon.core.procedural import cornell_box
from tests.core.test_session import RecordingHost

SAMPLES = 16
W, H = 32, 24
# The merge adds 4 float32 sums in float64, the 1-part film sums all 16 samples in float32: they differ by float32
# rounding of the sums. Measured on PoCL (2 cores), max |difference| / max |value| of the pass, the same in one
# tile and in two: Combined 9.0e-8, Depth 2.1e-7 (where a sample hit), Normal 1.2e-7, Position 1.8e-7, Denoising
# Albedo 2.4e-7. Allowed: 1e-6 of the pass's largest value (about 8 float32 ulps of it); parts that render the
# wrong sample numbers (sample_start ignored) fail it by the noise.
ROUNDING = 1e-6


class SumsHost(RecordingHost):
    def __init__(self, part, **kw):
        super().__init__(**kw)
        self.part = part

    def film_done(self, tile, film):
        self.part.add_tile(tile, film)


def settings(**kw):
    return RenderSettings(**dict(dict(width=W, height=H, samples=SAMPLES, seed=5, max_bounces=3), **kw))


def render_part(device, start, count, tiles):
    s = settings(sample_start=start, samples=count)
    part = FP.PartSums(s, tiles, scene_samples=SAMPLES)
    # every pass, so that the film holds every buffer (a render holds only those its passes read)
    report = session.render_frame(cornell_box(), s, tiles, [p.name for p in PASSES], device, SumsHost(part))
    assert report.samples == count
    return part


@pytest.mark.parametrize("tiles", [[(0, 0, W, H)], [(0, 0, 16, H), (16, 0, W, H)]], ids=["one tile", "two tiles"])
def test_four_parts_merge_to_the_one_part_render(device, tiles, tmp_path):
    one = render_part(device, 0, SAMPLES, tiles)
    one.save(tmp_path / "one.npz")
    reference = FP.merged_passes([tmp_path / "one.npz"], total=SAMPLES)
    # The 1-part file's merge is the film's own normalisation (float32 sums, float32 division).
    np.testing.assert_array_equal(reference["Combined"], PASSES[0].normalise(one.sums["combined"], SAMPLES, 0))
    paths = []
    for i in range(4):
        start, count = FP.parse_range(f"{i}/4", SAMPLES)
        assert (start, count) == (4 * i, 4)
        part = render_part(device, start, count, tiles)
        assert part.complete()
        paths.append(tmp_path / f"part{i}.npz")
        part.save(paths[-1])
    merged = FP.merged_passes(paths[::-1], total=SAMPLES)  # in any order
    worst = {}
    assert sorted(merged) == sorted(p.name for p in PASSES)
    for p in PASSES:
        a, b = merged[p.name].astype(np.float64), reference[p.name].astype(np.float64)
        if p.name == "Depth":  # where no sample hit both hold the background value (1e10)
            a, b = np.where(b >= DEPTH_BACKGROUND, 0, a), np.where(b >= DEPTH_BACKGROUND, 0, b)
        scale = max(np.abs(b).max(), 1e-30)
        worst[p.name] = np.abs(a - b).max() / scale
        assert np.abs(a - b).max() <= ROUNDING * scale, (p.name, worst[p.name])
    print("max |merged - 1 part| / max |pass|:", {k: f"{v:.2g}" for k, v in worst.items()})
    # Not trivially equal: one part alone is a noisier image of other samples.
    assert np.abs(np.load(paths[1])["sums_combined"] * 4 - one.sums["combined"]).max() > 0.05 * np.abs(
        one.sums["combined"]).max()


def test_a_sample_range_from_zero_is_the_render_it_always_was(device):
    from addon.core import Renderer
    r = Renderer(cornell_box(), device)
    a = r.render(settings()).read_combined()
    b = r.render(settings(sample_start=0)).read_combined()
    c = r.render(settings(sample_start=1)).read_combined()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_stopped_missing_or_mismatched_parts_are_refused(device, tmp_path):
    from addon.core import Renderer
    tiles = [(0, 0, W, H)]
    r = Renderer(cornell_box(), device)

    def part(start, count, stop_after=None, **kw):
        s = settings(sample_start=start, samples=count, **kw)
        p = FP.PartSums(s, tiles, scene_samples=SAMPLES)
        film = r.render(s, None if stop_after is None else (lambda done, total, film: done < stop_after))
        p.add_tile(tiles[0], film)
        path = tmp_path / f"p{start}_{count}_{stop_after}_{len(kw)}.npz"
        p.save(path)
        return path

    good = [part(0, 8), part(8, 8)]
    FP.merge_parts(good, total=SAMPLES)
    stopped = part(8, 8, stop_after=1)  # Esc / a time limit after the first wave
    assert np.load(stopped)["tile_samples"][0] < 8
    with pytest.raises(FP.PartError, match="incomplete.*holds 1 of its 8 samples"):
        FP.merge_parts([good[0], stopped])
    # A tile that never rendered (a stop between tiles)
    s = settings(sample_start=8, samples=8)
    unrendered = FP.PartSums(s, [(0, 0, 16, H), (16, 0, W, H)], scene_samples=SAMPLES)
    unrendered.add_tile((0, 0, 16, H), r.render(dataclasses.replace(s, region=(0, 0, 16, H))))
    assert not unrendered.complete()
    unrendered.save(tmp_path / "unrendered.npz")
    with pytest.raises(FP.PartError, match="was not rendered"):
        FP.merge_parts([good[0], tmp_path / "unrendered.npz"])
    with pytest.raises(FP.PartError, match="overlaps"):
        FP.merge_parts([good[0], part(4, 8), good[1]])
    with pytest.raises(FP.PartError, match="leaves samples 8 .. 9 out"):
        FP.merge_parts([good[0], part(10, 6)])
    with pytest.raises(FP.PartError, match="a part is missing"):
        FP.merge_parts(good[:1], total=SAMPLES)
    with pytest.raises(FP.PartError, match="seed|fingerprint"):
        FP.merge_parts([good[0], part(8, 8, seed=6)])
    with pytest.raises(FP.PartError, match="fingerprint"):
        FP.merge_parts([good[0], part(8, 8, max_bounces=2)])
    (tmp_path / "junk.npz").write_bytes(b"not a part")
    with pytest.raises(FP.PartError, match="not a CLRT sample part"):
        FP.merge_parts([tmp_path / "junk.npz"])


def test_sample_ranges_parse_and_are_checked():
    assert FP.parse_range("0:64", 10) == (0, 64)
    assert [FP.parse_range(f"{i}/3", 10) for i in range(3)] == [(0, 3), (3, 3), (6, 4)]
    for bad in ("5", "1:0", "-1:4", "3/3", "a:b", "0/20"):
        with pytest.raises(ValueError):
            FP.parse_range(bad, 10)
    with pytest.raises(ValueError, match="sample numbers"):
        settings(sample_start=(1 << 20) - 4, samples=8).validate()


def test_cryptomatte_tables_of_parts_merge_by_id_not_as_sums(device, tmp_path):
    """Cryptomatte's film buffers are ranked (id, weight) tables, not sums: parts merge them by id (FilmSums' `+`,
    as devices sharing a frame do). The two-object scene of test_cryptomatte split into 4 parts: the merged
    CryptoObject00 holds the 1-part render's ids, and coverage within float32 rounding (measured 0; allowed 1e-6).
    Added as sums, the ids would be 4x their value (a float id that names no object)."""
    from addon.core.camera import Camera, look_at
    from tests.core.test_cryptomatte import two_objects
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    scene = two_objects(cam, -1.0 + 3.8 * (2.0 / 8))
    passes = ["Combined", "CryptoObject00"]

    def part(start, count):
        s = RenderSettings(width=8, height=8, samples=count, sample_start=start, seed=3, max_bounces=1)
        p = FP.PartSums(s, [(0, 0, 8, 8)], scene_samples=16)
        session.render_frame(scene, s, [(0, 0, 8, 8)], passes, device, SumsHost(p))
        return p

    part(0, 16).save(tmp_path / "one.npz")
    for i in range(4):
        part(4 * i, 4).save(tmp_path / f"p{i}.npz")
    one = FP.merged_passes([tmp_path / "one.npz"], total=16)["CryptoObject00"]
    four = FP.merged_passes([tmp_path / f"p{i}.npz" for i in range(4)], total=16)["CryptoObject00"]
    assert np.count_nonzero(one[..., 0]) > 0
    np.testing.assert_array_equal(four[..., 0].view(np.uint32), one[..., 0].view(np.uint32))
    np.testing.assert_array_equal(four[..., 2].view(np.uint32), one[..., 2].view(np.uint32))
    np.testing.assert_allclose(four[..., [1, 3]], one[..., [1, 3]], atol=1e-6)
