"""The light kinds' registry (core/lights/__init__.py): the package finds its kind modules, and everything that lists
kinds (TREE_KINDS, the distant group's types, gpu_types' LIGHT_* numbers, the generated headers that kernels/
lights.cl dispatches through) follows from them. The recipe in docs/architecture.md ("A light type") is shown by a
throwaway kind written into a temporary copy of the package and of the kernels: its two files alone make the
device sample it."""

import shutil
import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

from addon.core import gpu_types as gt
from addon.core import lights
from addon.core.device import KERNEL_DIR, KERNEL_DIR_ENV, kernel_source

LIGHTS_DIR = Path(lights.__file__).resolve().parent
COPY = "addon.core._light_kinds_probe"  # under addon.core, so the copies' `from .. import gpu_types` resolves

BEAM_PY = '''"""A throwaway distant kind: a beam along -z with no size."""
from .record import DISTANT, _record

DEVICE_KINDS = {"LIGHT_BEAM": 7}
DEVICE_SAMPLE = "sample_beam"
DEVICE_HIT = None
GROUP = DISTANT

__all__ = ["beam_light"]


def beam_light(irradiance):
    return _record(DEVICE_KINDS["LIGHT_BEAM"], (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), irradiance)
'''

BEAM_CL = '''#ifndef CLRT_LIGHTS_BEAM_CL
#define CLRT_LIGHTS_BEAM_CL
#include "pocl_builtins.cl"
#include "types.h"
#include "light_sample.cl"

inline bool sample_beam(__global const Light *light, float3 p, float u1, float u2, LightSample *s)
{
    s->wi = -light->direction.xyz;
    s->distance = CLRT_FAR;
    s->weight = light->color.xyz * (1.0f + u1 + 2.0f * u2);
    s->pdf = 0.0f;
    return true;
}

#endif
'''

PROBE_CL = '''#include "lights.cl"
__kernel void probe(__global const Light *lights, __global float4 *out)
{
    LightSample s;
    bool ok = sample_light(&lights[0], (float3)(0.0f), 0.25f, 0.5f, &s);
    out[0] = (float4)(s.wi, ok ? 1.0f : 0.0f);
    out[1] = (float4)(s.weight, s.distance);
}
'''


def test_the_kinds_are_discovered_and_everything_that_lists_them_follows():
    names = {m.__name__.rsplit(".", 1)[-1]: m for m in lights.KINDS}
    assert list(names) == ["point", "sun", "area"]  # by smallest kind number, as the includes were hand-ordered
    assert lights.TREE_KINDS == (names["point"], names["area"])
    assert lights.DISTANT_TYPES == (gt.LIGHT_SUN,)
    numbers = {k: n for m in lights.KINDS for k, n in m.DEVICE_KINDS.items()}
    # Stored in every light record: today's numbers are kept (the determinism scenes are bit-identical).
    assert numbers == {"LIGHT_POINT": 0, "LIGHT_SUN": 1, "LIGHT_SPOT": 2, "LIGHT_AREA": 3}
    assert len(set(numbers.values())) == len(numbers)
    assert all(0 <= n <= gt.LIGHT_TYPE_MASK for n in numbers.values())
    for name, number in numbers.items():  # gpu_types reads them from the generated light_kinds.h
        assert getattr(gt, name) == number
    for module in lights.KINDS:
        for constructor in module.__all__:
            assert getattr(lights, constructor) is getattr(module, constructor)


@pytest.mark.parametrize("kinds, message", [({"LIGHT_BEAM": 2}, "clashes with point's LIGHT_SPOT"),
                                            ({"LIGHT_BEAM": 256}, "does not fit LIGHT_TYPE_MASK"),
                                            ({"BEAM": 7}, "must be LIGHT_<NAME>")])
def test_kinds_the_kernels_could_not_tell_apart_are_refused(kinds, message):
    beam = types.SimpleNamespace(__name__="x.beam", DEVICE_KINDS=kinds, GROUP=lights.DISTANT)
    with pytest.raises(ValueError, match=message):
        lights.check_kinds([*lights.KINDS, beam])
    tree_without_bounds = types.SimpleNamespace(__name__="x.beam", DEVICE_KINDS={"LIGHT_BEAM": 7}, GROUP=lights.TREE)
    with pytest.raises(ValueError, match="needs tree_bounds"):
        lights.check_kinds([tree_without_bounds])


@pytest.fixture
def package_with_a_new_kind(tmp_path, monkeypatch):
    """A copy of core/lights plus beam.py, importable as COPY (removed from sys.modules afterwards)."""
    folder = tmp_path / "lights"
    shutil.copytree(LIGHTS_DIR, folder, ignore=shutil.ignore_patterns("__pycache__"))
    (folder / "beam.py").write_text(BEAM_PY)
    package = types.ModuleType(COPY)
    package.__path__ = [str(folder)]
    monkeypatch.setitem(sys.modules, COPY, package)
    yield folder
    for name in [n for n in sys.modules if n.startswith(COPY + ".")]:
        del sys.modules[name]


def test_a_new_kind_is_its_own_files(package_with_a_new_kind, tmp_path, monkeypatch, device):
    """beam.py and lights/beam.cl, nothing else edited: discovery finds it, it joins the distant group, the
    generated headers number, include and dispatch it, and the device's sample_light reaches sample_beam."""
    modules = lights.check_kinds(lights.discover([str(package_with_a_new_kind)], COPY))
    assert [m.__name__.rsplit(".", 1)[-1] for m in modules] == ["point", "sun", "area", "beam"]
    assert [m.__name__.rsplit(".", 1)[-1] for m in lights.tree_kinds(modules)] == ["point", "area"]
    assert lights.distant_types(modules) == (gt.LIGHT_SUN, 7)
    kinds_h = lights.render_kinds_header(modules)
    dispatch_h = lights.render_dispatch_header(modules)
    assert "#define LIGHT_BEAM 7 " in kinds_h
    assert '#include "lights/beam.cl"' in dispatch_h
    assert "case LIGHT_BEAM: \\\n        return sample_beam(light, p, u1, u2, s);" in dispatch_h
    assert dispatch_h.count("LIGHT_BEAM") == 1  # no hit case: DEVICE_HIT None

    kernels = tmp_path / "kernels"
    shutil.copytree(KERNEL_DIR, kernels)
    (kernels / "lights" / "beam.cl").write_text(BEAM_CL)
    (kernels / "light_kinds.h").write_text(kinds_h)
    (kernels / "light_dispatch.h").write_text(dispatch_h)
    (kernels / "probe.cl").write_text(PROBE_CL)
    monkeypatch.setenv(KERNEL_DIR_ENV, str(kernels))
    options = ["-DBVH_STACK_SIZE=8", "-DTLAS_STACK_SIZE=8"] + (["-DCLRT_POCL=1"] if device.is_pocl else [])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        program = device.cl.Program(device.context, kernel_source("probe.cl")).build(options=options)
    beam = sys.modules[COPY + ".beam"]
    table = np.array([beam.beam_light((1.0, 2.0, 3.0))], dtype=gt.LIGHT)
    cl = device.cl
    lights_buf = cl.Buffer(device.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=table)
    out = device.empty(2 * 16)
    program.probe(device.queue, (1,), None, lights_buf, out)
    got = np.empty((2, 4), np.float32)
    cl.enqueue_copy(device.queue, got, out)
    assert got[0].tolist() == [0.0, 0.0, 1.0, 1.0]  # sample_beam's direction, and it returned true
    assert got[1, :3].tolist() == [2.25, 4.5, 6.75]  # colour x (1 + u1 + 2 u2), u1 = 0.25, u2 = 0.5
