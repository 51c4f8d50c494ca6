"""How the host launches CLRT's kernels: the work-group size, the rounded global size, and the traversal stack
size a program is compiled for. Shared by the integrator and the ray-query tracer."""

LOCAL_SIZE = 64
STACK_ROUNDING = 8  # stack sizes are rounded up so that scenes of similar depth share one compiled program


def round_up(n, multiple):
    return ((int(n) + multiple - 1) // multiple) * multiple


def stack_size_for(bvh):
    """BVH_STACK_SIZE for a program that traverses `bvh`: its real depth, rounded up."""
    return round_up(bvh.stack_size, STACK_ROUNDING)


def program_for(device, bvh):
    """The kernel program whose fixed traversal stack fits `bvh`."""
    return device.program({"BVH_STACK_SIZE": stack_size_for(bvh)})


def launch(device, kernel, count, *args):
    """Run `kernel` over `count` work items (padded to whole work groups; kernels ignore the padding)."""
    return kernel(device.queue, (round_up(max(count, 1), LOCAL_SIZE),), (LOCAL_SIZE,), *args)
