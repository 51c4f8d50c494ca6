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

    def read_combined(self):
        """(H, W, 4) float32 scene-linear RGBA, row 0 at the top of the image."""
        img = self._read(self.combined, 4)
        counts = np.full(self.width * self.height, max(self.samples, 1), np.float32)
        counts[:self.partial_pixels] = self.samples + 1
        return img / counts.reshape(self.height, self.width, 1)

    def _first_hit_average(self, buf):
        sums = self._read(buf, 4)
        hits = sums[..., 3:4]
        return np.where(hits > 0, sums[..., :3] / np.maximum(hits, 1), 0.0).astype(np.float32), hits[..., 0]

    def read_albedo(self):
        """(H, W, 3) diffuse albedo of the first hit (0 where every sample missed)."""
        return self._first_hit_average(self.albedo)[0]

    def read_normal(self):
        """(H, W, 3) world-space shading normal of the first hit, renormalised (0 where every sample missed)."""
        n = self._first_hit_average(self.normal)[0]
        length = np.linalg.norm(n, axis=-1, keepdims=True)
        return np.where(length > 0, n / np.maximum(length, 1e-30), 0.0).astype(np.float32)

    def read_depth(self, background=np.inf):
        """(H, W) distance from the camera plane along the view axis, averaged over the samples that hit;
        `background` where none did."""
        sums = self._read(self.depth, 2)
        hits = sums[..., 1]
        return np.where(hits > 0, sums[..., 0] / np.maximum(hits, 1), background).astype(np.float32)

