"""The film: per-pixel sums on the device, read back and normalised on demand."""

import numpy as np


class Film:
    """Accumulation buffers for Combined (RGBA) and the first-hit data passes (Albedo, Normal, Depth).

    Everything is summed per sample on the device; readback divides by the sample count (Combined) or by the
    number of samples that hit something (data passes), so edges average the way Cycles' passes do.
    """

    BYTES_PER_PIXEL = 16 * 3 + 8  # combined, albedo and normal float4 sums; depth (sum, hits)

    def __init__(self, device, width, height):
        self.device, self.width, self.height = device, int(width), int(height)
        pixels = self.width * self.height
        self.combined = device.empty(pixels * 16)
        self.albedo = device.empty(pixels * 16)
        self.normal = device.empty(pixels * 16)
        self.depth = device.empty(pixels * 8)  # (sum of z-depth, hits)
        self.samples = 0
        self.partial_pixels = 0  # pixels (in row order) holding one more sample: a render stopped mid-sample
        self.clear()

    @property
    def nbytes(self):
        return self.width * self.height * self.BYTES_PER_PIXEL

    def clear(self):
        cl, q = self.device.cl, self.device.queue
        for buf in (self.combined, self.albedo, self.normal, self.depth):
            cl.enqueue_fill_buffer(q, buf, np.zeros(1, np.float32), 0, buf.size)
        self.samples = 0
        self.partial_pixels = 0

    def _read(self, buf, channels):
        out = np.empty((self.height, self.width, channels), np.float32)
        self.device.cl.enqueue_copy(self.device.queue, out, buf)
        return out

    def read_sums(self):
        """The raw per-pixel sums (FilmSums): what devices that render parts of one frame's samples add up."""
        return FilmSums(self._read(self.combined, 4), self._read(self.albedo, 4), self._read(self.normal, 4),
                        self._read(self.depth, 2), self.samples, self.partial_pixels)

    def read_combined(self):
        """(H, W, 4) float32 scene-linear RGBA, row 0 at the top of the image."""
        return combined_image(self._read(self.combined, 4), self.samples, self.partial_pixels)

    def read_albedo(self):
        """(H, W, 3) diffuse albedo of the first hit (0 where every sample missed)."""
        return first_hit_average(self._read(self.albedo, 4))

    def read_normal(self):
        """(H, W, 3) world-space shading normal of the first hit, renormalised (0 where every sample missed)."""
        return unit_normals(first_hit_average(self._read(self.normal, 4)))

    def read_depth(self, background=np.inf):
        """(H, W) distance from the camera plane along the view axis, averaged over the samples that hit;
        `background` where none did."""
        return depth_image(self._read(self.depth, 2), background)


class FilmSums:
    """A film's sums read back to the host, with the same read_* methods as Film. `+` adds two films of one
    window (disjoint samples of the same frame, rendered on different devices) in float64."""

    def __init__(self, combined, albedo, normal, depth, samples, partial_pixels=0):
        self.combined, self.albedo, self.normal, self.depth = combined, albedo, normal, depth
        self.samples, self.partial_pixels = samples, partial_pixels

    def __add__(self, other):
        if self.partial_pixels or other.partial_pixels:
            raise ValueError("films holding part of a sample cannot be added")
        add = lambda a, b: np.add(a, b, dtype=np.float64)  # noqa: E731
        return FilmSums(add(self.combined, other.combined), add(self.albedo, other.albedo),
                        add(self.normal, other.normal), add(self.depth, other.depth), self.samples + other.samples)

    def read_combined(self):
        return combined_image(self.combined, self.samples, self.partial_pixels)

    def read_albedo(self):
        return first_hit_average(self.albedo)

    def read_normal(self):
        return unit_normals(first_hit_average(self.normal))

    def read_depth(self, background=np.inf):
        return depth_image(self.depth, background)


def combined_image(sums, samples, partial_pixels=0):
    """Combined sums over their sample counts (pixels before `partial_pixels` hold one sample more)."""
    h, w = sums.shape[:2]
    counts = np.full(w * h, max(samples, 1), sums.dtype)  # float32 sums: the division a device film always had
    counts[:partial_pixels] = samples + 1
    return (sums / counts.reshape(h, w, 1)).astype(np.float32)


def first_hit_average(sums):
    """rgb sums over the samples that hit something (w), 0 where none did."""
    hits = sums[..., 3:4]
    return np.where(hits > 0, sums[..., :3] / np.maximum(hits, 1), 0.0).astype(np.float32)


def unit_normals(n):
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return np.where(length > 0, n / np.maximum(length, 1e-30), 0.0).astype(np.float32)


def depth_image(sums, background):
    hits = sums[..., 1]
    return np.where(hits > 0, sums[..., 0] / np.maximum(hits, 1), background).astype(np.float32)
