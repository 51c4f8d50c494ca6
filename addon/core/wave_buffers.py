"""A render's path-slot buffers on the device: every wave row of the kernel interface table
(core/kernel_interface.py) that the host allocates, at its size rule, by name."""

from .kernel_interface import ONE, PARAMS, SHADOW_ENTRY, SLOT, WAVE_SAMPLE, _held


class WaveBuffers:
    """`args` names the buffers of one copy, as the kernels do (bind with KernelArgs.set_from); `live` and
    `live_count` are the two live lists and their counts a bounce alternates between (kernels/work_list.cl).
    Written and read on the device only. `first_hit`: the names of the first-hit buffers the render holds (None:
    every one); the others get one element, which the kernels never touch (RenderParams.first_hit_passes)."""

    def __init__(self, device, slots, per_wave, split_light_groups, first_hit=None):
        counts = {SLOT: slots, SHADOW_ENTRY: slots * (2 if split_light_groups else 1), WAVE_SAMPLE: per_wave, ONE: 1}
        self.args = {}
        self.nbytes = 0
        for p in PARAMS:
            if p.group != "wave" or not p.allocated:
                continue
            nbytes = (counts[p.size] if _held(p, first_hit) else 1) * p.itemsize
            copies = tuple(device.empty(nbytes) for _ in range(p.copies))
            self.nbytes += nbytes * p.copies
            if p.copies == 1:
                self.args[p.name] = copies[0]
            else:
                setattr(self, p.name, copies)

    def __getattr__(self, name):
        try:
            return self.__dict__["args"][name]
        except KeyError:
            raise AttributeError(name) from None
