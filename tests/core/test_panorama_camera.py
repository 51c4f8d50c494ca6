"""Panoramic cameras: the camera kernel's ray per pixel against float64 formulas written from Cycles' definitions.

The reference follows Cycles' own chain, written here independently: the pixel centre's raster position (u, v) on
the [0, 1]^2 viewplane (v up from the bottom row, lens shift added), the projection of kernel/camera/projection.h
in its panorama frame (equirectangular: phi = (lon_min - lon_max) u - lon_min, theta = (lat_min - lat_max) v +
pi/2 - lat_min, d = (sin theta cos phi, sin theta sin phi, cos theta); fisheyes: d = (cos theta, -cos phi sin theta,
sin phi sin theta) with phi = acos(a / r) signed by b; mirror ball: the view (0, -1, 0) reflected off the ball's
point (2u - 1, -sqrt(..), 2v - 1)), then Blender's sync matrix for that frame (intern/cycles/blender/camera.cpp:
+x forward, +y the camera's left, +z up; the mirror ball's -y forward) and the camera's rotation. The probe runs the
real generate_camera_rays with a zero pixel filter, so each ray is the pixel centre's.
"""

import numpy as np
import pytest

from addon.core import Camera, Renderer, RenderSettings, look_at, render
from addon.core.film import Film
from addon.core.integrator import Wavefront
from addon.core.kernel_launch import enqueue
from addon.core.procedural import cornell_box
from addon.core.render_params import FrameLayout
from addon.core import gpu_types as gt

# Largest angle between the kernel's ray and the float64 reference over every test image here, measured on PoCL:
# 4.9e-7 rad (float32 sin / cos / asin of angles up to pi, the normalize after; the mirror ball's inside 5.5e-7).
# Allowed: 2e-6. The mirror ball's rim (|(2u - 1, 2v - 1)| > 0.95) reads its normal from sqrt(1 - r^2), whose
# float32 rounding grows as 1 / sqrt(1 - r^2), as in Cycles: measured 2.2e-6 there, allowed 1e-5.
ANGLE_TOLERANCE = 2e-6
MIRRORBALL_RIM_TOLERANCE = 1e-5

# Cycles' panorama frames in Blender's camera axes: blender_camera_matrix's rotations (row-major), so the columns
# are the frame's x, y, z as camera-local vectors.
PANORAMA_FRAME = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
MIRRORBALL_FRAME = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])


def kernel_rays(device, camera, width, height):
    """(origins, unit directions, tmin, tmax, has_ray) of the camera kernel's rays, (H, W) with row 0 on top."""
    scene = cornell_box()
    scene.camera = camera
    settings = RenderSettings(width=width, height=height, samples=1, seed=0)
    renderer = Renderer(scene, device)
    layout = FrameLayout.of(settings, device.info.kind)
    assert layout.slots >= width * height
    front = Wavefront(renderer, settings, layout, Film(device, layout.width, layout.height))
    zeros = np.zeros(256, np.float32)  # the pixel filter's table: every offset 0, rays through pixel centres
    device.cl.enqueue_copy(device.queue, front.filter_table, zeros)
    front.begin_wave([0])
    front.begin_chunk(0, [0])
    enqueue(device, front.kernels["generate_camera_rays"].kernel, layout.slots)
    rays = np.empty(layout.slots, gt.RAY)
    active = np.empty(layout.slots, np.int32)
    paths = np.empty(layout.slots, gt.PATH_STATE)
    for host, name in ((rays, "rays"), (active, "active"), (paths, "paths")):
        device.cl.enqueue_copy(device.queue, host, getattr(front.buffers, name))
    device.queue.finish()
    n = width * height
    assert np.array_equal(paths["pixel"][:n], np.arange(n))
    shape = (height, width)
    return (rays["origin"][:n, :3].reshape(shape + (3,)).astype(np.float64),
            rays["direction"][:n, :3].reshape(shape + (3,)).astype(np.float64),
            rays["origin"][:n, 3].reshape(shape), rays["direction"][:n, 3].reshape(shape),
            active[:n].reshape(shape) != 0)


def raster_uv(camera, width, height):
    """Cycles' raster position of each pixel centre on the panorama viewplane [0, 1]^2 + shift (v up)."""
    px, py = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    return px / width + camera.shift_x, (height - py) / height + camera.shift_y


def fitted_sensor(camera, width, height):
    """Cycles' sensor for the equisolid fisheye (blender_camera_sync): AUTO fits the sensor width to the larger
    image side (horizontal only when wider), HORIZONTAL the width, VERTICAL the height."""
    if camera.sensor_fit == "AUTO":
        horizontal, size = width > height, camera.sensor_width
    elif camera.sensor_fit == "HORIZONTAL":
        horizontal, size = True, camera.sensor_width
    else:
        horizontal, size = False, camera.sensor_height
    return (size, size * height / width) if horizontal else (size * width / height, size)


def reference_rays(camera, width, height):
    """(unit world directions, has_ray) in float64, as Cycles makes them."""
    u, v = raster_uv(camera, width, height)
    t = camera.panorama_type
    has = np.ones(u.shape, bool)
    if t == "EQUIRECTANGULAR":
        phi = (camera.longitude_min - camera.longitude_max) * u - camera.longitude_min
        theta = (camera.latitude_min - camera.latitude_max) * v + np.pi / 2 - camera.latitude_min
        d = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)
    elif t == "MIRRORBALL":
        x, z = 2 * u - 1, 2 * v - 1
        has = x * x + z * z <= 1
        n = np.stack([x, -np.sqrt(np.maximum(1 - x * x - z * z, 0)), z], -1)
        view = np.array([0.0, -1.0, 0.0])
        d = 2 * (n @ view)[..., None] * n - view
    else:
        if t == "FISHEYE_EQUIDISTANT":
            a, b = 2 * (u - 0.5), 2 * (v - 0.5)
            r = np.hypot(a, b)
            has = r <= 1
            theta = r * camera.fisheye_fov / 2
        else:
            sw, sh = fitted_sensor(camera, width, height)
            a, b = (u - 0.5) * sw, (v - 0.5) * sh
            r = np.hypot(a, b)
            has = r <= 2 * camera.fisheye_lens * np.sin(camera.fisheye_fov / 4)
            theta = 2 * np.arcsin(np.minimum(r / (2 * camera.fisheye_lens), 1))
        phi = np.arccos(np.where(r > 0, a / np.where(r > 0, r, 1), 0))
        phi = np.where(b < 0, -phi, phi)
        d = np.stack([np.cos(theta), -np.cos(phi) * np.sin(theta), np.sin(phi) * np.sin(theta)], -1)
    frame = MIRRORBALL_FRAME if t == "MIRRORBALL" else PANORAMA_FRAME
    m = np.asarray(camera.matrix_world, np.float64)[:3, :3]
    rotation = m / np.linalg.norm(m, axis=0)
    world = d @ (rotation @ frame).T
    return world / np.linalg.norm(world, axis=-1, keepdims=True), has


def check(device, camera, width, height):
    origins, dirs, tmin, tmax, has = kernel_rays(device, camera, width, height)
    want, want_has = reference_rays(camera, width, height)
    assert np.array_equal(has, want_has), f"{(has != want_has).sum()} pixels disagree on having a ray"
    length = np.linalg.norm(dirs, axis=-1)
    assert np.abs(length[has] - 1).max() < 1e-6
    # the angle from the chord (arccos of a dot near 1 would turn float32 rounding into 1e-4 rad)
    unit = dirs / length[..., None]
    angle = 2 * np.arcsin(np.minimum(np.linalg.norm(unit - want, axis=-1) / 2, 1))
    rim = np.zeros(has.shape, bool)
    if camera.panorama_type == "MIRRORBALL":
        u, v = raster_uv(camera, width, height)
        rim = np.hypot(2 * u - 1, 2 * v - 1) > 0.95
        assert angle[has & rim].max() < MIRRORBALL_RIM_TOLERANCE
    inner = has & ~rim
    print(f"\n{camera.panorama_type} {width}x{height}: worst angle {angle[inner].max():.2e} rad over "
          f"{inner.sum()} rays" + (f", {angle[has & rim].max():.2e} on the rim" if rim.any() else ""))
    assert angle[inner].max() < ANGLE_TOLERANCE
    np.testing.assert_allclose(origins[has], np.broadcast_to(camera.matrix_world[:3, 3], origins[has].shape),
                               atol=1e-6)
    # Cycles clips panoramic rays spherically: from clip start to clip end along the ray
    assert np.all(tmin[has] == np.float32(camera.clip_start)) and np.all(tmax[has] == np.float32(camera.clip_end))
    return dirs, has


def tilted():
    """A camera-to-world matrix with no axis along the world's, scaled (which must not change the rays)."""
    m = look_at((0.3, -0.2, 0.1), (1.0, 2.0, 0.8), up=(0.2, 0.1, 1.0))
    m[:3, :3] *= 1.7
    return m


def test_equirectangular_full_sphere_looks_forward_at_the_centre_and_right_on_the_right(device):
    cam = Camera(kind="PANO", panorama_type="EQUIRECTANGULAR", matrix_world=np.eye(4), clip_start=0.05, clip_end=50)
    dirs, has = check(device, cam, 64, 32)
    assert has.all()
    # identity camera: forward -Z, right +X, up +Y; the image centre looks forward, 3/4 across right, the top up
    np.testing.assert_allclose(dirs[15:17, 31:33].mean((0, 1)), [0, 0, -1], atol=0.03)
    np.testing.assert_allclose(dirs[15:17, 47:49].mean((0, 1)), [1, 0, 0], atol=0.03)
    assert dirs[0, :, 1].min() > 0.99 and dirs[-1, :, 1].max() < -0.99
    assert dirs[16, 0, 2] > 0.99  # the left edge looks back


def test_equirectangular_latitude_and_longitude_ranges_and_shift(device):
    cam = Camera(kind="PANO", panorama_type="EQUIRECTANGULAR", matrix_world=tilted(), latitude_min=-0.3,
                 latitude_max=1.1, longitude_min=-2.0, longitude_max=0.7, shift_x=0.1, shift_y=-0.05)
    check(device, cam, 50, 30)


@pytest.mark.parametrize("fov", [np.pi, np.radians(230.0)], ids=["180", "230"])
def test_fisheye_equidistant_and_no_ray_outside_its_circle(device, fov):
    cam = Camera(kind="PANO", panorama_type="FISHEYE_EQUIDISTANT", fisheye_fov=fov, matrix_world=tilted())
    dirs, has = check(device, cam, 48, 48)
    assert not has[0, 0] and not has[-1, -1] and not has[0, -1] and has[24, 24] and has[24, 0] and has[0, 24]
    # a wide image: the circle spans the image in u and v alike (an ellipse in pixels)
    _, has = check(device, cam, 64, 40)
    assert has[20, 0] and has[0, 32] and not has[0, 0]


@pytest.mark.parametrize("fit, size", [("AUTO", (64, 40)), ("AUTO", (40, 64)), ("VERTICAL", (64, 40)),
                                       ("HORIZONTAL", (48, 48))])
def test_fisheye_equisolid_uses_lens_and_the_fitted_sensor(device, fit, size):
    cam = Camera(kind="PANO", panorama_type="FISHEYE_EQUISOLID", fisheye_fov=np.radians(200.0), fisheye_lens=9.0,
                 sensor_width=36.0, sensor_height=30.0, sensor_fit=fit, matrix_world=tilted())
    dirs, has = check(device, cam, *size)
    assert not has.all() and has.any()


def test_mirror_ball_looks_forward_at_its_centre_and_back_at_its_rim(device):
    cam = Camera(kind="PANO", panorama_type="MIRRORBALL", matrix_world=np.eye(4))
    dirs, has = check(device, cam, 48, 48)
    assert not has[0, 0] and has[24, 24]
    np.testing.assert_allclose(dirs[23:25, 23:25].mean((0, 1)), [0, 0, -1], atol=0.01)
    assert dirs[24, 0, 2] > 0.9  # near the rim: back, towards the camera's +Z
    check(device, Camera(kind="PANO", panorama_type="MIRRORBALL", matrix_world=tilted(), shift_x=0.05), 40, 32)


def test_pixels_outside_the_fisheye_circle_render_black(device):
    """Outside the circle Cycles traces nothing: the pixel keeps no light (black) and, on a transparent film,
    alpha 0; on an opaque film alpha 1, as Cycles' combined pass where no sample wrote transparency. Inside, the
    box or the grey world lights every pixel."""
    scene = cornell_box()
    m = np.asarray(scene.camera.matrix_world, np.float64)
    scene.camera = Camera(kind="PANO", panorama_type="FISHEYE_EQUIDISTANT", fisheye_fov=np.pi, matrix_world=m)
    scene.world_color = np.full(3, 0.2, np.float32)  # rays that leave the open box find light too
    # the pixel filter (1.5 px wide) reaches 0.75 px from a pixel's centre: centres farther than that (plus the
    # half diagonal) outside the circle get no ray, those as far inside get only rays
    u, v = raster_uv(scene.camera, 24, 24)
    r = np.hypot(2 * u - 1, 2 * v - 1) * 12  # in pixels from the centre
    outside, inside = r > 12 + 1.5, r < 12 - 1.5
    assert outside.sum() >= 50 and inside.sum() >= 300
    for transparent in (False, True):
        image = render(scene, 24, 24, 4, seed=1, max_bounces=2, transparent_film=transparent)
        assert np.all(image[outside][:, :3] == 0)
        assert np.all(image[outside][:, 3] == (0.0 if transparent else 1.0))
        if not transparent:  # (a transparent film shows no world)
            assert np.all(image[inside][:, :3].sum(-1) > 0)


def test_a_panoramic_camera_s_depth_is_the_distance(device):
    """Cycles' Depth of a panoramic camera is the hit's distance from the camera (not along the view axis): from
    the centre of a sphere of radius 2 (48 x 96 facets, each spanning pi / 48 both ways: its flat faces come no
    nearer the centre than 2 cos^2(pi / 96) = 1.99786), every pixel of an equirectangular image reads 1.99786 .. 2
    (measured 1.99794 .. 1.99978); a planar depth would fall towards 0 at the sides."""
    from addon.core.procedural import uv_sphere
    from addon.core.scene import SceneArrays
    tris, normals = uv_sphere((0, 0, 0), 2.0, 48, 96)
    cam = Camera(kind="PANO", panorama_type="EQUIRECTANGULAR", matrix_world=tilted(), clip_start=0.01)
    scene = SceneArrays(triangles=tris, normals=normals, material_albedo=[[0.5, 0.5, 0.5]],
                        material_emission=[[0, 0, 0]], camera=cam)
    scene.camera.matrix_world[:3, 3] = 0.0
    depth = Renderer(scene, device).render(RenderSettings(width=32, height=16, samples=2, seed=0,
                                                          max_bounces=0)).read_depth()
    print(f"\ndepth {depth.min():.5f} .. {depth.max():.5f}")
    assert depth.min() > 2 * np.cos(np.pi / 96) ** 2 - 1e-4 and depth.max() < 2 + 1e-4
