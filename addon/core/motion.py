"""Motion blur: transforms at the shutter's start and end, decomposed and interpolated as Cycles interpolates them.

Cycles (util/transform.h: transform_motion_decompose, transform_interpolate) splits each motion step's matrix into a
translation, a rotation quaternion and a scale (a 3x3 that may hold shear), interpolates the quaternions by slerp
and the rest linearly, and rebuilds the matrix. CLRT does the same with two steps (the shutter's start and end):

- `decompose(m)`: m[:3, :3] = R S with R the rotation of the polar decomposition (by SVD, float64) and S = R^T A
  (symmetric); a mirroring matrix keeps det(R) = +1 and a negative S. The translation is m[:3, 3].
- `interpolate(d0, d1, t)`: the matrix at t in [0, 1] (float64): slerp(q0, q1, t), S and T linearly. q1 is taken
  on q0's side (q1 or -q1, the same rotation) so that the slerp takes the short way, as Cycles does.
- `motion_record(m0, m1)`: the 8 float4 the kernels read (kernels/motion.cl): per step the quaternion (x, y, z, w)
  and the rows of S with the translation's component in w.

A ray's time t in [0, 1) comes from the sampler (kernels/sampler.cl `sampler_time`); t = 0 is the shutter's start.
The TLAS box of a moving instance (`motion_bounds`) is the union of its box at sub-steps of the shutter, widened by
how far a corner's path can leave the chord between two sub-steps.
"""

import numpy as np

# Sub-steps of the shutter a rotating instance's box is taken at: at most this angle (radians) apart.
BOUNDS_ANGLE_STEP = np.pi / 32
MOTION_RECORD_FLOAT4 = 8  # float4 per moving instance in the scene's motion buffer (and in the Camera record)


def quaternion_from_matrix(r):
    """(x, y, z, w) of a rotation matrix (float64, Shepperd's method)."""
    r = np.asarray(r, np.float64)
    tr = np.trace(r)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = (0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s)
    q = np.array(q, np.float64)
    return q / np.linalg.norm(q)


def matrix_from_quaternion(q):
    x, y, z, w = np.asarray(q, np.float64)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def decompose(m):
    """(q, S, T) of a 4x4 affine matrix: m[:3, :3] = R(q) S, T = m[:3, 3] (float64)."""
    m = np.asarray(m, np.float64)
    a = m[:3, :3]
    u, _, vt = np.linalg.svd(a)
    r = u @ vt
    if np.linalg.det(r) < 0:  # a mirror: keep R a rotation, S takes the sign
        r = -r
    return quaternion_from_matrix(r), r.T @ a, m[:3, 3].copy()


def slerp(q0, q1, t):
    q0, q1 = np.asarray(q0, np.float64), np.asarray(q1, np.float64)
    c = float(np.dot(q0, q1))
    if c < 0:
        q1, c = -q1, -c
    if c > 0.9995:
        q = q0 + t * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = np.arccos(min(c, 1.0))
    return (np.sin((1 - t) * theta) * q0 + np.sin(t * theta) * q1) / np.sin(theta)


def interpolate(d0, d1, t):
    """The 4x4 matrix at t in [0, 1] between two decompositions (float64)."""
    (q0, s0, t0), (q1, s1, t1) = d0, d1
    m = np.eye(4)
    m[:3, :3] = matrix_from_quaternion(slerp(q0, q1, t)) @ ((1 - t) * s0 + t * s1)
    m[:3, 3] = (1 - t) * t0 + t * t1
    return m


def moves(m0, m1):
    """Whether an instance's matrices at the shutter's start and end differ."""
    return not np.array_equal(np.asarray(m0), np.asarray(m1))


def motion_record(m0, m1):
    """(8, 4) float32: the two steps as kernels/motion.cl reads them."""
    rec = np.zeros((MOTION_RECORD_FLOAT4, 4), np.float32)
    d0, d1 = decompose(m0), decompose(m1)
    q1 = d1[0] if np.dot(d0[0], d1[0]) >= 0 else -d1[0]  # the same rotation, on q0's side: the short way
    for k, (q, s, t) in enumerate(((d0[0], d0[1], d0[2]), (q1, d1[1], d1[2]))):
        rec[4 * k] = q
        rec[4 * k + 1:4 * k + 4, :3] = s
        rec[4 * k + 1:4 * k + 4, 3] = t
    return rec


def rotation_angle(m0, m1):
    """The angle (radians) the rotation part turns through over the shutter."""
    q0, q1 = decompose(m0)[0], decompose(m1)[0]
    return 2.0 * np.arccos(min(abs(float(np.dot(q0, q1))), 1.0))


def motion_bounds(box, m0, m1):
    """(lo, hi) float64 world box enclosing object box `box` ((2, 3): lo, hi) at every time of the shutter between
    matrices m0 and m1: the union of its transformed corners at sub-steps at most BOUNDS_ANGLE_STEP of rotation
    apart, widened by how far a corner's path can leave the chord between two of them (its radius times
    1 - cos(step / 2), and the turn of its scale change over a step)."""
    box = np.asarray(box, np.float64)
    pick = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)])
    corners = box[pick, np.arange(3)]  # (8, 3)
    angle = rotation_angle(m0, m1)
    steps = max(2, int(np.ceil(angle / BOUNDS_ANGLE_STEP)) + 1)
    d0, d1 = decompose(m0), decompose(m1)
    pts, radius = [], 0.0
    for t in np.linspace(0.0, 1.0, steps):
        m = interpolate(d0, d1, t)
        pts.append(corners @ m[:3, :3].T + m[:3, 3])
        radius = max(radius, float(np.linalg.norm(corners @ m[:3, :3].T, axis=1).max()))
    pts = np.concatenate(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if angle > 0:
        step = angle / (steps - 1)
        change = float(np.linalg.norm(corners @ (d1[1] - d0[1]).T, axis=1).max()) / (steps - 1)
        pad = 2.0 * (radius * (1.0 - np.cos(0.5 * step)) + change * step)
        lo, hi = lo - pad, hi + pad
    return lo, hi


SHUTTER_TABLE_SIZE = 256  # entries of the shutter curve's inverse CDF (kernels/camera.cl, after the pixel filter's)


def curve_is_flat(curve):
    """Whether a shutter curve (values on [0, 1], evenly spaced) opens the shutter evenly (None: flat)."""
    if curve is None:
        return True
    c = np.asarray(curve, np.float64)
    return bool(np.all(c == c[0]))


def shutter_table(curve, size=SHUTTER_TABLE_SIZE):
    """(size,) float32: the times in [0, 1] at evenly spaced CDF values of the shutter's openness over time, the
    curve's values taken as piecewise linear between evenly spaced points (Cycles' shutter_curve_eval and
    util_cdf_inverted: a ray's time is this table at its uniform number). A curve that is zero everywhere is flat."""
    c = np.maximum(np.asarray(curve, np.float64).reshape(-1), 0.0)
    if c.size < 2 or c.sum() <= 0:
        return np.linspace(0.0, 1.0, size).astype(np.float32)
    x = np.linspace(0.0, 1.0, c.size)
    fine = np.linspace(0.0, 1.0, 16 * size + 1)
    density = np.interp(fine, x, c)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(fine))])
    cdf /= cdf[-1]
    # where the CDF is flat (a closed shutter) any time of the gap would do: take the first
    return np.interp(np.linspace(0.0, 1.0, size), cdf, fine).astype(np.float32)


def rigid(m):
    """A camera matrix with its scale removed (unit axes), as the camera record is built (core/camera.py)."""
    m = np.array(m, np.float64)
    for axis in range(3):
        m[:3, axis] /= np.linalg.norm(m[:3, axis])
    return m


def shutter_interval(frame, shutter, position):
    """(start, end) frame times of the shutter, Cycles' motion_blur_position: CENTER around the frame, START from
    it, END up to it."""
    if position == "START":
        return frame, frame + shutter
    if position == "END":
        return frame - shutter, frame
    return frame - 0.5 * shutter, frame + 0.5 * shutter
