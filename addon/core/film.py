"""The film: per-pixel sums on the device (one buffer per core/passes.py FILM_BUFFERS entry), read back and
normalised into passes on demand."""

import numpy as np

from . import cryptomatte
from . import passes as P


class Film:
    """The device buffers of FILM_BUFFERS, each an attribute of its name (film.combined, film.depth, ...).

    Everything is summed per sample on the device; `read(pass)` divides the pass's sums as its registry entry says
    (Combined by the sample count, the first-hit data passes by the number of samples that hit something, so
    edges average the way Cycles' passes do).
    """

    BYTES_PER_PIXEL = sum(b.bytes_per_pixel for b in P.FILM_BUFFERS)  # holding every buffer

    @staticmethod
    def bytes_per_pixel(held=P.FILM_BUFFERS):
        return sum(b.bytes_per_pixel for b in held)

    # adaptive sampling's own buffers (core/adaptive.py): the half-sample sums and converged flag (float4) and the
    # check's mask (int) per pixel
    ADAPTIVE_BYTES_PER_PIXEL = 16 + 4

    def __init__(self, device, width, height, held=P.FILM_BUFFERS, adaptive=False):
        """`held`: the FILM_BUFFERS it holds (passes.held_buffers of the passes asked for); each other one is a
        16-byte stand-in the kernels never touch (RenderParams.first_hit_passes), and reading it is an error.
        `adaptive`: it holds adaptive sampling's buffers (else 16-byte stand-ins)."""
        self.device, self.width, self.height = device, int(width), int(height)
        self.held = tuple(held)
        self.adaptive = bool(adaptive)
        pixels = self.width * self.height
        names = {b.name for b in self.held}
        for b in P.FILM_BUFFERS:
            setattr(self, b.name, device.empty(pixels * b.bytes_per_pixel if b.name in names else 16))
        self.adaptive_aux = device.empty(pixels * 16 if adaptive else 16)
        self.adaptive_mask = device.empty(pixels * 4 if adaptive else 16)
        self.unconverged_count = device.empty(16)
        self.samples = 0
        self.sample_limit = None  # the samples the render was asked for (adaptive sampling may stop before)
        self.partial_pixels = 0  # pixels (in row order) holding one more sample: a render stopped mid-sample
        self.clear()

    @property
    def nbytes(self):
        """Bytes of the buffers it holds (the stand-ins not counted)."""
        return self.width * self.height * (self.bytes_per_pixel(self.held) +
                                           (self.ADAPTIVE_BYTES_PER_PIXEL if self.adaptive else 0))

    def buffers(self):
        """{name: device buffer} of the buffers it holds, in FILM_BUFFERS order."""
        return {b.name: getattr(self, b.name) for b in self.held}

    def clear(self):
        cl, q = self.device.cl, self.device.queue
        for buf in [*self.buffers().values(), *((self.adaptive_aux,) if self.adaptive else ())]:
            cl.enqueue_fill_buffer(q, buf, np.zeros(1, np.float32), 0, buf.size)
        self.samples = 0
        self.partial_pixels = 0

    def sums(self, name):
        """(H, W, floats) float32: the raw sums of FILM_BUFFERS entry `name`, row 0 at the top."""
        floats = next((b.floats for b in self.held if b.name == name), None)
        if floats is None:
            raise ValueError(f"this film holds no {name!r} buffer: the render was not asked for a pass that reads it "
                             f"(RenderSettings.passes)")
        out = np.empty((self.height, self.width, floats), np.float32)
        self.device.cl.enqueue_copy(self.device.queue, out, getattr(self, name))
        return out

    def read_sums(self):
        """The raw per-pixel sums (FilmSums): what devices that render parts of one frame's samples add up."""
        return FilmSums({b.name: self.sums(b.name) for b in self.held}, self.samples, self.partial_pixels,
                        self.sample_limit)

    def read_adaptive(self):
        """(H, W, 4) float32 of adaptive sampling's half-sample sums (rgb: twice the class-A samples' radiance)
        and converged flag (w)."""
        if not self.adaptive:
            raise ValueError("this film holds no adaptive sampling buffers (RenderSettings.use_adaptive_sampling)")
        out = np.empty((self.height, self.width, 4), np.float32)
        self.device.cl.enqueue_copy(self.device.queue, out, self.adaptive_aux)
        return out

    # The readers below are shared with FilmSums (they read through `sums`).
    def pixel_samples(self):
        """(H, W) float32 of the samples each pixel took, where the film counts them (adaptive sampling, the
        Debug Sample Count pass); None where it does not (every pixel took `samples`)."""
        held = {b.name for b in self.held} if hasattr(self, "held") else set(self.buffers)
        return self.sums(P.SAMPLE_COUNT_BUFFER)[..., 0] if P.SAMPLE_COUNT_BUFFER in held else None

    def read(self, render_pass):
        """A pass (RenderPass or its name) as its registry entry normalises it: (H, W, channels) float32. Where
        the film counts each pixel's samples the passes divide by those counts."""
        p = P.by_name(render_pass) if isinstance(render_pass, str) else render_pass
        if p.per_render:
            return p.normalise(self.sums(p.buffer), self.sample_limit or self.samples, 0)
        counts = self.pixel_samples()
        if counts is not None:  # a pass divided by another buffer (read_pass) is a quotient of sums: no count
            return P.read_pass(p, self.sums, counts, 0)
        return P.read_pass(p, self.sums, self.samples, self.partial_pixels)

    def read_combined(self):
        """(H, W, 4) float32 scene-linear RGBA, row 0 at the top of the image."""
        return self.read(P.COMBINED)

    def read_albedo(self):
        """(H, W, 3) diffuse albedo of the first hit (0 where every sample missed)."""
        return self.read("Denoising Albedo")

    def read_normal(self):
        """(H, W, 3) world-space shading normal of the first hit, renormalised (0 where every sample missed)."""
        return self.read("Normal")

    def read_depth(self, background=np.inf):
        """(H, W) distance from the camera plane along the view axis (from the camera, for a panoramic one),
        averaged over the samples that hit;
        `background` where none did (the Depth pass holds passes.DEPTH_BACKGROUND there)."""
        return P.depth_image(self.sums("depth"), background)


class FilmSums:
    """A film's sums read back to the host ({FILM_BUFFERS name: (H, W, floats)}), with the same read methods as
    Film. `+` adds two films of one window (disjoint samples of the same frame, rendered on different devices) in
    float64."""

    def __init__(self, buffers, samples, partial_pixels=0, sample_limit=None):
        self.buffers, self.samples, self.partial_pixels = dict(buffers), samples, partial_pixels
        self.sample_limit = sample_limit

    def __add__(self, other):
        if self.partial_pixels or other.partial_pixels:
            raise ValueError("films holding part of a sample cannot be added")
        out = {name: np.add(sums, other.buffers[name], dtype=np.float64) for name, sums in self.buffers.items()
               if not name.startswith("crypto_")}
        # Cryptomatte tables are not sums: each kind's pairs of both films merged by id and ranked again
        for kind, _ in cryptomatte.KINDS:
            names = [n for n in (f"crypto_{kind}_{k}" for k in range(cryptomatte.MAX_PASSES)) if n in self.buffers]
            if names:
                out.update(zip(names, cryptomatte.merge([self.buffers[n] for n in names],
                                                        [other.buffers[n] for n in names])))
        return FilmSums({name: out[name] for name in self.buffers}, self.samples + other.samples)

    def sums(self, name):
        return self.buffers[name]

    pixel_samples = Film.pixel_samples
    read = Film.read
    read_combined = Film.read_combined
    read_albedo = Film.read_albedo
    read_normal = Film.read_normal
    read_depth = Film.read_depth
