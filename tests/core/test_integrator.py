"""The wavefront loop's bookkeeping: chunked slot arrays, stopping after a sample, data passes."""

import numpy as np

from addon.core import RenderSettings, Renderer, point_light, sun_light
from tests.core.test_physics import ALBEDO, RES, pixel_centres, plane_scene


def analytic_plane(pos, intensity):
    x, y = pixel_centres()
    r2 = (x - pos[0]) ** 2 + (y - pos[1]) ** 2 + pos[2] ** 2
    return ALBEDO / np.pi * (pos[2] / np.sqrt(r2) / r2)[..., None] * np.asarray(intensity)


def test_images_larger_than_the_slot_arrays_render_in_chunks(device):
    """97 slots for 48 x 48 pixels: 24 chunks, the last one partial. The point-light plane is deterministic, so
    the chunked image must match the analytic one as tightly as the unchunked render does."""
    pos, intensity = np.array([0.1, 0.2, 1.2]), (3.0, 3.0, 3.0)
    renderer = Renderer(plane_scene([point_light(pos, intensity)]), device)
    film = renderer.render(RenderSettings(width=RES, height=RES, samples=2, max_bounces=0, filter_width=1e-4,
                                          max_slots=97))
    np.testing.assert_allclose(film.read_combined()[..., :3], analytic_plane(pos, intensity), rtol=2e-4)


def test_on_sample_can_stop_the_render_and_keeps_what_was_rendered(device, monkeypatch):
    """One sample per wave here (test_sample_waves.py has the waves of several)."""
    monkeypatch.setenv("CLRT_WAVE_SLOTS", "1")
    pos, intensity = np.array([0.0, 0.0, 1.0]), (1.0, 1.0, 1.0)
    renderer = Renderer(plane_scene([point_light(pos, intensity)]), device)
    seen = []

    def on_sample(done, total, film):
        seen.append((done, total))
        return done < 3

    film = renderer.render(RenderSettings(width=RES, height=RES, samples=50, max_bounces=0, filter_width=1e-4),
                           on_sample)
    assert seen == [(1, 50), (2, 50), (3, 50)] and film.samples == 3
    np.testing.assert_allclose(film.read_combined()[..., :3], analytic_plane(pos, intensity), rtol=2e-4)


def test_should_stop_ends_a_sample_between_bounces_and_keeps_finished_chunks(device):
    """A stop asked for inside the third sample of a chunked render (97 slots, 24 chunks per sample) ends it after
    the current bounce: 2 whole samples, the chunks of the third that were complete count one sample more. The
    point-light plane is deterministic, so any miscount (e.g. dividing those pixels by 2) shows in the image."""
    pos, intensity = np.array([0.1, 0.2, 1.2]), (3.0, 3.0, 3.0)
    renderer = Renderer(plane_scene([point_light(pos, intensity)]), device)
    calls = []

    def should_stop():  # max_bounces 0: asked once per chunk (after the bounce that traces shadow rays)
        calls.append(1)
        return len(calls) >= 2 * 24 + 10 + 1

    film = renderer.render(RenderSettings(width=RES, height=RES, samples=5, max_bounces=0, filter_width=1e-4,
                                          max_slots=97), should_stop=should_stop)
    assert film.samples == 2 and film.partial_pixels == 10 * 97
    np.testing.assert_allclose(film.read_combined()[..., :3], analytic_plane(pos, intensity), rtol=2e-4)


def test_data_passes_describe_the_first_hit(device):
    """Orthographic camera 5 units above the plane z = 0: depth 5 everywhere, normal +z, albedo the
    material's; alpha 1 (opaque film)."""
    renderer = Renderer(plane_scene([point_light((0, 0, 1), (1, 1, 1))]), device)
    film = renderer.render(RenderSettings(width=16, height=16, samples=2, max_bounces=0))
    np.testing.assert_allclose(film.read_depth(), 5.0, rtol=1e-5)
    np.testing.assert_allclose(film.read_normal(), np.broadcast_to([0, 0, 1], (16, 16, 3)), atol=1e-6)
    np.testing.assert_allclose(film.read_albedo(), ALBEDO, rtol=1e-6)
    np.testing.assert_allclose(film.read_combined()[..., 3], 1.0)


def test_transparent_film_gives_coverage_alpha(device):
    """A plane filling only the left half of the view: alpha 1 there, 0 on the right, and no world light."""
    from addon.core import Camera, SceneArrays, look_at
    from addon.core.procedural import quad
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=4.0)
    scene = SceneArrays(triangles=quad((-3, -3, 0), (3, 0, 0), (0, 6, 0)), camera=cam,
                        world_color=np.ones(3, np.float32))
    img = Renderer(scene, device).render(RenderSettings(width=16, height=16, samples=4, filter_width=1e-4,
                                                        transparent_film=True)).read_combined()
    assert (img[:, :8, 3] == 1).all() and (img[:, 8:, 3] == 0).all()
    assert (img[:, 8:, :3] == 0).all()


def test_device_bytes_counts_every_buffer(device, monkeypatch):
    """The memory figure the engine shows equals the sum of the buffers the render allocates."""
    from addon.core.integrator import SLOT_BYTES
    renderer = Renderer(plane_scene([point_light((0, 0, 1), (1, 1, 1))]), device)
    settings = RenderSettings(width=20, height=10, samples=1, max_slots=64)
    film = renderer.render(settings)
    sod = renderer.on_device
    scene_bytes = sum(b.size for b in (sod.bvh.tlas, sod.bvh.instances, sod.bvh.nodes, sod.bvh.triangles,
                                       sod.bvh.motion, sod.shading, sod.corner_colors, sod.corner_attributes, sod.instance_attributes,
                                       sod.material_slots,
                                       sod.materials, sod.closures, sod.program, sod.object_shading,
                                       sod.textures, sod.texels, sod.lights, sod.emitters, sod.emitter_cdf,
                                       sod.light_tree, sod.world_cdf, sod.cryptomatte_instance,
                                       sod.cryptomatte_material, sod.volumes))
    assert renderer.device_bytes(settings) == scene_bytes + 64 * SLOT_BYTES + film.nbytes
    # ..., two validity flags, three work lists, the ray's time (motion blur), sampler, the first hit's albedo,
    # normal, depth, position, UV, pass indices and mist, and the light passes' three colours, ten sums, two
    # first-bounce shares and two shadow-ray splits (float4 each), the three Cryptomatte ids (float each), the
    # Ambient Occlusion value and ray (float4, Ray), the four Shader AOV slots and the eight Light Group sums (float4
    # each)
    assert SLOT_BYTES == 32 + 32 + 32 + 96 + 16 + 5 * 4 + 4 + 16 + 16 + 16 + 8 + 16 + 16 + 8 + 4 + 17 * 16 + 3 * 4 \
        + 16 + 32 + 4 * 16 + 8 * 16
    # With a sun beside the point light (both light groups), each slot holds a second shadow ray, its sample and
    # its two light-pass splits.
    renderer = Renderer(plane_scene([point_light((0, 0, 1), (1, 1, 1)), sun_light((0, 0, -1), (1, 1, 1))]),
                        device)
    film = renderer.render(settings)
    assert renderer.on_device.split_light_groups
    assert renderer.device_bytes(settings) == renderer.on_device.nbytes + 64 * (SLOT_BYTES + 32 + 16 + 32) + \
        film.nbytes
    # Waves of several samples (core/sample_waves.py) hold a slot per pixel and sample of the wave.
    monkeypatch.setenv("CLRT_WAVE_SLOTS", "800")
    settings = RenderSettings(width=20, height=10, samples=8)
    film = renderer.render(settings)
    assert renderer.device_bytes(settings) == renderer.on_device.nbytes + 800 * (SLOT_BYTES + 32 + 16 + 32) + \
        film.nbytes


def test_profiling_counts_the_rays_each_kind_traced(device):
    """A plane filling the left half of a 20 x 10 view, lit by a point light above it, one bounce: every pixel
    traces a camera ray, the 100 pixels on the plane one shadow ray and one bounce ray each (a bounce ray leaves
    the plane upwards and escapes: no further rays). 97 slots make three chunks, the last with 91 idle slots,
    which must not count. The counts come from the device's work lists (kernels/work_list.cl)."""
    from addon.core import Camera, SceneArrays, get_device, look_at
    from addon.core.procedural import quad
    from addon.core.lights import light_table
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=4.0)
    scene = SceneArrays(triangles=quad((-3, -3, 0), (3, 0, 0), (0, 6, 0)), camera=cam,
                        lights=light_table([point_light((-1.0, 0.0, 1.0), (1, 1, 1))]),
                        world_color=np.zeros(3, np.float32))
    renderer = Renderer(scene, get_device(device.info, profiling=True))
    samples = 3
    film = renderer.render(RenderSettings(width=20, height=10, samples=samples, max_bounces=1, filter_width=1e-4,
                                          max_slots=97))
    covered = film.read_albedo()[..., 0] > 0  # the pixels whose camera ray hit the plane
    assert covered.sum() == 100 and covered[:, :10].all()
    assert renderer.stats.rays == {"primary": 200 * samples, "shadow": 100 * samples, "diffuse": 100 * samples}
    assert all(renderer.stats.seconds[kind] > 0 for kind in ("primary", "shadow", "diffuse"))


def test_zero_samples_is_refused_not_a_black_frame(device):
    import pytest
    renderer = Renderer(plane_scene([point_light((0, 0, 1), (1, 1, 1))]), device)
    with pytest.raises(ValueError, match="samples must be at least 1"):
        renderer.render(RenderSettings(width=8, height=8, samples=0))
