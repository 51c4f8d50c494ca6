"""Light sampling routines of kernels/lights.cl against independent truths: sphere lights sampled by their cone,
rectangles by solid angle (spherical rectangles), and the light tree's choice of emitter, each as samples against
their pdf (chi-square over bins whose probabilities come from float64 geometry), pdfs against hit_light's, and
estimates against analytic or quadrature irradiance.

The chi-square bound: for k bins the statistic has mean k - 1 and standard deviation sqrt(2 (k - 1)); a test
fails above mean + 6 sd (chance of a false failure < 1e-6 under the null)."""

import numpy as np

from addon.core import gpu_types as gt
from addon.core import SceneArrays, area_light, light_table, point_light, spot_light, sun_light
from addon.core.light_sampling import build_light_sampling
from addon.core.procedural import quad
from tests.core.probes import probe_program

N = 1 << 17
_programs = {}


def chi_square_bound(bins):
    return (bins - 1) + 6 * np.sqrt(2 * (bins - 1))


def chi_square(counts, expected):
    keep = expected > 5  # pooled: bins too thin for the statistic
    rest_c, rest_e = counts[~keep].sum(), expected[~keep].sum()
    c = np.concatenate([counts[keep], [rest_c]]) if rest_e > 5 else counts[keep]
    e = np.concatenate([expected[keep], [rest_e]]) if rest_e > 5 else expected[keep]
    return float(np.sum((c - e) ** 2 / e)), len(c)


def _f4(a):
    a = np.asarray(a, np.float32).reshape(-1, 3)
    return np.concatenate([a, np.zeros((len(a), 1), np.float32)], axis=1)


def probe(device, lights, points, u, dirs, light_index=0, triangles=None, emission=None, world=(0, 0, 0),
          normals=None, split=False):
    """(sample (n, 4), weight (n, 4), hit (n, 4), pick (n, 4)) from the light_probe kernel for a scene of these
    lights (optionally emissive triangles and a world), light selection at receivers `normals` ((n, 4): xyz,
    w 1 for two-sided; None: no receiver term); u[:, 3] the group to choose from (kernels/lights.cl
    LIGHT_GROUP*), `split` the render's split_light_groups (the probabilities a bounce's MIS uses)."""
    prog = _programs.get(id(device))
    if prog is None:
        prog = _programs[id(device)] = probe_program(device)
    kernel = device.kernels(prog)["light_probe"]
    tris = triangles if triangles is not None else np.zeros((0, 3, 3), np.float32)
    mats = np.zeros(len(tris), np.int32)
    scene = SceneArrays(triangles=tris, material_ids=mats, material_albedo=[[0.5] * 3],
                        material_emission=[emission if emission is not None else [0, 0, 0]],
                        lights=light_table(lights), world_color=np.asarray(world, np.float32)).normalized()
    ls = build_light_sampling(scene)
    params = np.zeros((), gt.RENDER_PARAMS)
    params["world"][:3] = world
    params["world"][3] = ls.distant_cdf[-1] - ls.distant_cdf[-2] if ls.world_share > 0 else 0.0
    params["emitter_count"] = len(ls.emitters)
    params["analytic_light_count"] = len(scene.lights)
    params["distant_importance"] = ls.distant_importance
    params["distant_cone"] = ls.distant_cone
    params["light_tree_nodes"] = len(ls.tree)
    params["split_light_groups"] = int(split)
    n = len(points)
    tree = ls.tree if len(ls.tree) else np.zeros(1, gt.LIGHT_TREE_NODE)
    emitters = ls.emitters if len(ls.emitters) else np.zeros(1, gt.EMITTER)
    lights_buf = scene.lights if len(scene.lights) else np.zeros(1, gt.LIGHT)
    bufs = [device.upload(params), device.upload(lights_buf), device.upload(emitters), device.upload(tree),
            device.upload(ls.distant_cdf)]
    normals = np.zeros((n, 4), np.float32) if normals is None else np.broadcast_to(
        np.asarray(normals, np.float32), (n, 4)).copy()
    ins = [device.upload(_f4(points)), device.upload(normals), device.upload(np.asarray(u, np.float32).reshape(n, 4) if np.shape(u)[-1] == 4
                                                     else _f4(u)), device.upload(_f4(dirs))]
    outs = [device.empty(n * 16) for _ in range(4)]
    local = 64
    kernel(device.queue, ((n + local - 1) // local * local,), (local,), *bufs, np.int32(light_index), *ins, *outs,
           np.int32(n))
    res = [np.empty((n, 4), np.float32) for _ in range(4)]
    for host, buf in zip(res, outs):
        device.cl.enqueue_copy(device.queue, host, buf)
    return res, ls


def uniforms(seed, n=N):
    return np.random.default_rng(seed).random((n, 3))


# --- sphere lights -----------------------------------------------------------------------------------------------
def test_sphere_light_samples_its_cone_uniformly(device):
    """Directions are uniform over the cone the sphere subtends: (1 - cos theta) / (1 - cos theta_max) and phi
    are uniform (10 x 12 bins, chi-square); every sampled point lies on the sphere's near side (float32 rounding:
    measured <= 3e-6 relative, allow 1e-4); hit_light finds it along wi with the same pdf, 1 / solid angle
    (measured 2e-7, allow 1e-4)."""
    centre, radius = np.array([0.2, -0.1, 1.3]), 0.4
    p = np.array([0.0, 0.0, 0.0])
    (sample, weight, hit, _), _ = probe(device, [point_light(centre, (5, 5, 5), radius=radius)],
                                       np.tile(p, (N, 1)), uniforms(1), np.zeros((N, 3)))
    ok = sample[:, 3] > 0
    assert ok.all()
    wi = sample[:, :3].astype(np.float64)
    d = np.linalg.norm(centre - p)
    axis = (centre - p) / d
    omc_max = 1 - np.sqrt(1 - (radius / d) ** 2)
    solid_angle = 2 * np.pi * omc_max
    np.testing.assert_allclose(sample[:, 3], 1 / solid_angle, rtol=1e-4)
    x = (1 - wi @ axis) / omc_max
    t = np.cross(axis, [1.0, 0, 0])
    t /= np.linalg.norm(t)
    b = np.cross(axis, t)
    phi = np.arctan2(wi @ b, wi @ t)
    counts, _, _ = np.histogram2d(x, phi, bins=[10, 12], range=[[0, 1], [-np.pi, np.pi]])
    stat, bins = chi_square(counts.ravel(), np.full(120, N / 120))
    assert stat < chi_square_bound(bins), stat
    q = p + wi * weight[:, 3:4]
    np.testing.assert_allclose(np.linalg.norm(q - centre, axis=1), radius, rtol=1e-4)
    assert np.all(np.sum((q - centre) * (p - centre), axis=1) > -1e-6)  # the near side
    (_, _, hit, _), _ = probe(device, [point_light(centre, (5, 5, 5), radius=radius)], np.tile(p, (N, 1)),
                              uniforms(1), wi)
    assert (hit[:, 3] > 0).all()
    np.testing.assert_allclose(hit[:, 3], sample[:, 3], rtol=1e-4)
    np.testing.assert_allclose(hit[:, :3], 5 / (np.pi * radius ** 2), rtol=1e-5)


def test_sphere_light_irradiance_is_pi_L_sin2(device):
    """Irradiance of a sphere of radiance L on a surface facing its centre is pi L sin^2(theta_max) = I / d^2
    (exact for a sphere, any size); the estimator's mean over 2^17 samples matches within 5 standard errors of
    its measured spread."""
    centre, radius, intensity = np.array([0.0, 0.0, 0.9]), 0.6, 3.0
    (sample, weight, _, _), _ = probe(device, [point_light(centre, (intensity,) * 3, radius=radius)],
                                      np.zeros((N, 3)), uniforms(2), np.zeros((N, 3)))
    est = weight[:, 0].astype(np.float64) * sample[:, 2]  # cosine to the surface normal +z
    expect = intensity / 0.9 ** 2
    assert abs(est.mean() - expect) < 5 * est.std() / np.sqrt(N) + 1e-6 * expect, (est.mean(), expect)


def test_spot_sphere_is_cut_by_its_cone_along_the_sampled_direction(device):
    """A spot with a radius lights only directions inside its cone as seen from the sampled point: from a point
    well outside the cone nothing, from its axis everything."""
    spot = spot_light((0, 0, 2), (0, 0, -1), (4, 4, 4), spot_size=np.radians(40), radius=0.1)
    (s_in, _, _, _), _ = probe(device, [spot], np.zeros((1000, 3)), uniforms(3, 1000), np.zeros((1000, 3)))
    (s_out, _, _, _), _ = probe(device, [spot], np.tile([3.0, 0, 0], (1000, 1)), uniforms(3, 1000),
                                np.zeros((1000, 3)))
    assert (s_in[:, 3] > 0).all() and not (s_out[:, 3] > 0).any()


def test_soft_falloff_disk_is_sampled_uniformly_by_area_facing_the_point(device):
    """With Soft Falloff (Cycles' default for a point light with a radius) the light is a disk of radius r facing
    the shading point: sampled points lie on that disk (plane through the centre perpendicular to the axis: measured
    3e-7, allow 1e-5), uniformly by area (r^2 fraction and angle in 10 x 12 bins, chi-square); the pdf is
    d^2 / (cos pi r^2) (float64 from the sampled points, measured 2e-6, allow 1e-4) and hit_light reports the same
    pdf and the radiance I / (pi r^2) along the sampled directions."""
    centre, radius, intensity = np.array([0.3, -0.2, 1.1]), 0.5, 5.0
    p = np.array([0.0, 0.1, 0.0])
    light = point_light(centre, (intensity,) * 3, radius=radius, soft=True)
    (sample, weight, _, _), _ = probe(device, [light], np.tile(p, (N, 1)), uniforms(11), np.zeros((N, 3)))
    assert (sample[:, 3] > 0).all()
    wi = sample[:, :3].astype(np.float64)
    q = p + wi * weight[:, 3:4].astype(np.float64)
    axis = (centre - p) / np.linalg.norm(centre - p)
    off = q - centre
    np.testing.assert_allclose(off @ axis, 0.0, atol=1e-5)
    t = np.cross(axis, [1.0, 0, 0])
    t /= np.linalg.norm(t)
    b = np.cross(axis, t)
    frac = np.sum(off * off, axis=1) / radius ** 2
    assert frac.max() <= 1 + 1e-5
    phi = np.arctan2(off @ b, off @ t)
    counts, _, _ = np.histogram2d(frac, phi, bins=[10, 12], range=[[0, 1], [-np.pi, np.pi]])
    stat, bins = chi_square(counts.ravel(), np.full(120, N / 120))
    assert stat < chi_square_bound(bins), stat
    dist2 = np.sum((q - p) ** 2, axis=1)
    cos_light = wi @ axis
    np.testing.assert_allclose(sample[:, 3], dist2 / (cos_light * np.pi * radius ** 2), rtol=1e-4)
    (_, _, hit, _), _ = probe(device, [light], np.tile(p, (N, 1)), uniforms(11), wi)
    assert (hit[:, 3] > 0).all()
    np.testing.assert_allclose(hit[:, 3], sample[:, 3], rtol=1e-4)
    np.testing.assert_allclose(hit[:, :3], intensity / (np.pi * radius ** 2), rtol=1e-5)
    # A direction past the disk's rim misses it.
    rim = centre + 1.01 * radius * t - p
    (_, _, miss, _), _ = probe(device, [light], p[None], uniforms(11, 1), (rim / np.linalg.norm(rim))[None])
    assert miss[0, 3] == 0


def test_soft_falloff_irradiance_on_axis_is_I_over_d2_plus_r2(device):
    """A disk of radiance L = I / (pi r^2) facing a surface on its axis at distance d gives it pi L r^2 / (d^2 + r^2)
    = I / (d^2 + r^2), where the sphere of the same radius gives I / d^2 (here 1.56x more): the estimator's mean over
    2^17 samples matches within 5 standard errors of its measured spread, also with the point inside the radius."""
    for height, radius in ((0.8, 0.6), (0.3, 0.6)):
        centre, intensity = np.array([0.0, 0.0, height]), 3.0
        light = point_light(centre, (intensity,) * 3, radius=radius, soft=True)
        (sample, weight, _, _), _ = probe(device, [light], np.zeros((N, 3)), uniforms(12), np.zeros((N, 3)))
        assert (sample[:, 3] > 0).all()
        est = weight[:, 0].astype(np.float64) * sample[:, 2]  # cosine to the surface normal +z
        expect = intensity / (height ** 2 + radius ** 2)
        assert abs(est.mean() - expect) < 5 * est.std() / np.sqrt(N) + 1e-6 * expect, (height, est.mean(), expect)


# --- sun disks -----------------------------------------------------------------------------------------------
SUN_TOWARDS = np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93])  # towards the sun


def sun_disk_coordinates(wi, towards, radius):
    """(rho^2, phi) of directions on the sun's disk of `radius` (tan of its half-angle) at unit distance along
    `towards`: where wi meets the plane perpendicular to `towards` at distance 1, in units of the radius."""
    q = wi / (wi @ towards)[:, None]
    off = q - towards
    t = np.cross(towards, [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    b = np.cross(towards, t)
    x, y = off @ t / radius, off @ b / radius
    return x * x + y * y, np.arctan2(y, x)


def test_sun_disk_samples_cover_its_angle_uniformly_by_area(device):
    """A sun of 12 deg (Blender's Angle, the full diameter) is a disk of radius tan(6 deg) at unit distance, of
    uniform radiance (the convention hit_light shares), sampled uniformly by its area: rho^2 and phi uniform.
    Chi-square over 10 x 12 bins of the disk plus one bin of rho^2 in (1, 4] for directions up to twice the
    radius (a disk sampled twice as wide puts 3/4 of its samples there: soft shadows twice as wide, which only a
    17-minute Cycles comparison noticed). The pdf is d^3 / (pi r^2) (d = |q|, float64), hit_light reports the
    same pdf and radiance along each sampled direction (rel 1e-4), and the weight is radiance / pdf."""
    half = np.radians(6.0)
    r = np.tan(half)
    color = np.array([2.0, 1.5, 1.0])
    sun = sun_light(-SUN_TOWARDS, color, angle=2 * half)
    (sample, weight, _, _), _ = probe(device, [sun], np.zeros((N, 3)), uniforms(11), np.zeros((N, 3)))
    assert (sample[:, 3] > 0).all()
    wi = sample[:, :3].astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(wi, axis=1), 1.0, rtol=1e-5)
    rho2, phi = sun_disk_coordinates(wi, SUN_TOWARDS, r)
    inside = np.histogram2d(rho2, phi, bins=[10, 12], range=[[0, 1], [-np.pi, np.pi]])[0].ravel()
    beyond = np.count_nonzero((rho2 > 1) & (rho2 <= 4))
    counts = np.append(inside, [beyond, N - inside.sum() - beyond])
    expected = np.append(np.full(120, N / 120), [0.0, 0.0])
    stat, bins = chi_square(counts, expected + 1e-9)
    assert beyond <= 1e-4 * N and counts[-1] == 0  # rounding at the rim only
    assert stat < chi_square_bound(bins), stat
    d = 1.0 / (wi @ SUN_TOWARDS)  # |q|
    np.testing.assert_allclose(sample[:, 3], d ** 3 / (np.pi * r * r), rtol=1e-4)
    np.testing.assert_allclose(weight[:, :3], color * (1 / d ** 3)[:, None], rtol=1e-4)
    (_, _, hit, _), _ = probe(device, [sun], np.zeros((N, 3)), uniforms(11), wi)
    inner = rho2 < 1 - 1e-4  # directions on the rim may fall either side in float32
    assert inner.mean() > 0.999 and (hit[inner, 3] > 0).all()
    np.testing.assert_allclose(hit[inner, 3], sample[inner, 3], rtol=1e-4)
    np.testing.assert_allclose(hit[inner, :3], np.broadcast_to(color / (np.pi * r * r), (inner.sum(), 3)),
                               rtol=1e-5)


def test_sun_pdf_integrates_to_one_and_is_zero_outside_the_disk(device):
    """hit_light's pdf for the sun, integrated over directions drawn uniformly from a cone of twice the sun's
    half-angle (float64 solid angle), is 1 within 5 standard errors: what the sampler claims is a density over
    exactly the disk, no wider and no narrower. Directions outside the disk find no sun."""
    half = np.radians(8.0)
    sun = sun_light(-SUN_TOWARDS, (1.0, 1.0, 1.0), angle=2 * half)
    cone = 2 * half
    u = np.random.default_rng(12).random((N, 2))
    cos_t = 1 - u[:, 0] * (1 - np.cos(cone))
    sin_t = np.sqrt(1 - cos_t ** 2)
    t = np.cross(SUN_TOWARDS, [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    b = np.cross(SUN_TOWARDS, t)
    phi = 2 * np.pi * u[:, 1]
    dirs = (cos_t[:, None] * SUN_TOWARDS + sin_t[:, None] * (np.cos(phi)[:, None] * t + np.sin(phi)[:, None] * b))
    (_, _, hit, _), _ = probe(device, [sun], np.zeros((N, 3)), uniforms(12), dirs)
    solid_angle = 2 * np.pi * (1 - np.cos(cone))
    est = hit[:, 3].astype(np.float64) * solid_angle
    assert abs(est.mean() - 1) < 5 * est.std() / np.sqrt(N), est.mean()
    rho2, _ = sun_disk_coordinates(dirs, SUN_TOWARDS, np.tan(half))
    assert (hit[rho2 > 1 + 1e-4, 3] == 0).all() and (hit[rho2 < 1 - 1e-4, 3] > 0).all()


# --- rectangles by solid angle -----------------------------------------------------------------------------------
def rect_cell_solid_angles(p, centre, u, v, cells, sub=64):
    """Float64 solid angle of each of cells x cells parts of the rectangle centre + [-1, 1] u + [-1, 1] v seen
    from p (midpoint rule, sub x sub points per cell)."""
    n = np.cross(u, v)
    n /= np.linalg.norm(n)
    g = (np.arange(cells * sub) + 0.5) / (cells * sub) * 2 - 1
    su, sv = np.meshgrid(g, g, indexing="ij")
    q = centre + su[..., None] * u + sv[..., None] * v
    to = q - p
    d2 = np.sum(to * to, axis=-1)
    cos_l = np.abs(to @ n) / np.sqrt(d2)
    da = 4 * np.linalg.norm(u) * np.linalg.norm(v) / (cells * sub) ** 2
    omega = cos_l / d2 * da
    return omega.reshape(cells, sub, cells, sub).sum(axis=(1, 3))


def test_rectangle_samples_follow_solid_angle(device):
    """A 1 x 2 rectangle 0.35 below-and-beside the shading point (it fills a large, skewed part of the view):
    sampled points, binned 8 x 8 over the rectangle, follow each cell's share of the solid angle (float64
    quadrature; chi-square); the pdf is 1 / solid angle (float32: measured 1e-5, allow 5e-4); hit_light returns
    the same pdf along the sampled directions; the irradiance estimate matches the quadrature within 5 standard
    errors (it has almost no variance: only the surface cosine varies)."""
    centre = np.array([0.0, 0.0, 1.0])
    light = area_light(centre, (0, 0, -1), (1, 0, 0), 1.0, 2.0, (2.0, 2.0, 2.0))
    u, v = light["axis_u"][:3].astype(np.float64), light["axis_v"][:3].astype(np.float64)
    p = np.array([0.3, 0.5, 0.65])
    (sample, weight, _, _), _ = probe(device, [light], np.tile(p, (N, 1)), uniforms(4), np.zeros((N, 3)))
    assert (sample[:, 3] > 0).all()
    wi = sample[:, :3].astype(np.float64)
    q = p + wi * weight[:, 3:4]
    np.testing.assert_allclose(q[:, 2], 1.0, atol=1e-4)  # on the light's plane
    su, sv = (q - centre) @ u / (u @ u), (q - centre) @ v / (v @ v)
    assert np.all(np.abs(su) <= 1 + 1e-4) and np.all(np.abs(sv) <= 1 + 1e-4)
    cells = 8
    omega = rect_cell_solid_angles(p, centre, u, v, cells)
    total = omega.sum()
    np.testing.assert_allclose(sample[:, 3], 1 / total, rtol=5e-4)
    counts, _, _ = np.histogram2d(su, sv, bins=[cells, cells], range=[[-1, 1], [-1, 1]])
    stat, bins = chi_square(counts.ravel(), (omega / total).ravel() * N)
    assert stat < chi_square_bound(bins), stat
    (_, _, hit, _), _ = probe(device, [light], np.tile(p, (N, 1)), uniforms(4), wi)
    np.testing.assert_allclose(hit[:, 3], sample[:, 3], rtol=5e-4)
    # Irradiance on a surface facing up (+z) at p: quadrature of L cos_surface dOmega.
    g = (np.arange(512) + 0.5) / 512 * 2 - 1
    a, b = np.meshgrid(g, g, indexing="ij")
    to = centre + a[..., None] * u + b[..., None] * v - p
    d2 = np.sum(to * to, axis=-1)
    e_quad = float(np.sum(2.0 * (to[..., 2] / np.sqrt(d2)) ** 2 / d2) * 4 * 0.5 * 1.0 / 512 ** 2)
    est = weight[:, 0].astype(np.float64) * sample[:, 2]
    assert abs(est.mean() - e_quad) < 5 * est.std() / np.sqrt(N) + 1e-4 * e_quad, (est.mean(), e_quad)


def test_far_rectangle_falls_back_to_area_sampling_with_matching_pdfs(device):
    """Seen from afar (area / distance^2 below 1e-2) a rectangle is sampled by area: pdf distance^2 / (cos A), and
    hit_light agrees with it (measured 1e-6, allow 1e-4)."""
    light = area_light((0, 0, 5.0), (0, 0, -1), (1, 0, 0), 0.2, 0.3, (1.0, 1.0, 1.0))
    p = np.array([0.4, 0.1, 0.0])
    (sample, weight, _, _), _ = probe(device, [light], np.tile(p, (4096, 1)), uniforms(5, 4096),
                                      np.zeros((4096, 3)))
    wi = sample[:, :3].astype(np.float64)
    dist = weight[:, 3].astype(np.float64)
    np.testing.assert_allclose(sample[:, 3], dist ** 2 / (wi[:, 2] * 0.06), rtol=1e-4)
    (_, _, hit, _), _ = probe(device, [light], np.tile(p, (4096, 1)), uniforms(5, 4096), wi)
    np.testing.assert_allclose(hit[:, 3], sample[:, 3], rtol=1e-4)


# --- the light tree ----------------------------------------------------------------------------------------------
def many_lights(seed=0, count=40):
    rng = np.random.default_rng(seed)
    lights = []
    for i in range(count):
        pos = rng.uniform(-3, 3, 3)
        pos[2] = rng.uniform(0.2, 2.0)
        colour = rng.uniform(0.1, 5.0, 3)
        kind = i % 3
        if kind == 0:
            lights.append(point_light(pos, colour, radius=rng.uniform(0, 0.1)))
        elif kind == 1:
            lights.append(spot_light(pos, rng.normal(size=3), colour, spot_size=rng.uniform(0.3, 2.0), radius=0.05))
        else:
            lights.append(area_light(pos, rng.normal(size=3), (1, 0, 0), rng.uniform(0.1, 1), rng.uniform(0.1, 1),
                                     colour))
    lights.append(sun_light((0.2, 0.3, -1.0), (2.0, 2.0, 2.0), angle=0.05))
    return lights


def emissive_triangles():
    return np.concatenate([quad((-1, -1, 2.5), (0.5, 0, 0), (0, 0.5, 0)),
                           quad((2, 1, 0.5), (0, 0.3, 0), (0, 0, 0.3))]).astype(np.float32)


def test_tree_choice_follows_its_pdf_and_the_pdfs_sum_to_one(device):
    """40 local lights of every kind, 4 emissive triangles and a sun. At each of 6 shading points, with a random
    receiver normal (one-sided, or two-sided for a refracting surface, alternately): choose_emitter's picks follow the probabilities emitter_pick_probability gives every emitter, plus
    the walks that end at an inner node whose children both have zero importance at p (no light; the node's own
    bound was looser), which take exactly the probability missing from the sum (chi-square over the emitters
    and that outcome); the probability choose_emitter reports for its pick is the one emitter_pick_probability
    recomputes (the same float operations: allow 1e-6)."""
    lights = many_lights()
    tris = emissive_triangles()
    rng = np.random.default_rng(9)
    kw = dict(triangles=tris, emission=[3.0, 3.0, 3.0], world=(0.2, 0.3, 0.4))
    for i, point in enumerate(rng.uniform(-3, 3, (6, 3))):
        point[2] = abs(point[2]) * 0.3
        normal = rng.normal(size=3)
        kw["normals"] = [*(normal / np.linalg.norm(normal)), i % 2]
        n = N // 2
        u = np.zeros((n, 4))
        u[:, 2] = rng.random(n)
        (_, _, _, pick), ls = probe(device, lights, np.tile(point, (n, 1)), u, np.zeros((n, 3)), **kw)
        k = len(ls.emitters)
        probs = np.zeros(k)
        for e in range(k):
            (_, _, _, pe), _ = probe(device, lights, point[None], np.zeros((1, 4)), np.zeros((1, 3)), light_index=e,
                                     **kw)
            probs[e] = pe[0, 3]
        assert probs.sum() <= 1 + 1e-5 and probs.sum() > 0.5, probs.sum()
        chosen = pick[:, 0].astype(np.int64)
        found = chosen >= 0
        np.testing.assert_allclose(pick[found, 1], pick[found, 2], rtol=1e-6)
        np.testing.assert_allclose(pick[found, 1], probs[chosen[found]], rtol=1e-5)
        counts = np.append(np.bincount(chosen[found], minlength=k), np.count_nonzero(~found))
        expected = np.append(probs, max(1 - probs.sum(), 0.0)) * n
        stat, bins = chi_square(counts.astype(np.float64), expected)
        assert stat < chi_square_bound(bins), (point, stat)


def test_receiver_below_the_light_horizon_never_picks_it_unless_two_sided(device):
    """A point light 1 below a surface and a sun overhead. Facing up (a reflecting receiver) the lamp is never
    picked: every sample goes to the sun; facing down, the sun is behind the surface and every sample goes to the
    lamp; for a refracting receiver (two-sided) both are picked, each by its irradiance at normal incidence
    (lamp I / d^2 = 5 against the sun's 1, in luminance)."""
    lamp = point_light((0, 0, -1), (5.0, 5.0, 5.0), radius=0.05)
    sun = sun_light((0, 0, -1), (1.0, 1.0, 1.0))
    u = np.zeros((2000, 4))
    u[:, 2] = np.random.default_rng(2).random(2000)
    pts = np.zeros((2000, 3))
    (_, _, _, one), _ = probe(device, [lamp, sun], pts, u, pts, normals=[0, 0, 1, 0])
    assert (one[:, 0] == 1).all() and one[0, 3] == 0
    (_, _, _, facing), _ = probe(device, [lamp, sun], pts, u, pts, normals=[0, 0, -1, 0])
    assert (facing[:, 0] == 0).all() and facing[0, 3] == 1
    (_, _, _, two), _ = probe(device, [lamp, sun], pts, u, pts, normals=[0, 0, 1, 1])
    assert set(two[:, 0].astype(int)) == {0, 1}
    # The lamp's sphere (radius 0.05 at distance 1) widens its node's receiver bound: still cos 0 = 1 here.
    np.testing.assert_allclose(two[0, 3], 5.0 / 6.0, rtol=1e-5)


def test_suns_behind_the_receiver_are_never_picked_and_the_choice_follows_its_pdf(device):
    """Two suns (directions 20 deg apart, one with a 10 deg disk) and local lights of every kind: for receivers
    facing away from both suns by more than the cone holding them (and their disks), the suns' pick probability
    is 0 and no sample picks them; for receivers facing them, or two-sided, they are picked, and at every
    receiver choose_emitter's picks follow emitter_pick_probability (chi-square, as
    test_tree_choice_follows_its_pdf_and_the_pdfs_sum_to_one), whose sum is 1."""
    lights = many_lights(seed=3, count=12)[:-1]
    suns = [sun_light((0.0, 0.0, -1.0), (2.0, 2.0, 2.0)),
            sun_light((np.sin(0.35), 0.0, -np.cos(0.35)), (1.0, 1.0, 1.0), angle=np.radians(20))]
    lights = lights + suns
    k = len(lights)
    point = np.array([0.5, -0.3, 0.4])
    rng = np.random.default_rng(5)
    away = [0.0, 0.0, -1.0, 0.0]
    tilted = np.array([np.sin(1.2), 0.0, np.cos(1.2)])
    for normal in (away, [0.0, 0.0, 1.0, 0.0], [*tilted, 0.0], [0.0, 0.0, -1.0, 1.0]):
        n = N // 2
        u = np.zeros((n, 4))
        u[:, 2] = rng.random(n)
        (_, _, _, pick), _ = probe(device, lights, np.tile(point, (n, 1)), u, np.zeros((n, 3)), normals=normal)
        probs = np.array([probe(device, lights, point[None], np.zeros((1, 4)), np.zeros((1, 3)), light_index=e,
                                normals=normal)[0][3][0, 3] for e in range(k)])
        chosen = pick[:, 0].astype(np.int64)
        found = chosen >= 0
        sun_picked = np.isin(chosen, [k - 2, k - 1]).mean()
        if normal is away:
            assert probs[-2:].max() == 0 and sun_picked == 0
        else:
            assert probs[-2:].min() > 0 and sun_picked > 0
        assert abs(probs.sum() + (~found).mean() - 1) < 6 * np.sqrt(1.0 / n) + 1e-5, probs.sum()
        counts = np.append(np.bincount(chosen[found], minlength=k), np.count_nonzero(~found))
        expected = np.append(probs, max(1 - probs.sum(), 0.0)) * n
        stat, bins = chi_square(counts.astype(np.float64), expected)
        assert stat < chi_square_bound(bins), (normal, stat)


def test_split_groups_choose_within_their_own_group_by_its_pdf(device):
    """Split light groups (a scene with local and distant emitters: one light sample from each group at every
    vertex). Local lights of every kind, emissive triangles and two suns: the local group's sample picks only local
    emitters and the distant group's only suns, each following the probabilities emitter_pick_probability gives
    under split groups (chi-square, as test_tree_choice_follows_its_pdf_and_the_pdfs_sum_to_one), which sum to 1
    within each group (the local one's with the walks that find no light), and the probability reported for a
    pick is the one recomputed for MIS (same float operations: 1e-6). The scene does split by default."""
    lights = many_lights(seed=4, count=12)[:-1]
    suns = [sun_light((0.0, 0.0, -1.0), (2.0, 2.0, 2.0)),
            sun_light((np.sin(0.35), 0.0, -np.cos(0.35)), (1.0, 1.0, 1.0), angle=np.radians(20))]
    lights = lights + suns
    kw = dict(triangles=emissive_triangles(), emission=[3.0, 3.0, 3.0], split=True)
    rng = np.random.default_rng(8)
    point = np.array([0.3, 0.2, 0.5])
    n = N // 2
    for normal in ([0.0, 0.0, 1.0, 0.0], [0.0, 0.0, -1.0, 1.0]):
        kw["normals"] = normal
        for group in (1, 2):
            u = np.zeros((n, 4))
            u[:, 2], u[:, 3] = rng.random(n), group
            (_, _, _, pick), ls = probe(device, lights, np.tile(point, (n, 1)), u, np.zeros((n, 3)), **kw)
            assert ls.split_groups
            k = len(ls.emitters)
            distant = np.zeros(k, bool)
            distant[len(lights) - 2:len(lights)] = True  # the suns are the last analytic lights
            probs = np.array([probe(device, lights, point[None], np.zeros((1, 4)), np.zeros((1, 3)), light_index=e,
                                    **kw)[0][3][0, 3] for e in range(k)])
            chosen = pick[:, 0].astype(np.int64)
            found = chosen >= 0
            own = distant if group == 2 else ~distant
            assert own[chosen[found]].all(), "a sample chose outside its group"
            np.testing.assert_allclose(pick[found, 1], pick[found, 2], rtol=1e-6)
            group_probs = np.where(own, probs, 0.0)
            if group == 2:
                assert found.all()
                np.testing.assert_allclose(group_probs.sum(), 1.0, rtol=1e-5)
            assert group_probs.sum() <= 1 + 1e-5 and group_probs.sum() > 0.5, group_probs.sum()
            counts = np.append(np.bincount(chosen[found], minlength=k)[own], np.count_nonzero(~found))
            expected = np.append(group_probs[own], max(1 - group_probs.sum(), 0.0)) * n
            stat, bins = chi_square(counts.astype(np.float64), expected)
            assert stat < chi_square_bound(bins), (normal, group, stat)


def test_tree_never_picks_a_light_that_cannot_reach_the_point(device):
    """Behind an area light (one-sided), its pick probability is 0, and with only that light and a sun, every
    sample goes to the sun; in front of it, both are picked."""
    area = area_light((0, 0, 1), (0, 0, -1), (1, 0, 0), 0.5, 0.5, (5.0, 5.0, 5.0))
    sun = sun_light((0, 0, -1), (1.0, 1.0, 1.0))
    u = np.zeros((2000, 4))
    u[:, 2] = np.random.default_rng(1).random(2000)
    (_, _, _, behind), _ = probe(device, [area, sun], np.tile([0.0, 0.0, 3.0], (2000, 1)), u, np.zeros((2000, 3)))
    assert (behind[:, 0] == 1).all() and behind[0, 3] == 0
    (_, _, _, front), _ = probe(device, [area, sun], np.tile([0.0, 0.0, 0.0], (2000, 1)), u, np.zeros((2000, 3)))
    assert 0 < front[0, 3] < 1 and set(front[:, 0].astype(int)) == {0, 1}


def _tree_children(tree):
    """{inner node: first child} and {leaf node: emitter} of a LIGHT_TREE_NODE array."""
    refs = tree["bounds_max"][:, 3].view(np.int32)
    return {i: int(r) for i, r in enumerate(refs) if r >= 0}, {i: int(-r - 1) for i, r in enumerate(refs) if r < 0}


def _leaf_depths(tree):
    inner, leaves = _tree_children(tree)
    depth, stack = {}, [(0, 0)]
    while stack:
        node, d = stack.pop()
        if node in leaves:
            depth[leaves[node]] = d
        else:
            stack += [(inner[node], d + 1), (inner[node] + 1, d + 1)]
    return depth


def grid_lights(seed=7):
    """The equal-error many_lights layout: 10 x 10 point lights 1 apart, at heights 0.25-0.75."""
    rng = np.random.default_rng(seed)
    return [point_light((-4.5 + i, -4.5 + j, 0.25 + 0.5 * rng.random()), rng.uniform(0.2, 1.0, 3), radius=0.03)
            for j in range(10) for i in range(10)]


def test_tree_splits_a_flat_grid_of_lights_across_it():
    """A 10 x 10 grid of lights 1 apart whose heights vary by 0.5: every inner node of 4 or more lights splits
    them into two groups side by side (their boxes are apart along x or y), not into a high and a low layer that
    each span the grid (which a Morton code scaled to each axis's own extent did: its height bit came first)."""
    scene = SceneArrays(triangles=np.zeros((0, 3, 3), np.float32), material_ids=np.zeros(0, np.int32),
                        material_albedo=[[0.5] * 3], material_emission=[[0, 0, 0]],
                        lights=light_table(grid_lights())).normalized()
    tree = build_light_sampling(scene).tree
    inner, leaves = _tree_children(tree)
    counts = {}

    def count(node):
        counts[node] = 1 if node in leaves else count(inner[node]) + count(inner[node] + 1)
        return counts[node]

    count(0)
    lo, hi = tree["bounds_min"][:, :3], tree["bounds_max"][:, :3]
    checked = 0
    for node, first in inner.items():
        if counts[node] < 4:
            continue
        a, b = first, first + 1
        apart = (hi[a, :2] < lo[b, :2]) | (hi[b, :2] < lo[a, :2])
        assert apart.any(), (node, lo[a], hi[a], lo[b], hi[b])
        checked += 1
    assert checked >= 20


def test_tree_stays_within_32_levels_where_spatial_splits_would_not(device):
    """Emitters at 2^j / 512 (j = 0..9) along each axis and 64 more at the origin: their Morton codes differ
    from the origin's in one bit each, from bit 3 to bit 29, so splitting at the highest differing bit would peel
    them off one level at a time and reach the cluster at the origin (one code, six more levels by halving) 33
    levels deep; the builder halves instead where a spatial split would not fit the trails' 32 levels. Every leaf
    is at most 31 deep and has its own trail, and the choice at a point follows the probabilities the trails give
    (chi-square, as test_tree_choice_follows_its_pdf_and_the_pdfs_sum_to_one)."""
    positions = [np.eye(3)[a] * 2.0 ** j / 512 for j in range(10) for a in range(3)] + [np.zeros(3)] * 64
    lights = [point_light(x, (1.0, 1.0, 1.0), radius=0.0) for x in positions]
    scene = SceneArrays(triangles=np.zeros((0, 3, 3), np.float32), material_ids=np.zeros(0, np.int32),
                        material_albedo=[[0.5] * 3], material_emission=[[0, 0, 0]],
                        lights=light_table(lights)).normalized()
    ls = build_light_sampling(scene)
    depth = _leaf_depths(ls.tree)
    assert sorted(depth) == list(range(len(lights)))
    assert max(depth.values()) <= 31
    trails = ls.emitters.view(np.uint32).reshape(-1, 12)[:, 11]
    paths = {(int(trails[e]) & ((1 << d) - 1), d) for e, d in depth.items()}
    assert len(paths) == len(lights)
    point = np.array([0.3, 0.5, 0.2])
    n = N // 2
    u = np.zeros((n, 4))
    u[:, 2] = np.random.default_rng(4).random(n)
    (_, _, _, pick), _ = probe(device, lights, np.tile(point, (n, 1)), u, np.zeros((n, 3)))
    probs = np.array([probe(device, lights, point[None], np.zeros((1, 4)), np.zeros((1, 3)), light_index=e)[0][3][0, 3]
                      for e in range(len(lights))])
    np.testing.assert_allclose(probs.sum(), 1.0, rtol=1e-5)
    chosen = pick[:, 0].astype(np.int64)
    assert (chosen >= 0).all()
    stat, bins = chi_square(np.bincount(chosen, minlength=len(lights)).astype(np.float64), probs * n)
    assert stat < chi_square_bound(bins), stat
