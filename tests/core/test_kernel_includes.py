"""Each kernel file includes what it uses (kernels/*.cl, behind include guards), and the host's inliner
(core/device.py kernel_source) turns a file and everything it reaches into one program: each file once, where an
include first reaches it. So neither top-level program (clrt.cl, constant_program.cl) carries a list of the
others, and a file that forgets an include fails to compile here, on its own."""

import re
import warnings

import pytest

from addon.core import device as device_module
from addon.core.device import KERNEL_DIR, kernel_source

KERNEL_FILES = sorted(p.relative_to(KERNEL_DIR).as_posix() for p in KERNEL_DIR.rglob("*.cl"))  # lights/ too


@pytest.mark.parametrize("name", KERNEL_FILES)
def test_each_kernel_file_compiles_from_its_own_includes(device, name):
    """Compiled (not linked) alone, with only what its own includes bring in: an undeclared function, type or
    macro is an error in OpenCL C."""
    options = ["-DBVH_STACK_SIZE=8", "-DTLAS_STACK_SIZE=8"] + (["-DCLRT_POCL=1"] if device.is_pocl else [])
    program = device.cl.Program(device.context, kernel_source(name))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pyopencl's note that compile() skips its cache
        try:
            program.compile(options=options, devices=[device.device])
        except device.cl.RuntimeError:
            log = program.get_build_info(device.device, device.cl.program_build_info.LOG)
            pytest.fail(f"{name} does not compile on its own:\n{log[:3000]}")


def test_the_programs_name_only_their_kernel_files():
    """No include list is copied: constant_program.cl includes the interpreter alone, clrt.cl only the files
    that hold kernels."""
    def includes(name):
        return [line.split('"')[1] for line in (KERNEL_DIR / name).read_text().splitlines()
                if line.lstrip().startswith('#include "')]
    assert includes("constant_program.cl") == ["svm_run.cl"]
    with_kernels = [n for n in KERNEL_FILES if "__kernel void" in (KERNEL_DIR / n).read_text()]
    assert sorted(includes("clrt.cl")) == sorted(set(with_kernels) - {"clrt.cl", "constant_program.cl"})


def test_the_program_holds_each_file_once_and_pocl_builtins_first():
    """Every kernel file's guard is defined exactly once in the render program, and pocl_builtins.cl (which
    redefines `inline` on PoCL) comes before the first line of code (anything but comments and preprocessor
    lines: a file's guard precedes its includes)."""
    source = kernel_source()
    guards = {}
    for name in KERNEL_FILES + ["types.h"]:
        for line in (KERNEL_DIR / name).read_text().splitlines():
            if line.startswith("#define CLRT_") and line.split()[1].endswith(("_CL", "_H")):
                guards[name] = line.split()[1]
                break
    assert set(guards) == set(KERNEL_FILES + ["types.h"]) - {"clrt.cl", "constant_program.cl"}
    for name, guard in guards.items():
        assert source.count(f"#define {guard}\n") == 1, name
    code = re.sub(r"/\*.*?\*/", lambda m: " " * len(m.group(0)), source, flags=re.S)
    first_code = re.search(r"^[ \t]*[^#\s]", code, re.M).start()
    assert source.index(f"#define {guards['pocl_builtins.cl']}\n") < first_code


def test_the_inliner_inlines_a_file_once_looks_beside_the_includer_then_in_the_folder(tmp_path, monkeypatch):
    (tmp_path / "lights").mkdir()
    (tmp_path / "base.h").write_text("BASE\n")
    (tmp_path / "a.cl").write_text('#include "base.h"\nA\n')
    (tmp_path / "lights" / "local.cl").write_text("LOCAL\n")
    (tmp_path / "lights" / "point.cl").write_text('#include "base.h"\n#include "local.cl"\n#include "../a.cl"\nPOINT\n')
    (tmp_path / "main.cl").write_text('#include "a.cl"\n#include "lights/point.cl"\n#include "base.h"\nMAIN\n')
    monkeypatch.setenv(device_module.KERNEL_DIR_ENV, str(tmp_path))
    lines = [line for line in kernel_source("main.cl").splitlines() if line]
    assert lines == ["BASE", "A", "LOCAL", "POINT", "MAIN"]
    (tmp_path / "broken.cl").write_text('#include "missing.cl"\n')
    with pytest.raises(FileNotFoundError, match="missing.cl .included by broken.cl"):
        kernel_source("broken.cl")
