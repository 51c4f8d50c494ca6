"""The kernels' __constant tables against NVIDIA's 64 KiB per program (core/constant_tables.py): every table is
listed with its true size and its feature gate, every build the host chooses fits, and a build that leaves the rough
glass tables out compiles, renders and says so. (On 12-25 every NVIDIA build failed with "File uses too much
global constant data (0x10e50 bytes, 0x10000 max)" once the Thin Film's table had joined the others.)"""

import itertools
import re
from pathlib import Path

import numpy as np
import pytest

from addon.core import constant_tables as ct
from addon.core import RenderSettings, SceneArrays, look_at, session
from addon.core.camera import Camera
from addon.core.device import Device
from addon.core.materials import Closure
from addon.core.procedural import quad
from tests.core.test_glass import camera_rays, furnace
from tests.core.test_session import RecordingHost

KERNELS = Path(__file__).resolve().parents[2] / "addon" / "kernels"
SIZES = {"float": 4, "uint": 4, "int": 4}


def declared_tables():
    """{name: (bytes, the #if line above it or None)} of every program-scope __constant array of the kernels."""
    out = {}
    for path in KERNELS.glob("*.cl"):
        text = path.read_text()
        for m in re.finditer(r"^__constant (\w+) (\w+)((?:\[[^\]]+\])+) = \{", text, re.M):
            dims = [int(eval(d, {}, {"SVM_CIE_COUNT": 81})) for d in re.findall(r"\[([^\]]+)\]", m.group(3))]
            before = text[:m.start()]
            opened = [line for line in before.splitlines() if line.startswith(("#if ", "#endif"))]
            gate = opened[-1] if opened and opened[-1].startswith("#if ") else None
            out[m.group(2)] = (SIZES[m.group(1)] * int(np.prod(dims)), gate, path.name)
    return out


def test_every_table_is_listed_with_its_size_and_its_gate():
    declared = declared_tables()
    listed = {t.name: t for t in ct.TABLES}
    assert sorted(declared) == sorted(listed)
    for name, (nbytes, gate, file) in declared.items():
        assert listed[name].bytes == nbytes, name
        feature = listed[name].feature
        if file == "sheen_table.cl":  # the whole file is included only in sheen builds (kernels/bsdf.cl)
            assert feature == "CLRT_FEATURE_SHEEN" and '#if CLRT_FEATURE_SHEEN\n#include "sheen.cl"' in \
                (KERNELS / "bsdf.cl").read_text()
        elif file == "thin_film_table.cl":  # likewise, from kernels/fresnel.cl
            assert feature == "CLRT_FEATURE_THIN_FILM" and \
                re.search(r'#if CLRT_FEATURE_THIN_FILM[^\n]*\n#include "thin_film_table.cl"',
                          (KERNELS / "fresnel.cl").read_text())
        else:
            assert (gate or "").split()[1:2] == ([feature] if feature else []), (name, gate)


@pytest.mark.parametrize("thin_film, sheen", list(itertools.product([0, 1], repeat=2)))
def test_every_build_fits_64_kib_and_keeps_the_glass_tables_where_they_fit(thin_film, sheen):
    defines = {"CLRT_FEATURE_THIN_FILM": thin_film, "CLRT_FEATURE_SHEEN": sheen}
    fitted, note = ct.fit_tables(defines, ct.MIN_CONSTANT_BYTES)
    assert ct.constant_bytes(fitted) <= ct.MIN_CONSTANT_BYTES - ct.MARGIN_BYTES
    # what NVIDIA counted on 12-25 for the build without thin film and sheen: 0x10e50 bytes with the thin film's
    # table, i.e. these tables' sum and 4 bytes of its own
    assert ct.constant_bytes({"CLRT_FEATURE_SHEEN": 0}) == 0x10e50 - 4
    keeps = not (thin_film or sheen)
    assert fitted["CLRT_FEATURE_GLASS_TABLES"] == int(keeps) and (note is None) == keeps
    if note:
        assert "rough glass" in note and ("thin film" in note) == bool(thin_film) and ("sheen" in note) == bool(sheen)
    big, none = ct.fit_tables(defines, 1 << 20)  # PoCL: 1 MiB
    assert big["CLRT_FEATURE_GLASS_TABLES"] == 1 and none is None


def test_a_build_without_the_glass_tables_renders_rough_glass_and_the_render_says_so(device, monkeypatch):
    """A rough Multiscatter GGX glass plane with a Thin Film on a device of 64 KiB of __constant memory: the build leaves the glass
    tables out (kernels/multiscatter.cl: no energy compensation), it compiles and renders, and the report warns.
    The furnace of one rough interface then loses the multiple-scattering share the tables restore: at roughness
    0.8, entering, 8 samples, measured 0.9993 with the tables and 0.863 without (single scattering: test_glass's
    reference is 0.857); asserted: without is finite, above 0.5 and at least 0.01 below with."""
    tris = quad((-30, -30, 0), (60, 0, 0), (0, 60, 0))
    m = look_at(np.array([0.0, -3.0, 2.0]), (0, 0, 0))
    closure = Closure(base_color=(1, 1, 1), roughness=0.8, transmission=1.0, specular_ior_level=0.5, multiscatter=True,
                      thin_film_thickness=1e-3)  # a film below the cutoff: the build has the table, no colour
    full = furnace(closure, tris, None, m, 8, 3, 4)
    monkeypatch.setattr(Device, "max_constant_bytes", property(lambda self: ct.MIN_CONSTANT_BYTES))
    without = furnace(closure, tris, None, m, 8, 3, 4)
    d = camera_rays(m)
    on = np.abs(d[..., 2]) > 0.3
    assert np.isfinite(without).all()
    assert 0.5 < without[on].mean() < full[on].mean() - 0.01, (without[on].mean(), full[on].mean())
    # the report: the session shows the note as a warning
    scene = SceneArrays(triangles=tris, material_albedo=[[1, 1, 1]], material_emission=[[0, 0, 0]],
                        closures=[[closure]], camera=Camera(matrix_world=m, lens=50),
                        world_color=np.ones(3, np.float32))
    host = RecordingHost()
    session.render_frame(scene, RenderSettings(width=8, height=8, samples=1), [(0, 0, 8, 8)], ["Combined"],
                         device, host)
    assert any("rough glass renders without its multiple-scattering energy" in w and "thin film" in w
               for w in host.warnings), host.warnings


def test_every_program_the_device_builds_fits_it(device, monkeypatch):
    """Device.program fits any defines, the tests' probe programs too (kernels/types.h defaults every feature on:
    81 KiB of tables): on a 64 KiB device the glass tables go, and last_table_note says so; a build that fits
    keeps them and has no note; defines that leave them out themselves are kept as they are."""
    assert ct.constant_bytes({}) > ct.MIN_CONSTANT_BYTES
    fitted, note = ct.fit_tables({}, ct.MIN_CONSTANT_BYTES)
    assert fitted["CLRT_FEATURE_GLASS_TABLES"] == 0 and note
    assert ct.fit_tables({"CLRT_FEATURE_GLASS_TABLES": 0}, ct.MIN_CONSTANT_BYTES) == \
        ({"CLRT_FEATURE_GLASS_TABLES": 0}, None)
    monkeypatch.setattr(Device, "max_constant_bytes", property(lambda self: ct.MIN_CONSTANT_BYTES))
    defines = {"CLRT_FEATURE_SVM": 0, "CLRT_FEATURE_MOTION": 0, "CLRT_FEATURE_VOLUME": 0,
               "CLRT_FEATURE_SUBSURFACE": 0, "CLRT_FEATURE_ROUND": 0, "CLRT_FEATURE_COAT_NORMAL": 0,
               "BVH_STACK_SIZE": 16, "TLAS_STACK_SIZE": 8}
    device.program(defines)  # thin film and sheen on (the defaults), so the glass tables go
    assert "rough glass" in device.last_table_note
    device.program(dict(defines, CLRT_FEATURE_THIN_FILM=0, CLRT_FEATURE_SHEEN=0))
    assert device.last_table_note is None
