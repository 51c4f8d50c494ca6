"""The viewport session (core/viewport.py) with fake update records, on the real OpenCL device.

The truth for every image is an ordinary render: once the viewport has accumulated its samples, its image must be
bit for bit the one Renderer.render gives for the same scene, view and settings (same device, same seed), after
any sequence of edits. What an edit cost is counted independently of the session's own bookkeeping: BVH builds
through the module's build_bvh, kernel compiles through the device's compile counter, and device memory through a
device proxy that keeps every buffer the session allocates.
"""

import dataclasses
import gc
import os
import shutil
import sys
import threading

import numpy as np
import pytest

from addon.core import Camera, DeviceError, Renderer, RenderSettings, look_at
from addon.core import viewport as vp
from addon.core.procedural import cornell_box
from addon.core.viewport import GEOMETRY, NONE, SHADING, VIEW, UpdateRecord

W, H = 48, 36  # region pixels: small, so that PoCL renders a level in milliseconds
SAMPLES = 3
TIMEOUT = 120.0


def settings(samples=SAMPLES, seed=5, pixel_size=1, start_resolution=8):
    return vp.ViewportSettings(RenderSettings(samples=samples, seed=seed, max_bounces=2), pixel_size,
                               start_resolution)


def reference(scene, camera, width, height, base, device):
    """What a plain render of this scene through this camera gives: the viewport's truth."""
    scene = dataclasses.replace(scene, camera=camera)
    opts = dataclasses.replace(base.render, width=width, height=height)
    return Renderer(scene, device).render(opts).read_combined()


def finished(session, generation):
    image = session.latest_image()
    return image is not None and image.generation >= generation and image.done


def wait_done(session, generation):
    assert session.wait_for(lambda s: finished(s, generation) or s.error, TIMEOUT), session.status()
    assert session.error is None, session.error
    return session.latest_image()


class CountingBuilds:
    """Counts mesh BVH builds (the BLAS cache's calls of build_bvh)."""

    def __init__(self, monkeypatch):
        from addon.core import blas_cache
        self.count = 0
        real = blas_cache.build_bvh

        def counted(*args, **kwargs):
            self.count += 1
            return real(*args, **kwargs)

        monkeypatch.setattr(blas_cache, "build_bvh", counted)


# --- what each update triggers -----------------------------------------------------------------------------------

@pytest.mark.parametrize("record, action", [
    (UpdateRecord("OBJECT", "Cube", "MESH", transform=True), GEOMETRY),
    (UpdateRecord("OBJECT", "Cube", "MESH", geometry=True), GEOMETRY),
    (UpdateRecord("MESH", "Cube", geometry=True), GEOMETRY),
    (UpdateRecord("OBJECT", "Cube", "MESH", shading=True), SHADING),
    (UpdateRecord("OBJECT", "Cube", "MESH"), NONE),  # a selection change
    (UpdateRecord("MATERIAL", "Red", shading=True), SHADING),
    (UpdateRecord("NODETREE", "Shader Nodetree", shading=True), SHADING),
    (UpdateRecord("WORLD", "World", shading=True), SHADING),
    (UpdateRecord("LIGHT", "Light", shading=True), SHADING),
    (UpdateRecord("OBJECT", "Light", "LIGHT", transform=True), SHADING),  # lights are not in the BVH
    (UpdateRecord("IMAGE", "tex.png", shading=True), SHADING),
    (UpdateRecord("OBJECT", "Camera", "CAMERA", transform=True), VIEW),
    (UpdateRecord("CAMERA", "Camera"), VIEW),
    (UpdateRecord("SCENE", "Scene"), NONE),  # its settings are compared on their own
    (UpdateRecord("COLLECTION", "Collection"), GEOMETRY),
    (UpdateRecord("SOMETHING_NEW", "x"), GEOMETRY),  # unknown: rebuild, to be safe
])
def test_each_update_record_triggers(record, action):
    assert vp.update_action(record) == action


def test_a_batch_needs_its_most_expensive_update():
    material = UpdateRecord("MATERIAL", "Red", shading=True)
    moved = UpdateRecord("OBJECT", "Cube", "MESH", transform=True)
    camera = UpdateRecord("OBJECT", "Camera", "CAMERA", transform=True)
    assert vp.plan_updates([]) == NONE
    assert vp.plan_updates([UpdateRecord("SCENE"), camera]) == VIEW
    assert vp.plan_updates([UpdateRecord("SCENE"), camera, material]) == SHADING
    assert vp.plan_updates([material, moved, camera]) == GEOMETRY


# --- the view's camera --------------------------------------------------------------------------------------------

def gl_frustum(left, right, bottom, top, near, far):
    """glFrustum's matrix (what Blender's perspective_m4 builds for RegionView3D.window_matrix)."""
    return np.array([[2 * near / (right - left), 0, (right + left) / (right - left), 0],
                     [0, 2 * near / (top - bottom), (top + bottom) / (top - bottom), 0],
                     [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
                     [0, 0, -1, 0]])


def gl_ortho(left, right, bottom, top, near, far):
    return np.array([[2 / (right - left), 0, 0, -(right + left) / (right - left)],
                     [0, 2 / (top - bottom), 0, -(top + bottom) / (top - bottom)],
                     [0, 0, -2 / (far - near), -(far + near) / (far - near)],
                     [0, 0, 0, 1]])


def kernel_rays(camera, width, height):
    """Origins and directions of pixel-centre rays, as kernels/camera.cl builds them from the device record, and
    their clip distances along the ray."""
    rec = camera.to_device(width, height)
    px, py = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    x, y = 2 * px / width - 1, 1 - 2 * py / height
    on_plane = rec["shift"][:3] + x[..., None] * rec["right"][:3] + y[..., None] * rec["up"][:3]
    forward = rec["forward"][:3].astype(np.float64)
    if camera.kind == "ORTHO":
        origins = rec["position"][:3] + on_plane
        dirs = np.broadcast_to(forward, origins.shape)
        tmin = np.full(x.shape, rec["forward"][3])
    else:
        origins = np.broadcast_to(rec["position"][:3], on_plane.shape)
        dirs = forward + on_plane
        dirs = dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
        tmin = rec["forward"][3] / (dirs @ forward)
    return origins.astype(np.float64), dirs.astype(np.float64), tmin, (x, y)


def ndc(projection, view, points):
    p = np.concatenate([points, np.ones(points.shape[:-1] + (1,))], axis=-1) @ (projection @ view).T
    return p[..., :3] / p[..., 3:4]


@pytest.mark.parametrize("kind", ["PERSP", "ORTHO"])
def test_camera_from_view_sees_what_the_matrices_project(kind):
    width, height = 40, 30
    view = np.linalg.inv(look_at((1.0, -4.0, 2.0), (0.2, 0.5, 0.7)))
    # An off-centre window (a camera view's zoom and offset, or lens shift) with the region's 4:3 aspect.
    if kind == "PERSP":
        half_w = 0.3
        projection = gl_frustum(-half_w + 0.05, half_w + 0.05, -0.75 * half_w - 0.02, 0.75 * half_w - 0.02, 0.1, 50.0)
    else:  # Blender's orthographic views clip from a negative near distance
        projection = gl_ortho(-2.2, 1.8, -1.6, 1.4, -25.0, 25.0)
    camera = vp.camera_from_view(view, projection)
    assert camera.kind == kind
    origins, dirs, tmin, (x, y) = kernel_rays(camera, width, height)
    for t in (0.0, 1.0, 7.5):
        seen = ndc(projection, view, origins + dirs * (tmin[..., None] + t))
        np.testing.assert_allclose(seen[..., 0], x, atol=1e-5)
        np.testing.assert_allclose(seen[..., 1], y, atol=1e-5)
    start = ndc(projection, view, origins + dirs * tmin[..., None])
    np.testing.assert_allclose(start[..., 2], -1.0, atol=1e-4)  # rays start on the near clip plane


def test_refinement_starts_coarse_and_ends_at_the_pixel_size():
    assert vp.refinement_divisors(640, 480, 1, 64) == [16, 8, 4, 2, 1]  # 40x30 is the first at most 64^2 pixels
    assert vp.refinement_divisors(640, 480, 2, 64) == [16, 8, 4, 2]
    assert vp.refinement_divisors(640, 480, 1, 0) == [1]
    assert vp.refinement_divisors(30, 20, 1, 64) == [1]
    assert vp.level_size(641, 481, 16) == (41, 31)


# --- the session ---------------------------------------------------------------------------------------------------

def test_progressive_refinement_ends_in_the_image_of_a_plain_render(device, monkeypatch):
    builds = CountingBuilds(monkeypatch)
    scene = cornell_box()
    base = settings(start_resolution=8)
    seen = []
    session = vp.ViewportSession(device, base, on_image=lambda: seen.append(session._image))
    try:
        session.update(GEOMETRY, scene)
        generation = session.set_view(vp.View(scene.camera, W, H))
        image = wait_done(session, generation)
    finally:
        assert session.stop()
    expected_divisors = vp.refinement_divisors(W, H, 1, 8)
    assert expected_divisors == [8, 4, 2, 1]  # 6x5 is the first level of at most 8^2 pixels
    levels = [(im.divisor, im.pixels.shape[:2], im.samples) for im in seen if im.generation == generation]
    assert levels == [(8, (5, 6), 1), (4, (9, 12), 1), (2, (18, 24), 1)] + \
        [(1, (H, W), s) for s in range(1, SAMPLES + 1)]
    assert builds.count == 1
    np.testing.assert_array_equal(image.pixels, reference(scene, scene.camera, W, H, base, device))


def test_edits_trigger_only_what_they_need_and_each_image_is_right(device, monkeypatch):
    builds = CountingBuilds(monkeypatch)
    scene = cornell_box()
    base = settings()
    session = vp.ViewportSession(device, base)
    try:
        session.update(GEOMETRY, scene)
        view = vp.View(scene.camera, W, H)
        wait_done(session, session.set_view(view))
        assert builds.count == 1
        compiles = device.compile_count

        # A view change: nothing exported, nothing uploaded, nothing built.
        moved_camera = dataclasses.replace(scene.camera, matrix_world=look_at((0.6, -3.4, 1.3), (0, 0, 0.9)))
        uploads = session.stats["shading_uploads"]
        image = wait_done(session, session.set_view(vp.View(moved_camera, W, H)))
        assert (builds.count, session.stats["shading_uploads"], device.compile_count) == (1, uploads, compiles)
        np.testing.assert_array_equal(image.pixels, reference(scene, moved_camera, W, H, base, device))

        # A material edit: new shading buffers only.
        edited = dataclasses.replace(scene, material_albedo=scene.material_albedo * np.array([[1, 1, 1], [0.2, 1, 3],
                                                                                             [1, 1, 1], [1, 1, 1]],
                                                                                            np.float32))
        edited.material_albedo[1] = np.minimum(edited.material_albedo[1], 0.9)
        image = wait_done(session, session.update(SHADING, edited))
        assert (builds.count, session.stats["shading_uploads"], device.compile_count) == (1, uploads + 1, compiles)
        np.testing.assert_array_equal(image.pixels, reference(edited, moved_camera, W, H, base, device))

        # A light edit is shading as well.
        lights = edited.lights.copy()
        lights["color"][:, :3] *= 0.5  # half the area light's radiance
        relit = dataclasses.replace(edited, lights=lights)
        image = wait_done(session, session.update(vp.plan_updates([UpdateRecord("LIGHT", "Area", shading=True)]),
                                                  relit))
        assert (builds.count, device.compile_count) == (1, compiles)
        np.testing.assert_array_equal(image.pixels, reference(relit, moved_camera, W, H, base, device))

        # Faces given another material: shading again (the per-triangle records change, the BVH does not).
        ids = relit.material_ids.copy()
        ids[4:6] = 1  # the back wall turns red
        reassigned = dataclasses.replace(relit, material_ids=ids)
        image = wait_done(session, session.update(SHADING, reassigned))
        assert (builds.count, device.compile_count) == (1, compiles)
        np.testing.assert_array_equal(image.pixels, reference(reassigned, moved_camera, W, H, base, device))
        relit = reassigned

        # An object moved: the BVH is rebuilt.
        tris = relit.triangles.copy()
        sphere = slice(10, 10 + (tris.shape[0] - 12 - 10) // 2)  # the first sphere, after the box's 10 triangles
        tris[sphere] += np.array([0.2, -0.3, 0.1], np.float32)
        moved = dataclasses.replace(relit, triangles=tris)
        image = wait_done(session, session.update(GEOMETRY, moved))
        assert builds.count == 2
        np.testing.assert_array_equal(image.pixels, reference(moved, moved_camera, W, H, base, device))
        assert not np.array_equal(image.pixels, reference(relit, moved_camera, W, H, base, device))

        # Mistaken for a shading edit although the triangles changed: the session rebuilds rather than lie.
        back = dataclasses.replace(moved, triangles=relit.triangles)
        image = wait_done(session, session.update(SHADING, back))
        assert builds.count == 3 and session.stats["geometry_fallbacks"] == 1
        np.testing.assert_array_equal(image.pixels, reference(relit, moved_camera, W, H, base, device))
    finally:
        assert session.stop()


def test_an_instance_moved_rebuilds_only_the_top_level(device, monkeypatch):
    """Two instances of one mesh; moving one (a new matrix, the same mesh) builds no mesh BVH, only the top
    level, and the image is the plain render of the moved scene."""
    from addon.core.scene import instance_table
    builds = CountingBuilds(monkeypatch)
    box = cornell_box()
    n = box.triangle_count
    scene = dataclasses.replace(box, meshes=np.array([[0, n]]), instances=instance_table([0], [np.eye(4)]))
    base = settings()
    session = vp.ViewportSession(device, base)
    try:
        session.update(GEOMETRY, scene)
        wait_done(session, session.set_view(vp.View(scene.camera, W, H)))
        assert builds.count == 1 and session.stats["tlas_builds"] == 1
        shifted = np.eye(4)
        shifted[:3, 3] = (0.1, 0.0, 0.05)
        moved = dataclasses.replace(scene, instances=instance_table([0], [shifted]))
        image = wait_done(session, session.update(GEOMETRY, moved))
        assert builds.count == 1 and session.stats["tlas_builds"] == 2
        np.testing.assert_array_equal(image.pixels, reference(moved, scene.camera, W, H, base, device))
        assert not np.array_equal(image.pixels, reference(scene, scene.camera, W, H, base, device))
    finally:
        assert session.stop()


def test_a_change_restarts_accumulation_from_the_coarsest_level(device):
    scene = cornell_box()
    many = settings(samples=100000, start_resolution=8)  # never finishes on its own
    session = vp.ViewportSession(device, many)
    try:
        session.update(GEOMETRY, scene)
        first = session.set_view(vp.View(scene.camera, W, H))
        assert session.wait_for(lambda s: (s._image is not None and s._image.generation == first
                                           and s._image.samples >= 3 and s._image.final_level), TIMEOUT)
        seen = []
        session._on_image = lambda: seen.append(session._image)
        other = dataclasses.replace(scene.camera, lens=50.0)
        second = session.set_view(vp.View(other, W, H))
        assert session.wait_for(lambda s: any(im.generation == second and im.final_level for im in seen), TIMEOUT)
        fresh = [im for im in seen if im.generation == second]
        assert fresh[0].divisor == 8 and fresh[0].samples == 1  # back to the coarsest level, one sample
        final = [im for im in fresh if im.final_level]
        assert final[0].samples == 1  # accumulation started over
        # The same view again changes nothing.
        assert session.set_view(vp.View(dataclasses.replace(other), W, H)) == second
    finally:
        assert session.stop()


def test_settings_change_restarts_and_pixel_size_sets_the_final_resolution(device):
    scene = cornell_box()
    session = vp.ViewportSession(device, settings())
    try:
        session.update(GEOMETRY, scene)
        wait_done(session, session.set_view(vp.View(scene.camera, W, H)))
        assert session.set_settings(settings()) == session.generation  # equal settings: no restart
        coarse = settings(pixel_size=2)
        image = wait_done(session, session.set_settings(coarse))
        assert image.divisor == 2 and image.pixels.shape[:2] == (H // 2, W // 2)
        np.testing.assert_array_equal(image.pixels, reference(scene, scene.camera, W // 2, H // 2, coarse, device))
    finally:
        assert session.stop()


@pytest.mark.parametrize("width, height", [(527, 397), (641, 479), (1001, 13)])
def test_levels_of_a_whole_region_are_whole_whatever_its_size(device, width, height):
    """Odd region sizes do not divide by the level's divisor; the level must still be rendered whole."""
    scene = cornell_box()
    session = vp.ViewportSession(device, settings(samples=1, start_resolution=64))
    try:
        session.update(GEOMETRY, scene)
        image = wait_done(session, session.set_view(vp.View(scene.camera, width, height)))
    finally:
        assert session.stop()
    assert image.placement == (0.0, 0.0, 1.0, 1.0) and image.pixels.shape[:2] == (height, width)


def test_a_render_region_renders_and_places_only_that_window(device):
    scene = cornell_box()
    base = settings()
    window = (10, 6, 37, 29)  # region pixels, top-left origin
    seen = []
    session = vp.ViewportSession(device, base, on_image=lambda: seen.append(session._image))
    try:
        session.update(GEOMETRY, scene)
        generation = session.set_view(vp.View(scene.camera, W, H, window))
        image = wait_done(session, generation)
        # The same window again, and a window covering everything, are no new views.
        assert session.set_view(vp.View(scene.camera, W, H, window)) == generation
        assert vp.View(scene.camera, W, H, (0, 0, W, H)).same_as(vp.View(scene.camera, W, H))
    finally:
        assert session.stop()
    assert image.pixels.shape[:2] == (window[3] - window[1], window[2] - window[0])
    np.testing.assert_allclose(image.placement, (10 / W, 6 / H, 37 / W, 29 / H))
    truth = Renderer(scene, device).render(dataclasses.replace(base.render, width=W, height=H, region=window))
    np.testing.assert_array_equal(image.pixels, truth.read_combined())
    for im in seen:  # every coarse level covers at least the window
        left, top, right, bottom = im.placement
        assert left * W <= window[0] and top * H <= window[1] and right * W >= window[2] and bottom * H >= window[3]


class TrackingDevice:
    """The real device, keeping every buffer allocated through it so a test can see which are still referenced."""

    def __init__(self, device):
        self._device = device
        self.buffers = []

    def __getattr__(self, name):
        return getattr(self._device, name)

    def upload(self, *args, **kwargs):
        self.buffers.append(self._device.upload(*args, **kwargs))
        return self.buffers[-1]

    def empty(self, *args, **kwargs):
        self.buffers.append(self._device.empty(*args, **kwargs))
        return self.buffers[-1]

    def live(self):
        """The buffers something besides this list still refers to, and their bytes."""
        gc.collect()
        # sys.getrefcount sees this list's reference, the loop variable and its own argument.
        live = [b for b in self.buffers if sys.getrefcount(b) > 3]
        return len(live), sum(b.size for b in live)

    def forget(self):
        self.buffers.clear()


def viewport_threads():
    return [t for t in threading.enumerate() if t.name.startswith("clrt-viewport")]


def test_twenty_start_stop_cycles_leave_no_thread_and_no_device_memory(device):
    scene = cornell_box()
    tracking = TrackingDevice(device)
    lent = []
    allocated = []
    for cycle in range(20):
        session = vp.ViewportSession(tracking, settings(samples=100000), give_back=lent.append)
        session.update(GEOMETRY, scene)
        session.set_view(vp.View(scene.camera, W, H))
        # Stop at different moments: before the BVH, while sampling coarse levels, while accumulating.
        if cycle % 3:
            assert session.wait_for(lambda s: s._image is not None and s._image.samples >= cycle % 3, TIMEOUT)
        assert session.stop(), f"cycle {cycle}: the thread did not end"
        assert not session.running and not viewport_threads()
        count, nbytes = tracking.live()
        assert (count, nbytes) == (0, 0), f"cycle {cycle}: {count} buffers ({nbytes} bytes) still referenced"
        allocated.append(len(tracking.buffers))
        tracking.forget()
    # Handed back by every session that had opened it (those stopped before their first job never did).
    assert all(d is tracking for d in lent) and 13 <= len(lent) <= 20
    assert max(allocated) > 0  # the buffers were allocated through the proxy: the check saw them


def test_no_device_is_a_message_not_a_crash():
    def no_device():
        raise DeviceError("No OpenCL device matches 'nope'. Available: ...")

    scene = cornell_box()
    session = vp.ViewportSession(no_device, settings())
    try:
        session.update(GEOMETRY, scene)
        session.set_view(vp.View(scene.camera, W, H))
        assert session.wait_for(lambda s: s.error is not None, TIMEOUT)
        assert session.status().startswith("CLRT error: No OpenCL device matches 'nope'")
        assert session.running  # waiting for the next update, which tries again
    finally:
        assert session.stop()


def test_kernel_build_failure_is_a_message_and_the_fix_renders(tmp_path, monkeypatch, device):
    from addon.core.device import KERNEL_DIR, KERNEL_DIR_ENV, Device
    broken = tmp_path / "kernels"
    shutil.copytree(KERNEL_DIR, broken)
    with open(broken / "clrt.cl", "a") as f:
        f.write("\nthis is not OpenCL;\n")
    monkeypatch.setenv(KERNEL_DIR_ENV, str(broken))
    own = Device(device.info)  # a fresh context: nothing memoised
    scene = cornell_box()
    session = vp.ViewportSession(own, settings())
    try:
        session.update(GEOMETRY, scene)
        session.set_view(vp.View(scene.camera, W, H))
        assert session.wait_for(lambda s: s.error is not None, TIMEOUT)
        assert "OpenCL kernel build failed" in session.status()
        monkeypatch.delenv(KERNEL_DIR_ENV)
        image = wait_done(session, session.update(GEOMETRY, scene))
        np.testing.assert_array_equal(image.pixels, reference(scene, scene.camera, W, H, settings(), own))
    finally:
        assert session.stop()


def test_the_pool_lends_a_device_to_one_session_at_a_time(device):
    pool = vp.DevicePool()
    spec = device.info.key
    a, b = pool.borrow(spec), pool.borrow(spec)
    assert a is not b and a is not device  # own contexts: no kernel objects shared with renders or each other
    pool.give_back(a)
    assert pool.borrow(spec) is a


def test_a_cold_kernel_build_shows_its_seconds_counting_in_the_viewport(tmp_path, monkeypatch, device):
    """The viewport's first view of a scene's features on a device compiles the kernels: its status text counts the
    compile's seconds (a real compile on a fresh context and an empty kernel cache, held until the text has shown
    1 s: a gate, not a clock), then the view renders."""
    from addon.core.device import Device
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path))
    own = Device(device.info)  # a fresh context: nothing memoised
    counted = threading.Event()
    compile_ = own._compile
    monkeypatch.setattr(own, "_compile", lambda *args: (counted.wait(TIMEOUT), compile_(*args))[1])
    scene = cornell_box()
    session = vp.ViewportSession(own, settings())
    try:
        generation = session.update(GEOMETRY, scene)
        session.set_view(vp.View(scene.camera, W, H))
        shown = []
        assert session.wait_for(lambda s: shown.append(s.status()) or shown[-1].endswith(": 1 s"), TIMEOUT), shown
        counted.set()
        assert f"Compiling kernels for {own.name}: 0 s" in shown
        wait_done(session, generation)
    finally:
        counted.set()
        assert session.stop()
