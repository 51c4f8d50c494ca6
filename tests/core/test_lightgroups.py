"""Light Groups (core/lightgroups.py, core/passes.py lightgroup_*): each group's pass is its lights' share of
Combined, whatever the bounce, and light of no group is in none; a point light's group over a plane against the
closed form. Against Cycles: tests/blender/test_lightgroups.py."""

import numpy as np

from addon.core import Camera, Renderer, RenderSettings, SceneArrays, look_at
from addon.core import gpu_types as gt
from addon.core import lights as L
from addon.core import passes as P
from addon.core.lightgroups import NO_GROUP, instance_flag, light_in_group
from addon.core.procedural import quad
from scripts.determinism import materials_scene

SETTINGS = dict(width=24, height=16, samples=2, seed=3, max_bounces=3)


def grouped(light_groups, instance_group, world_group):
    """determinism.py's materials scene (every analytic light, an emissive quad, a textured world) with its
    lights, its one instance (the emissive quad's) and its world in these Light Group slots (NO_GROUP: none)."""
    scene = materials_scene().normalized()
    scene.lights = np.concatenate([light_in_group(rec, g)[None] for rec, g in zip(scene.lights, light_groups)])
    scene.instances["visibility"] |= instance_flag(instance_group)
    scene.world_lightgroup = world_group
    return scene


def group_sums(film):
    return np.array([film.sums(f"lightgroup_{k}")[..., :3] for k in range(P.MAX_LIGHTGROUPS)], np.float64)


def test_the_header_agrees():
    assert gt.MAX_LIGHTGROUPS == P.MAX_LIGHTGROUPS


def test_groups_and_the_ungrouped_rest_add_up_to_combined(device):
    """Two renders of the same paths (groups change no random number and no arithmetic of Combined): the first
    with the point and spot lights in groups 0 and 1, the rest in none; the second with the sun, area light,
    emissive quad and world in groups 2, 3, 4 and 5, the point and spot in none. Per pixel in float64, the first's
    groups 0-1 plus the second's 2-5 (the first's ungrouped rest) equal Combined's rgb sums, the same in both
    renders, within float32 rounding of the sums (measured worst 2.4e-7 of the pixel's largest part; 2e-6
    allowed); every group has light, and a slot no emitter names stays 0 exactly."""
    first = Renderer(grouped([0, 1, NO_GROUP, NO_GROUP], NO_GROUP, NO_GROUP), device).render(
        RenderSettings(**SETTINGS))
    second = Renderer(grouped([NO_GROUP, NO_GROUP, 2, 3], 4, 5), device).render(RenderSettings(**SETTINGS))
    combined = first.sums("combined")[..., :3].astype(np.float64)
    np.testing.assert_array_equal(combined, second.sums("combined")[..., :3])
    a, b = group_sums(first), group_sums(second)
    parts = np.concatenate([a[:2], b[2:6]])
    for k, part in enumerate(parts):
        assert np.abs(part).max() > 1e-3 * np.abs(combined).max(), k
    np.testing.assert_array_equal(a[2:], 0.0)
    np.testing.assert_array_equal(b[:2], 0.0)
    np.testing.assert_array_equal(b[6:], 0.0)
    error = np.abs(parts.sum(axis=0) - combined) / (np.abs(parts).max(axis=0) + 1e-30)
    print(f"worst relative error {error.max():.3g}")
    assert error.max() < 2e-6, error.max()


def test_a_point_light_group_over_a_plane(device):
    """A diffuse plane (albedo a) seen from above by an orthographic camera, a point light (intensity I, W/sr) in
    group 0, a constant world in no group (left to the bounces: the light sample always picks the light). Group 0
    at a pixel over the plane point x is the closed form a / pi x I cos(theta) / d^2 (the light sample of a delta
    light is exact; nothing else reflects), Group 1 (no emitter) is 0, and Combined minus group 0 is the world's
    a x world (exact for a constant world). Measured: within 4.2e-7 relative (pixel centres: filter width 1e-4);
    1e-4 allowed."""
    albedo, world = np.array([0.7, 0.5, 0.3]), np.array([0.05, 0.1, 0.2])
    lights = [((0.3, -0.2, 1.5), (20.0, 16.0, 12.0))]
    tris = quad((-50, -50, 0), (100, 0, 0), (0, 100, 0))
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    records = L.light_table([light_in_group(L.point_light(p, i), k) for k, (p, i) in enumerate(lights)])
    scene = SceneArrays(triangles=tris, material_albedo=[albedo], material_emission=[[0, 0, 0]], camera=cam,
                        lights=records, world_color=np.asarray(world, np.float32))
    res = 16
    film = Renderer(scene, device).render(RenderSettings(width=res, height=res, samples=16, filter_width=1e-4,
                                                         max_bounces=2, passes=["Combined", "Light Group 0",
                                                                                "Light Group 1"]))
    centres = (np.arange(res) + 0.5) / res * 2.0 - 1.0
    x, y = np.meshgrid(centres, -centres)  # row 0 at the top: +y
    point = np.stack([x, y, np.zeros_like(x)], -1)
    groups = []
    for k, (p, intensity) in enumerate(lights):
        to = np.asarray(p) - point
        d2 = (to ** 2).sum(-1)
        cos = to[..., 2] / np.sqrt(d2)
        expect = albedo / np.pi * np.asarray(intensity) * (cos / d2)[..., None]
        got = film.read(f"Light Group {k}").astype(np.float64)
        print(f"group {k}: worst relative error {np.abs(got / expect - 1).max():.3g}")
        np.testing.assert_allclose(got, expect, rtol=1e-4)
        groups.append(got)
    np.testing.assert_array_equal(film.read("Light Group 1"), 0.0)
    rest = film.read_combined()[..., :3] - groups[0]
    np.testing.assert_allclose(rest, np.broadcast_to(albedo * world, rest.shape), rtol=1e-4, atol=1e-6)


def test_the_view_layer_list_picks_the_group_passes():
    """The first MAX_LIGHTGROUPS named groups, in the list's order, become "Combined_<name>" passes of slots 0, 1,
    ...; the rest are reported (export), a name no group has puts its owner in none; only the held slots' sums
    are allocated, and no toggle turns a group pass on."""
    from types import SimpleNamespace
    names = [f"g{k}" for k in range(P.MAX_LIGHTGROUPS + 2)]
    layer = SimpleNamespace(lightgroups=[SimpleNamespace(name=n) for n in names[:3] + [""] + names[3:]])
    kept, dropped = P.view_layer_lightgroups(layer)
    assert kept == names[:P.MAX_LIGHTGROUPS] and dropped == names[P.MAX_LIGHTGROUPS:]
    assert [(name, p.name) for name, p in P.lightgroup_passes(layer)] == \
        [(f"Combined_g{k}", f"Light Group {k}") for k in range(P.MAX_LIGHTGROUPS)]
    assert P.lightgroup_slots(layer).get("g9", NO_GROUP) == NO_GROUP
    assert [b.name for b in P.held_buffers(["Light Group 2"])] == ["combined", "lightgroup_2"]
    assert not any(P.is_enabled(p, SimpleNamespace()) for p in P.PASSES if p.lightgroup is not None)
