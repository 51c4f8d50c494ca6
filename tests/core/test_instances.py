"""Two-level BVH (instances): traversal against a float64 brute force over the flattened world-space triangles,
the flat scene as one identity instance, visibility, and emissive instances as lights (NEE probabilities and an
analytic irradiance)."""

import numpy as np
import pytest

from addon.core import SceneArrays, Tracer, build_bvh, render
from addon.core import gpu_types as gt
from addon.core.integrator import SceneOnDevice
from addon.core.light_sampling import build_light_sampling
from addon.core.procedural import quad
from addon.core.scene import SceneError, instance_table
from addon.core.scene_bvh import build_scene_bvh
from tests.core.test_physics import ALBEDO, HALF, RES, pixel_centres, plane_scene
from tests.core.test_traversal import check_closest, check_occlusion, random_rays, random_soup


def rotation(rng):
    q = rng.normal(size=4)
    a, b, c, d = q / np.linalg.norm(q)
    return np.array([[a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
                     [2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b)],
                     [2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d]])


def random_matrices(rng, count, spread=8.0):
    """Rotations x non-uniform scales (each axis 0.4..2.5, a third of them mirrored on one axis) + translations;
    one in five without rotation, so that axis-aligned instances appear too."""
    out = np.zeros((count, 4, 4))
    for i in range(count):
        scale = rng.uniform(0.4, 2.5, 3)
        if i % 3 == 0:
            scale[rng.integers(3)] *= -1
        r = np.eye(3) if i % 5 == 0 else rotation(rng)
        out[i, :3, :3] = r @ np.diag(scale)
        out[i, :3, 3] = rng.uniform(-spread, spread, 3)
        out[i, 3, 3] = 1
    return out


def instanced_scene(rng, mesh_sizes=(150, 300, 1), instances=40):
    """Meshes (object-space soups near the origin) and random instances of them."""
    meshes = [random_soup(rng, n, size=0.3, spread=1.5) for n in mesh_sizes]
    firsts = np.cumsum([0] + [len(m) for m in meshes])[:-1]
    matrices = random_matrices(rng, instances)
    which = rng.integers(0, len(meshes), instances)
    scene = SceneArrays(triangles=np.concatenate(meshes), meshes=np.stack([firsts, mesh_sizes], 1),
                        instances=instance_table(which, matrices))
    return scene.normalized()


def flattened(scene):
    """float64 world-space triangles of every instance, and each one's (instance, original triangle)."""
    parts, owner = [], []
    for i, row in enumerate(scene.instances):
        first, count = scene.meshes[row["mesh"]]
        t = scene.triangles[first:first + count].astype(np.float64)
        m = row["matrix"]
        parts.append(t @ m[:3, :3].T + m[:3, 3])
        owner.append(np.stack([np.full(count, i), np.arange(first, first + count)], 1))
    return np.concatenate(parts), np.concatenate(owner)


class FlatIndexTracer:
    """A Tracer over a SceneBVH whose closest() reports hits as indices into flattened()'s triangle list, so the
    one-level brute-force checks of test_traversal apply unchanged."""

    def __init__(self, tracer, scene, owner):
        self.tracer = tracer
        self.index = {(int(i), int(p)): k for k, (i, p) in enumerate(owner)}

    def closest(self, o, d, tmin=0.0, tmax=np.inf):
        t, prim, inst, u, v = self.tracer.closest_instance(o, d, tmin, tmax)
        flat = np.array([self.index[(i, p)] if p >= 0 else -1 for i, p in zip(inst, prim)], np.int64)
        return t, flat, u, v

    def occluded(self, o, d, tmin=0.0, tmax=np.inf):
        return self.tracer.occluded(o, d, tmin, tmax)


@pytest.mark.parametrize("inside", [False, True])
def test_two_level_traversal_matches_brute_force(device, inside):
    """Random rotations, non-uniform and negative scales, three meshes (one of a single triangle), 40 instances:
    closest hit (instance, triangle, t) and occlusion agree with float64 brute force over the world-space
    triangles, up to the near-edge and grazing tolerances of test_traversal (float32 moves a ray by ~1e-7
    relative when it is taken into object space; the tolerances are 1e-4)."""
    rng = np.random.default_rng(11 + inside)
    scene = instanced_scene(rng)
    world, owner = flattened(scene)
    sbvh = build_scene_bvh(scene)
    assert sbvh.tlas.depth >= 2 and sbvh.stats()["meshes"] == 3
    tracer = FlatIndexTracer(Tracer(sbvh, device), scene, owner)
    o, d = random_rays(rng, 3000, inside=inside, aim_at=world.astype(np.float32))
    t_ref, prim_ref = check_closest(tracer, world, o, d)
    tmax = np.where(np.isfinite(t_ref), t_ref * rng.choice([0.5, 1.5], len(o)), 5.0).astype(np.float32)
    check_occlusion(tracer, world, o, d, t_ref, prim_ref, tmax)


def test_instance_of_instance_is_the_composed_matrix(device):
    """Nested instancing is flattened on the host into one matrix product (the exporter's depsgraph already
    gives composed matrices); the product through the device equals the brute force of the twice-moved mesh."""
    rng = np.random.default_rng(5)
    mesh = random_soup(rng, 200, size=0.3, spread=1.5)
    outer, inner = random_matrices(rng, 2)
    scene = SceneArrays(triangles=mesh, meshes=[[0, 200]], instances=instance_table([0], [outer @ inner]))
    world = mesh.astype(np.float64) @ (outer @ inner)[:3, :3].T + (outer @ inner)[:3, 3]
    twice = (mesh.astype(np.float64) @ inner[:3, :3].T + inner[:3, 3]) @ outer[:3, :3].T + outer[:3, 3]
    np.testing.assert_allclose(world, twice, atol=1e-9)
    scene = scene.normalized()
    tracer = FlatIndexTracer(Tracer(build_scene_bvh(scene), device), scene, flattened(scene)[1])
    o, d = random_rays(rng, 2000, aim_at=world.astype(np.float32))
    check_closest(tracer, twice, o, d)


def test_identity_instance_equals_the_flat_bvh(device):
    """A scene without instances, and the same triangles as one explicit identity instance, give bit for bit
    the one-level BVH's hits (the identity instance skips every transform)."""
    rng = np.random.default_rng(2)
    tris = random_soup(rng, 3000)
    o, d = random_rays(rng, 3000, aim_at=tris)
    flat = Tracer(build_bvh(tris), device).closest(o, d)
    implicit = SceneArrays(triangles=tris).normalized()
    explicit = SceneArrays(triangles=tris, meshes=[[0, 3000]], instances=instance_table([0], [np.eye(4)])).normalized()
    for scene in (implicit, explicit):
        got = Tracer(build_scene_bvh(scene), device).closest(o, d)
        for a, b in zip(flat, got):
            np.testing.assert_array_equal(a, b)
    assert (flat[1] >= 0).mean() > 0.3


def test_zero_instances_hit_nothing(device):
    rng = np.random.default_rng(3)
    tris = random_soup(rng, 100)
    scene = SceneArrays(triangles=tris, meshes=[[0, 100]], instances=instance_table([], np.zeros((0, 4, 4))))
    tracer = Tracer(build_scene_bvh(scene.normalized()), device)
    o, d = random_rays(rng, 500, aim_at=tris)
    t, prim, _, _ = tracer.closest(o, d)
    assert (prim == -1).all() and np.isinf(t).all()
    assert not tracer.occluded(o, d).any()
    # ... and such a scene renders (black, the world only)
    img = render(SceneArrays(triangles=tris, meshes=[[0, 100]], instances=instance_table([], np.zeros((0, 4, 4))),
                             world_color=np.full(3, 0.25, np.float32)), 8, 8, 1)
    np.testing.assert_allclose(img[..., :3], 0.25, rtol=1e-6)


def test_ray_visibility_per_instance(device):
    """An instance hidden from camera rays is still met by bounce and shadow rays; one that casts no shadow is
    still seen by the camera."""
    tri = np.array([[[-1, -1, 0], [1, -1, 0], [0, 1, 0]]], np.float32)
    up = np.eye(4)
    up[2, 3] = 1.0
    vis = [gt.INSTANCE_VISIBLE_BOUNCE | gt.INSTANCE_VISIBLE_SHADOW, gt.INSTANCE_VISIBLE_CAMERA]
    scene = SceneArrays(triangles=tri, meshes=[[0, 1]],
                        instances=instance_table([0, 0], [np.eye(4), up], visibility=vis)).normalized()
    tracer = Tracer(build_scene_bvh(scene), device)
    o, d = np.array([[0, 0, 5]], np.float32), np.array([[0, 0, -1]], np.float32)
    t_cam, _, inst_cam, _, _ = tracer.closest_instance(o, d, ray_mask=gt.INSTANCE_VISIBLE_CAMERA)
    t_bounce, _, inst_bounce, _, _ = tracer.closest_instance(o, d, ray_mask=gt.INSTANCE_VISIBLE_BOUNCE)
    assert inst_cam[0] == 1 and t_cam[0] == pytest.approx(4.0)
    assert inst_bounce[0] == 0 and t_bounce[0] == pytest.approx(5.0)
    # shadow rays: only instance 0 (z = 0) blocks; a segment that ends between the two sees nothing
    assert tracer.occluded(o, d, 0.0, np.float32(6.0))[0]
    assert not tracer.occluded(o, d, 0.0, np.float32(4.5))[0]


def test_bad_instances_are_scene_errors():
    tri = np.zeros((1, 3, 3), np.float32)
    singular = np.eye(4)
    singular[2, 2] = 0
    bad_slot = SceneArrays(triangles=tri, material_ids=[2], meshes=[[0, 1]],
                           instances=instance_table([0], [np.eye(4)], slot_offset=0, slot_count=1))
    for scene, match in ((SceneArrays(triangles=tri, meshes=[[0, 1]], instances=instance_table([0], [singular])),
                          "singular"),
                         (SceneArrays(triangles=tri, meshes=[[0, 1]], instances=instance_table([1], [np.eye(4)])),
                          "not one of the 1 meshes"),
                         (SceneArrays(triangles=tri, meshes=[[0, 1]],
                                      instances=instance_table([0], [np.full((4, 4), np.nan)])), "NaN"),
                         (bad_slot, "uses slot 2")):
        with pytest.raises(SceneError, match=match):
            scene.normalized()


# --- emissive instances -------------------------------------------------------------------------------------

def emitter_instances():
    """Two instances of one emissive unit square (object space: [-1, 1]^2 at z = 0, normal +z): one scaled
    (0.5, -0.25, -1) (mirrored, facing down) at height 1, one rotated 25 degrees about x and scaled (0.3, 0.4)
    at height 1.3; returns their matrices and, per instance, (centre, downward unit normal, half axes)."""
    a = np.radians(25)
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    specs = [(np.diag([0.5, -0.25, -1.0]), np.array([0.2, 0.1, 1.0])),
             (rx @ np.diag([0.3, 0.4, 1.0]), np.array([-0.8, -0.6, 1.3]))]
    matrices, rects = [], []
    for lin, centre in specs:
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = lin, centre
        matrices.append(m)
        n = np.linalg.inv(lin).T @ np.array([0, 0, 1.0])
        n /= np.linalg.norm(n)
        rects.append((centre, n if n[2] < 0 else -n, lin @ np.array([1.0, 0, 0]), lin @ np.array([0, 1.0, 0])))
    return np.array(matrices), rects


def emissive_instanced_scene(radiance=2.0):
    square = quad((-1, -1, 0), (2, 0, 0), (0, 2, 0))
    plane = quad((-20, -20, 0), (40, 0, 0), (0, 40, 0))
    matrices, rects = emitter_instances()
    instances = np.concatenate([instance_table([0], [np.eye(4)], slot_offset=0, slot_count=1),
                                instance_table([1, 1], matrices, slot_offset=1, slot_count=1)])
    scene = SceneArrays(triangles=np.concatenate([plane, square]), material_ids=[0, 0, 0, 0],
                        material_albedo=[[ALBEDO] * 3, [0, 0, 0]],
                        material_emission=[[0, 0, 0], [radiance] * 3], camera=plane_scene([]).camera,
                        meshes=[[0, 2], [2, 2]], instances=instances, material_slots=[0, 1])
    return scene, rects


def test_emitter_entries_of_instances_carry_world_geometry_and_power(device):
    """NEE's distribution lists each instance's emissive triangles with their world vertices, their material and
    an energy L A_world in the light tree (float64 from the flattened triangles), and a triangle's rank in its
    mesh finds that entry for either instance (the MIS lookup of hit_shading)."""
    scene, _ = emissive_instanced_scene()
    scene = scene.normalized()
    sampling = build_light_sampling(scene)
    emitters, rank, first = sampling.emitters, sampling.emissive_rank, sampling.first_emitter
    world, owner = flattened(scene)
    emissive = np.flatnonzero(owner[:, 0] > 0)  # instances 1 and 2: the square's two triangles each
    area = 0.5 * np.linalg.norm(np.cross(world[:, 1] - world[:, 0], world[:, 2] - world[:, 0]), axis=1)
    expect = area[emissive] / area[emissive].sum()
    assert len(emitters) == 4 and (first == [-1, 0, 2]).all()
    refs = sampling.tree["bounds_max"][:, 3].view(np.int32)
    leaf_energy = {int(-r - 1): float(e) for r, e in zip(refs, sampling.tree["bounds_min"][:, 3]) if r < 0}
    total = sum(leaf_energy.values())
    for k, flat in enumerate(emissive):
        inst, tri = owner[flat]
        index = first[inst] + rank[tri]
        entry = emitters[index]
        assert entry["v0"].view(np.int32)[3] == gt.EMITTER_TRIANGLE and entry["e1"].view(np.int32)[3] == 1
        np.testing.assert_allclose(entry["v0"][:3], world[flat, 0], atol=1e-6)
        np.testing.assert_allclose(entry["e1"][:3], world[flat, 1] - world[flat, 0], atol=1e-6)
        np.testing.assert_allclose(leaf_energy[index] / total, expect[k], rtol=1e-6)
    assert (rank[:2] == -1).all()


def irradiance_from_rectangles(rects, radiance, points, n=120):
    """Irradiance at plane points (normal +z) from two-sided emitting rectangles (centre, normal, half axes u, v)
    that may hide one another, by midpoint quadrature in float64 with an exact segment-rectangle test."""
    a = (np.arange(n) + 0.5) / n * 2 - 1
    su, sv = [g.reshape(-1, 1) for g in np.meshgrid(a, a)]
    out = np.zeros(points.shape[0])
    for k, (c, normal, u, v) in enumerate(rects):
        emit = c + su * u + sv * v
        d_area = 4 * np.linalg.norm(np.cross(u, v)) / emit.shape[0]
        for i in range(0, points.shape[0], 32):
            p = points[i:i + 32, None, :]
            to = emit[None] - p
            d2 = np.sum(to * to, axis=-1)
            cos_s = np.clip(to[..., 2], 0, None) / np.sqrt(d2)
            cos_l = np.abs(to @ normal) / np.sqrt(d2)
            visible = np.ones(d2.shape, bool)
            for j, (c2, n2, u2, v2) in enumerate(rects):
                if j == k:
                    continue
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = ((c2 - p) @ n2) / (to @ n2)
                    q = p + t[..., None] * to - c2
                    inside = (np.abs(q @ u2) / (u2 @ u2) <= 1) & (np.abs(q @ v2) / (v2 @ v2) <= 1)
                visible &= ~((t > 0) & (t < 1) & inside)
            out[i:i + 32] += radiance * np.sum(cos_s * cos_l / d2 * visible, axis=1) * d_area
    return out


def test_emissive_instances_light_a_plane_like_the_quadrature(device):
    """The two emissive instances (one mirrored, one rotated, both non-uniformly scaled) light the plane below them
    with the irradiance integral over both world rectangles (each partly hiding the other): light sampling (picking
    instance and triangle) and bounces (MIS with the looked-up pick probability and world area) together. Noise per
    4x4 block at 256 samples, measured from two seeds: 0.9% and 1.0% rms (max 3.4%); allow 5% (5 sigma)."""
    scene, rects = emissive_instanced_scene()
    img = render(scene, RES, RES, 256, seed=4, max_bounces=0, filter_width=1e-4)[..., 0]
    x, y = pixel_centres()
    pts = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    expect = (ALBEDO / np.pi * irradiance_from_rectangles(rects, 2.0, pts)).reshape(RES, RES)
    covered = np.zeros((RES, RES), bool)  # seen from above, an emitter shows its own radiance: leave those out
    margin = 2 * HALF / RES
    for c, n, u, v in rects:
        ext = np.abs(u) + np.abs(v)
        covered |= (np.abs(x - c[0]) <= ext[0] + margin) & (np.abs(y - c[1]) <= ext[1] + margin)
    block = lambda a: a.reshape(RES // 4, 4, RES // 4, 4).mean(axis=(1, 3))
    keep = block(covered.astype(float)) == 0
    assert keep.sum() > 60
    np.testing.assert_allclose(block(img)[keep], block(expect)[keep], rtol=0.05, atol=1e-4)


def test_device_memory_of_many_instances(device):
    """1000 instances of one 2000-triangle mesh hold the mesh once: per instance at most its Instance record and
    two TLAS nodes (a binary tree has fewer inner nodes than leaves' instances), and the geometry far below the
    flattened scene's (1000 x 2000 triangles x the per-triangle bytes)."""
    rng = np.random.default_rng(9)
    mesh = random_soup(rng, 2000, size=0.2, spread=1.0)
    scene = SceneArrays(triangles=mesh, meshes=[[0, 2000]],
                        instances=instance_table(np.zeros(1000, int), random_matrices(rng, 1000, spread=50)))
    mem = SceneOnDevice(device, scene).memory()
    assert mem["instances"] == 1000 and mem["triangles"] == 2000 and mem["instanced_triangles"] == 2_000_000
    assert mem["bytes_per_instance"] <= gt.INSTANCE.itemsize + 2 * gt.BVH_NODE.itemsize
    flat_estimate = mem["instanced_triangles"] * mem["bytes_per_triangle"]
    assert mem["geometry_bytes"] < flat_estimate / 200


def test_instanced_render_equals_the_flattened_scene(device):
    """Shading through hit_shading: textured, smooth-normal spheres (Principled, glass, coated) instanced with
    rotations, non-uniform and mirrored scales render like the same triangles moved into world space on the host
    (normals by the float64 inverse transpose, as the exporter used to). Same seed, so the paths draw the same
    numbers (no sun or world, whose pick probabilities scale with the scene's bounds, which the instance boxes only
    bound from outside); the images differ only where float32 rounding of the moved ray flips a decision (a path's
    fate near an edge, a Russian-roulette draw), measured here: 0.03% of pixels off by more than 1e-3, means within
    0.01%; allow 1% and 0.2%. (With the normals left untransformed, 36% of pixels differ.)"""
    from addon.core import Camera, area_light, look_at, light_table, point_light
    from addon.core.materials import Closure, TextureRef
    from addon.core.procedural import uv_sphere
    from addon.core.textures import Texture
    sphere, normals = uv_sphere((0, 0, 0), 0.5, 12, 24)
    p = sphere.reshape(-1, 3).astype(np.float64)
    uv = np.stack([np.arctan2(p[:, 1], p[:, 0]) / (2 * np.pi) + 0.5, np.arccos(np.clip(p[:, 2] / 0.5, -1, 1))
                   / np.pi], 1).reshape(-1, 3, 2).astype(np.float32)
    floor = quad((-3, -3, 0), (6, 0, 0), (0, 6, 0))
    checker = np.add.outer(np.arange(8), np.arange(8)) % 2
    texture = Texture(np.where(checker[..., None] == 0, np.float32([0.9, 0.2, 0.1, 1]),
                               np.float32([0.1, 0.3, 0.8, 1])).astype(np.float32), "Closest", "REPEAT")
    closures = [[Closure(base_color=(0.5, 0.5, 0.5))],
                [Closure(base_color_texture=TextureRef(0), specular_ior_level=0.5, roughness=0.3)],
                [Closure(kind="glass", base_color=(0.9, 1.0, 0.9), roughness=0.0, ior=1.45)],
                [Closure(base_color=(0.2, 0.5, 0.8), coat_weight=1.0, coat_roughness=0.1, roughness=0.6)]]
    rng = np.random.default_rng(21)
    lin = [np.diag([1.0, 1.0, 1.0]), rotation(rng) @ np.diag([1.4, 0.7, 1.0]), np.diag([-1.0, 1.2, 0.8]),
           rotation(rng) @ np.diag([0.8, -0.9, 1.3])]
    centres = [(-1.6, 0, 0.6), (-0.55, 0, 0.6), (0.55, 0, 0.6), (1.6, 0, 0.6)]
    matrices = np.zeros((4, 4, 4))
    for k in range(4):
        matrices[k, :3, :3], matrices[k, :3, 3], matrices[k, 3, 3] = lin[k], centres[k], 1
    common = dict(material_albedo=np.full((4, 3), 0.5, np.float32), material_emission=np.zeros((4, 3), np.float32),
                  lights=light_table([point_light((1, -2, 3), (40, 40, 40), radius=0.2),
                                      area_light((-1, -1.5, 2.5), (0, 0.3, -1), (1, 0, 0), 0.8, 0.4, (5, 5, 5))]),
                  closures=closures, textures=[texture],
                  camera=Camera(matrix_world=look_at((0, -5, 2.2), (0, 0, 0.5)), lens=40.0))
    n = len(sphere)
    instanced = SceneArrays(
        triangles=np.concatenate([floor, sphere]), normals=np.concatenate([_flat_normals(floor), normals]),
        uvs=np.concatenate([np.zeros((2, 3, 2), np.float32), uv]), material_ids=np.zeros(2 + n, np.int32),
        meshes=[[0, 2], [2, n]], material_slots=[0, 1, 2, 3, 1],
        instances=np.concatenate([instance_table([0], [np.eye(4)], 0, 1),
                                  instance_table([1] * 4, matrices, slot_offset=[1, 2, 3, 4], slot_count=1)]),
        **common)
    world_t, world_n = [floor], [_flat_normals(floor)]
    for m in matrices:
        world_t.append((sphere.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]).reshape(-1, 3, 3).astype(np.float32))
        nn = normals.reshape(-1, 3) @ np.linalg.inv(m[:3, :3])
        world_n.append((nn / np.linalg.norm(nn, axis=1, keepdims=True)).reshape(-1, 3, 3).astype(np.float32))
    flat = SceneArrays(triangles=np.concatenate(world_t), normals=np.concatenate(world_n),
                       uvs=np.concatenate([np.zeros((2, 3, 2), np.float32)] + [uv] * 4),
                       material_ids=np.concatenate([[0, 0]] + [np.full(n, k) for k in (1, 2, 3, 1)]).astype(np.int32),
                       **common)
    opts = dict(samples=16, seed=3, max_bounces=4)
    a = render(instanced, 64, 48, **opts)[..., :3]
    b = render(flat, 64, 48, **opts)[..., :3]
    off = (np.abs(a - b) > 1e-3 * np.maximum(1, np.abs(b))).any(axis=-1)
    assert off.mean() < 0.01, f"{off.mean():.2%} of pixels differ"
    assert abs(a.mean() / b.mean() - 1) < 0.002
    assert b.mean() > 0.05


def _flat_normals(tris):
    from addon.core.scene import geometric_normals
    return geometric_normals(tris)


def test_normal_map_on_a_mirrored_instance_is_the_mirror_image(device):
    """A normal-mapped plane (the map tilts the normal towards +u and +v) seen from straight above with a point
    light on the mirror plane x = 0: the instance mirrored by diag(-1, 1, 1) must render as the unmirrored
    image flipped left to right (a mirrored bitangent would tilt the normals the wrong way along y). Delta light,
    no bounces, pixel centres: deterministic up to float32 rounding, measured max 2.3e-4 relative (a few pixels
    near the terminator); allow 1e-3.
    With the handedness ignored (instance.cl), pixels differ up to 185-fold."""
    from addon.core import light_table, point_light
    from addon.core.materials import Closure, TextureRef
    from addon.core.textures import Texture
    plane = quad((-2, -2, 0), (4, 0, 0), (0, 4, 0))
    uvs = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], np.float32)
    tilt = Texture(np.tile(np.float32([0.7, 0.75, 0.8, 1.0]), (2, 2, 1)), "Closest", "REPEAT")
    images = []
    for sx in (1.0, -1.0):
        scene = SceneArrays(triangles=plane, uvs=uvs, meshes=[[0, 2]],
                            instances=instance_table([0], [np.diag([sx, 1.0, 1.0, 1.0])]),
                            closures=[[Closure(base_color=(0.8, 0.8, 0.8), normal_texture=TextureRef(0))]],
                            textures=[tilt], lights=light_table([point_light((0.0, 0.4, 1.2), (8, 8, 8))]),
                            camera=plane_scene([]).camera)
        images.append(render(scene, RES, RES, 1, max_bounces=0, filter_width=1e-4)[..., 0])
    unmirrored, mirrored = images
    assert unmirrored.std() > 0.1 * unmirrored.mean() and not np.allclose(unmirrored, unmirrored[:, ::-1], rtol=0.1)
    np.testing.assert_allclose(mirrored, unmirrored[:, ::-1], rtol=1e-3, atol=1e-6)


def test_stochastic_alpha_of_stacked_instances_is_independent(device):
    """Two instances of one half-transparent black quad (Transparent weight 0.5), one above the other, over a
    white world seen from above: a camera ray reaches the world through both with probability 0.25 if the two
    instances decide independently (0.5 if they shared their decisions, as instances of one triangle would when
    keyed on object-space position alone). 48x48 pixels x 64 samples: the mean's binomial sigma is 0.0011;
    allow 0.006 (measured 0.2506; 0.5006 with the instance left out of the key)."""
    from addon.core.materials import Closure
    square = quad((-5, -5, 0), (10, 0, 0), (0, 10, 0))
    up = np.eye(4)
    up[2, 3] = 1.0
    scene = SceneArrays(triangles=square, meshes=[[0, 2]], instances=instance_table([0, 0], [np.eye(4), up]),
                        closures=[[Closure(base_color=(0, 0, 0), weight=0.5), Closure(kind="transparent", weight=0.5)]],
                        material_albedo=[[0, 0, 0]], world_color=np.ones(3, np.float32),
                        camera=plane_scene([]).camera)
    img = render(scene, RES, RES, 64, max_bounces=1, filter_width=1e-4)[..., 0]
    assert abs(img.mean() - 0.25) < 0.006, img.mean()
