"""Light Paths > Caustics (Filter Glossy, Reflective and Refractive Caustics): the blur rule against a float64
reading of Cycles' formula, the blurred and cut surfaces against the float64 BSDF reference of
tests/core/bsdf_probe.py, and renders against analytic answers (a furnace; what a floor sees of a sphere)."""

import numpy as np
import pytest

from addon.core import Camera, RenderSettings, SceneArrays, look_at, render
from addon.core import gpu_types as gt
from addon.core.render_params import filter_glossy_constant
from addon.core.materials import Closure
from addon.core.procedural import quad, uv_sphere

from .bsdf_probe import (assert_near_reference, direction, fibonacci_sphere, filter_glossy_probe, material,
                         principled_reference, probe)

FLT_MAX = np.finfo(np.float32).max
IOR = 1.5


# --- the blur rule ------------------------------------------------------------------------------------------------
def cycles_blur(filter_glossy, min_pdf):
    """Cycles' blur alpha (0: none) for float32 inputs: scene/integrator.cpp turns Filter Glossy into
    k = 1 / value (FLT_MAX for 0, which surface_shader_prepare_closures reads as off); a vertex blurs when
    blur_pdf = k min_ray_pdf (float32) is below 1, raising alpha to sqrt(1 - blur_pdf) / 2, here in float64."""
    fg = np.float32(filter_glossy)
    if fg == 0:
        return np.zeros_like(min_pdf, np.float64)
    with np.errstate(over="ignore"):
        blur_pdf = (np.float32(1) / fg) * np.asarray(min_pdf, np.float32)
    return np.where(blur_pdf < 1, 0.5 * np.sqrt(np.maximum(1 - blur_pdf.astype(np.float64), 0)), 0.0)


@pytest.mark.parametrize("filter_glossy", [0.0, 0.25, 1.0, 2.0, 10.0])
def test_blur_alpha_is_cycles_formula(device, filter_glossy):
    """The kernel's blur alpha for min pdfs from 1e-6 to 1e6, FLT_MAX (a camera ray) and the float32 neighbours
    of the threshold pdf = Filter Glossy, against Cycles' formula in float64: the same vertices blur, by the same
    alpha to float32 rounding of a square root (measured 6e-8 relative; allow 5e-7)."""
    k = filter_glossy_constant(filter_glossy)
    assert k == (np.float32(1) / np.float32(filter_glossy) if filter_glossy > 0 else 0)
    threshold = np.float32(max(filter_glossy, 1e-3))
    pdfs = np.concatenate([np.geomspace(1e-6, 1e6, 4001), [FLT_MAX, 0.0],
                           [np.nextafter(threshold, np.float32(0)), threshold, np.nextafter(threshold, FLT_MAX)]])
    got = filter_glossy_probe(device, k, pdfs).astype(np.float64)
    expect = cycles_blur(filter_glossy, pdfs.astype(np.float32))
    np.testing.assert_array_equal(got > 0, expect > 0)
    np.testing.assert_allclose(got, expect, rtol=5e-7, atol=0)
    if filter_glossy > 0:
        assert got.max() == pytest.approx(0.5, rel=1e-6)  # a pdf-0 bounce blurs to alpha 1/2, never more


def test_negative_filter_glossy_is_refused():
    with pytest.raises(ValueError, match="filter_glossy"):
        RenderSettings(filter_glossy=-0.5).validate()


# --- blurred and cut surfaces against the float64 reference --------------------------------------------------------
def sphere_pairs(seed, n=1 << 14, min_cos=0.02):
    """Random pairs: wo above the surface, wi anywhere on the sphere, both at least min_cos off the horizon."""
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    a[:, 2] = np.abs(a[:, 2])
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    keep = (a[:, 2] > min_cos) & (np.abs(b[:, 2]) > min_cos)
    return a[keep], b[keep]


# (label, Closure keywords): every lobe the blur and the cuts act on
SURFACES = [
    ("mirror metal", dict(base=(1.0, 0.77, 0.34), metallic=1.0, roughness=0.0)),
    ("plastic r0.1", dict(base=(0.05, 0.2, 0.6), roughness=0.1)),
    ("smooth glass", dict(roughness=0.0, transmission=1.0)),
    ("coated half glass, metal r0.3", dict(base=(0.9, 0.5, 0.2), specular_tint=(0.8, 0.9, 1.0), roughness=0.3,
                                           transmission=0.6, metallic=0.2, coat_weight=0.5, coat_roughness=0.05)),
    ("refraction bsdf r0.2", dict(kind="refraction", base=(0.8, 0.6, 0.4), roughness=0.2)),
]
SURFACE_IDS = [s[0] for s in SURFACES]
_KEYS = dict(base="base", metallic="metallic", roughness="roughness", specular_tint="tint",
             transmission="transmission", coat_weight="coat", coat_roughness="coat_roughness")


@pytest.fixture(scope="module")
def grid():
    return fibonacci_sphere(1 << 18)


def _alpha(roughness):
    return max(min(max(roughness, 0.0), 1.0) ** 2, 1e-3)


def reference(kw, wo, wi, blur=0.0, slack=False):
    """principled_reference with every microfacet lobe's alpha raised to max(alpha, blur): Cycles'
    bsdf_microfacet_blur. The layering keeps the closure's own roughness (the layer albedos are the unblurred
    closure's, as Cycles blurs after setting up the weights); without Multiscatter GGX no other weight depends on
    alpha. slack: also principled_reference's slack for the kernel's tabulated layer albedos."""
    args = {_KEYS[k]: v for k, v in kw.items() if k in _KEYS}
    args["roughness"] = np.sqrt(max(_alpha(kw.get("roughness", 0.5)), blur))
    args["coat_roughness"] = np.sqrt(max(_alpha(kw.get("coat_roughness", 0.03)), blur))
    layering = {"roughness": kw.get("roughness", 0.5), "coat_roughness": kw.get("coat_roughness", 0.03)}
    return principled_reference(wo, wi, ior=IOR, level=0.5, refraction_only=kw.get("kind") == "refraction",
                                slack=slack, layering=layering, **args)


def _mat(kw):
    return material(ior=IOR, **kw)


@pytest.mark.parametrize("blur", [0.05, 0.3, 0.5])
@pytest.mark.parametrize("label, kw", SURFACES, ids=SURFACE_IDS)
def test_blurred_surface_is_the_reference_with_raised_alpha(device, label, kw, blur):
    """f of a blurred surface equals the float64 reference with alpha -> max(alpha, blur) in every microfacet
    lobe (coat, metal, specular layer, glass, Refraction BSDF); the diffuse base is untouched. Directions anywhere
    on the sphere. Tolerance as tests/core/test_glass.py's eval test (measured here at most 1e-4; allow 2e-3, and
    the slack of the tabulated layer albedos)."""
    wo, wi = sphere_pairs(5)
    ev, _, _ = probe(device, _mat(kw), wo, wi, [(0, 0, 0)], blur=blur)
    ref, slack = reference(kw, wo, wi, blur, slack=True)
    assert_near_reference(ev[:, :3], ref, slack, 2e-3, 1e-6 * max(ref.max(), 1e-3))


@pytest.mark.parametrize("label, kw", SURFACES, ids=SURFACE_IDS)
def test_blurred_surface_samples_what_it_evaluates(device, grid, label, kw):
    """Light samples and bounces of a blurred vertex see the same surface: sample() draws from the blurred lobes
    (its pdf equals eval's at the sampled direction, and its weight is f cos / pdf of the blurred reference, to
    float32 rounding: allow 2e-3 as test_bsdf), so MIS between the two stays consistent; and the samples follow
    that pdf: the mean weight (the directional albedo, 2^16 samples) equals the quadrature of the blurred f cos
    over 2^18 directions within 5 sigma of its noise plus 2e-3 (measured within 2.4 sigma). Blur 0.3, which
    every lobe's alpha is then at least, so the quadrature resolves it."""
    blur = 0.3
    mat = _mat(kw)
    for k, c in enumerate((1.0, 0.5, 0.15)):
        wo = direction(c, 0.4)
        ev_grid, _, _ = probe(device, mat, wo[None], grid, [(0, 0, 0)], blur=blur)
        quadrature = np.sum(ev_grid[:, :3] * np.abs(grid[:, 2:3]), axis=0, dtype=np.float64) * 4 * np.pi / len(grid)
        u = np.random.default_rng(20 + k).random((1 << 16, 3))
        _, sm, wt = probe(device, mat, wo[None], [(0, 0, 1)], u, blur=blur)
        ok = sm[:, 3] > 0
        assert ok.mean() > 0.5, (label, c)
        ev, _, _ = probe(device, mat, wo[None], sm[ok, :3], [(0, 0, 0)], blur=blur)
        np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=2e-3)
        ref, slack = reference(kw, np.broadcast_to(wo, (int(ok.sum()), 3)), sm[ok, :3].astype(np.float64), blur,
                               slack=True)
        scale = np.abs(sm[ok, 2:3]) / sm[ok, 3:4]
        assert_near_reference(wt[ok], ref * scale, slack * scale, 2e-3, 1e-6)
        w = np.where(ok[:, None], wt, 0.0).astype(np.float64)
        sigma = w.std(axis=0) / np.sqrt(len(w))
        assert (np.abs(w.mean(axis=0) - quadrature) <= 5 * sigma + 2e-3).all(), (label, c, w.mean(0), quadrature)


def test_blur_keeps_the_energy_compensation_of_the_closure(device):
    """Cycles blurs closures after setting them up, so Multiscatter GGX's factor stays the one of the closure's
    own roughness (bsdf_blur's "TODO: Recompute energy preservation after blur?"): a blurred compensated mirror
    metal is the blurred single-scattering one times the unblurred factor (about 1 for alpha 1e-3), not the factor
    of the blurred alpha (1.05 to 1.3 for alpha 0.45). Float32 only: allow 1e-4."""
    wo, wi = sphere_pairs(9)
    up = wi[:, 2] > 0.1
    wo, wi = wo[up], wi[up]
    args = dict(base=(1.0, 0.77, 0.34), metallic=1.0, roughness=0.0)
    ms, ss = material(ior=IOR, multiscatter=True, **args), material(ior=IOR, **args)
    factor = lambda blur: probe(device, ms, wo, wi, [(0, 0, 0)], blur=blur)[0][:, :3] \
        / probe(device, ss, wo, wi, [(0, 0, 0)], blur=blur)[0][:, :3]
    keep = probe(device, ss, wo, wi, [(0, 0, 0)], blur=0.45)[0][:, 0] > 1e-3
    np.testing.assert_allclose(factor(0.45)[keep], factor(0.0)[keep], rtol=1e-4)
    rough = material(ior=IOR, multiscatter=True, base=(1.0, 0.77, 0.34), metallic=1.0, roughness=np.sqrt(0.45))
    rough_ss = material(ior=IOR, base=(1.0, 0.77, 0.34), metallic=1.0, roughness=np.sqrt(0.45))
    f_rough = probe(device, rough, wo, wi, [(0, 0, 0)])[0][:, :3] / probe(device, rough_ss, wo, wi, [(0, 0, 0)])[0][:, :3]
    assert np.median(f_rough[keep]) > 1.02 * np.median(factor(0.0)[keep])  # the test can tell the two apart


def cut_reference(kw, wo, wi, cut):
    """What Cycles' closure setup keeps after a diffuse bounce with caustics off (svm_closure.h): reflective off
    drops coat, metal (its Metallic share of the weight still taken), specular layer (the diffuse base then not
    attenuated by it) and glass reflection; refractive off drops the glass refraction and the Refraction BSDF."""
    full, slack = reference(kw, wo, wi, slack=True)
    up = wi[:, 2:3] > 0
    if kw.get("kind") == "refraction":
        return (np.zeros_like(full) if cut & gt.CAUSTICS_REFRACTIVE else full), slack
    if cut & gt.CAUSTICS_REFLECTIVE:
        m, t = kw.get("metallic", 0.0), kw.get("transmission", 0.0)
        diffuse = (1 - m) * (1 - t) * np.asarray(kw.get("base", (0.8, 0.8, 0.8))) / np.pi
        refract = reference(dict(kw, coat_weight=0.0), wo, wi)  # below the surface: the refraction alone
        kept = np.where(up, diffuse, refract)
    else:
        kept = full
    if cut & gt.CAUSTICS_REFRACTIVE:
        kept = np.where(up, kept, 0.0)
    return np.broadcast_to(kept, full.shape), slack  # the full surface's slack bounds what is kept


@pytest.mark.parametrize("cut", [gt.CAUSTICS_REFLECTIVE, gt.CAUSTICS_REFRACTIVE,
                                 gt.CAUSTICS_REFLECTIVE | gt.CAUSTICS_REFRACTIVE], ids=["reflective off",
                                                                                         "refractive off", "both off"])
@pytest.mark.parametrize("label, kw", SURFACES, ids=SURFACE_IDS)
def test_cut_surface_keeps_what_cycles_keeps(device, label, kw, cut):
    """f of a cut surface against cut_reference (float64), and sampling only the lobes kept: every sample's pdf
    equals eval's there, and a surface with nothing left returns no samples. Tolerances as the eval tests."""
    wo, wi = sphere_pairs(11)
    mat = _mat(kw)
    ev, _, _ = probe(device, mat, wo, wi, [(0, 0, 0)], cut=cut)
    ref, slack = cut_reference(kw, wo, wi, cut)
    assert_near_reference(ev[:, :3], ref, slack, 2e-3, 1e-6 * max(ref.max(), 1e-3))
    u = np.random.default_rng(3).random((1 << 13, 3))
    _, sm, _ = probe(device, mat, direction(0.7, 0.2)[None], [(0, 0, 1)], u, cut=cut)
    ok = sm[:, 3] > 0
    if not ref.any():
        assert not ok.any(), label
        return
    ev, _, _ = probe(device, mat, direction(0.7, 0.2)[None], sm[ok, :3], [(0, 0, 0)], cut=cut)
    np.testing.assert_allclose(ev[:, 3], sm[ok, 3], rtol=5e-3)
    assert (ev[:, :3].max(axis=1) > 0).all()  # nothing is sampled where the cut surface has no value


# --- renders ------------------------------------------------------------------------------------------------------
RES = 48
HALF = 2.0  # the orthographic camera sees [-HALF, HALF]^2 of the floor
CENTRE_HEIGHT, RADIUS = 1.0, 0.5


def pixel_centres():
    c = (np.arange(RES) + 0.5) / RES * 2 * HALF - HALF
    return np.meshgrid(c, -c)


def floor_and_sphere(sphere, floor_albedo=0.5):
    """A Lambertian floor (z = 0) under a sphere of closure `sphere` floating at height CENTRE_HEIGHT, in a
    uniform white world (radiance 1), seen straight down by an orthographic camera."""
    floor = quad((-20, -20, 0), (40, 0, 0), (0, 40, 0))
    ball, normals = uv_sphere((0, 0, CENTRE_HEIGHT), RADIUS, 48, 96)
    tris = np.concatenate([floor, ball])
    flat = np.repeat(np.array([[[0, 0, 1]]], np.float32), 2, axis=0).repeat(3, axis=1)
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2 * HALF,
                 clip_start=0.1, clip_end=100)
    scene = SceneArrays(triangles=tris, normals=np.concatenate([flat, normals]),
                        material_ids=np.r_[np.zeros(2, np.int32), np.ones(len(ball), np.int32)],
                        material_albedo=[[floor_albedo] * 3, [1, 1, 1]], material_emission=[[0, 0, 0]] * 2,
                        camera=cam, world_color=np.ones(3, np.float32))
    scene.closures = [[Closure(base_color=(floor_albedo,) * 3)], [sphere]]
    return scene


MIRROR = Closure(base_color=(1, 1, 1), metallic=1.0, roughness=0.0, multiscatter=True)
REFRACTION = Closure(kind="refraction", base_color=(1, 1, 1), roughness=0.0, ior=IOR)


def sphere_view_factor(x, y):
    """The cosine-weighted share of a floor point's sky that the sphere hides, R^2 h / D^3 (a sphere wholly
    above the horizon of a horizontal element: view factor (R / D)^2 cos)."""
    d2 = x * x + y * y + CENTRE_HEIGHT ** 2
    return RADIUS ** 2 * CENTRE_HEIGHT / d2 ** 1.5


def ring_means(img, mask, r, edges):
    return np.array([img[mask & (r >= a) & (r < b)].mean() for a, b in zip(edges[:-1], edges[1:])])


@pytest.mark.parametrize("sphere, toggle", [(MIRROR, "caustics_reflective"), (REFRACTION, "caustics_refractive")],
                         ids=["mirror, reflective off", "refraction, refractive off"])
def test_caustics_off_leave_the_floor_only_the_sky(device, sphere, toggle):
    """With the toggle off, a path that reaches the sphere after the floor's diffuse bounce ends there (Cycles:
    the closure is not set up), at any bounce count: the floor shows albedo x the sky the sphere leaves it,
    a (1 - R^2 h / D^3), exactly. Compared over rings about the sphere's foot, away from its silhouette (the
    48 x 96 faces hide 0.1% less than the sphere). Noise of a ring mean at 64 samples, from two seeds: at most
    0.15%; allow 1%. With the toggle on the same floor is brighter by the caustic (more than 3% by the
    sphere): the test tells the two apart. The sphere's own top, seen by the camera before any diffuse bounce,
    keeps its lobes: the mirror's top shows the white sky (1 within 1%)."""
    x, y = pixel_centres()
    r = np.hypot(x, y)
    visible_floor = r > RADIUS + 2 * (2 * HALF / RES)
    edges = np.linspace(RADIUS + 0.1, HALF, 8)
    expect = ring_means(0.5 * (1 - sphere_view_factor(x, y)), visible_floor, r, edges)
    scene = floor_and_sphere(sphere)
    off = render(scene, RES, RES, 64, seed=3, max_bounces=8, filter_width=1e-4, **{toggle: False})[..., 0]
    on = render(scene, RES, RES, 64, seed=3, max_bounces=8, filter_width=1e-4)[..., 0]
    got_off, got_on = ring_means(off, visible_floor, r, edges), ring_means(on, visible_floor, r, edges)
    print(f"\nrings off {np.round(got_off / expect - 1, 4)}, on {np.round(got_on / expect - 1, 4)}")
    np.testing.assert_allclose(got_off, expect, rtol=0.01)
    assert got_on[0] > 1.03 * expect[0]
    if sphere is MIRROR:
        top = r < 0.2 * RADIUS
        assert off[top].mean() == pytest.approx(1.0, rel=0.01)


def test_first_hit_is_never_blurred_or_cut(device):
    """A camera ray's min pdf is FLT_MAX and no diffuse bounce precedes it, so on a convex object in a uniform
    world (every reflection escapes) Filter Glossy (10, its maximum in Blender) and Caustics change nothing: bit
    for bit the image of their defaults, for a white coated plastic and a mirror. The smooth Refraction BSDF
    sphere's paths shade a second vertex where they leave it: a bounce of a smooth lobe (a delta in Cycles) does
    not lower the path's min pdf, so that vertex is not blurred either (CLRT's smooth lobes are GGX of alpha
    1e-3, whose rare far-off samples would otherwise have pdfs below 10)."""
    for sphere in (Closure(base_color=(1, 1, 1), roughness=0.05, specular_ior_level=0.5, coat_weight=0.5),
                   MIRROR, REFRACTION):
        tris, normals = uv_sphere((0, 0, 0), 1.0, 24, 48)
        scene = SceneArrays(triangles=tris, normals=normals, material_emission=[[0, 0, 0]],
                            camera=Camera(matrix_world=look_at((0, -4, 0), (0, 0, 0)), lens=50),
                            world_color=np.ones(3, np.float32))
        scene.closures = [[sphere]]
        plain = render(scene, 24, 24, 4, seed=2, max_bounces=4)
        filtered = render(scene, 24, 24, 4, seed=2, max_bounces=4, filter_glossy=10.0, caustics_reflective=False,
                          caustics_refractive=False)
        np.testing.assert_array_equal(plain, filtered)


def test_filter_glossy_zero_keeps_the_furnace_and_one_blurs_as_cycles(device):
    """A white furnace: a floor of albedo 1 under a white mirror (Multiscatter GGX) in a world of radiance 1;
    every path ends in the world with its weight intact, so the floor shows 1 at Filter Glossy 0 (measured
    0.9985 near the sphere, 0.9996 far from it, at 64 samples; allow 0.5%). At Filter Glossy 1 the mirror, seen
    after the floor's diffuse bounce, is blurred to alpha 0.41-0.5 with the energy compensation of its own alpha
    kept, as Cycles (bsdf_blur), so the floor loses the light the blurred single-scattering lobe does (measured
    0.969 near, 0.994 far): below 0.99 near, and less lost far from the sphere than near it."""
    x, y = pixel_centres()
    r = np.hypot(x, y)
    near = (r > RADIUS + 0.1) & (r < 1.0)
    far = r > 1.7
    scene = floor_and_sphere(MIRROR, floor_albedo=1.0)
    exact = render(scene, RES, RES, 64, seed=5, max_bounces=32, filter_width=1e-4)[..., 0]
    blurred = render(scene, RES, RES, 64, seed=5, max_bounces=32, filter_width=1e-4, filter_glossy=1.0)[..., 0]
    print(f"\nfloor near the sphere: FG 0 {exact[near].mean():.5f}, FG 1 {blurred[near].mean():.5f}; "
          f"far: {exact[far].mean():.5f}, {blurred[far].mean():.5f}")
    assert exact[near].mean() == pytest.approx(1.0, rel=5e-3)
    assert exact[far].mean() == pytest.approx(1.0, rel=5e-3)
    assert blurred[near].mean() < 0.99
    assert blurred[near].mean() < blurred[far].mean() < exact[far].mean()
