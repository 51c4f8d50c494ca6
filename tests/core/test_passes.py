"""The pass registry (core/passes.py) is where the film, the session and the engine get their passes: the film
holds exactly its buffers, as wide as the kernel that sums into them declares; the session writes exactly the
passes asked for, with the registry's channels and the values a half-covered plane must give; a view layer's
toggles pick the passes the engine registers (tests/blender/test_addon.py checks that against Blender)."""

import re
from types import SimpleNamespace

import numpy as np
import pytest

from addon.core import Camera, RenderSettings, SceneArrays, light_table, look_at, point_light, session
from addon.core import passes as P
from addon.core.device import KERNEL_DIR
from addon.core.film import Film
from addon.core.procedural import quad
from tests.core.test_physics import ALBEDO
from tests.core.test_session import RecordingHost

RES = 16


def test_every_pass_reads_a_film_buffer_and_names_are_unique():
    buffers = {b.name for b in P.FILM_BUFFERS}
    assert len(buffers) == len(P.FILM_BUFFERS)
    assert len({p.name for p in P.PASSES}) == len(P.PASSES)
    for p in P.PASSES:
        assert p.buffer in buffers, p.name
        assert p.kind in ("COLOR", "VALUE", "VECTOR") and p.channels == len(p.chan_id) >= 1, p.name
    assert P.COMBINED.toggle is None  # Blender needs Combined in every result
    with pytest.raises(ValueError, match="no pass 'Shadow'"):
        P.by_name("Shadow")


def test_the_film_buffers_are_the_ones_accumulate_samples_sums_into():
    """kernels/film.cl's accumulate_samples takes one __global floatN parameter per film buffer: `film` for
    combined, `film_<name>` for the others, in FILM_BUFFERS order, as its generated parameter list
    (kernels/kernel_interface.h, from core/kernel_interface.py's table, which makes these rows from the registry)
    declares them; test_kernel_interface holds the compiled kernel to that list."""
    from addon.core import kernel_interface as ki
    header = (KERNEL_DIR / "kernel_interface.h").read_text()
    block = re.search(r"#define ACCUMULATE_SAMPLES_PARAMS(.*?)\n\n", header, re.S).group(1)
    declared = re.findall(r"__global\s+float(\d?)\s*\*\s*(film\w*)", block)
    expected = [("" if b.floats == 1 else str(b.floats), "film" if b.name == "combined" else f"film_{b.name}")
                for b in P.FILM_BUFFERS]
    assert declared == expected
    assert [p.name for p in ki.kernel_params("accumulate_samples") if p.group == "film"] == [n for _, n in expected]


def test_the_film_allocates_the_registry_buffers_and_nothing_else(device):
    film = Film(device, 5, 3)
    adaptive = ("adaptive_aux", "adaptive_mask", "unconverged_count")  # adaptive sampling's: stand-ins when off
    on_device = {name: value for name, value in vars(film).items() if isinstance(value, device.cl.Buffer)}
    assert {name: on_device.pop(name).size for name in adaptive} == {name: 16 for name in adaptive}
    assert {name: buf.size for name, buf in on_device.items()} == \
        {b.name: 15 * b.bytes_per_pixel for b in P.FILM_BUFFERS}
    assert film.nbytes == sum(buf.size for buf in on_device.values())
    assert Film(device, 5, 3, adaptive=True).nbytes == film.nbytes + 15 * Film.ADAPTIVE_BYTES_PER_PIXEL
    for b in P.FILM_BUFFERS:  # cleared: every sum starts at zero
        np.testing.assert_array_equal(film.sums(b.name), np.zeros((3, 5, b.floats), np.float32))


def half_plane_scene():
    """The plane z = 0 under an orthographic camera 5 above, covering the left half of the frame only (x < 0)."""
    tris = quad((-20, -20, 0), (20, 0, 0), (0, 40, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    return SceneArrays(triangles=tris, material_albedo=[[ALBEDO] * 3], material_emission=[[0, 0, 0]],
                       lights=light_table([point_light((0, 0, 1), (1, 1, 1))]), camera=cam)


class PassHost(RecordingHost):
    def __init__(self):
        super().__init__()
        self.final = None

    def write_tile(self, handle, passes, final):
        super().write_tile(handle, passes, final)
        if final:
            self.final = passes


def render_passes(device, names):
    host = PassHost()
    settings = RenderSettings(width=RES, height=RES, samples=2, max_bounces=0, filter_width=1e-4)
    session.render_frame(half_plane_scene(), settings, [settings.window()], names, device, host)
    return host.final


def test_the_session_writes_the_registry_passes_with_their_first_hit_values(device):
    """Every pass asked for, with its registry channels, holding what the half-covered plane gives: where the
    camera ray hits (left half), depth 5 (the camera's height), normal +z, the material's albedo; where it
    misses, Cycles' background depth 1e10 and zero normal and albedo. Alpha 1 everywhere (opaque film). The
    plane's edge lies between pixel columns, so no pixel is partly covered."""
    out = render_passes(device, [p.name for p in P.PASSES])
    assert list(out) == [p.name for p in P.PASSES]
    for p in P.PASSES:
        assert out[p.name].shape == (RES, RES, p.channels) and out[p.name].dtype == np.float32, p.name
    hit = np.zeros((RES, RES), bool)
    hit[:, :RES // 2] = True
    np.testing.assert_allclose(out["Depth"][..., 0][hit], 5.0, rtol=1e-5)
    np.testing.assert_array_equal(out["Depth"][..., 0][~hit], P.DEPTH_BACKGROUND)
    np.testing.assert_allclose(out["Normal"][hit], np.broadcast_to([0, 0, 1], (hit.sum(), 3)), atol=1e-6)
    np.testing.assert_array_equal(out["Normal"][~hit], 0.0)
    np.testing.assert_allclose(out["Denoising Albedo"][hit], ALBEDO, rtol=1e-6)
    np.testing.assert_array_equal(out["Denoising Albedo"][~hit], 0.0)
    np.testing.assert_array_equal(out["Combined"][..., 3], 1.0)
    assert (out["Combined"][..., :3][hit] > 0).all() and (out["Combined"][..., :3][~hit] == 0).all()


def test_the_session_writes_only_what_was_asked_for_and_refuses_unknown_passes(device):
    assert list(render_passes(device, [])) == ["Combined"]
    assert list(render_passes(device, ["Normal"])) == ["Combined", "Normal"]
    with pytest.raises(ValueError, match="no pass 'Shadow'"):
        render_passes(device, ["Normal", "Shadow"])


def view_layer(depth=6, **on):
    """A stand-in for bpy's ViewLayer: Blender's toggles as attributes, CLRT's own under .clrt; `depth` its
    Cryptomatte Levels (pass_cryptomatte_depth, Blender's default 6)."""
    layer = SimpleNamespace(clrt=SimpleNamespace(), pass_cryptomatte_depth=depth)
    for p in P.PASSES:
        if p.toggle is not None:
            owner, attribute = P.toggle_owner(layer, p.toggle)
            setattr(owner, attribute, getattr(owner, attribute, False) or on.get(p.name, False))
    return layer


def test_the_view_layer_toggles_pick_the_passes():
    assert [p.name for p in P.enabled_passes(view_layer())] == ["Combined"]
    assert [p.name for p in P.enabled_passes(view_layer(**{"Denoising Albedo": True, "Depth": True}))] == \
        ["Combined", "Depth", "Denoising Albedo"]
    everything = view_layer(depth=16, **{p.name: True for p in P.PASSES})
    assert P.enabled_passes(everything) == [p for p in P.PASSES if p.aov is None and p.lightgroup is None]  # lists
    # Cryptomatte Levels: two per pass, rounded up (Cycles), one toggle for all of a kind's passes
    for depth, count in ((6, 3), (5, 3), (2, 1), (1, 1), (16, 8), (32, 8)):
        layer = view_layer(depth=depth, CryptoObject00=True)
        assert [p.name for p in P.enabled_passes(layer)] == \
            ["Combined"] + [f"CryptoObject{k:02d}" for k in range(count)], depth
    assert P.own_toggles() == {"use_pass_albedo": P.by_name("Denoising Albedo"),
                               "pass_debug_sample_count": P.by_name("Debug Sample Count"),
                               "use_pass_volume_direct": P.by_name("Volume Direct"),
                               "use_pass_volume_indirect": P.by_name("Volume Indirect")}
    assert P.toggle_owner(everything, "clrt.use_pass_albedo") == (everything.clrt, "use_pass_albedo")


def position_scene(camera, z=0.0, extent=((-1.0, -0.8), (1.2, 1.5))):
    """The plane at height z over the rectangle `extent` ((x0, y0), (x1, y1)) under `camera`: part of the frame
    sees it, the rest the (black) world."""
    (x0, y0), (x1, y1) = extent
    tris = quad((x0, y0, z), (x1 - x0, 0, 0), (0, y1 - y0, 0))
    return SceneArrays(triangles=tris, material_albedo=[[ALBEDO] * 3], material_emission=[[0, 0, 0]],
                       lights=light_table([point_light((0, 0, 3), (1, 1, 1))]), camera=camera)


def render_scene_passes(device, scene, names, res=RES, samples=2, filter_width=1e-4):
    host = PassHost()
    settings = RenderSettings(width=res, height=res, samples=samples, max_bounces=0, filter_width=filter_width)
    session.render_frame(scene, settings, [settings.window()], names, device, host)
    return host.final


def plane_hits(camera, res, z, extent, offsets):
    """float64 ray-plane intersections of the camera rays through the film points (x + ox, y + oy) of every
    pixel for each (ox, oy) in `offsets` (pixel units, row 0 at the top): (len(offsets), res, res, 3), NaN where
    the ray misses the rectangle."""
    (x0, y0), (x1, y1) = extent
    half_w, half_h, _ = camera.plane_half_extents(res, res)
    m = np.asarray(camera.matrix_world, np.float64)
    out = []
    for ox, oy in offsets:
        col, row = np.meshgrid(np.arange(res) + ox, np.arange(res) + oy)
        u = (2.0 * col / res - 1.0) * half_w
        v = (1.0 - 2.0 * row / res) * half_h
        if camera.kind == "ORTHO":
            origin = m[:3, 3] + u[..., None] * m[:3, 0] + v[..., None] * m[:3, 1]
            direction = np.broadcast_to(-m[:3, 2], origin.shape)
        else:
            origin = np.broadcast_to(m[:3, 3], u.shape + (3,))
            direction = u[..., None] * m[:3, 0] + v[..., None] * m[:3, 1] - m[:3, 2]
        t = (z - origin[..., 2]) / direction[..., 2]
        p = origin + t[..., None] * direction
        inside = (t > 0) & (p[..., 0] > x0) & (p[..., 0] < x1) & (p[..., 1] > y0) & (p[..., 1] < y1)
        out.append(np.where(inside[..., None], p, np.nan))
    return np.array(out)


def test_the_position_pass_is_the_camera_ray_s_hit_on_a_plane(device):
    """Position under a perspective camera looking down at a plane at an angle: each pixel holds the world-space
    point where its camera ray meets the plane, against the float64 intersection of the ray through the pixel's
    centre (the filter is a point, so every sample takes that ray), and exactly 0 where the ray misses, as
    Cycles writes there. Pixels the rectangle's edge crosses (a corner on the other side) are left out."""
    res, z, extent = 24, 0.25, ((-1.0, -0.8), (1.2, 1.5))
    cam = Camera(kind="PERSP", matrix_world=look_at((0.7, -3.0, 2.5), (0.2, 0.3, 0.0)), lens=55.0,
                 clip_start=0.1, clip_end=100)
    out = render_scene_passes(device, position_scene(cam, z, extent), ["Position"], res)
    position = out["Position"]
    assert position.shape == (res, res, 3) and position.dtype == np.float32
    centre, *corners = plane_hits(cam, res, z, extent, [(0.5, 0.5), (0, 0), (1, 0), (0, 1), (1, 1)])
    every = np.isfinite(np.array(corners)[..., 0]).all(axis=0) & np.isfinite(centre[..., 0])
    none = ~np.isfinite(np.array(corners)[..., 0]).any(axis=0) & ~np.isfinite(centre[..., 0])
    assert every.sum() > res * res // 4 and none.sum() > res * res // 8  # both plane and world in view
    np.testing.assert_allclose(position[every], centre[every], rtol=0, atol=2e-5)
    np.testing.assert_array_equal(position[none], 0.0)


def test_the_position_pass_averages_the_samples_that_hit(device):
    """Pixels half on a plane at height 1 (an orthographic camera above, the plane's edge crossing pixels, a wide
    pixel filter): the samples that hit average to a point on the plane, z exactly 1, not diluted towards the
    world's 0 by the samples that missed; x and y stay within the filter's reach of the pixel."""
    res, z, extent = 16, 1.0, ((-20.0, -20.0), (0.3, 20.0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    position = render_scene_passes(device, position_scene(cam, z, extent), ["Position"], res, samples=16,
                                   filter_width=1.5)["Position"]
    centre = plane_hits(cam, res, z, extent, [(0.5, 0.5)])[0]
    edge_col = int(np.floor((0.3 + 1.0) / 2.0 * res))  # the column the plane's edge x = 0.3 crosses
    edge = position[:, edge_col]
    assert np.isfinite(centre[:, edge_col - 1, 0]).all() and not np.isfinite(centre[:, edge_col + 2, 0]).any()
    np.testing.assert_allclose(edge[:, 2], z, rtol=0, atol=1e-6)
    pixel = 2.0 / res
    col_x = (edge_col + 0.5) * pixel - 1.0
    assert (np.abs(edge[:, 0] - col_x) < 1.5 * pixel).all() and (edge[:, 0] < 0.3).all()
    np.testing.assert_array_equal(position[:, edge_col + 2:], 0.0)  # beyond the filter's reach: nothing hit
    touched = (position != 0).any(axis=-1)  # every pixel some sample hit, inside or on the edge
    assert touched[:, :edge_col + 1].all()
    np.testing.assert_allclose(position[touched][:, 2], z, rtol=0, atol=1e-6)


def test_every_first_hit_buffer_is_written_by_shade():
    """A FILM_BUFFERS entry with a first_hit buffer needs its line in shade.cl's write_first_hit_passes
    (`if (first_hit->name) first_hit->name[slot] = ...`): the generated struct gives it the pointer, not the
    value, and a null pointer where the render holds no such buffer (test_only_the_passes_asked_for_cost_memory)."""
    source = (KERNEL_DIR / "shade.cl").read_text()
    body = re.search(r"void write_first_hit_passes\(.*?\)\s*\{(.*?)\n\}", source, re.S).group(1)
    written = re.findall(r"if \(first_hit->(\w+)\)\s*first_hit->\1\[slot\]\s*=", body)
    assert sorted(written) == sorted(b.name for b in P.FILM_BUFFERS if b.first_hit is not None)


def uv_of(points, extent, uv_scale=(0.5, 2.0), uv_offset=(0.1, -0.3)):
    """The plane's UV map at world points (x, y): linear in x and y over the rectangle `extent`."""
    (x0, y0), (x1, y1) = extent
    u = (points[..., 0] - x0) / (x1 - x0) * uv_scale[0] + uv_offset[0]
    v = (points[..., 1] - y0) / (y1 - y0) * uv_scale[1] + uv_offset[1]
    return np.stack([u, v], axis=-1)


def uv_scene(camera, z, extent, with_uvs=True):
    """position_scene's plane with the UV map uv_of (None: a mesh without UVs)."""
    scene = position_scene(camera, z, extent)
    if with_uvs:
        scene.uvs = uv_of(scene.triangles[..., :2], extent).astype(np.float32)
    return scene


def test_the_uv_pass_is_the_uv_map_at_the_camera_ray_s_hit(device):
    """UV under a perspective camera on a plane whose UV map is linear in x and y (u 0.1..0.6, v -0.3..1.7):
    (u, v, 1) at each pixel from the float64 ray-plane hit of the pixel centre's ray (point filter), within
    2e-5 (measured worst 5.7e-6: the float32 hit and barycentric interpolation); 0 0 0 where the ray misses, and
    0 0 0 on the same plane without a UV map, as Cycles writes a mesh without one."""
    res, z, extent = 24, 0.25, ((-1.0, -0.8), (1.2, 1.5))
    cam = Camera(kind="PERSP", matrix_world=look_at((0.7, -3.0, 2.5), (0.2, 0.3, 0.0)), lens=55.0,
                 clip_start=0.1, clip_end=100)
    uv = render_scene_passes(device, uv_scene(cam, z, extent), ["UV"], res)["UV"]
    assert uv.shape == (res, res, 3) and uv.dtype == np.float32
    centre, *corners = plane_hits(cam, res, z, extent, [(0.5, 0.5), (0, 0), (1, 0), (0, 1), (1, 1)])
    every = np.isfinite(np.array(corners)[..., 0]).all(axis=0) & np.isfinite(centre[..., 0])
    none = ~np.isfinite(np.array(corners)[..., 0]).any(axis=0) & ~np.isfinite(centre[..., 0])
    assert every.sum() > res * res // 4 and none.sum() > res * res // 8
    expected = uv_of(centre, extent)
    np.testing.assert_allclose(uv[every][:, :2], expected[every], rtol=0, atol=2e-5)
    np.testing.assert_array_equal(uv[every][:, 2], 1.0)
    np.testing.assert_array_equal(uv[none], 0.0)
    bare = render_scene_passes(device, uv_scene(cam, z, extent, with_uvs=False), ["UV"], res)["UV"]
    np.testing.assert_array_equal(bare, 0.0)


def test_the_uv_pass_averages_over_every_sample(device):
    """Pixels half on a UV-mapped plane (orthographic, a wide filter, 16 samples): the third channel is the
    share of the pixel's samples that hit (k / 16), and u, v are diluted by the misses as Cycles' UV pass is
    (measured: its third channel takes the values k / 64 at 64 samples): (u, v) / that share is a UV of the
    plane within the filter's reach of the pixel."""
    res, z, extent = 16, 1.0, ((-20.0, -20.0), (0.3, 20.0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    samples = 16
    uv = render_scene_passes(device, uv_scene(cam, z, extent), ["UV"], res, samples=samples,
                             filter_width=1.5)["UV"]
    share = uv[..., 2]
    np.testing.assert_allclose(share * samples, np.round(share * samples), rtol=0, atol=1e-5)
    partial = (share > 0) & (share < 1)
    assert partial.sum() >= res, partial.sum()  # the edge's column (and its filter's reach) is partly covered
    full = share == 1
    pixel = 2.0 / res
    col, row = np.meshgrid(np.arange(res), np.arange(res))
    centre = np.stack([(col + 0.5) * pixel - 1.0, 1.0 - (row + 0.5) * pixel], axis=-1)
    undiluted = uv[..., :2] / np.maximum(share, 1e-30)[..., None]
    expected = uv_of(centre, extent)
    reach = 1.5 * pixel * np.array([0.5 / 20.3, 2.0 / 40.0])  # the filter's reach in UV units
    touched = share > 0
    assert (np.abs(undiluted - expected)[touched] <= reach + 1e-5).all()
    assert (np.abs(undiluted - expected)[full].max(axis=0) > 0).all()  # filtered, not the centre's ray
    np.testing.assert_array_equal(uv[:, int(np.floor((0.3 + 1.0) / 2.0 * res)) + 2:], 0.0)


def mist_reference(points, camera, start, depth, falloff):
    """Cycles' mist at world points, float64: the distance from the camera (along the view axis for an
    orthographic one) from start over depth, clamped to [0, 1], to the falloff's power."""
    m = np.asarray(camera.matrix_world, np.float64)
    d = points - m[:3, 3]
    distance = np.abs(d @ -m[:3, 2]) if camera.kind == "ORTHO" else np.linalg.norm(d, axis=-1)
    return np.clip((distance - start) / depth, 0.0, 1.0) ** falloff


@pytest.mark.parametrize("kind, start, depth, falloff", [("PERSP", 3.0, 2.5, 1.0), ("PERSP", 3.1, 2.2, 2.0),
                                                         ("PERSP", 2.9, 2.6, 0.5), ("ORTHO", 2.6, 2.0, 2.0)])
def test_the_mist_pass_follows_the_distance_formula(device, kind, start, depth, falloff):
    """Mist on a plane seen at an angle (point filter, so every sample takes the pixel centre's ray): the World's
    Mist Pass settings applied to the distance from the camera, Euclidean for a perspective camera and along
    the view axis for an orthographic one, against the float64 formula within 2e-5 (measured worst 4.3e-6,
    quadratic: float32 hits and distances); exactly 1 where the ray misses, as Cycles writes the background (measured)."""
    res, z, extent = 24, 0.25, ((-1.0, -0.8), (1.2, 1.5))
    if kind == "PERSP":
        cam = Camera(kind="PERSP", matrix_world=look_at((0.7, -3.0, 2.5), (0.2, 0.3, 0.0)), lens=55.0,
                     clip_start=0.1, clip_end=100)
    else:
        cam = Camera(kind="ORTHO", matrix_world=look_at((0.5, -2.5, 2.5), (0.2, 0.3, 0.0)), ortho_scale=3.0,
                     clip_start=0.1, clip_end=100)
    scene = position_scene(cam, z, extent)
    scene.mist = (start, depth, falloff)
    mist = render_scene_passes(device, scene, ["Mist"], res)["Mist"]
    assert mist.shape == (res, res, 1) and mist.dtype == np.float32
    centre, *corners = plane_hits(cam, res, z, extent, [(0.5, 0.5), (0, 0), (1, 0), (0, 1), (1, 1)])
    every = np.isfinite(np.array(corners)[..., 0]).all(axis=0) & np.isfinite(centre[..., 0])
    none = ~np.isfinite(np.array(corners)[..., 0]).any(axis=0) & ~np.isfinite(centre[..., 0])
    assert every.sum() > res * res // 4 and none.sum() > res * res // 8
    expected = mist_reference(centre, cam, start, depth, falloff)
    assert 0.0 < expected[every].min() and expected[every].max() < 1.0  # every pixel on the ramp
    np.testing.assert_allclose(mist[every][:, 0], expected[every], rtol=0, atol=2e-5)
    np.testing.assert_array_equal(mist[none], 1.0)


def index_scene(camera):
    """Two rectangles side by side at heights 0 and 0.5, two instances of two meshes: the left one's object pass
    index 3, material 7; the right one's 5 and 2 (its material is the scene's second)."""
    left = quad((-0.9, -0.6, 0.0), (0.9, 0, 0), (0, 1.2, 0))
    right = quad((0.0, -0.6, 0.5), (0.9, 0, 0), (0, 1.2, 0))
    from addon.core.scene import instance_table
    return SceneArrays(triangles=np.concatenate([left, right]), material_ids=np.array([0, 0, 1, 1], np.int32),
                       material_albedo=[[ALBEDO] * 3] * 2, material_emission=[[0, 0, 0]] * 2,
                       meshes=np.array([[0, 2], [2, 2]]), instances=instance_table([0, 1], np.stack([np.eye(4)] * 2)),
                       instance_pass_index=[3, 5], material_pass_index=[7, 2],
                       lights=light_table([point_light((0, 0, 3), (1, 1, 1))]), camera=camera)


def test_the_index_passes_are_sample_0_s_and_never_averaged(device):
    """Object Index and Material Index of two rectangles (orthographic from above, a wide filter, 16 samples):
    each pixel holds the indices of what its sample 0 hit, exactly (3 / 7 on the left, 5 / 2 on the right, 0 where
    sample 0 missed): never a mix at the edges, and the same as a 1-sample render's, as Cycles writes both
    (measured: integers only at object edges, identical at 1 and 64 samples)."""
    res = 16
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    names = ["Object Index", "Material Index", "Mist"]
    scene = index_scene(cam)
    scene.mist = (100.0, 1.0, 1.0)  # no mist before 100: the Mist pass is 1 - the share of samples that hit
    many = render_scene_passes(device, scene, names, res, samples=16, filter_width=1.5)
    one = render_scene_passes(device, scene, names, res, samples=1, filter_width=1.5)
    ob, ma = many["Object Index"][..., 0], many["Material Index"][..., 0]
    assert many["Object Index"].shape == (res, res, 1)
    np.testing.assert_array_equal(ob, one["Object Index"][..., 0])
    np.testing.assert_array_equal(ma, one["Material Index"][..., 0])
    assert set(np.unique(ob)) == {0.0, 3.0, 5.0} and set(np.unique(ma)) == {0.0, 2.0, 7.0}
    np.testing.assert_array_equal(ma[ob == 3], 7.0)
    np.testing.assert_array_equal(ma[ob == 5], 2.0)
    np.testing.assert_array_equal(ma[ob == 0], 0.0)
    col, row = np.meshgrid(np.arange(res), np.arange(res))
    x, y = (col + 0.5) / res * 2 - 1, 1 - (row + 0.5) / res * 2
    inside_y = np.abs(y) < 0.6 - 0.2
    np.testing.assert_array_equal(ob[inside_y & (x > -0.7) & (x < -0.2)], 3.0)  # well inside: constant
    np.testing.assert_array_equal(ob[inside_y & (x > 0.2) & (x < 0.7)], 5.0)
    np.testing.assert_array_equal(ob[(np.abs(x) > 0.9 + 0.2) | (np.abs(y) > 0.6 + 0.2)], 0.0)
    # where the filter mixes hits and misses the indices stay whole: sample 0's, 0 or the object's
    share = 1.0 - many["Mist"][..., 0]
    mixed = (share > 0) & (share < 1)
    assert mixed.sum() >= 2 * res, mixed.sum()
    assert set(np.unique(ob[mixed])) == {0.0, 3.0, 5.0}


def test_only_the_passes_asked_for_cost_memory(device, monkeypatch):
    """A render asked for Normal alone (RenderSettings.passes, as the session asks for the view layer's passes)
    holds the film buffers of Combined and Normal and the Normal's first-hit slot buffer, no others (16-byte /
    one-element stand-ins that the kernels leave alone, RenderParams.first_hit_passes): the film's and path
    slots' bytes drop by the other buffers' and the memory figure follows. Combined and Normal stay bit-identical
    to a render holding every buffer, and a pass whose buffer the film does not hold cannot be read."""
    from addon.core import Renderer, integrator
    from addon.core import kernel_interface as ki
    made = []

    class Recording(integrator.WaveBuffers):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(integrator, "WaveBuffers", Recording)
    cam = Camera(kind="PERSP", matrix_world=look_at((0.7, -3.0, 2.5), (0.2, 0.3, 0.0)), lens=55.0,
                 clip_start=0.1, clip_end=100)
    renderer = Renderer(uv_scene(cam, 0.25, ((-1.0, -0.8), (1.2, 1.5))), device)
    every = RenderSettings(width=RES, height=RES, samples=2, max_slots=64)
    normal_only = RenderSettings(width=RES, height=RES, samples=2, max_slots=64, passes=("Normal",))
    full = renderer.render(every)
    few = renderer.render(normal_only)
    assert [b.name for b in few.held] == ["combined", "normal"]
    assert few.nbytes == RES * RES * (16 + 16)
    assert full.nbytes == RES * RES * sum(b.bytes_per_pixel for b in P.FILM_BUFFERS)
    others = [b for b in P.FILM_BUFFERS if b.first_hit is not None and b.name != "normal"]
    # and the light passes' sums, the first bounce's two shares and the shadow rays' two splits (float4),
    # and the Ambient Occlusion pass's rays
    from addon.core import gpu_types as gt
    others_slot = sum(ki._VECTOR_BYTES[b.first_hit.ctype] for b in others) + (len(P.LIGHT_FILM_BUFFERS) + 4) * 16 \
        + gt.RAY.itemsize
    assert made[0].nbytes - made[1].nbytes == (64 - 1) * others_slot
    assert renderer.device_bytes(every) - renderer.device_bytes(normal_only) == \
        64 * others_slot + full.nbytes - few.nbytes
    np.testing.assert_array_equal(few.read_combined(), full.read_combined())
    np.testing.assert_array_equal(few.read("Normal"), full.read("Normal"))
    assert (few.read("Normal") != 0).any()
    with pytest.raises(ValueError, match="no 'uv' buffer"):
        few.read("UV")
    named = {b.name: b for b in P.FILM_BUFFERS}
    assert P.first_hit_mask(P.held_buffers(("UV", "Object Index", "Material Index"))) == \
        P.first_hit_bit(named["uv"]) | P.first_hit_bit(named["index"])


def test_the_view_layer_aov_list_picks_the_aov_passes():
    """Shader AOVs: the view layer's list, in order, its first MAX_AOVS valid entries (kernels/types.h MAX_AOVS,
    the same number) each the Color (RGBA) or Value (X) pass of its slot; invalid ones skipped, the rest named as
    left out; a render of a slot's pass holds that slot's film buffer only."""
    from addon.core import gpu_types as gt
    assert P.MAX_AOVS == gt.MAX_AOVS
    aov = lambda name, kind, valid=True: SimpleNamespace(name=name, type=kind, is_valid=valid)  # noqa: E731
    layer = SimpleNamespace(aovs=[aov("a", "COLOR"), aov("dup", "VALUE", False), aov("b", "VALUE"),
                                  aov("c", "COLOR"), aov("d", "VALUE"), aov("e", "VALUE")])
    kept, dropped = P.view_layer_aovs(layer)
    assert kept == [("a", "COLOR"), ("b", "VALUE"), ("c", "COLOR"), ("d", "VALUE")] and dropped == ["e"]
    picked = P.aov_passes(layer)
    assert [(name, p.name, p.chan_id) for name, p in picked] == [
        ("a", "AOV 0 Color", "RGBA"), ("b", "AOV 1 Value", "X"), ("c", "AOV 2 Color", "RGBA"),
        ("d", "AOV 3 Value", "X")]
    everything = view_layer(depth=16, **{p.name: True for p in P.PASSES})
    assert not any(p.aov is not None for p in P.enabled_passes(everything))  # no toggle turns one on
    assert [b.name for b in P.held_buffers(["AOV 1 Value"])] == ["combined", "aov_1"]
