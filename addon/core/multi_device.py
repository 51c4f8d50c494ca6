"""One frame's samples shared by several devices.

Every device holds its own copy of the scene and kernels (a Renderer each) and renders whole samples of the
same window; they take the next sample number from a shared queue as soon as they finish one, so a faster
device simply takes more (the share follows the measured speed with no model of it). A sample's noise depends
only on the seed, its number and the pixel (kernels/rng.cl), so the films add up to the image one device makes,
up to the order of the float additions. A device that fails is dropped: its film is discarded and every sample
it took goes back to the queue for the others; the frame fails only when no device is left.
"""

import threading
import time
from dataclasses import dataclass, field, replace

from . import background

SNAPSHOT_INTERVAL = 1.0  # seconds between a device's progressive copies of its film


class SampleQueue:
    """Sample numbers (an iterable: a range) handed out one at a time. A device asking when none are left waits while
    another device is still rendering (its samples may come back if it fails) and gets None once none is."""

    def __init__(self, numbers):
        self._pending = list(numbers)
        self._busy = set()
        self._cond = threading.Condition()
        self.stopped = False

    def take(self, worker):
        with self._cond:
            self._busy.discard(worker)
            self._cond.notify_all()
            while True:
                if self.stopped:
                    return None
                if self._pending:
                    self._busy.add(worker)
                    return self._pending.pop(0)
                if not self._busy:
                    return None
                self._cond.wait()

    def give_back(self, worker, samples):
        with self._cond:
            self._busy.discard(worker)
            self._pending = sorted(set(self._pending) | set(samples))
            self._cond.notify_all()

    def idle(self, worker):
        with self._cond:
            self._busy.discard(worker)
            self._cond.notify_all()

    def stop(self):
        with self._cond:
            self.stopped = True
            self._cond.notify_all()


@dataclass
class DeviceShare:
    """One device's part of a tile: the samples it finished and the latest copy of its film."""
    name: str
    samples: list = field(default_factory=list)
    snapshot: object = None  # FilmSums after some of its samples
    film: object = None  # FilmSums once it finished
    error: BaseException = None
    seconds: float = 0.0


def share_names(renderers):
    """A name per renderer's device for reports: the device's name (a sub-device's label), numbered where several
    are alike (two cards of one model: "NVIDIA H100 #1", "NVIDIA H100 #2"), so that no share hides another."""
    names = [r.device.info.label if r.device.info.sub_device else r.device.name for r in renderers]
    seen = {}
    out = []
    for name in names:
        if names.count(name) > 1:
            seen[name] = seen.get(name, 0) + 1
            name = f"{name} #{seen[name]}"
        out.append(name)
    return out


def render_shared(renderers, settings, stop):
    """Render settings.sample_numbers() of settings' window on every renderer at once; returns (shares, threads,
    queue). The caller watches the threads (each renders until the queue is empty, `stop` is set, or its device
    fails), calls queue.stop() with stop.set() so no device waits for work, and combines the shares' films."""
    queue = SampleQueue(settings.sample_numbers())
    shares = [DeviceShare(name) for name in share_names(renderers)]
    # A device takes a wave's samples at once (core/sample_waves.py): at most an eighth of its fair share per wave,
    # so that one device cannot take the frame while the others start.
    fair = max(1, settings.samples // (8 * len(renderers)))
    cap = fair if settings.max_wave_samples <= 0 else min(fair, settings.max_wave_samples)
    settings = replace(settings, max_wave_samples=cap)

    def work(index, renderer, share):
        taken = []

        def numbers():
            while not stop.is_set():
                n = queue.take(index)
                if n is None:
                    return
                taken.append(n)
                yield n

        last = [time.perf_counter()]

        def on_sample(done, total, film):
            share.samples = list(taken[:done])
            now = time.perf_counter()
            if now - last[0] >= SNAPSHOT_INTERVAL:
                share.snapshot = film.read_sums()
                last[0] = now
            return not stop.is_set()

        start = time.perf_counter()
        try:
            film = renderer.render(settings, on_sample, samples=numbers())
            share.film = film.read_sums()
            share.samples = list(taken[:film.samples])
            queue.idle(index)
        except Exception as exc:  # a lost device, out of memory, a driver error: the others carry on
            share.error, share.film, share.snapshot = exc, None, None
            share.samples = []
            queue.give_back(index, taken)  # every sample it took is redone by the others
        finally:
            share.seconds = time.perf_counter() - start
            renderer.last_film = None

    threads = [background.start(work, f"clrt-device-{i}", (i, r, s))  # waited for at exit
               for i, (r, s) in enumerate(zip(renderers, shares))]
    return shares, threads, queue


def combined(shares, final):
    """The sum of the shares' films (final ones, or the latest snapshots for progress); None if there is none."""
    films = [s.film if final else (s.film or s.snapshot) for s in shares if s.error is None]
    films = [f for f in films if f is not None]
    if not films:
        return None
    total = films[0]
    for f in films[1:]:
        total = total + f
    return total
