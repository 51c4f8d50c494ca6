"""One frame's samples rendered in parts (on a render farm: scripts/clrt_farm.py, docs/farm.md) and merged.

A sample's random numbers depend only on the render's seed, the pixel and the sample number (kernels/sampler.cl),
and the film adds a render's samples in sample order. So a render of sample numbers [start, start + count)
(RenderSettings.sample_start, .samples) holds exactly those samples' sums, and the parts of [0, N) added up are
the sums of the whole render of N samples, up to float32 rounding (each part sums in float32 on the device; the
merge adds the parts in float64). The passes are then normalised from the merged sums as core/passes.py does.

A part file (.npz, written by `PartSums.save`, e.g. by a Blender render with `-- --clrt-samples START:COUNT
--clrt-sums PART.npz`) holds the raw sums of every FILM_BUFFERS entry over the rendered window, what it rendered
of each tile (samples, and whether a stop left a sample half done), the sample range it was asked for and a
fingerprint of every other setting that changes the image. `merge_parts` refuses parts that are not complete
(a stop: Esc, a time limit, a signal; a tile missing), that overlap or leave a gap, or that differ in anything but
their sample range: such a merge would not be the render it claims to be.
"""

import dataclasses
import functools
import operator
import os

import numpy as np

from . import passes as P
from .film import FilmSums

FORMAT = 1
# Settings that change how a render runs but not its image (the wave shape, the slot count) or that a part
# sets for itself (its sample range and time limit).
_NOT_IMAGE = {"sample_start", "samples", "time_limit", "max_slots", "max_wave_samples"}


class PartError(ValueError):
    """A part that must not be merged (incomplete, mismatched, overlapping, or not a part file)."""


def fingerprint(settings):
    """A string of every RenderSettings field that changes the image, except the sample range."""
    fields = {k: v for k, v in dataclasses.asdict(settings).items() if k not in _NOT_IMAGE}
    fields["window"] = settings.window()
    return repr(sorted(fields.items()))


def parse_range(text, scene_samples):
    """`START:COUNT` (sample numbers START .. START + COUNT - 1) or `I/K` (part I of K equal parts of the scene's
    `scene_samples`, I from 0) -> (start, count). A ValueError for anything else or an empty part."""
    text = text.strip()
    try:
        if ":" in text:
            start, count = (int(v) for v in text.split(":"))
        elif "/" in text:
            index, parts = (int(v) for v in text.split("/"))
            if not 0 <= index < parts:
                raise ValueError
            start = index * scene_samples // parts
            count = (index + 1) * scene_samples // parts - start
        else:
            raise ValueError
    except ValueError:
        raise ValueError(f"--clrt-samples takes START:COUNT or PART/PARTS (e.g. 0:64 or 2/4), not {text!r}") from None
    if start < 0 or count < 1:
        raise ValueError(f"--clrt-samples {text}: no samples to render (start {start}, count {count}"
                         f"{f' of the scene s {scene_samples}' if '/' in text else ''})")
    return start, count


class PartSums:
    """Collects a part's tiles (session.FrameHost.film_done) into window-sized sums and saves them."""

    def __init__(self, settings, tiles, scene_samples=None):
        self.settings, self.tiles = settings, [tuple(map(int, t)) for t in tiles]
        self.scene_samples = settings.samples if scene_samples is None else int(scene_samples)
        x0, y0, x1, y1 = self.window = settings.window()
        # the sums of the FILM_BUFFERS the render holds (core/passes.held_buffers: those its passes read), made
        # from the first tile's film
        self.sums = {}
        self.done = {}  # tile -> (samples, partial_pixels)

    def add_tile(self, tile, film):
        tx0, ty0, tx1, ty1 = tile = tuple(map(int, tile))
        x0, y0, x1, y1 = self.window
        for b in film.held:
            out = self.sums.setdefault(b.name, np.zeros((y1 - y0, x1 - x0, b.floats), np.float32))
            out[ty0 - y0:ty1 - y0, tx0 - x0:tx1 - x0] = film.sums(b.name)
        self.done[tile] = (int(film.samples), int(film.partial_pixels))

    def arrays(self):
        done = [self.done.get(t, (0, 0)) for t in self.tiles]
        out = {f"sums_{name}": sums for name, sums in self.sums.items()}
        out.update(format=np.int64(FORMAT), sample_start=np.int64(self.settings.sample_start),
                   sample_count=np.int64(self.settings.samples), scene_samples=np.int64(self.scene_samples),
                   size=np.array([self.settings.width, self.settings.height], np.int64),
                   window=np.array(self.window, np.int64), seed=np.int64(self.settings.seed),
                   fingerprint=np.array(fingerprint(self.settings)),
                   tiles=np.array(self.tiles, np.int64).reshape(-1, 4),
                   tile_samples=np.array([d[0] for d in done], np.int64),
                   tile_partial=np.array([d[1] for d in done], np.int64),
                   tile_rendered=np.array([t in self.done for t in self.tiles], bool))
        return out

    def complete(self):
        return incomplete_reason(self.arrays()) is None

    def save(self, path):
        """Writes the part (atomically: a file of that name is always whole)."""
        path = os.fspath(path)
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        tmp = f"{path}.tmp{os.getpid()}.npz"
        np.savez(tmp, **self.arrays())
        os.replace(tmp, path)


def load_part(path):
    """A part file's arrays ({name: numpy array}); a PartError for a file that is not one."""
    try:
        with np.load(os.fspath(path), allow_pickle=False) as f:
            part = {k: f[k] for k in f.files}
    except (OSError, ValueError) as exc:
        raise PartError(f"{path}: not a CLRT sample part ({exc})") from None
    missing = "sums_combined" not in part or any(k[len("sums_"):] not in {b.name for b in P.FILM_BUFFERS}
                                                 for k in part if k.startswith("sums_"))
    if "format" not in part or int(part["format"]) != FORMAT or missing:
        raise PartError(f"{path}: not a CLRT sample part of format {FORMAT}")
    part["path"] = os.fspath(path)
    return part


def incomplete_reason(part):
    """None for a part that rendered every sample it was asked for in every tile, else why not."""
    asked = int(part["sample_count"])
    for tile, rendered, samples, partial in zip(part["tiles"], part["tile_rendered"], part["tile_samples"],
                                                 part["tile_partial"]):
        if not rendered:
            return f"tile {tuple(int(v) for v in tile)} was not rendered (the render was stopped)"
        if int(samples) != asked or int(partial):
            return (f"tile {tuple(int(v) for v in tile)} holds {int(samples)} of its {asked} samples"
                    f"{' and part of one more' if int(partial) else ''} (the render was stopped)")
    return None


def merge_parts(parts, total=None):
    """The FilmSums (float64) of parts (part files' paths or load_part dicts) that together render sample numbers
    0 .. N - 1 of one frame (N = `total` when given: a part left out at the end is refused too); a PartError,
    saying which part and why, for anything else."""
    parts = [p if isinstance(p, dict) else load_part(p) for p in parts]
    if not parts:
        raise PartError("no parts to merge")

    def name(p):
        return p.get("path", "a part")

    for p in parts:
        reason = incomplete_reason(p)
        if reason is not None:
            raise PartError(f"{name(p)} is incomplete, refusing to merge it: {reason}")
    first = parts[0]
    for p in parts[1:]:
        held = sorted(k for k in first if k.startswith("sums_"))
        if sorted(k for k in p if k.startswith("sums_")) != held:
            raise PartError(f"{name(p)} holds other passes' sums than {name(first)} ({', '.join(held)})")
        for key in ("fingerprint", "size", "window", "seed", "scene_samples"):
            if not np.array_equal(p[key], first[key]):
                raise PartError(f"{name(p)} is not a part of the render {name(first)} is a part of (its {key} "
                                f"differs)")
    ranges = sorted((int(p["sample_start"]), int(p["sample_count"]), name(p)) for p in parts)
    expect = 0
    for start, count, who in ranges:
        if start != expect:
            what = "overlaps the part before" if start < expect else f"leaves samples {expect} .. {start - 1} out"
            raise PartError(f"{who} (samples {start} .. {start + count - 1}) {what}")
        expect = start + count
    if total is not None and expect != int(total):
        raise PartError(f"the parts render samples 0 .. {expect - 1}, not the {int(total)} samples asked for "
                        f"(a part is missing)")
    # FilmSums' `+` adds the sums in float64 and merges what is not a sum (the Cryptomatte tables, by id)
    films = [FilmSums({b.name: p[f"sums_{b.name}"] for b in P.FILM_BUFFERS if f"sums_{b.name}" in first},
                      int(p["sample_count"])) for p in parts]
    buffers = {k: np.asarray(v, np.float64) for k, v in functools.reduce(operator.add, films).buffers.items()}
    return FilmSums(buffers, expect)


def merged_passes(parts, total=None):
    """{pass name: (H, W, C) float32} of every CLRT pass whose sums the merged parts hold (core/passes.py's
    normalisation)."""
    film = merge_parts(parts, total)
    return {p.name: film.read(p) for p in P.PASSES if all(b in film.buffers for b in p.buffers)}
