"""The tests' probe kernels (tests/core/kernels/*.cl): CLRT's program plus kernels that run one device function
over arrays. Users' programs never contain them."""

from pathlib import Path

_KERNELS = Path(__file__).resolve().parent / "kernels"
# Appended in this order: probes.cl (BSDFs, textures, world, rng...), the shader programs' probe (svm_probes.cl),
# then the procedural textures' probes: one test program for every probe.
PROBE_FILES = ("probes.cl", "svm_probes.cl", "svm_texture_probes.cl")
PROBES = "\n".join((_KERNELS / name).read_text(encoding="utf-8") for name in PROBE_FILES)


def probe_program(device, defines=None):
    """CLRT's program with the probe kernels, built for a small fixed stack unless `defines` say otherwise."""
    return device.program({"BVH_STACK_SIZE": 8, "TLAS_STACK_SIZE": 8, **(defines or {})}, extra_source=PROBES)


def probe_kernel(device, name, defines=None):
    return device.kernels(probe_program(device, defines))[name]
