"""Blackbody and Wavelength (kernels/svm_spectral.cl) against numpy references of Cycles' definitions
(svm_reference.py), through the shader-program probe kernel as the other nodes (test_svm_nodes.py); the kernel's
CIE table against the CIE's published properties; the Blackbody definition against the values Cycles' own fit
gives at its ends. Whole renders against Cycles: tests/blender/test_shader_nodes.py."""

import numpy as np
import pytest

from addon.core import svm
from tests.core import svm_reference as ref
from tests.core.test_svm_nodes import N, RNG, assert_close, f4, run_program

TABLE = ref.cie_1931_table()


def test_the_table_is_the_cie_1931_standard_observer():
    """CIE 015's 2-degree observer at 5 nm: ybar peaks at 1 at 555 nm, xbar's peak is 1.06220 at 600 nm, zbar's
    1.78260 at 445 nm, and the equal-energy illuminant E is its white (the three sums agree within 0.01%)."""
    nm = 380 + 5 * np.arange(81)
    assert TABLE.shape == (81, 3)
    assert nm[np.argmax(TABLE[:, 1])] == 555 and TABLE[:, 1].max() == 1.0
    assert nm[np.argmax(TABLE[:, 0])] == 600 and abs(TABLE[:, 0].max() - 1.0622) < 1e-4
    assert nm[np.argmax(TABLE[:, 2])] == 445 and abs(TABLE[:, 2].max() - 1.7826) < 1e-4
    sums = TABLE.sum(axis=0)
    assert np.ptp(sums) < 1e-4 * sums.mean(), sums
    assert (TABLE >= 0).all()


def test_wavelength(device):
    """Random wavelengths over 340-820 nm (both ends black), plus the table's edges: just under 380 nm (Cycles
    truncates the index toward zero, so 375-380 nm extrapolates the first interval), 780 nm and beyond (black)."""
    nm = RNG.uniform(340, 820, N)
    nm[:8] = [375.5, 379.99, 380.0, 555.0, 779.99, 780.0, 375.0, 374.9]
    nm = nm.astype(np.float32)
    got = run_program(device, lambda p, x: p.emit(svm.SVM_WAVELENGTH, 0, (x,)), [f4(nm)])[:, :3]
    want = ref.wavelength(nm.astype(np.float64), TABLE)
    assert (want[(nm < 375) | (nm >= 780)] == 0).all()
    assert_close(got, want, what="wavelength")


def test_blackbody(device):
    """Log-uniform temperatures over 300-30000 K (both clamps reached) against the float64 definition."""
    kelvin = np.exp(RNG.uniform(np.log(300), np.log(30000), N)).astype(np.float32)
    kelvin[:4] = [800.0, 12000.0, 6500.0, 0.0]
    got = run_program(device, lambda p, x: p.emit(svm.SVM_BLACKBODY, 0, (x,)), [f4(kelvin)])[:, :3]
    want = ref.blackbody(kelvin.astype(np.float64), TABLE)
    assert_close(got, want, what="blackbody")


@pytest.mark.parametrize("kelvin, cycles, tolerance", [
    # Cycles' fit at its clamps (intern/cycles/kernel/svm/math_util.h, svm_math_blackbody_color_rec709), before
    # its final max(0). Measured distance of the 5 nm definition: 1.6e-4 at 12000 K and 0.0089 at 800 K (0.17% of
    # the red), the fit's own error against Planck's law being of that order.
    (12000.0, (0.8262954810464208, 0.9945080501520986, 1.566307710274283), 5e-4),
    (800.0, (5.413294490189271, -0.20319390035873933, -0.0822535242887164), 0.012),
])
def test_blackbody_definition_is_what_cycles_fit(kelvin, cycles, tolerance):
    """The reference's definition (Planck x CIE 1931 -> Rec.709, luminance 1) gives what Cycles' fit gives at its
    ends, before the clamp at zero: the normalisation, the matrix and the radiation constant are Cycles'."""
    t = np.clip(np.array([kelvin]), 800.0, 12000.0)
    um = (380 + 5 * np.arange(81)) * 1e-3
    radiance = 1.0 / (um ** 5 * np.expm1(1.4388e4 / (um * t)))
    rgb = ref.XYZ_TO_REC709 @ (radiance @ TABLE)
    rgb /= rgb @ ref.REC709_LUMINANCE
    assert np.abs(rgb - np.asarray(cycles)).max() < tolerance, rgb
