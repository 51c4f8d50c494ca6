"""Light Paths > Caustics (Filter Glossy, Reflective and Refractive Caustics) against Cycles, on issue 17's scene:
Blender's own studio HDRI forest.exr as the world, a mirror-gold, a rough-gold and a plastic sphere on a diffuse
plane, 8 bounces of each kind, no clamping, the same setting in both engines."""

import functools
import os

import bpy
import numpy as np
import pytest

from . import compare, scenes

WIDTH, HEIGHT = 64, 40
SAMPLES = 128


def principled(name, base, metallic=0.0, roughness=0.5, transmission=0.0, ior=1.5):
    """A Principled BSDF as a user makes it (Multiscatter GGX, Blender's default distribution)."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    node = mat.node_tree.nodes["Principled BSDF"]
    node.inputs["Base Color"].default_value = (*base, 1)
    node.inputs["Metallic"].default_value = metallic
    node.inputs["Roughness"].default_value = roughness
    node.inputs["Transmission Weight"].default_value = transmission
    node.inputs["IOR"].default_value = ior
    return mat


def sphere(name, location, radius, mat):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, radius=radius, location=location)
    obj = bpy.context.object
    obj.name = name
    obj.data.shade_smooth()
    obj.data.materials.append(mat)
    return obj


def forest_world(scene):
    """Blender's own studio HDRI forest.exr (it ships with every Blender and with bpy) as an Environment Texture."""
    path = os.path.join(bpy.utils.system_resource('DATAFILES'), "studiolights", "world", "forest.exr")
    image = bpy.data.images.load(path)
    scenes.environment_world(scene, image, strength=1.0)


def gold_spheres_on_a_plane(glass=False):
    """Issue 17's scene; with glass, a fourth sphere of clear glass for the refractive toggle."""
    scene = scenes.empty_scene(WIDTH, HEIGHT)
    forest_world(scene)
    v, f = scenes.quad(12.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.8, 0.8, 0.8)))
    gold = (1.0, 0.766, 0.336)
    sphere("MirrorGold", (-1.1, 0.0, 0.5), 0.5, principled("MirrorGold", gold, metallic=1.0, roughness=0.0))
    sphere("RoughGold", (0.0, 0.3, 0.5), 0.5, principled("RoughGold", gold, metallic=1.0, roughness=0.35))
    sphere("Plastic", (1.1, 0.0, 0.5), 0.5, principled("Plastic", (0.05, 0.2, 0.6), roughness=0.1))
    if glass:
        sphere("Glass", (0.0, -0.9, 0.35), 0.35, principled("Glass", (1.0, 1.0, 1.0), roughness=0.0,
                                                              transmission=1.0))
    scenes.add_camera((0.0, -4.2, 2.4), (0.0, 0.0, 0.35), lens=40.0)
    return scene


def render_both(scene, settings, samples=SAMPLES, seeds=(1, 2)):
    """[CLRT seed 1, CLRT seed 2, Cycles seed 1, Cycles seed 2] with the same Light Paths settings in both."""
    renders = []
    for engine in ("CLRT", "CYCLES"):
        for seed in seeds:
            scenes.configure(scene, engine, samples, seed, bounces=8)
            target = scene.clrt if engine == "CLRT" else scene.cycles
            for name, value in settings.items():
                setattr(target, name, value)
            renders.append(scenes.render_configured(scene))
    return renders


@functools.lru_cache(maxsize=None)
def _renders(glass, settings):
    """render_both of the scene for settings (a tuple of (name, value)), rendered once per test session: the
    variance test reuses the comparisons' renders."""
    scene = gold_spheres_on_a_plane(glass)
    return render_both(scene, dict(settings))


CASES = [
    # Filter Glossy 0: no blur in either engine (the issue found the two within 0.6% in every band like this).
    (False, (("blur_glossy", 0.0),), "filter glossy 0"),
    # Cycles' default: the floor's paths to the gold spheres blur them to alpha up to 0.5.
    (False, (("blur_glossy", 1.0),), "filter glossy 1 (default)"),
    (False, (("blur_glossy", 2.0),), "filter glossy 2"),
    # Reflective Caustics off (Filter Glossy at its default): after the floor's diffuse bounce the gold spheres
    # are black and the plastic one is its diffuse base alone, not attenuated by its specular layer.
    (False, (("caustics_reflective", False),), "reflective caustics off"),
    # A glass sphere in front: its caustic on the floor (blurred by Filter Glossy 1) with both toggles on, and
    # gone with Refractive Caustics off, where the glass keeps its reflection after a diffuse bounce.
    (True, (), "glass, caustics on"),
    (True, (("caustics_refractive", False),), "glass, refractive caustics off"),
]


BAND = 4  # image rows per floor band
BAND_SYSTEMATIC = 0.01


def floor_mask(renders):
    """Pixels where every render sees the floor (normal straight up, depth finite)."""
    mask = np.ones(renders[0]["Combined"].shape[:2], bool)
    for r in renders:
        mask &= (r["Normal"][..., 2] > 0.999) & (r["Depth"][..., 0] < 1e9)
    return mask


def floor_bands(image, mask):
    """Mean luminance of the floor in each band of BAND rows (NaN where a band holds under 20 floor pixels)."""
    lum = compare.luminance(image["Combined"])
    return np.array([lum[y:y + BAND][mask[y:y + BAND]].mean() if mask[y:y + BAND].sum() >= 20 else np.nan
                     for y in range(0, lum.shape[0], BAND)])


def compare_floor_bands(renders, label):
    """The issue's measure: the floor's mean in bands of rows (those beside the spheres are where Filter Glossy
    shows), CLRT's two seeds against Cycles' two, within 5 sigma of the bands' measured noise (floored at its
    median, as compare.block_noise) plus BAND_SYSTEMATIC. Returns the largest relative difference."""
    mask = floor_mask(renders)
    c1, c2, y1, y2 = (floor_bands(r, mask) for r in renders)
    clrt, cycles = (c1 + c2) / 2, (y1 + y2) / 2
    noise = np.hypot(c1 - c2, y1 - y2) / 2  # of the difference of the two-seed means
    keep = np.isfinite(noise)
    noise = np.maximum(noise, np.median(noise[keep]))
    diff = np.abs(clrt - cycles)[keep]
    bound = 5.0 * noise[keep] + BAND_SYSTEMATIC * cycles[keep]
    rel = diff / cycles[keep]
    print(f"\n{label}: floor bands CLRT/Cycles - 1 (%): {np.round(100 * (clrt / cycles - 1)[keep], 2)}, "
          f"noise (%): {np.round(100 * (noise / cycles)[keep], 2)}")
    assert (diff <= bound).all(), (f"{label}: floor band {np.argmax(diff / bound)} differs by "
                                   f"{100 * rel[np.argmax(diff / bound)]:.2f}%, over its bound")
    return float(rel.max())


@pytest.mark.parametrize("glass, settings, label", CASES, ids=[c[2] for c in CASES])
def test_caustics_settings_match_cycles(fresh, glass, settings, label):
    """Each setting, set by the same name on Cycles' and CLRT's scene settings: the image within compare.py's
    bounds (mean within 3%, 8x8 blocks within 5 sigma plus 3%), and the floor's rows within 5 sigma of their
    noise plus 1%. 128 samples of 64 x 40 at seeds 1 and 2. Measured (CLRT/Cycles - 1 per band, worst): Filter
    Glossy 0 +1.1% (noise 1.2%), 1 +0.9%, 2 +0.9%, Reflective off +0.6%, glass +0.9% and Refractive off +0.9%
    (the same band, the floor's far edge, in every case). The bands resolve the settings: Cycles' own floor at
    Filter Glossy 0 is up to 7.5% brighter than at 1 beside the spheres, Reflective off 4% darker in the mean."""
    renders = _renders(glass, settings)
    compare.compare(*renders, label)
    compare_floor_bands(renders, label)


def floor_pixel_variance(renders):
    """(CLRT, Cycles) per-pixel variance of one render's floor luminance, from each engine's two seeds:
    mean((a - b)^2) / 2 over the floor."""
    mask = floor_mask(renders)
    lum = [compare.luminance(r["Combined"])[mask] for r in renders]
    return float(np.mean((lum[0] - lum[1]) ** 2) / 2), float(np.mean((lum[2] - lum[3]) ** 2) / 2)


def test_floor_noise_falls_with_filter_glossy_as_in_cycles(fresh):
    """Filter Glossy exists to remove the floor's caustic fireflies: the per-pixel variance of the floor at 1.0
    against 0, in each engine, from the comparisons' renders. Measured: Cycles 0.0040 -> 0.00084 (x 0.21), CLRT
    0.030 -> 0.0031 (x 0.10; CLRT's fireflies at 0 are brighter, and its floor noise is 4x Cycles' at any
    setting, Reflective Caustics off included). Require CLRT's ratio at most 1.5 x Cycles' and below
    1/2. At 2.0 (blur alpha 0.46-0.5 instead of 0.41-0.5 on the floor's bounces) neither engine changes much:
    Cycles x 0.97, CLRT x 1.006; require CLRT's noise at 2.0 within 15% above its noise at 1.0."""
    var = {fg: floor_pixel_variance(_renders(False, (("blur_glossy", fg),))) for fg in (0.0, 1.0, 2.0)}
    print("\nfloor variance (CLRT, Cycles) by Filter Glossy:", var)
    clrt_ratio, cycles_ratio = var[1.0][0] / var[0.0][0], var[1.0][1] / var[0.0][1]
    assert cycles_ratio < 0.5, f"Cycles' own floor noise should fall with Filter Glossy (x {cycles_ratio:.3f})"
    assert clrt_ratio < 0.5 and clrt_ratio <= 1.5 * cycles_ratio, \
        f"CLRT's floor variance fell x {clrt_ratio:.3f} from Filter Glossy 0 to 1, Cycles' x {cycles_ratio:.3f}"
    assert var[2.0][0] <= 1.15 * var[1.0][0], f"CLRT's floor noise rose from Filter Glossy 1 to 2: {var}"


def test_panel_defaults_are_cycles_and_reach_the_renderer(fresh):
    """CLRT's Caustics settings have Cycles' names and defaults (Filter Glossy 1.0, both caustics on) and the
    engine hands them to the core (where Filter Glossy defaults to 0)."""
    from addon.settings import render_settings
    scene = bpy.context.scene
    for name in ("blur_glossy", "caustics_reflective", "caustics_refractive"):
        assert getattr(scene.clrt, name) == getattr(scene.cycles, name), name
        assert scene.clrt.bl_rna.properties[name].name == scene.cycles.bl_rna.properties[name].name, name
    assert scene.clrt.blur_glossy == pytest.approx(1.0)
    scene.clrt.blur_glossy, scene.clrt.caustics_refractive = 2.5, False
    settings = render_settings(scene, 8, 8, None)
    assert (settings.filter_glossy, settings.caustics_reflective, settings.caustics_refractive) == (2.5, True, False)
