"""SceneArrays validation and .npz round trip; the camera's Blender conventions, checked end to end by where a
small emitter lands in the rendered image."""

import numpy as np
import pytest

from addon.core import Camera, SceneArrays, SceneError, point_light, light_table, look_at, render
from addon.core.procedural import cornell_box, quad


def test_npz_round_trip_keeps_every_array(tmp_path):
    scene = cornell_box()
    scene.camera.shift_x, scene.camera.aperture_radius, scene.camera.focus_distance = 0.1, 0.02, 3.0
    path = tmp_path / "scene.npz"
    scene.save(path)
    back = SceneArrays.load(path)
    ref = scene.normalized()
    for name in ("triangles", "normals", "uvs", "material_ids", "material_albedo", "material_emission", "lights",
                 "world_color"):
        assert np.array_equal(getattr(back, name), getattr(ref, name)), name
    for f in ref.camera.__dataclass_fields__:
        assert np.array_equal(np.asarray(getattr(back.camera, f)), np.asarray(getattr(ref.camera, f))), f


def test_npz_round_trip_of_closures_textures_and_a_world_map_renders_the_same_image(tmp_path, device):
    """The determinism scene (every closure kind, textured weights and normal maps, a textured world) saved and
    loaded: the closures, textures and world come back field for field, and the render is bit-identical."""
    import importlib.util
    from pathlib import Path
    from addon.core import RenderSettings, Renderer
    spec = importlib.util.spec_from_file_location(
        "determinism", Path(__file__).resolve().parents[2] / "scripts" / "determinism.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    scene = module.materials_scene()
    path = tmp_path / "materials.npz"
    scene.save(path)
    back = SceneArrays.load(path)
    ref = scene.normalized()
    assert back.closures == ref.closures and back.world_texture == ref.world_texture
    assert np.array_equal(back.world_rotation, ref.world_rotation)
    assert [(t.interpolation, t.extension, t.srgb) for t in back.textures] == \
        [(t.interpolation, t.extension, t.srgb) for t in ref.textures]
    assert all(np.array_equal(a.pixels, b.pixels) for a, b in zip(back.textures, ref.textures))
    opts = RenderSettings(width=24, height=16, samples=2, seed=4)
    a = Renderer(scene, device).render(opts).read_combined()
    b = Renderer(back, device).render(opts).read_combined()
    assert a.tobytes() == b.tobytes()


def test_npz_round_trip_keeps_instances(tmp_path):
    from addon.core.scene import instance_table
    tris = np.concatenate([quad((0, 0, 0), (1, 0, 0), (0, 1, 0)), quad((0, 0, 1), (1, 0, 0), (0, 1, 0))])
    m = np.eye(4)
    m[:3, :3] = np.diag([-1.0, 2.0, 0.5])
    scene = SceneArrays(triangles=tris, meshes=[[0, 2], [2, 2]], material_ids=[0, 0, 1, 0],
                        material_albedo=[[0.5] * 3, [0.2] * 3], material_emission=[[0] * 3, [1] * 3],
                        instances=instance_table([0, 1, 1], [np.eye(4), m, np.eye(4)], slot_offset=[0, 0, 1],
                                                 slot_count=2, visibility=[28, 16, 4]),
                        material_slots=[1, 0, 1], instance_pass_index=[4, 0, 9], material_pass_index=[2, 7],
                        mist=(1.0, 6.0, 0.5))
    scene.save(tmp_path / "inst.npz")
    back, ref = SceneArrays.load(tmp_path / "inst.npz"), scene.normalized()
    for name in ("triangles", "meshes", "instances", "material_slots", "material_ids", "instance_pass_index",
                 "material_pass_index", "mist"):
        assert np.array_equal(getattr(back, name), getattr(ref, name)), name
    assert np.array_equal(back.flattened().triangles, ref.flattened().triangles)


def test_validation_names_the_problem():
    tris = quad((0, 0, 0), (1, 0, 0), (0, 1, 0))
    with pytest.raises(SceneError, match="material_pass_index must give 1 values"):
        SceneArrays(triangles=tris, material_pass_index=[1, 2]).normalized()
    with pytest.raises(SceneError, match="mist must be"):
        SceneArrays(triangles=tris, mist=(0.0, -1.0, 2.0)).normalized()
    assert list(SceneArrays(triangles=tris).normalized().mist) == [5.0, 25.0, 2.0]  # Blender's defaults
    with pytest.raises(SceneError, match="triangle 1 uses material 3"):
        SceneArrays(triangles=tris, material_ids=[0, 3]).normalized()
    bad = tris.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(SceneError, match="triangle 0"):
        SceneArrays(triangles=bad).normalized()
    with pytest.raises(SceneError, match="shape"):
        SceneArrays(triangles=np.zeros((2, 4, 3), np.float32)).normalized()
    with pytest.raises(ValueError, match="sensor fit"):
        SceneArrays(triangles=tris, camera=Camera(sensor_fit="DIAGONAL")).normalized()


def emitter_scene(camera, target):
    """A tiny emitting square at `target`, facing the camera's position, in a black world."""
    eye = np.asarray(camera.matrix_world)[:3, 3]
    n = eye - target
    n /= np.linalg.norm(n)
    u = np.cross(n, [0.3, 0.5, 0.8])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    s = 0.01 * np.linalg.norm(eye - target)
    tris = quad(target - s * (u + v), 2 * s * u, 2 * s * v)
    return SceneArrays(triangles=tris, material_albedo=[[0, 0, 0]], material_emission=[[100, 100, 100]], camera=camera)


def bright_centroid(img):
    w = img[..., 0]
    ys, xs = np.indices(w.shape)
    return (w * xs).sum() / w.sum() + 0.5, (w * ys).sum() / w.sum() + 0.5  # in pixel units, top-left origin


def expected_pixel(cam, point, width, height):
    """Blender's projection written from its definitions: the sensor spans the fitted dimension with field of
    view 2 atan(sensor / 2 lens) (or ortho_scale world units), the other dimension follows the aspect ratio,
    and shift moves the image by that many fitted-dimension widths."""
    m = np.asarray(cam.matrix_world)
    local = np.linalg.inv(m) @ np.append(point, 1.0)
    landscape = width >= height
    fit = cam.sensor_fit if cam.sensor_fit != "AUTO" else ("HORIZONTAL" if landscape else "VERTICAL")
    if cam.kind == "ORTHO":
        span = cam.ortho_scale
        px, py = local[0], local[1]
    else:
        sensor = cam.sensor_height if cam.sensor_fit == "VERTICAL" else cam.sensor_width
        span = 2 * np.tan(np.arctan(sensor / (2 * cam.lens)))  # the fitted side at unit distance
        px, py = local[0] / -local[2], local[1] / -local[2]
    if fit == "HORIZONTAL":
        span_x, span_y = span, span * height / width
        fitted = span_x
    else:
        span_x, span_y = span * width / height, span
        fitted = span_y
    px -= cam.shift_x * fitted
    py -= cam.shift_y * fitted
    return (px / span_x + 0.5) * width, (0.5 - py / span_y) * height


CAMERAS = {
    "landscape": (Camera(lens=35), 64, 40),
    "portrait_auto_fit": (Camera(lens=50), 40, 64),
    "vertical_fit": (Camera(lens=30, sensor_fit="VERTICAL", sensor_height=20), 64, 40),
    "shifted": (Camera(lens=40, shift_x=0.12, shift_y=-0.08), 64, 48),
    "orthographic": (Camera(kind="ORTHO", ortho_scale=5.0, shift_x=0.05), 64, 40),
}


@pytest.mark.parametrize("name", list(CAMERAS))
def test_camera_conventions_place_points_where_blender_does(device, name):
    cam, w, h = CAMERAS[name]
    cam.matrix_world = look_at((1.0, -6.0, 2.0), (0.0, 0.0, 0.5))
    rng = np.random.default_rng(len(name))
    for _ in range(3):
        target = np.array([0.0, 0.0, 0.5]) + rng.uniform(-0.8, 0.8, 3)
        ex, ey = expected_pixel(cam, target, w, h)
        assert 2 < ex < w - 2 and 2 < ey < h - 2, "the point must be in view for this check"
        img = render(emitter_scene(cam, target), w, h, 16, seed=1, max_bounces=0)
        gx, gy = bright_centroid(img)
        assert abs(gx - ex) < 0.35 and abs(gy - ey) < 0.35, (gx, gy, ex, ey)


def test_render_region_equals_the_same_window_of_the_full_frame(device):
    """The region's Depth pass pixel by pixel against the same window of the full frame (nearly no pixel filter,
    so a pixel's depth is that of its centre and does not depend on its random stream): a window shifted by one
    pixel, flipped or mirrored does not match. Combined: the same pixels with other random streams, so only the
    means are compared."""
    from addon.core import Renderer, RenderSettings
    scene = cornell_box(with_spheres=True)
    films = {}
    for name, region in (("full", None), ("part", (10, 5, 30, 20))):
        settings = RenderSettings(width=40, height=30, samples=2, seed=3, max_bounces=1, filter_width=0.01,
                                  region=region)
        film = Renderer(scene, device).render(settings)
        films[name] = (film.read_combined(), film.read_depth())
    (full, full_depth), (part, part_depth) = films["full"], films["part"]
    assert part.shape == (15, 20, 4) and part_depth.shape == (15, 20)
    window = full_depth[5:20, 10:30]
    assert np.isfinite(window).all()
    # A pixel's samples land within filter_width / 2 of its centre in x and y, so its depth can move by up to
    # filter_width x the depth's change to the next pixel (taken from the full frame), plus float rounding.
    around = full_depth[4:21, 9:31]  # the window and its neighbours
    step = np.max([np.abs(around[1 + dy:16 + dy, 1 + dx:21 + dx] - window)
                   for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1))], axis=0)
    tolerance = 0.01 * step + 1e-6 * window
    assert np.all(np.abs(part_depth - window) <= tolerance), np.abs(part_depth - window).max()
    # The check can fail: the window one pixel off (in x or y), flipped or mirrored puts pixels outside it (at
    # least 10 of the 300 for each: the back wall is flat, so not all).
    for wrong in (full_depth[6:21, 10:30], full_depth[5:20, 11:31], window[::-1], window[:, ::-1]):
        assert np.count_nonzero(np.abs(part_depth - wrong) > tolerance) >= 10
    assert abs(part[..., :3].mean() / full[5:20, 10:30, :3].mean() - 1) < 0.15


def test_depth_of_field_blurs_only_out_of_focus(device):
    """With the focus on the near emitter, it stays sharp while a far one spreads over more pixels."""
    cam = Camera(matrix_world=look_at((0, -6, 0), (0, 0, 0)), lens=50, aperture_radius=0.4, focus_distance=6.0)
    near = emitter_scene(cam, np.array([0.3, 0.0, 0.0]))
    far = emitter_scene(cam, np.array([0.3, 20.0, 0.0]))
    spread = []
    for scene in (near, far):
        img = render(scene, 64, 64, 64, seed=2, max_bounces=0)[..., 0]
        spread.append(int((img > 0.05 * img.max()).sum()))
    assert spread[1] > 3 * spread[0], spread
