"""Round primitives (core/round_primitives.py, kernels/round.cl): spheres and round cone pieces intersected on the
device, against float64 brute force.

The truth is independent of the device's quadratics: a round cone is the union of the spheres c(s) = a + s (b - a)
with radius r(s) = ra + s (rb - ra), s in [0, 1], so a point q lies inside it where min_s |q - c(s)| - r(s) <= 0
(a convex function of s, minimised by golden-section search in float64); along a ray that distance is convex too,
so the first hit is the bisection of the entry before its minimum. Tolerances: the device works in float32,
so its t may differ by a few ulps of the ray's length (about 4 here): the bound is 1e-5, four times the worst
measured (2.5e-6 over 1,000 rays in an earlier run of 250 per case, now 150, spheres and cones, identity and skewed instances; 1e-6 typical). Rays that pass
within 1e-3 of a primitive's size of its silhouette (grazing: hit and miss are both right in float32) are left out.
"""

import numpy as np
import pytest

from addon.core import gpu_types as gt
from addon.core import round_primitives as rp
from addon.core.scene import SceneArrays, instance_table
from addon.core.scene_bvh import build_scene_bvh
from addon.core.tracer import Tracer

GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def signed_distance(q, prims):
    """min over s in [0, 1] of |q - c(s)| - r(s) for points q (M, 3) of primitives prims (M, 8), float64: negative
    inside."""
    a, ra, b, rb = prims[:, 0:3], prims[:, 3], prims[:, 4:7], prims[:, 7]

    def f(s):
        c = a + s[:, None] * (b - a)
        return np.linalg.norm(q - c, axis=1) - (ra + s * (rb - ra))

    lo, hi = np.zeros(q.shape[0]), np.ones(q.shape[0])
    for _ in range(40):
        x1, x2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
        left = f(x1) < f(x2)
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
    return np.minimum(f((lo + hi) / 2), np.minimum(f(np.zeros_like(lo)), f(np.ones_like(lo))))


def brute_force_hits(org, d, prims, tmax):
    """Per row of rays org, d (M, 3) and primitives (M, 8): the float64 first t in (0, tmax) where the ray enters
    the primitive (inf: none), and how close the ray comes to its surface relative to its size (a grazing
    measure). The signed distance is convex along the ray (the minimum over s of a function convex in (point,
    s)), so its minimum is found by golden-section search and the entry by bisection before it."""
    def f(t):
        return signed_distance(org + t[:, None] * d, prims)

    m = org.shape[0]
    lo, hi = np.zeros(m), np.full(m, float(tmax))
    for _ in range(64):
        x1, x2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
        left = f(x1) < f(x2)
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
    t_min = (lo + hi) / 2
    lowest = f(t_min)
    size = np.maximum(prims[:, 3], prims[:, 7])
    lo, hi = np.zeros(m), t_min
    for _ in range(48):
        mid = (lo + hi) / 2
        inside = f(mid) <= 0
        hi, lo = np.where(inside, mid, hi), np.where(inside, lo, mid)
    t = np.where(lowest > 0, np.inf, np.where(f(np.zeros(m)) <= 0, 0.0, hi))
    return t, lowest / size


def round_scene(prims, matrix=None):
    """A SceneArrays of one round mesh holding `prims`, one instance of it (identity unless `matrix`)."""
    n = prims.shape[0]
    scene = SceneArrays(triangles=np.zeros((n, 3, 3), np.float32), meshes=np.array([[0, n]]),
                        instances=instance_table(0, np.eye(4) if matrix is None else matrix),
                        mesh_kinds=np.array([rp.MESH_ROUND]), round_primitives=prims)
    return scene.normalized()


def random_prims(rng, count, spheres_only=False):
    a = rng.uniform(-1, 1, (count, 3))
    ra = rng.uniform(0.05, 0.3, count)
    if spheres_only:
        return rp.spheres(a, ra)
    b = a + rng.normal(0, 0.4, (count, 3))
    rb = np.where(rng.random(count) < 0.2, ra, rng.uniform(0.01, 0.3, count))
    return np.concatenate([a, ra[:, None], b, rb[:, None]], axis=1).astype(np.float32)


def check_against_brute_force(tracer, prims, matrix, rng, rays=300):
    """Closest hits of rays aimed near random primitives (from a sphere of radius 4 around them) against the float64
    truth over every primitive; returns the largest |t - t64|."""
    inv = np.linalg.inv(matrix)
    p64 = prims.astype(np.float64)
    k = rng.integers(prims.shape[0], size=rays)
    size = np.maximum(p64[k, 3], p64[k, 7])
    target = p64[k, 0:3] + rng.random((rays, 1)) * (p64[k, 4:7] - p64[k, 0:3]) + \
        rng.normal(0, 1, (rays, 3)) * 0.6 * size[:, None]
    target_w = target @ matrix[:3, :3].T + matrix[:3, 3]
    org_w = rng.normal(0, 1, (rays, 3))
    org_w = 4.0 * org_w / np.linalg.norm(org_w, axis=1, keepdims=True)
    d_w = target_w - org_w
    d_w /= np.linalg.norm(d_w, axis=1, keepdims=True)
    t, prim, _, _ = tracer.closest(org_w.astype(np.float32), d_w.astype(np.float32))
    # the truth in object space: the same t (the direction is moved, not normalised)
    org_o, d_o = org_w @ inv[:3, :3].T + inv[:3, 3], d_w @ inv[:3, :3].T
    n = prims.shape[0]
    truth, graze = brute_force_hits(np.repeat(org_o, n, axis=0), np.repeat(d_o, n, axis=0), np.tile(p64, (rays, 1)),
                                    8.0)
    truth, graze = truth.reshape(rays, n), np.abs(graze.reshape(rays, n))
    best = truth.min(axis=1)
    keep = ~((graze > 0) & (graze < 1e-3)).any(axis=1)  # grazing a silhouette: hit and miss both right in float32
    assert keep.sum() > rays * 0.8
    misses = keep & np.isinf(best)
    assert np.isinf(t[misses]).all(), f"{np.isfinite(t[misses]).sum()} rays hit where the truth misses"
    hits = keep & np.isfinite(best)
    assert hits.sum() > rays * 0.3 and np.isfinite(t[hits]).all(), \
        f"{np.isinf(t[hits]).sum()} rays miss where the truth hits"
    errors = np.abs(t[hits] - best[hits])
    assert errors.max() < 1e-5, errors.max()
    return errors.max()


@pytest.mark.parametrize("kind", ["spheres", "round cones"])
def test_round_primitive_hits_match_float64_brute_force(device, kind):
    rng = np.random.default_rng(7 if kind == "spheres" else 8)
    prims = random_prims(rng, 6, spheres_only=kind == "spheres")
    for matrix in (np.eye(4), np.array([[0.0, -1.3, 0, 0.2], [0.9, 0, 0, -0.1], [0, 0, 1.1, 0.3], [0, 0, 0, 1]])):
        scene_bvh = build_scene_bvh(round_scene(prims, matrix))
        assert scene_bvh.has_round and scene_bvh.instances["info"][0, 2] & gt.INSTANCE_ROUND
        tracer = Tracer(scene_bvh, device=device)
        worst = check_against_brute_force(tracer, prims, matrix, rng, rays=150)
        print(f"{kind}: worst |t - t64| {worst:.2g}")


def test_rays_leaving_a_round_surface_do_not_hit_it_again(device):
    """Self-intersection: from points on a sphere and on a thin round cone (a hair's 2 mm), moved out along the
    normal by what the renderer's offset moves them (offset_ray_origin: 256 float32 ulps, about 3e-5 at 1), rays
    into the outer hemisphere find nothing (each primitive is convex and alone); moved in by as much, rays into
    the inner hemisphere find the far side, not the surface they start at."""
    rng = np.random.default_rng(3)
    prims = np.array([[0.3, 0.2, 0.1, 0.5, 0.3, 0.2, 0.1, 0.5],
                      [0.9, -0.4, 0.7, 0.002, 1.1, -0.3, 0.75, 0.0015]], np.float32)
    for k, prim in enumerate(prims):
        tracer = Tracer(build_scene_bvh(round_scene(prim[None])), device=device)
        p = prim.astype(np.float64)
        n = 2000
        s = rng.random(n)
        axis = p[4:7] - p[0:3]
        centre = p[0:3] + s[:, None] * axis
        radial = rng.normal(0, 1, (n, 3))
        if np.linalg.norm(axis) > 0:
            w = axis / np.linalg.norm(axis)
            radial -= (radial @ w)[:, None] * w
        radial /= np.linalg.norm(radial, axis=1, keepdims=True)
        surface = centre + (p[3] + s[:, None] * (p[7] - p[3])) * radial
        offset = 256 * np.spacing(np.abs(surface).astype(np.float32)).astype(np.float64)
        origins = (surface + radial * np.maximum(offset, 1.0 / 65536)).astype(np.float32)
        out = rng.normal(0, 1, (n, 3))
        out /= np.linalg.norm(out, axis=1, keepdims=True)
        out *= np.sign(np.einsum("ij,ij->i", out, radial))[:, None]
        out[np.einsum("ij,ij->i", out, radial) < 0.05] = radial[np.einsum("ij,ij->i", out, radial) < 0.05]
        t_out, _, _, _ = tracer.closest(origins, out.astype(np.float32), ray_mask=gt.INSTANCE_VISIBLE_BOUNCE)
        assert np.isinf(t_out).all(), f"primitive {k}: {np.isfinite(t_out).sum()} of {n} outgoing rays hit it"
        inside = (surface - radial * np.maximum(offset, 1.0 / 65536)).astype(np.float32)
        t_in, _, _, _ = tracer.closest(inside, (-out).astype(np.float32), ray_mask=gt.INSTANCE_VISIBLE_BOUNCE)
        assert np.isfinite(t_in).all(), f"primitive {k}: {np.isinf(t_in).sum()} of {n} inward rays escape"
        assert (t_in > 1e-2 * min(p[3], p[7])).all(), f"primitive {k}: an inward ray hits at {t_in.min()}"


def test_a_round_mesh_becomes_box_stand_ins_and_packed_primitives():
    """normalized() replaces a round mesh's triangle rows by (lo, hi, hi) of its primitives' boxes (zero area: never
    in the light distribution) and the BLAS's packed records carry the primitives in BVH order."""
    rng = np.random.default_rng(1)
    prims = random_prims(rng, 40)
    scene = round_scene(prims)
    lo, hi = scene.triangles[:, 0], scene.triangles[:, 1]
    p = prims.astype(np.float64)
    assert (lo <= np.minimum(p[:, 0:3] - p[:, 3:4], p[:, 4:7] - p[:, 7:8])).all()
    assert (hi >= np.maximum(p[:, 0:3] + p[:, 3:4], p[:, 4:7] + p[:, 7:8])).all()
    assert (scene.triangles[:, 1] == scene.triangles[:, 2]).all()
    bvh = build_scene_bvh(scene)
    packed = bvh.triangles
    index = packed["v0"][:, 3].view(np.int32)
    assert sorted(index.tolist()) == list(range(40))
    assert np.array_equal(packed["v0"][:, :3], prims[index, 0:3])
    assert np.array_equal(packed["e1"][:, :3], prims[index, 4:7])
    assert np.array_equal(packed["e1"][:, 3], prims[index, 3]) and np.array_equal(packed["e2"][:, 0], prims[index, 7])


def test_curve_tessellation_passes_through_the_control_points():
    """Catmull-Rom pieces start at every control point (the ends repeated) and join end to end; one point is a
    sphere; straight control points give straight pieces."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 5]], np.float64)
    radii = np.array([0.1, 0.2, 0.3, 0.4])
    prims, owner, along = rp.tessellate_curves(pts, radii, [0, 3, 4], segments=4)
    assert prims.shape == (9, 8) and (owner[:8] == 0).all() and owner[8] == 1
    assert np.allclose(prims[0:8:4, 0:3], pts[0:2]) and np.allclose(prims[7, 4:7], pts[2])
    assert np.allclose(prims[1:8, 0:4], prims[0:7, 4:8])  # joined end to end
    assert np.allclose(prims[8, 0:3], prims[8, 4:7]) and prims[8, 3] == np.float32(0.4)
    line = np.array([[0, 0, 0], [0, 0, 1], [0, 0, 2]], np.float64)
    straight, _, _ = rp.tessellate_curves(line, np.full(3, 0.01), [0, 3], segments=8)
    assert np.allclose(straight[:, [0, 1, 4, 5]], 0.0, atol=1e-7)
    assert np.allclose(along[0], [0, 0.125])


def test_a_volume_only_sphere_attenuates_by_its_chords(device):
    """A round primitive as a volume boundary: an absorbing volume-only sphere (a point cloud of one point) between
    an orthographic camera and a plane lit by a point light. Each pixel is the plane's answer times
    exp(-sigma_a (camera chord + shadow ray chord)), the chords of the sphere in float64. Absorption alone is
    deterministic, so one sample is exact up to float32 (as test_volume's slab: allowed 3e-4); pixels whose
    camera or shadow ray passes within 2 % of the radius of the sphere's silhouette are left out (a chord's slope
    is unbounded there). The boundary's side comes from the hit's normal: with the stored triangle normal the
    sphere's inside would be taken for its outside."""
    from addon.core import Camera, SceneArrays as Arrays, light_table, look_at, point_light, render
    from addon.core.procedural import quad
    from .test_physics import ALBEDO, HALF, RES, pixel_centres
    from .test_volume import medium
    pos, intensity = np.array([0.3, -0.2, 2.5]), np.array([10.0, 5.0, 2.0])
    sigma_a = np.array([0.8, 0.4, 0.2])
    centre, radius = np.array([0.1, 0.05, 1.0]), 0.6
    plane = quad((-20, -20, 0), (40, 0, 0), (0, 40, 0))
    n = len(plane)
    prims = np.zeros((n + 1, 8), np.float32)
    prims[n] = rp.spheres(centre, radius)[0]
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=0.1, clip_end=100)
    scene = Arrays(triangles=np.concatenate([plane, np.zeros((1, 3, 3), np.float32)]),
                   material_albedo=[[ALBEDO] * 3, [0.0] * 3], material_emission=[[0, 0, 0]] * 2,
                   material_ids=np.array([0] * n + [1], np.int32), lights=light_table([point_light(pos, intensity)]),
                   camera=cam, meshes=np.array([[0, n], [n, 1]]), instances=instance_table([0, 1], [np.eye(4)] * 2),
                   mesh_kinds=np.array([rp.MESH_TRIANGLES, rp.MESH_ROUND]), round_primitives=prims)
    scene.material_volume = np.stack([medium(), medium(sigma_a=sigma_a, boundary=True)])
    img = render(scene, RES, RES, 1, max_bounces=0, filter_width=1e-4)[..., :3]
    x, y = pixel_centres()
    p = np.stack([x, y, np.zeros_like(x)], axis=-1)

    def chord(origin, direction):
        """(chord length, closest approach over the radius) of unit rays through the sphere."""
        f = origin - centre
        b = np.einsum("...i,...i->...", f, direction)
        closest = np.linalg.norm(f - b[..., None] * direction, axis=-1)
        return 2 * np.sqrt(np.maximum(radius ** 2 - closest ** 2, 0.0)), closest / radius

    cam_chord, cam_near = chord(p, np.array([0.0, 0.0, 1.0]))
    to_light = pos - p
    r = np.linalg.norm(to_light, axis=-1)
    light_chord, light_near = chord(p, to_light / r[..., None])
    expect = ALBEDO / np.pi * (pos[2] / r ** 3)[..., None] * intensity * np.exp(
        -sigma_a * (cam_chord + light_chord)[..., None])
    keep = (np.abs(cam_near - 1) > 0.02) & (np.abs(light_near - 1) > 0.02)
    assert (cam_chord[keep] > 0).sum() > 50 and (light_chord[keep] > 0).sum() > 50
    np.testing.assert_allclose(img[keep], expect[keep], rtol=3e-4)


def test_round_meshes_survive_npz_and_are_validated(tmp_path):
    """save/load keeps mesh_kinds and round_primitives (the farm and benchmarks load scenes from .npz); a round mesh
    without primitives, a negative radius and a flattening (world-space triangles cannot hold spheres) are refused."""
    from addon.core.errors import SceneError
    rng = np.random.default_rng(5)
    scene = round_scene(random_prims(rng, 5))
    scene.save(tmp_path / "round.npz")
    back = SceneArrays.load(tmp_path / "round.npz").normalized()
    assert np.array_equal(back.mesh_kinds, scene.mesh_kinds)
    assert np.array_equal(back.round_primitives, scene.round_primitives)
    assert np.array_equal(back.triangles, scene.triangles)
    with pytest.raises(SceneError, match="needs round_primitives"):
        SceneArrays(triangles=np.zeros((1, 3, 3), np.float32), mesh_kinds=[rp.MESH_ROUND]).normalized()
    bad = rp.spheres([0, 0, 0], [-1.0])
    with pytest.raises(SceneError, match="negative radius"):
        SceneArrays(triangles=np.zeros((1, 3, 3), np.float32), mesh_kinds=[rp.MESH_ROUND],
                    round_primitives=bad).normalized()
    with pytest.raises(SceneError, match="cannot be flattened"):
        scene.flattened()
