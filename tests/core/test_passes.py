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
    declared = re.findall(r"__global\s+float(\d)\s*\*\s*(film\w*)", block)
    expected = [(str(b.floats), "film" if b.name == "combined" else f"film_{b.name}") for b in P.FILM_BUFFERS]
    assert declared == expected
    assert [p.name for p in ki.kernel_params("accumulate_samples") if p.group == "film"] == [n for _, n in expected]


def test_the_film_allocates_the_registry_buffers_and_nothing_else(device):
    film = Film(device, 5, 3)
    on_device = {name: value for name, value in vars(film).items() if isinstance(value, device.cl.Buffer)}
    assert {name: buf.size for name, buf in on_device.items()} == \
        {b.name: 15 * b.bytes_per_pixel for b in P.FILM_BUFFERS}
    assert film.nbytes == sum(buf.size for buf in on_device.values())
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
    with pytest.raises(ValueError, match="no pass 'Mist'"):
        render_passes(device, ["Normal", "Mist"])


def view_layer(**on):
    """A stand-in for bpy's ViewLayer: Blender's toggles as attributes, CLRT's own under .clrt."""
    layer = SimpleNamespace(clrt=SimpleNamespace())
    for p in P.PASSES:
        if p.toggle is not None:
            owner, attribute = P.toggle_owner(layer, p.toggle)
            setattr(owner, attribute, on.get(p.name, False))
    return layer


def test_the_view_layer_toggles_pick_the_passes():
    assert [p.name for p in P.enabled_passes(view_layer())] == ["Combined"]
    assert [p.name for p in P.enabled_passes(view_layer(**{"Denoising Albedo": True, "Depth": True}))] == \
        ["Combined", "Depth", "Denoising Albedo"]
    everything = view_layer(**{p.name: True for p in P.PASSES})
    assert P.enabled_passes(everything) == list(P.PASSES)
    assert P.own_toggles() == {"use_pass_albedo": P.by_name("Denoising Albedo")}
    assert P.toggle_owner(everything, "clrt.use_pass_albedo") == (everything.clrt, "use_pass_albedo")
