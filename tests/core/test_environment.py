"""Equirectangular environment worlds: the kernel's lookup and importance sampling (kernels/environment.cl) against
float64 numpy references (core/environment.py and quadrature), and rendered irradiance against the analytic
integral of the map."""

import numpy as np
import pytest

from addon.core import Camera, RenderSettings, Renderer, SceneArrays, light_table, look_at, point_light
from addon.core import environment as env
from addon.core import gpu_types as gt
from addon.core.integrator import world_distribution
from addon.core.procedural import quad
from addon.core.textures import Texture, pack_textures
from tests.core.bsdf_probe import fibonacci_sphere
from tests.core.probes import probe_program


def rotation_about(axis, angle):
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def hot_spot_map(width=64, height=32, background=(0.4, 0.5, 0.6), spot=(3000.0, 2500.0, 2000.0), at=(40, 22),
                 lower=None, interpolation="Closest", seed=0):
    """An (height, width) map: a mildly varying sky, one bright texel (a sun), optionally another colour for the
    lower hemisphere (rows below the horizon)."""
    rng = np.random.default_rng(seed)
    px = np.ones((height, width, 4), np.float32)
    px[..., :3] = np.asarray(background, np.float32) * rng.uniform(0.5, 1.5, (height, width, 1))
    if lower is not None:
        px[:height // 2, :, :3] = lower
    px[at[1], at[0], :3] = spot
    return Texture(px, interpolation, "REPEAT", "hot spot")


def probe_world(device, texture, color=(1.0, 1.0, 1.0), rotation=np.eye(3), dirs=None, u=None, table=True):
    """Run kernels/environment.cl's world_probe: ((N, 3) radiance along dirs, (N,) pdf of dirs, (M, 3) directions
    drawn from u, (M,) their pdf), in world coordinates."""
    scene = SceneArrays(textures=[texture], world_texture=0, world_color=np.asarray(color, np.float32),
                        world_rotation=rotation)
    cdf, size = world_distribution(scene) if table else (np.zeros(1, np.float32), (0, 0))
    params = np.zeros((), gt.RENDER_PARAMS)
    params["world"][:3] = color
    params["world_x"][:3], params["world_y"][:3], params["world_z"][:3] = np.asarray(rotation, np.float32)
    params["world_map"] = (0, *size, 0)
    info, texels = pack_textures([texture.validated()])
    dirs = np.zeros((1, 3)) if dirs is None else dirs
    u = np.zeros((1, 2)) if u is None else u
    n = max(len(dirs), len(u))
    f4 = lambda a: np.concatenate([np.broadcast_to(np.asarray(a, np.float32), (n, a.shape[1])),
                                   np.zeros((n, 4 - a.shape[1]), np.float32)], axis=1)
    prog = probe_program(device)
    kernel = device.kernels(prog)["world_probe"]
    bufs = [device.upload(np.array([params])), device.upload(info), device.upload(texels), device.upload(cdf),
            device.upload(f4(dirs)), device.upload(f4(u))]
    outs = [device.empty(n * 16) for _ in range(2)]
    kernel(device.queue, ((n + 63) // 64 * 64,), (64,), *bufs, *outs, np.int32(n))
    rad, smp = np.empty((n, 4), np.float32), np.empty((n, 4), np.float32)
    device.cl.enqueue_copy(device.queue, rad, outs[0])
    device.cl.enqueue_copy(device.queue, smp, outs[1])
    return rad[:len(dirs), :3], rad[:len(dirs), 3], smp[:len(u), :3], smp[:len(u), 3]


# --- mapping and lookup --------------------------------------------------------------------------------------------
def test_equirectangular_mapping_round_trips_and_follows_blenders_axes():
    """u = 0.5 looks along +x, 0.25 along +y, 0 along -x; v = 1 at the zenith, 0.5 on the horizon."""
    uv = np.random.default_rng(1).uniform(0.001, 0.999, (1000, 2))
    np.testing.assert_allclose(env.direction_to_uv(env.uv_to_direction(uv)), uv, atol=1e-12)
    axes = np.array([[1, 0, 0], [0, 1, 0], [-1, 1e-12, 0], [0, -1, 0], [0, 0, 1], [0.6, 0, 0.8]])
    expect = [[0.5, 0.5], [0.25, 0.5], [0.0, 0.5], [0.75, 0.5], [None, 1.0], [0.5, 0.5 + np.arcsin(0.8) / np.pi]]
    got = env.direction_to_uv(axes)
    for (eu, ev), (gu, gv) in zip(expect, got):
        assert (eu is None or abs(gu - eu) < 1e-9) and abs(gv - ev) < 1e-9


@pytest.mark.parametrize("interpolation", ["Linear", "Closest"])
def test_kernel_lookup_matches_float64_reference(device, interpolation):
    """Directions (Fibonacci sphere plus the neighbourhoods of the map's poles, where rows wrap) through a rotation
    into a random 24 x 12 map: the kernel's radiance equals strength x the float64 bilinear / closest lookup at
    the mapped uv. Float32
    rotation, atan2 and texel weights: 3e-4 relative (measured worst 1.2e-4, next to a pole, where rounding the
    direction moves u by ~eps / cos(elevation)); directions whose uv lands within 1e-4 texel of a Closest texel edge
    may pick the neighbour, so those are left out."""
    rng = np.random.default_rng(2)
    px = np.concatenate([rng.uniform(0, 4, (12, 24, 3)), np.ones((12, 24, 1))], axis=2).astype(np.float32)
    tex = Texture(px, interpolation, "REPEAT")
    rotation = rotation_about((0.3, -0.5, 0.8), 1.1)
    poles = np.concatenate([rng.normal(0, 0.02, (50, 3)) + [0, 0, 1], rng.normal(0, 0.02, (50, 3)) - [0, 0, 1]])
    dirs = np.concatenate([fibonacci_sphere(4000), poles @ rotation])  # world directions near the map's poles
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    color = (2.0, 1.5, 0.5)
    radiance, _, _, _ = probe_world(device, tex, color, rotation, dirs=dirs)
    uv = env.direction_to_uv(dirs @ rotation.T)
    expect = np.asarray(color) * env.lookup(tex, uv)[:, :3]
    keep = np.ones(len(dirs), bool)
    if interpolation == "Closest":
        frac = np.stack([uv[:, 0] * 24, uv[:, 1] * 12], axis=1) % 1.0
        keep = ((frac > 1e-4) & (frac < 1 - 1e-4)).all(axis=1)
    np.testing.assert_allclose(radiance[keep], expect[keep], rtol=3e-4, atol=1e-5)


@pytest.mark.parametrize("interpolation", ["Linear", "Closest"])
def test_kernel_lookup_of_a_ramp_is_the_ramp(device, interpolation):
    """A truth that does not go through core/environment.py (the float64 mirror the test above compares with):
    a map whose texel (i, j) holds (i, j, 1) seen through a rotation. Linear interpolation of a linear function
    is that function, so between the first and last texel centres (away from where Repeat wraps) the kernel
    returns (u w - 1/2, v h - 1/2); Closest returns the floor of (u w, v h). Directions come from
    uv drawn here and mapped with Blender's convention written out (u = 0.5 looks along +x, v = 1 at the zenith)."""
    w, h = 24, 12
    jj, ii = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    px = np.stack([ii, jj, np.ones_like(ii), np.ones_like(ii)], axis=-1).astype(np.float32)
    tex = Texture(px, interpolation, "REPEAT")
    rotation = rotation_about((0.3, -0.5, 0.8), 1.1)
    rng = np.random.default_rng(5)
    uv = np.stack([rng.uniform(0.6 / w, 1 - 0.6 / w, 3000), rng.uniform(0.6 / h, 1 - 0.6 / h, 3000)], axis=1)
    phi, elevation = (0.5 - uv[:, 0]) * 2 * np.pi, (uv[:, 1] - 0.5) * np.pi
    local = np.stack([np.cos(elevation) * np.cos(phi), np.cos(elevation) * np.sin(phi), np.sin(elevation)], axis=1)
    radiance, _, _, _ = probe_world(device, tex, rotation=rotation, dirs=local @ rotation)
    x, y = uv[:, 0] * w, uv[:, 1] * h
    if interpolation == "Linear":
        expect = np.stack([x - 0.5, y - 0.5], axis=1)
        np.testing.assert_allclose(radiance[:, :2], expect, atol=2e-3)
    else:
        keep = ((x % 1 > 1e-3) & (x % 1 < 1 - 1e-3) & (y % 1 > 1e-3) & (y % 1 < 1 - 1e-3))
        np.testing.assert_array_equal(radiance[keep, :2], np.stack([np.floor(x), np.floor(y)], axis=1)[keep])
    np.testing.assert_allclose(radiance[:, 2], 1.0, rtol=1e-6)


# --- the importance table ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("interpolation", ["Linear", "Closest"])
def test_cell_weights_are_mean_luminance_times_solid_angle(interpolation):
    """Each cell's weight / its solid angle equals the mean over the cell of the interpolated luminance, against
    midpoint quadrature (48 x 48 points per cell) of the float64 lookup, at the texture's resolution and on a
    coarser grid than the texture (as big maps get); the cells' solid angles tile the sphere (4 pi). At 48 points
    per cell the quadrature patches' edges fall on the texel centres, where the bilinear interpolant has its kinks,
    so midpoint quadrature is exact too: agreement to 1e-9 (with 24 points the patches straddle kinks on the
    coarse grid and quadrature alone is 1.6% off, which is how this was checked)."""
    rng = np.random.default_rng(3)
    px = np.concatenate([rng.uniform(0, 1, (8, 16, 3)) ** 3, np.ones((8, 16, 1))], axis=2).astype(np.float32)
    px[5, 11, :3] = 50.0
    tex = Texture(px, interpolation, "REPEAT")
    white = Texture(np.ones((8, 16, 4), np.float32), "Closest", "REPEAT")
    for width, height in ((16, 8), (6, 3)):
        m = 48
        u = (np.arange(width * m) + 0.5) / (width * m)
        v = (np.arange(height * m) + 0.5) / (height * m)
        uu, vv = np.meshgrid(u, v)
        lum = env.lookup(tex, np.stack([uu, vv], axis=-1))[..., :3] @ env.LUMINANCE
        mean = lum.reshape(height, m, width, m).mean(axis=(1, 3))
        solid_angle = env.cell_weights(white, size=(width, height))  # luminance 1 everywhere
        assert abs(solid_angle.sum() - 4 * np.pi) < 1e-9
        np.testing.assert_allclose(env.cell_weights(tex, size=(width, height)) / solid_angle, mean, rtol=1e-9)


def test_pdf_integrates_to_one_over_the_sphere(device):
    """The kernel's pdf of directions on a uv grid 4 x 4 times finer than the table, times the exact solid angle of
    each grid patch (2 pi^2 cos(elevation) du dv at its centre; the pdf is constant on each patch), sums to 1 to
    float32 precision; a Fibonacci-sphere Monte Carlo estimate of the same integral on a smooth map agrees
    within its quadrature error (1%)."""
    tex = hot_spot_map(width=32, height=16, at=(20, 11), interpolation="Linear")
    m = 4
    u = (np.arange(32 * m) + 0.5) / (32 * m)
    v = (np.arange(16 * m) + 0.5) / (16 * m)
    uu, vv = np.meshgrid(u, v)
    dirs = env.uv_to_direction(np.stack([uu, vv], axis=-1).reshape(-1, 2))
    _, pdf, _, _ = probe_world(device, tex, dirs=dirs)
    solid_angle = 2 * np.pi ** 2 * np.cos((vv.reshape(-1) - 0.5) * np.pi) / (32 * m * 16 * m)
    assert abs(float(np.sum(pdf * solid_angle)) - 1.0) < 1e-4

    smooth = hot_spot_map(width=32, height=16, spot=(1.0, 1.0, 1.0), at=(3, 3), interpolation="Linear")
    sphere = fibonacci_sphere(200_000)
    _, pdf, _, _ = probe_world(device, smooth, dirs=sphere)
    assert abs(float(pdf.mean() * 4 * np.pi) - 1.0) < 0.01


def test_samples_follow_the_pdf_and_report_it(device):
    """200k directions drawn by the kernel from random numbers: per-cell counts against the table's cell
    probabilities (chi-square, p > 1e-4), each sample's pdf equal to world_direction_pdf at it and to the float64
    reference, and the drawn directions map back to where the float64 sampling reference puts them. A rotation
    is applied, so both ways through it are checked."""
    tex = hot_spot_map(width=32, height=16, at=(20, 11), spot=(300.0, 300.0, 300.0), interpolation="Linear")
    rotation = rotation_about((1.0, 2.0, 0.5), 0.7)
    n = 200_000
    u = np.random.default_rng(4).uniform(0, 1, (n, 2)).astype(np.float32)
    _, _, drawn, pdf = probe_world(device, tex, rotation=rotation, u=u)
    assert (pdf > 0).all()

    table, size = env.build_table(tex)
    local = drawn.astype(np.float64) @ rotation.T
    ref_uv, _ = env.sample_uv(table, size, u[:, 0], u[:, 1])
    # A direction drawn on a cell's edge (float32 on the device; its angles' cos and sin within 2.5e-7,
    # kernels/geometry.cl unit_circle) may round into the neighbouring cell, whose pdf the lookups then report
    # (1 of 200k did, in each comparison below): samples within 2e-6 cells of an edge (a few float32 ulps of uv)
    # are left out of the pdf comparisons. Uniformly about n x 2 dims x 4e-6 = 1.6 of them are expected; more
    # than 12 would mean the kernel piles samples onto edges.
    cell = ref_uv * np.asarray(size, np.float64)
    on_edge = (np.abs(cell - np.round(cell)) < 2e-6).any(axis=1)
    assert on_edge.sum() <= 12
    _, pdf_again, _, _ = probe_world(device, tex, rotation=rotation, dirs=drawn)
    np.testing.assert_allclose(pdf_again[~on_edge], pdf[~on_edge], rtol=2e-3)
    np.testing.assert_allclose(env.direction_pdf(table, size, local)[~on_edge], pdf[~on_edge], rtol=2e-3)
    got_uv = env.direction_to_uv(local)
    du = (got_uv[:, 0] - ref_uv[:, 0] + 0.5) % 1.0 - 0.5  # u wraps
    assert np.abs(du).max() < 1e-4 and np.abs(got_uv[:, 1] - ref_uv[:, 1]).max() < 1e-4

    width, height = size
    i = np.clip((got_uv[:, 0] * width).astype(int), 0, width - 1)
    j = np.clip((got_uv[:, 1] * height).astype(int), 0, height - 1)
    counts = np.bincount(j * width + i, minlength=width * height)
    weights = env.cell_weights(tex).reshape(-1)
    expect = n * weights / weights.sum()
    used = expect > 5  # chi-square needs a few expected counts per cell; the rest are pooled
    stat = float((((counts - expect) ** 2)[used] / expect[used]).sum())
    dof = int(used.sum()) - 1
    # Chi-square with hundreds of degrees of freedom is close to normal (mean dof, variance 2 dof): 4 sigma
    # is a false-alarm chance of ~3e-5.
    z = (stat - dof) / np.sqrt(2 * dof)
    pooled, pooled_expect = counts[~used].sum(), expect[~used].sum()
    print(f"\nchi-square {stat:.1f} over {dof} degrees of freedom (z = {z:.2f}); pooled cells {pooled} against "
          f"{pooled_expect:.1f} expected")
    assert z < 4.0 and abs(pooled - pooled_expect) <= 4 * np.sqrt(pooled_expect) + 1


# --- rendered against the analytic integral ------------------------------------------------------------------------
ALBEDO = 0.6
RES = 24


def plane_under(texture, color=(1.0, 1.0, 1.0), lights=()):
    """A diffuse plane z = 0 facing up, seen straight down by an orthographic camera; nothing else in the scene,
    so every pixel's expected radiance is albedo / pi x the irradiance from the upper hemisphere. (Rays leaving
    the plane upwards never meet it again, so it need only cover the view; a small plane also keeps the scene's
    bounding sphere, and with it the world's share of light samples, small next to a point light.)"""
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    return SceneArrays(triangles=quad((-2, -2, 0), (4, 0, 0), (0, 4, 0)), material_albedo=[[ALBEDO] * 3],
                       material_emission=[[0, 0, 0]], lights=light_table(list(lights)), camera=cam,
                       textures=[texture], world_texture=0, world_color=np.asarray(color, np.float32))


def closest_map_irradiance(texture, color=(1.0, 1.0, 1.0)):
    """Exact irradiance on an upward plane from a Closest-interpolated map: each texel of the upper hemisphere
    sends L x integral of cos(theta) over its cell = L x dphi x (sin^2 e1 - sin^2 e0) / 2."""
    px = np.asarray(texture.pixels, np.float64)[..., :3]
    h, w = px.shape[:2]
    e = (np.arange(h + 1) / h - 0.5) * np.pi
    # Rows wholly above the horizon (h is even, so one row edge lies on it); the plane sees nothing below.
    band = np.where(e[:-1] >= 0, 0.5 * (np.sin(e[1:]) ** 2 - np.sin(e[:-1]) ** 2), 0.0)
    return np.asarray(color) * (px * band[:, None, None] * (2 * np.pi / w)).sum(axis=(0, 1))


def render_plane(scene, samples, seed=0, table=True):
    renderer = Renderer(scene)
    if not table:  # the same world, drawn cosine-weighted about the normal instead of from the luminance table
        renderer.on_device.world_cdf_size = (0, 0)
    film = renderer.render(RenderSettings(width=RES, height=RES, samples=samples, seed=seed, max_bounces=2,
                                          filter_width=1e-4))
    return film.read_combined()[..., :3].astype(np.float64)


def test_plane_under_a_map_gets_the_analytic_irradiance(device):
    """A sun-like texel, a varying sky and a bright lower hemisphere that the plane must not see (samples below the
    surface are dropped), plus a point light so the world's pick probability is below 1 and MIS has to weigh
    both: the image mean equals albedo / pi x (the map's exact cosine integral + the point light's irradiance at
    each pixel) within 4 standard errors of a fixed noise model (plus 0.1% for float32 sums): the standard error
    of the image mean measured from the pixels' spread at 16 samples, seed 0, was 1.04-1.16% of the expectation
    per channel; the bound uses 1.2%, and the spread must stay below 1.5x that (a noisier sampler fails instead
    of widening its own bound)."""
    tex = hot_spot_map(lower=(5.0, 5.0, 5.0))
    color = (0.7, 0.8, 0.9)
    light_pos, intensity = np.array([0.0, 0.0, 3.0]), np.array([20.0, 20.0, 20.0])
    img = render_plane(plane_under(tex, color, [point_light(light_pos, intensity)]), samples=16)
    c = (np.arange(RES) + 0.5) / RES * 2 - 1
    x, y = np.meshgrid(c, -c)
    r2 = x ** 2 + y ** 2 + light_pos[2] ** 2
    point = (light_pos[2] / np.sqrt(r2) / r2)[..., None] * intensity
    expect = ALBEDO / np.pi * (closest_map_irradiance(tex, color) + point)
    residual = img - expect
    standard_error = residual.std(axis=(0, 1)) / np.sqrt(RES * RES)
    mean_expect = expect.mean(axis=(0, 1))
    print(f"\nplane: mean {img.mean(axis=(0, 1)).round(4)}, expected {mean_expect.round(4)}, "
          f"standard error {(standard_error / mean_expect).round(5)} of the expectation")
    model = 0.012 * mean_expect
    assert (standard_error < 1.5 * model).all(), standard_error / mean_expect
    assert (np.abs(residual.mean(axis=(0, 1))) <= 4 * model + 1e-3 * mean_expect).all()


def test_importance_sampling_beats_cosine_sampling_at_equal_samples(device):
    """The hot-spot plane at 4 samples per pixel, with the luminance table and with cosine-weighted world
    sampling (the same kernel with the table switched off), each against the exact irradiance: per-pixel RMSE.
    Measured (PoCL, seeds 1, 2, 3, 7): table 0.60-0.63, cosine 19-22, ratio 32-36 (the sun texel gives 83-92%
    of the irradiance per channel and a cosine sample finds it once in ~700 tries); assert a ratio above 10."""
    tex = hot_spot_map()
    scene = plane_under(tex)
    expect = ALBEDO / np.pi * closest_map_irradiance(tex)
    errors = {}
    for table in (True, False):
        img = render_plane(scene, samples=4, seed=7, table=table)
        errors[table] = float(np.sqrt(np.mean((img - expect) ** 2)))
        print(f"\n{'table' if table else 'cosine'}: RMSE {errors[table]:.4g} (expected {expect.round(4)}, "
              f"mean {img.mean(axis=(0, 1)).round(4)})")
    ratio = errors[False] / errors[True]
    print(f"RMSE ratio cosine / table: {ratio:.3g}")
    assert ratio > 10.0


def test_world_share_of_light_samples_follows_the_maps_mean():
    """Next to a sun (the other distant emitter), a textured world's share of the distant light samples is its
    irradiance estimate pi x luminance(mean x strength) against the sun's, where the map's solid-angle mean colour
    matches fine quadrature of the float64 lookup (2048 x 1024 points, within 0.2%: the estimate treats
    cos(elevation) as constant across a texel row). A constant world is not light-sampled (share 0: bounces find
    it, as Cycles disables background MIS for a constant world)."""
    from addon.core.gpu_types import LUMINANCE
    from addon.core.light_sampling import build_light_sampling
    from addon.core.lights import sun_light
    tex = hot_spot_map(interpolation="Linear")
    n = 1024
    uu, vv = np.meshgrid((np.arange(2 * n) + 0.5) / (2 * n), (np.arange(n) + 0.5) / n)
    weight = np.cos((vv - 0.5) * np.pi)[..., None]
    quadrature = (env.lookup(tex, np.stack([uu, vv], axis=-1))[..., :3] * weight).sum(axis=(0, 1)) / weight.sum()
    mean = env.mean_color(tex)
    np.testing.assert_allclose(mean, quadrature, rtol=2e-3)

    strength = np.array([0.5, 0.7, 0.9], np.float32)
    sun_e = 1.5
    sun = sun_light((0.1, 0.2, -1.0), (sun_e,) * 3)
    textured = plane_under(tex, strength, [sun]).normalized()
    world_e = np.pi * float((strength * quadrature) @ LUMINANCE)
    share = build_light_sampling(textured).world_share
    assert 0.05 < share < 0.95
    np.testing.assert_allclose(share, world_e / (world_e + sun_e), rtol=3e-3)
    constant = plane_under(tex, strength * mean, [sun])
    constant.world_texture = -1
    assert build_light_sampling(constant.normalized()).world_share == 0.0
