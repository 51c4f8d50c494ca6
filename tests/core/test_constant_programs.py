"""Shader programs evaluated once (core/constant_programs.py, kernels/constant_program.cl): what a light's node
tree folds into its colour. The values against the float64 references of the nodes (svm_reference.py, Cycles'
definitions), the refusal of programs that read the shading point, and the memo that spares an unchanged program
a second device run."""

import numpy as np
import pytest

from addon.core import constant_programs, svm
from addon.core.svm import ProgramBuilder
from tests.core import svm_reference as ref
from tests.core.test_svm_nodes import assert_close

RNG = np.random.default_rng(2615)
TABLE = ref.cie_1931_table()


def test_blackbody_times_math_strength(device):
    """A light's usual tree: Blackbody(Temperature = 1000 x t) as the colour, scaled by a Math strength
    (a^b + c), folded into one colour: against Planck x CIE 1931 and numpy's power, over log-uniform
    temperatures (both of Blackbody's clamps, 800 and 12000 K, reached)."""
    t = np.exp(RNG.uniform(np.log(0.5), np.log(20.0), 24)).astype(np.float32)
    a, b, c = (RNG.uniform(0.5, 3.0, 24).astype(np.float32) for _ in range(3))
    for k in range(24):
        p = ProgramBuilder()
        kelvin = p.math("MULTIPLY", p.const(1000.0), p.const(t[k]))
        color = p.emit(svm.SVM_BLACKBODY, 0, (kelvin,))
        strength = p.math("ADD", p.math("POWER", p.const(a[k]), p.const(b[k])), p.const(c[k]))
        emission = p.emit(svm.SVM_VECTOR_MATH, svm.VECTOR_MATH_OPS["SCALE"], (color, None, strength))
        program = p.finish(keep=(emission,))
        got = constant_programs.evaluate(program, [program.registers[emission]], device)[0, :3]
        kelvin64 = np.float64(np.float32(1000.0 * t[k]))
        want = ref.blackbody(np.array([kelvin64]), TABLE)[0] * (np.float64(a[k]) ** b[k] + c[k])
        assert_close(got[None], want[None], what=f"blackbody {kelvin64:.0f} K x strength")


def test_wavelength_colour(device):
    nm = RNG.uniform(360, 800, 16).astype(np.float32)
    p = ProgramBuilder()
    values = [p.emit(svm.SVM_WAVELENGTH, 0, (p.const(x),)) for x in nm]
    program = p.finish(keep=values)
    got = constant_programs.evaluate(program, [program.registers[v] for v in values], device)[:, :3]
    assert_close(got, ref.wavelength(nm.astype(np.float64), TABLE), what="wavelength")


@pytest.mark.parametrize("op", sorted(set(svm.MATH_OPS) & set(ref.MATH)))
def test_math(device, op):
    """Every Math operation on eight random constant triples, read from eight registers of one program."""
    a = RNG.uniform(-4, 4, 8).astype(np.float32)
    b = RNG.uniform(-4, 4, 8).astype(np.float32)
    c = RNG.uniform(-1, 2, 8).astype(np.float32)
    if op in ("ARCSINE", "ARCCOSINE"):
        a = RNG.uniform(-1.5, 1.5, 8).astype(np.float32)
    p = ProgramBuilder()
    values = [p.math(op, p.const(a[k]), p.const(b[k]), p.const(c[k])) for k in range(8)]
    program = p.finish(keep=values)
    got = constant_programs.evaluate(program, [program.registers[v] for v in values], device)[:, 0]
    want = ref.MATH[op](*(x.astype(np.float64) for x in (a, b, c)))
    assert_close(got, want, what=op)


def test_programs_reading_the_shading_point_are_refused(device):
    for which in ("position", "uv", "ray_length"):
        p = ProgramBuilder()
        one = p.const(1.0)
        value = p.math("MULTIPLY", p.emit(svm.SVM_GEOMETRY, svm.DEFINES[f"SVM_GEOM_{which.upper()}"]), one)
        program = p.finish(keep=(value,))
        assert constant_programs.context_instructions(program) == [1]  # the CONST is instruction 0
        with pytest.raises(ValueError):
            constant_programs.evaluate(program, [program.registers[value]], device)
    p = ProgramBuilder()  # Fresnel reads the normal and the incoming direction without an SVM_GEOMETRY
    value = p.emit(svm.SVM_FRESNEL, 0, (p.const(1.45), None))
    assert constant_programs.context_instructions(p.finish(keep=(value,))) == [1]


def test_an_unchanged_program_runs_once(device):
    constant_programs.clear_cache()

    def program(x):
        p = ProgramBuilder()
        v = p.math("SQRT", p.const(x))
        prog = p.finish(keep=(v,))
        return prog, [prog.registers[v]]

    before = constant_programs.runs
    first = constant_programs.evaluate(*program(9.0), device)
    again = constant_programs.evaluate(*program(9.0), device)  # the same records, encoded anew
    assert constant_programs.runs == before + 1
    np.testing.assert_array_equal(first, again)
    other = constant_programs.evaluate(*program(16.0), device)
    assert constant_programs.runs == before + 2
    assert first[0, 0] == 3.0 and other[0, 0] == 4.0
