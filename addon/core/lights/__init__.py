"""Lights, one module per kind: its record constructor, its device kinds and, for the kinds in the light tree, its
bounds (point.py: point and spot lights, sun.py, area.py); record.py holds the shared record, its flags and the
table. kernels/lights/<module>.cl samples and hits each kind on the device.

The package finds its kinds itself, so that a new kind is its two files (core/lights/<kind>.py and
kernels/lights/<kind>.cl) plus its Blender mapping (export/lights.py), with no list to extend. A kind module
declares (see point.py):

- DEVICE_KINDS: {"LIGHT_<NAME>": number}, the type numbers it writes into Light.position.w. They are stored in
  light records, so a kind keeps its number; each must be unique and fit LIGHT_TYPE_MASK.
- DEVICE_SAMPLE, DEVICE_HIT: the names of its functions in kernels/lights/<module>.cl, with the signatures that
  kernels/lights.cl's sample_light and hit_light have (DEVICE_HIT None: bounces never find it).
- GROUP: TREE (the light tree holds it; the module has tree_bounds, its part of the tree's bounds) or DISTANT
  (picked with the world by irradiance, as the sun: its record keeps the direction it shines along in
  direction.xyz and its angular radius in direction.w, which the distant group's cone reads).
- __all__: its constructors, exported from here.

From these follow TREE_KINDS, DISTANT_TYPES and the generated headers kernels/light_kinds.h (the LIGHT_* numbers,
which core/gpu_types.py reads as it reads types.h) and kernels/light_dispatch.h (the kind files' includes and
sample_light's / hit_light's cases), written by `scripts/generate_kernel_interface.py` and checked by
tests/core/test_kernel_interface.py. A kind module must not import this package (it is imported from here)."""

import importlib
import pkgutil
from pathlib import Path

from .. import gpu_types as gt
from .record import DISTANT, TREE, light_table, soft_falloff, visible_to_camera

KERNEL_DIR = Path(__file__).resolve().parent.parent.parent / "kernels"
KINDS_HEADER_PATH = KERNEL_DIR / "light_kinds.h"
DISPATCH_HEADER_PATH = KERNEL_DIR / "light_dispatch.h"


def discover(package_path=__path__, package=__name__):
    """The kind modules of the package at `package_path` (every module that declares DEVICE_KINDS; record.py and
    helpers without it are none), in the order of their smallest kind number."""
    modules = []
    for info in pkgutil.iter_modules(package_path):
        module = importlib.import_module(f"{package}.{info.name}")
        if hasattr(module, "DEVICE_KINDS"):
            modules.append(module)
    return sorted(modules, key=lambda m: min(m.DEVICE_KINDS.values()))


def check_kinds(modules):
    """Refuses kind modules that the kernels could not tell apart or would not know where to put."""
    seen = {}
    for module in modules:
        short = module.__name__.rsplit(".", 1)[-1]
        if module.GROUP not in (TREE, DISTANT):
            raise ValueError(f"{short}: GROUP must be TREE or DISTANT, not {module.GROUP!r}")
        if module.GROUP == TREE and not hasattr(module, "tree_bounds"):
            raise ValueError(f"{short}: a kind of the light tree needs tree_bounds")
        for name, number in module.DEVICE_KINDS.items():
            if not name.startswith("LIGHT_") or not name[6:].isidentifier():
                raise ValueError(f"{short}: kind name {name!r} must be LIGHT_<NAME>")
            if type(number) is not int or not 0 <= number <= gt.LIGHT_TYPE_MASK:
                raise ValueError(f"{short}: {name} = {number!r} does not fit LIGHT_TYPE_MASK")
            for other, (other_module, other_number) in seen.items():
                if other == name or other_number == number:
                    raise ValueError(f"{short}: {name} = {number} clashes with {other_module}'s {other} = "
                                     f"{other_number}")
            seen[name] = (short, number)
    return modules


def render_kinds_header(modules):
    """The text of kernels/light_kinds.h: every kind's LIGHT_* number, nothing else (files that only compare a
    light's type include it without pulling in every kind's code)."""
    out = ["/* GENERATED from the kind modules core/lights/<kind>.py (DEVICE_KINDS) by",
           " * `scripts/generate_kernel_interface.py`: edit those, not this file (tests/core/test_kernel_interface.py",
           " * checks that they agree). Light.position.w & LIGHT_TYPE_MASK (types.h) is one of these. */",
           "#ifndef CLRT_LIGHT_KINDS_H", "#define CLRT_LIGHT_KINDS_H", ""]
    kinds = sorted((n, name, m) for m in modules for name, n in m.DEVICE_KINDS.items())
    for number, name, module in kinds:
        out.append(f"#define {name} {number} /* core/lights/{module.__name__.rsplit('.', 1)[-1]}.py */")
    out += ["", "#endif", ""]
    return "\n".join(out)


def _macro(head, modules, function, args):
    """A multi-line #define `head` whose body is a switch case per kind module, returning function(module)(args)."""
    body = []
    for module in modules:
        if function(module):
            body += [f"    case {name}:" for name in sorted(module.DEVICE_KINDS, key=module.DEVICE_KINDS.get)]
            body.append(f"        return {function(module)}({args});")
    return " \\\n".join([f"#define {head}", *body])


def render_dispatch_header(modules):
    """The text of kernels/light_dispatch.h: the includes of kernels/lights/<module>.cl and the switch cases that
    kernels/lights.cl's sample_light and hit_light expand, one per kind."""
    out = ["/* GENERATED from the kind modules core/lights/<kind>.py (DEVICE_KINDS, DEVICE_SAMPLE, DEVICE_HIT) by",
           " * `scripts/generate_kernel_interface.py`: edit those, not this file (tests/core/test_kernel_interface.py",
           " * checks that they agree). kernels/lights.cl includes it once. */",
           "#ifndef CLRT_LIGHT_DISPATCH_H", "#define CLRT_LIGHT_DISPATCH_H", '#include "types.h"',
           '#include "light_kinds.h"']
    out += [f'#include "lights/{m.__name__.rsplit(".", 1)[-1]}.cl"' for m in modules]
    out += ["", "/* sample_light's cases: each kind's sample function. */",
            _macro("LIGHT_SAMPLE_CASES(light, p, u1, u2, s)", modules, lambda m: m.DEVICE_SAMPLE,
                   "light, p, u1, u2, s"),
            "", "/* hit_light's cases: each kind that bounces can find. */",
            _macro("LIGHT_HIT_CASES(light, p, d, tmax, radiance, pdf)", modules, lambda m: m.DEVICE_HIT,
                   "light, p, d, tmax, radiance, pdf"),
            "", "#endif", ""]
    return "\n".join(out)


def tree_kinds(modules):
    """The kind modules that the light tree holds, each adding its part of the tree's bounds."""
    return tuple(m for m in modules if m.GROUP == TREE)


def distant_types(modules):
    """The type numbers of the distant group: picked with the world by irradiance, not in the tree."""
    return tuple(sorted(n for m in modules if m.GROUP == DISTANT for n in m.DEVICE_KINDS.values()))


KINDS = check_kinds(discover())
TREE_KINDS = tree_kinds(KINDS)  # core/light_sampling.py _local_light_bounds
DISTANT_TYPES = distant_types(KINDS)  # core/light_sampling.py build_light_sampling
GENERATED_HEADERS = {KINDS_HEADER_PATH: lambda: render_kinds_header(KINDS),
                     DISPATCH_HEADER_PATH: lambda: render_dispatch_header(KINDS)}

_constructors = {name: getattr(m, name) for m in KINDS for name in m.__all__}
globals().update(_constructors)

__all__ = ["DISTANT_TYPES", "KINDS", "TREE_KINDS", "light_table", "soft_falloff", "visible_to_camera",
           *sorted(_constructors)]
