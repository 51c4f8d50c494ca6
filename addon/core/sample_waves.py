"""How many samples one wave of path slots holds.

A wave is one pass of the integrator's kernels over the path slots: camera rays, then every bounce until the
last path ends. Its fixed costs do not depend on how many paths it carries: a dozen launches per bounce, each
with its host enqueue (tens of microseconds on PoCL) and the bounces where only a few paths are still alive
(an open scene under a sky keeps 2-60 of 19,200 paths from its fourth bounce on). A small image with one sample
per wave pays them for every sample; several samples of it in one wave share them, and on a GPU a wave of a
small image has too few paths to fill the card.

So an image smaller than the target slot count gets `target // pixels` samples per wave (never more than the
render asks for): slot i renders pixel i % pixels of the wave's sample i // pixels (kernels/camera.cl); larger
images keep one sample per wave, in chunks of up to `max_slots` pixels. The first wave holds one sample and each
next one twice as many, up to that number, so the first image (and what an early Esc keeps) comes after one
sample's time, as before. Every sample draws the same numbers in any wave (the sampler, stochastic transparency
and the film's order of addition do not depend on the wave), so the image is the same bit for bit. Targets
(docs/benchmarks.md, 2026-12-25): 2^16 slots on a CPU (2^17 and 2^18 measured no better on 2-core PoCL), 2^20
on a GPU (an H100 holds about 2^18 threads at once; not tuned further). $CLRT_WAVE_SLOTS=N sets the target (1:
one sample per wave, for A/B)."""

import os

WAVE_SLOTS_ENV = "CLRT_WAVE_SLOTS"
CPU_WAVE_SLOTS = 1 << 16
GPU_WAVE_SLOTS = 1 << 20


def wave_target(device_kind, max_slots):
    """Slots a wave aims for on a device of this kind ("CPU", "GPU"; None: the larger, for estimates before the
    device is known), at most max_slots."""
    env = os.environ.get(WAVE_SLOTS_ENV, "")
    if env.isdigit() and int(env) > 0:
        target = int(env)
    else:
        target = CPU_WAVE_SLOTS if device_kind == "CPU" else GPU_WAVE_SLOTS
    return max(1, min(target, int(max_slots)))


def wave_shape(pixels, samples, max_slots, device_kind, max_per_wave=0):
    """(slots, samples per wave) for a region of `pixels` pixels rendered with `samples` samples: the slot arrays'
    length and how many samples each wave holds (1: the region renders in chunks of `slots` pixels).
    `max_per_wave` > 0 caps the samples per wave (the viewport shows every sample; devices sharing a frame take
    its samples a few at a time)."""
    pixels, max_slots = max(int(pixels), 1), max(int(max_slots), 1)
    per_wave = max(1, min(int(samples), wave_target(device_kind, max_slots) // pixels))
    if int(max_per_wave) > 0:
        per_wave = min(per_wave, int(max_per_wave))
    if per_wave == 1:
        return min(pixels, max_slots), 1
    return pixels * per_wave, per_wave
