"""The Sobol-Burley sampler (kernels/sampler.cl) against the properties that define it: every dimension of the
first 2^m samples of a pixel is stratified (one value in each interval [k / 2^m, (k + 1) / 2^m)), the pairs a
path uses as 2D points (a light position, a BSDF direction) are (0, 2)-nets (one point in every elementary
interval of area 2^-m), different pixels and dimension sets are decorrelated, and dimensions past the table fall
back to MWC64X (uniform, not stratified)."""

import numpy as np

from addon.core.device import KERNEL_DIR
from tests.core.probes import probe_program

CAMERA_DIMS, BOUNCE_DIMS, BOUNCES = 4, 8, 32
SECOND_LIGHT_FIRST = CAMERA_DIMS + BOUNCE_DIMS * BOUNCES  # one set per bounce for split light groups' 2nd sample
TABLE_DIMS = SECOND_LIGHT_FIRST + 4 * BOUNCES
_programs = {}


def draws(device, key, samples, dims):
    prog = _programs.get(id(device))
    if prog is None:
        prog = _programs[id(device)] = probe_program(device)
    out = device.empty(samples * dims * 4)
    device.kernels(prog)["sampler_probe"](device.queue, ((samples + 63) // 64 * 64,), (64,), out, np.uint32(key),
                                          np.int32(samples), np.int32(dims))
    host = np.empty((samples, dims), np.float32)
    device.cl.enqueue_copy(device.queue, host, out)
    return host.astype(np.float64)


def test_table_size_matches_the_kernel():
    src = (KERNEL_DIR / "sampler.cl").read_text()
    for name, value in (("SAMPLER_CAMERA_DIMENSIONS", CAMERA_DIMS), ("SAMPLER_BOUNCE_DIMENSIONS", BOUNCE_DIMS),
                        ("SAMPLER_BOUNCES", BOUNCES)):
        assert f"#define {name} {value}" in src


def test_every_dimension_is_stratified(device):
    """For 256 samples of a pixel, every table dimension puts exactly one value in each 1/256 interval."""
    u = draws(device, 12345, 256, TABLE_DIMS)
    assert u.min() >= 0 and u.max() < 1
    cells = np.floor(u * 256).astype(int)
    for d in range(TABLE_DIMS):
        assert np.array_equal(np.sort(cells[:, d]), np.arange(256)), d


def test_two_dimensional_points_are_nets(device):
    """The pairs used together (camera filter x, y; each bounce's light u1, u2 and BSDF u1, u2, and the second light
    sample's u1, u2) put one of 256 samples in every elementary interval of area 1/256 (16 x 16, 32 x 8, ...,
    256 x 1), for several pixels."""
    pairs = [(0, 1)]
    for b in range(BOUNCES):
        base = CAMERA_DIMS + b * BOUNCE_DIMS
        second = SECOND_LIGHT_FIRST + 4 * b
        pairs += [(base + 2, base + 3), (base + 5, base + 6), (second + 2, second + 3)]
    for key in (1, 777, 0xDEADBEEF):
        u = draws(device, key, 256, TABLE_DIMS)
        for a, b in pairs:
            for bits in range(0, 9):
                nx, ny = 1 << bits, 1 << (8 - bits)
                cell = np.floor(u[:, a] * nx).astype(int) * ny + np.floor(u[:, b] * ny).astype(int)
                assert np.array_equal(np.sort(cell), np.arange(256)), (key, a, b, nx, ny)


def test_pixels_and_sets_are_decorrelated(device):
    """Two pixels' sequences, and two dimension sets of one pixel, are not the same points: their correlation
    over 4096 samples is within 5 standard errors (1 / sqrt(n)) of 0."""
    a = draws(device, 1, 4096, 16)
    b = draws(device, 2, 4096, 16)
    n = len(a)
    for x, y in ((a[:, 0], b[:, 0]), (a[:, 6], b[:, 6]), (a[:, 4], a[:, 12]), (a[:, 6], a[:, 14])):
        r = np.corrcoef(x, y)[0, 1]
        assert abs(r) < 5 / np.sqrt(n), r


def test_past_the_table_numbers_are_uniform(device):
    """Dimensions past the table come from MWC64X: uniform (chi-square over 32 bins, bound mean + 6 sd), and not
    stratified like the table's."""
    u = draws(device, 5, 4096, TABLE_DIMS + 4)[:, TABLE_DIMS:]
    counts = np.histogram(u.ravel(), bins=32, range=(0, 1))[0]
    expected = u.size / 32
    stat = np.sum((counts - expected) ** 2 / expected)
    assert stat < 31 + 6 * np.sqrt(62), stat
    cells = np.floor(u[:256, 0] * 256).astype(int)
    assert not np.array_equal(np.sort(cells), np.arange(256))


def bounce_draws(device, key, samples, bounce):
    prog = _programs.get(id(device))
    if prog is None:
        prog = _programs[id(device)] = probe_program(device)
    out = device.empty(samples * 12 * 4)
    device.kernels(prog)["sampler_bounce_probe"](device.queue, ((samples + 63) // 64 * 64,), (64,), out,
                                                 np.uint32(key), np.int32(samples), np.int32(bounce))
    host = np.empty((samples, 12), np.float32)
    device.cl.enqueue_copy(device.queue, host, out)
    return host.astype(np.float64)


def test_every_bounce_and_set_past_the_table_draws_its_own_numbers(device):
    """Past the table (bounce 32 on) each bounce's sets draw from MWC64X streams of their own: the first set's,
    the second light's and the BSDF's numbers, and those of two bounces, are uncorrelated (within 5 standard
    errors of 0 over 4096 samples), never the same values, and uniform (chi-square, as above). Within the table,
    the second light's set is stratified like the others."""
    n = 4096
    a, b = bounce_draws(device, 9, n, 40), bounce_draws(device, 9, n, 41)
    columns = [a[:, 0], a[:, 5], a[:, 8], b[:, 0], b[:, 5], b[:, 8]]
    for i in range(len(columns)):
        for j in range(i + 1, len(columns)):
            assert not np.array_equal(columns[i], columns[j]), (i, j)
            r = np.corrcoef(columns[i], columns[j])[0, 1]
            assert abs(r) < 5 / np.sqrt(n), (i, j, r)
    counts = np.histogram(a.ravel(), bins=32, range=(0, 1))[0]
    expected = a.size / 32
    assert np.sum((counts - expected) ** 2 / expected) < 31 + 6 * np.sqrt(62)
    inside = bounce_draws(device, 9, 256, 3)
    for d in (5, 6, 7):  # the second light's pick and position
        assert np.array_equal(np.sort(np.floor(inside[:, d] * 256).astype(int)), np.arange(256)), d
