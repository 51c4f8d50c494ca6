"""The tests' probe kernels (tests/core/kernels/probes.cl): CLRT's program plus kernels that run one device
function over arrays. Users' programs never contain them."""

from pathlib import Path

_KERNELS = Path(__file__).resolve().parent / "kernels"
# probes.cl, then the shader programs' probe (svm_probes.cl): one test program for every probe
PROBES = "\n".join((_KERNELS / name).read_text(encoding="utf-8") for name in ("probes.cl", "svm_probes.cl"))


def probe_program(device, defines=None):
    """CLRT's program with the probe kernels, built for a small fixed stack unless `defines` say otherwise."""
    return device.program({"BVH_STACK_SIZE": 8, "TLAS_STACK_SIZE": 8, **(defines or {})}, extra_source=PROBES)


def probe_kernel(device, name, defines=None):
    return device.kernels(probe_program(device, defines))[name]
