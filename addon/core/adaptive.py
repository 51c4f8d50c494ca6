"""Adaptive sampling (Render Properties > Sampling > Noise Threshold), with Cycles' rules and error estimate.

Every pixel keeps two sums: the film's Combined sum I of all its samples, and A, twice the sum of its samples of
class A (half of the sample numbers: `sample_is_class_a`, the parity of the sample number's odd bits, so any run
of sample numbers from 0 splits about evenly and both halves stay well stratified). Both estimate the same pixel
value; their difference measures the noise. At a check, a pixel of n samples has

    error = (|I.r - A.r| + |I.g - A.g| + |I.b - A.b|) / n / (0.0001 + normalize(I.r + I.g + I.b) / n))

with normalize(v) = sqrt(v) below 1 and v above (bright pixels need relatively less precision), and it has
converged when error < the threshold x 5 (Cycles' scale). Its converged flag then spreads: a pixel stops only if
its 8 neighbours have converged too (Cycles filters the mask over neighbours in x, then in y: a 3x3 box), so the
edge of a noisy region keeps sampling. A stopped pixel's slots get no camera ray (kernels/camera.cl), the work
lists skip them, and the film adds nothing for them (kernels/film.cl); each pixel counts its own samples (the
film's sample_count buffer), which every pass divides by.

Checks come every 16 samples once more than the minimum are done (Cycles' adaptive step: after sample index s
with s > min_samples and s % 16 == 15), so a pixel that stops at once has taken ((min_samples + 1) | 15) + 1
samples. A Noise Threshold of 0 is automatic: max(0.001, 1 / samples); Min Samples 0 is automatic:
ceil(16 / threshold^0.3) (0.01 -> 64), and never fewer than 4. The kernels: kernels/film.cl adaptive_check
(the error, into a mask) and adaptive_filter (the 3x3 spread, into the film's adaptive aux w, counting the pixels
still sampling; the render stops when none is)."""

import math
from dataclasses import dataclass

ADAPTIVE_STEP = 16  # samples between convergence checks (a power of two), as Cycles
THRESHOLD_SCALE = 5.0  # Cycles scales the Noise Threshold by this before comparing


def automatic_threshold(samples):
    """Cycles' Noise Threshold for 0: from the sample count."""
    return max(0.001, 1.0 / max(int(samples), 1))


def automatic_min_samples(threshold):
    """Cycles' Min Samples for 0: threshold 0.1 -> 32, 0.01 -> 64, 0.001 -> 128 (at least 4)."""
    return max(4, int(math.ceil(16.0 / math.pow(threshold, 0.3))))


def sample_is_class_a(sample):
    """Whether sample number `sample` adds to the half-sample buffer: the parity of its odd bits (the split of
    Christensen et al.'s progressive multi-jittered sequences, which suits Owen-scrambled Sobol too)."""
    return bin(int(sample) & 0xAAAAAAAA).count("1") & 1 == 1


@dataclass(frozen=True)
class AdaptiveSampling:
    """A render's adaptive sampling: the threshold the kernels compare with (already x THRESHOLD_SCALE), the
    minimum samples and the samples between checks."""
    threshold: float
    min_samples: int
    step: int = ADAPTIVE_STEP

    @classmethod
    def of(cls, settings):
        """From RenderSettings (use_adaptive_sampling, adaptive_threshold, adaptive_min_samples, samples); None when
        off or when the threshold is 0 with nothing to make it automatic from."""
        if not settings.use_adaptive_sampling:
            return None
        threshold = float(settings.adaptive_threshold)
        if threshold == 0.0:
            threshold = automatic_threshold(settings.samples)
        if threshold <= 0.0:
            return None
        minimum = int(settings.adaptive_min_samples)
        minimum = automatic_min_samples(threshold) if minimum == 0 else max(4, minimum)
        return cls(threshold * THRESHOLD_SCALE, minimum)

    def checks_after(self, done):
        """Whether a check follows the sample that makes `done` samples (index done - 1)."""
        s = done - 1
        return s > self.min_samples and (s & (self.step - 1)) == self.step - 1

    def next_check(self, done):
        """The smallest sample count after `done` that is followed by a check."""
        first = ((self.min_samples + 1) | (self.step - 1)) + 1
        if done < first:
            return first
        return (done // self.step + 1) * self.step

    def first_stop(self):
        """The fewest samples a pixel takes: those before the first check."""
        return self.next_check(0)
