"""Motion blur (core/motion.py, kernels/motion.cl): the shutter time each camera ray draws, the interpolated
transforms against float64, the TLAS boxes of moving instances, and the time-averaged coverage of a sliding square
(object motion) and of a still square seen by a sliding camera against the analytic integral."""

import numpy as np
import pyopencl as cl

from addon.core import SceneArrays, render
from addon.core import motion
from addon.core.camera import Camera, look_at
from addon.core.procedural import quad
from addon.core.scene import instance_table
from addon.core.scene_bvh import build_scene_bvh
from tests.core.probes import probe_program


def axis_rotation(axis, angle):
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def affine(r=np.eye(3), s=(1.0, 1.0, 1.0), t=(0.0, 0.0, 0.0)):
    m = np.eye(4)
    m[:3, :3] = np.asarray(r) @ np.diag(s)
    m[:3, 3] = t
    return m


AXIS = (0.3, -0.5, 0.8)
M0 = affine(axis_rotation(AXIS, 0.2), (1.0, 1.5, 0.7), (1.0, -2.0, 0.5))
M1 = affine(axis_rotation(AXIS, 0.2 + 2.6), (1.0, 1.5, 0.7), (3.0, 1.0, -0.5))  # 149 degrees of turn


def test_interpolation_is_slerp_about_the_axis_in_float64():
    """A turn about one axis with a fixed scale and a linear translation: the interpolated matrix at t is the
    rotation by the angle's linear interpolation (slerp's path), the scale and the translation's lerp."""
    d0, d1 = motion.decompose(M0), motion.decompose(M1)
    worst = 0.0
    for t in np.linspace(0, 1, 33):
        expect = affine(axis_rotation(AXIS, 0.2 + 2.6 * t), (1.0, 1.5, 0.7), (1 - t) * M0[:3, 3] + t * M1[:3, 3])
        worst = max(worst, np.abs(motion.interpolate(d0, d1, t) - expect).max())
    assert worst < 1e-12, worst
    # the decomposition rebuilds each step exactly, a mirrored matrix included
    mirrored = affine(axis_rotation(AXIS, 1.0), (-1.0, 2.0, 0.5), (0, 1, 2))
    q, s, t = motion.decompose(mirrored)
    assert np.abs(motion.matrix_from_quaternion(q) @ s - mirrored[:3, :3]).max() < 1e-12


def test_device_transform_matches_float64(device):
    """kernels/motion.cl motion_transform at 257 times against core/motion.py's float64 interpolation: within
    float32 rounding of the matrices' entries (measured 1.9e-7 of their size, bound 4e-6)."""
    times = np.linspace(0, 1, 257).astype(np.float32)
    record = device.upload(motion.motion_record(M0, M1))
    out = device.empty(times.size * 48)
    kernel = device.kernels(probe_program(device))["motion_probe"]
    kernel(device.queue, (times.size,), None, record, device.upload(times), out, np.int32(times.size))
    rows = np.empty((times.size, 3, 4), np.float32)
    cl.enqueue_copy(device.queue, rows, out)
    d0, d1 = motion.decompose(M0), motion.decompose(M1)
    expect = np.stack([motion.interpolate(d0, d1, float(t))[:3] for t in times])
    scale = np.abs(expect).max()
    err = np.abs(rows - expect).max() / scale
    assert err < 4e-6, err
    # and a wrong interpolation (lerp of the matrices) is far off: the test can fail
    lerp = np.stack([((1 - t) * M0 + t * M1)[:3] for t in times])
    assert np.abs(rows - lerp).max() / scale > 0.1


def test_camera_ray_times_are_uniform_and_stratified(device):
    """sampler_time over 4096 pixels x 16 samples: chi-square of 64 bins against uniform (df 63; p = 1e-4 needs
    110), and each pixel's 16 samples one in each sixteenth of the shutter (Owen-scrambled van der Corput)."""
    pixels, samples = 4096, 16
    out = device.empty(pixels * samples * 4)
    kernel = device.kernels(probe_program(device))["sampler_time_probe"]
    kernel(device.queue, (pixels * samples,), None, out, np.uint32(12345), np.int32(pixels), np.int32(samples))
    u = np.empty(pixels * samples, np.float32)
    cl.enqueue_copy(device.queue, u, out)
    assert u.min() >= 0 and u.max() < 1
    counts = np.bincount((u * 64).astype(int), minlength=64)
    expected = u.size / 64
    chi2 = ((counts - expected) ** 2 / expected).sum()
    assert chi2 < 110, chi2
    strata = np.sort((u.reshape(pixels, samples) * samples).astype(int), axis=1)
    assert (strata == np.arange(samples)).all()
    # pixels differ (each has its own scramble)
    assert np.unique(u.reshape(pixels, samples)[:, 0]).size > pixels * 0.99


def test_tlas_box_encloses_the_whole_motion():
    """A mesh turning 149 degrees while it moves and scales: points of it at 2001 times of the shutter all lie
    in its instance's TLAS box; the box of the two steps alone would miss some (so the test can fail)."""
    rng = np.random.default_rng(3)
    tris = quad((-1, -0.5, -0.2), (2, 0, 0), (0, 1, 0.4))
    scene = SceneArrays(triangles=tris, meshes=np.array([[0, 2]]), instances=instance_table(0, M0[None]),
                        instance_motion=np.stack([M0, M1])[None]).normalized()
    sb = build_scene_bvh(scene)
    lo, hi = sb.bounds.astype(np.float64)
    w = rng.dirichlet((1, 1, 1), 200)
    pts = np.concatenate([tris.reshape(-1, 3), np.einsum("nk,tkc->tnc", w, tris).reshape(-1, 3)]).astype(np.float64)
    d0, d1 = motion.decompose(M0), motion.decompose(M1)
    world = np.concatenate([pts @ m[:3, :3].T + m[:3, 3]
                            for m in (motion.interpolate(d0, d1, t) for t in np.linspace(0, 1, 2001))])
    assert (world >= lo).all() and (world <= hi).all()
    ends = np.concatenate([pts @ m[:3, :3].T + m[:3, 3] for m in (M0, M1)])
    assert ((world < ends.min(axis=0)) | (world > ends.max(axis=0))).any()
    # not much larger than the motion's own box
    assert np.all(hi - lo < 1.05 * (world.max(axis=0) - world.min(axis=0)) + 1e-3)


HALF, WIDTH, ROWS = 1.0, 64, 4
SQUARE = 0.5  # the square's width
START, TRAVEL = -0.6, 1.2  # its centre's x at the shutter's start, and how far it goes


def pixel_x():
    return (np.arange(WIDTH) + 0.5) / WIDTH * 2 * HALF - HALF


def analytic_coverage(x):
    """The fraction of the shutter during which the square covers x, its centre going START -> START + TRAVEL."""
    enter = np.clip((x - 0.5 * SQUARE - START) / TRAVEL, 0, 1)
    leave = np.clip((x + 0.5 * SQUARE - START) / TRAVEL, 0, 1)
    return leave - enter


def square_scene(object_motion=None, camera_motion=None, square_at=0.0):
    tris = quad((-0.5 * SQUARE + square_at, -2, 0), (SQUARE, 0, 0), (0, 4, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=0.1, clip_end=100, motion=camera_motion)
    return SceneArrays(triangles=tris, material_albedo=[[0, 0, 0]], material_emission=[[1, 1, 1]],
                       world_color=(0, 0, 0), camera=cam, meshes=np.array([[0, 2]]),
                       instances=instance_table(0, np.eye(4)[None]), instance_motion=object_motion)


def render_row(scene, samples=256):
    img = render(scene, WIDTH, ROWS, samples, max_bounces=0, filter_width=1e-4)
    return img[..., 0].astype(np.float64)


def test_sliding_square_coverage_matches_the_integral(device):
    """Shutter 1: an emissive square sliding 1.2 in x over a black world, seen from above (orthographic, point
    pixels); each pixel's value is the fraction of the shutter the square covers its centre. 256 stratified
    times: measured max error 0.0026 (object and camera motion alike), bound 0.012 (3/256); the still square
    (no motion) is far off."""
    steps = np.stack([affine(t=(START, 0, 0)), affine(t=(START + TRAVEL, 0, 0))])[None]
    rows = render_row(square_scene(object_motion=steps))
    expect = analytic_coverage(pixel_x())
    err = np.abs(rows - expect[None]).max()
    assert err < 0.012, err
    still = render_row(square_scene(), samples=4)
    assert np.abs(still - expect[None]).max() > 0.3


def test_panning_camera_coverage_matches_the_integral(device):
    """The same coverage from a still square and a camera sliding the other way (camera motion)."""
    cam0, cam1 = (look_at((x, 0, 5), (x, 0, 0), up=(0, 1, 0)) for x in (-START, -START - TRAVEL))
    rows = render_row(square_scene(camera_motion=np.stack([cam0, cam1])))
    err = np.abs(rows - analytic_coverage(pixel_x())[None]).max()
    assert err < 0.012, err


def test_motion_survives_the_npz_round_trip(tmp_path):
    """instance_motion and the camera's motion are saved and loaded with the scene; a scene without keeps none."""
    steps = np.stack([affine(t=(START, 0, 0)), affine(t=(START + TRAVEL, 0, 0))])[None]
    cams = np.stack([look_at((x, 0, 5), (x, 0, 0), up=(0, 1, 0)) for x in (0.1, -0.1)])
    scene = square_scene(object_motion=steps, camera_motion=cams)
    scene.save(tmp_path / "m.npz")
    back = SceneArrays.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.instance_motion, steps)
    np.testing.assert_array_equal(back.camera.motion, cams)
    square_scene().save(tmp_path / "s.npz")
    still = SceneArrays.load(tmp_path / "s.npz")
    assert still.instance_motion is None and still.camera.motion is None


def test_shutter_curve_weighs_the_times(device):
    """A shutter curve rising linearly from closed to open (openness t): the sliding square's coverage of x is
    then the integral of 2t over the times it covers x, leave^2 - enter^2. Measured max error 0.0056, bound 0.012;
    the even shutter's coverage is far off (so the curve is applied)."""
    steps = np.stack([affine(t=(START, 0, 0)), affine(t=(START + TRAVEL, 0, 0))])[None]
    scene = square_scene(object_motion=steps)
    scene.camera.shutter_curve = np.linspace(0.0, 1.0, 256)
    rows = render_row(scene)
    x = pixel_x()
    enter = np.clip((x - 0.5 * SQUARE - START) / TRAVEL, 0, 1)
    leave = np.clip((x + 0.5 * SQUARE - START) / TRAVEL, 0, 1)
    err = np.abs(rows - (leave ** 2 - enter ** 2)[None]).max()
    assert err < 0.012, err
    assert np.abs(rows - analytic_coverage(x)[None]).max() > 0.1
    # the table itself: the inverse of t^2 is sqrt
    table = motion.shutter_table(np.linspace(0.0, 1.0, 256))
    assert np.abs(table - np.sqrt(np.linspace(0, 1, 256))).max() < 1e-5  # measured 1.2e-7


def test_a_moving_object_in_an_absorbing_world_is_its_coverage_times_the_transmittance(device):
    """Motion blur and volumes together (both compiled in): the sliding emissive square of the test above seen
    through an absorbing world fog. Absorption alone is deterministic, so each pixel is the coverage integral times
    exp(-sigma_a (5 - clip start)) per channel, the camera ray's path through the fog (float64). Same bound as the
    sliding square's (0.012); without the fog's attenuation the red channel would be 2.7x too bright."""
    from tests.core.test_volume import medium
    sigma_a = np.array([0.2, 0.1, 0.05])
    steps = np.stack([affine(t=(START, 0, 0)), affine(t=(START + TRAVEL, 0, 0))])[None]
    scene = square_scene(object_motion=steps)
    scene.world_volume = medium(sigma_a=sigma_a)
    img = render(scene, WIDTH, ROWS, 256, max_bounces=0, filter_width=1e-4)[..., :3].astype(np.float64)
    expect = analytic_coverage(pixel_x())[None, :, None] * np.exp(-sigma_a * (5.0 - 0.1))
    err = np.abs(img - expect).max()
    assert err < 0.012, err
