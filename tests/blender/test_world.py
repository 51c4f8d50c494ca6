"""Environment Texture worlds: the export of Background <- Environment Texture (strength, Mapping rotation,
warnings), and CLRT against Cycles under an HDR sky with a sun-like hot spot."""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender


def sky_with_sun(width=128, height=64, sun_uv=(0.3, 0.72), sun_radiance=400.0):
    """(height, width, 3) linear RGB, row 0 at the bottom: a sky brightening towards the horizon whose colour
    also changes with azimuth (so a wrong u or rotation shows), a dark ground below the horizon, and a 3 x 3 texel
    sun of the given radiance centred at sun_uv."""
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    uu, vv = np.meshgrid(u, v)
    elevation = (vv - 0.5) * np.pi
    px = np.zeros((height, width, 3), np.float32)
    sky = elevation >= 0
    horizon = np.exp(-3.0 * np.maximum(elevation, 0.0))
    px[..., 0] = np.where(sky, 0.15 + 0.35 * horizon * (0.6 + 0.4 * np.cos(2 * np.pi * uu)), 0.08)
    px[..., 1] = np.where(sky, 0.25 + 0.3 * horizon, 0.06)
    px[..., 2] = np.where(sky, 0.6 + 0.2 * np.sin(2 * np.pi * uu), 0.04)
    i, j = int(sun_uv[0] * width), int(sun_uv[1] * height)
    px[j - 1:j + 2, i - 1:i + 2] = sun_radiance * np.array([1.0, 0.9, 0.75], np.float32)
    return px


def sphere_on_ground(width=48, height=48):
    """A smooth diffuse sphere on a grey ground square; the camera also sees the sky above the ground."""
    import bpy
    scene = scenes.empty_scene(width, height)
    v, f = scenes.quad(8.0)
    scenes.mesh_object("Ground", v, f, scenes.material("Ground", (0.5, 0.5, 0.5)))
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=0.6, location=(0.0, 0.0, 0.6))
    ball = bpy.context.object
    ball.data.shade_smooth()
    ball.data.materials.append(scenes.material("Ball", (0.8, 0.8, 0.8)))
    scenes.add_camera((0.0, -4.0, 1.3), (0.0, 0.0, 0.7), lens=30.0)
    return scene


def render_clrt(bpy, scene, samples, seed, bounces, table=True):
    """Combined of a CLRT render, from the exporter's arrays through the core with the engine's settings; with
    table=False the world is light-sampled cosine-weighted instead of from its luminance table."""
    from addon.core import RenderSettings, Renderer
    from addon.export import export_scene

    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    r = scene.render
    settings = RenderSettings(width=r.resolution_x, height=r.resolution_y, samples=samples, seed=seed,
                              max_bounces=bounces, filter_width=scene.clrt.filter_width)
    renderer = Renderer(arrays)
    if not table:
        renderer.on_device.world_cdf_size = (0, 0)
    return {"Combined": renderer.render(settings).read_combined()}, stats


def test_environment_export_reads_strength_and_mapping_rotation(fresh, bpy_clrt, tmp_path):
    """Background <- Environment Texture x Strength exports as the texture (its pixels as Blender holds them),
    colour = strength (the Background's own Color is not used), and the Mapping node's rotation as world_rotation,
    checked against mathutils' Euler matrix."""
    bpy = bpy_clrt
    from mathutils import Euler

    from addon.export import export_scene
    scene = fresh
    scenes.add_camera((0, -3, 1), (0, 0, 0))
    pixels = sky_with_sun(32, 16)
    image = scenes.environment_image(tmp_path / "sky.exr", pixels)
    rotation = (0.2, -0.3, math.radians(30))
    scenes.environment_world(scene, image, strength=2.5, rotation=rotation)
    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert not stats.warnings
    assert arrays.world_texture == 0
    np.testing.assert_allclose(arrays.world_color, 2.5)
    np.testing.assert_allclose(arrays.textures[0].pixels[..., :3], pixels, rtol=1e-6)
    np.testing.assert_allclose(arrays.world_rotation, np.array(Euler(rotation, 'XYZ').to_matrix()), atol=1e-6)


def test_unsupported_world_setups_warn_and_fall_back(fresh, bpy_clrt, tmp_path):
    """Mirror Ball projection: a warning (read as equirectangular). A linked Strength: a warning, its unlinked value.
    No image: a warning and the Background's own colour x strength."""
    bpy = bpy_clrt
    from addon.export import export_scene
    scene = fresh
    scenes.add_camera((0, -3, 1), (0, 0, 0))
    image = scenes.environment_image(tmp_path / "sky.exr", sky_with_sun(16, 8))
    tex = scenes.environment_world(scene, image, strength=1.5, projection='MIRROR_BALL')
    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert arrays.world_texture == 0 and any("MIRROR_BALL" in w for w in stats.warnings)

    tex.projection = 'EQUIRECTANGULAR'
    tree = scene.world.node_tree
    value = tree.nodes.new("ShaderNodeValue")
    tree.links.new(value.outputs[0], tree.nodes["Background"].inputs["Strength"])
    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert any("Strength is linked" in w for w in stats.warnings)
    np.testing.assert_allclose(arrays.world_color, 1.5)

    tex.image = None
    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert arrays.world_texture == -1 and any("has no image" in w for w in stats.warnings)
    np.testing.assert_allclose(arrays.world_color, [0.0, 1.5, 0.0])


def test_hdr_sky_with_a_sun_matches_cycles_and_importance_sampling_pays(fresh, bpy_clrt, tmp_path):
    """A diffuse sphere on a grey ground under an HDR sky whose 3 x 3 texel sun (radiance 400, about 85% of the
    light on the ground) casts a sharp shadow, the map turned 30 degrees about Z by a Mapping node; the camera
    sees sky too. CLRT against Cycles, 3 bounces, 256 samples, two seeds each: compare.py's bounds (per channel,
    image, quadrants and blocks within 5 sigma of measured noise plus 1%).

    Measured (PoCL, bpy 5.0.1): mean +0.19%, worst block 0.38 of its bound (1.6% apart), median block noise
    0.26%. The bounds catch a wrong map orientation: with the Mapping rotation transposed the mean is 3.3% off
    and a block 9.8x its bound; with the rotation dropped a block is 7.5x its bound (128 samples).

    Then CLRT at 16 samples with and without the luminance table (cosine-weighted world sampling), per-pixel
    luminance RMSE against the mean of the Cycles renders (whose own noise and the engines' 0.2% difference only
    add to both errors, so the ratio is if anything understated). Measured over seeds 3-6: table 0.098-0.101,
    cosine 1.06-1.10, ratio 10.7-11.2; assert a ratio above 4."""
    bpy = bpy_clrt
    scene = sphere_on_ground()
    image = scenes.environment_image(tmp_path / "sky.exr", sky_with_sun())
    scenes.environment_world(scene, image, strength=1.0, rotation=(0.0, 0.0, math.radians(30)))
    samples, bounces = 256, 3
    clrt = [render_clrt(bpy, scene, samples, seed, bounces)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed, bounces=bounces) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, "HDR sky with a sun: sphere on ground")

    reference = 0.5 * (compare.luminance(cycles[0]["Combined"]) + compare.luminance(cycles[1]["Combined"]))
    rmse = {}
    for table in (True, False):
        img = compare.luminance(render_clrt(bpy, scene, 16, 3, bounces, table=table)[0]["Combined"])
        rmse[table] = float(np.sqrt(np.mean((img - reference) ** 2)))
    print(f"16 samples, luminance RMSE against Cycles: table {rmse[True]:.4g}, cosine {rmse[False]:.4g}, "
          f"ratio {rmse[False] / rmse[True]:.3g}")
    assert rmse[False] > 4.0 * rmse[True]


def test_zenith_blends_the_top_and_bottom_rows_as_cycles(fresh, bpy_clrt, tmp_path):
    """Cycles repeats environment images in v as well, so straight up it shows half the top row and half the
    bottom row. A 8 x 4 map, top row 1 and the rest 0, seen by a 2000 mm lens pointing at the zenith: CLRT's
    image mean within 2% of Cycles' (measured: Cycles 0.509; clamping v instead would give 1.0)."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(8, 8)
    px = np.zeros((4, 8, 3), np.float32)
    px[3] = 1.0
    scenes.environment_world(scene, scenes.environment_image(tmp_path / "pole.exr", px))
    scenes.add_camera((0, 0, 0), (0, 1e-4, 1), lens=2000.0)
    cycles = float(scenes.render(scene, "CYCLES", 16, 0)["Combined"][..., :3].mean())
    clrt = float(render_clrt(bpy, scene, 16, 0, 1)[0]["Combined"][..., :3].mean())
    print(f"\nzenith: CLRT {clrt:.4f}, Cycles {cycles:.4f}")
    assert abs(clrt - cycles) < 0.02 * cycles


@pytest.mark.parametrize("vector_type", ["POINT", "VECTOR", "TEXTURE"])
def test_sky_seen_through_a_rotated_mapping_matches_cycles(fresh, bpy_clrt, tmp_path, vector_type):
    """No geometry: a 14 mm camera looking sideways and up at a sky whose colour changes with azimuth and
    elevation (a dim 3 x 3 texel patch as a landmark), through a Mapping node of each vector type with a rotation
    about all three axes. Camera rays only, so this checks the direction -> uv mapping and the rotation
    convention (Texture type: the inverse rotation) pixel block by pixel block, with compare.py's bounds.

    Measured (bpy 5.0.1, 16 samples): Point and Vector mean +0.09%, worst block 0.21 of its bound; Texture +0.01%,
    0.13. The Texture view's mean (0.301) is 21% below the Point view's (0.381), so reading a Texture mapping's
    rotation the Point way would fail the mean by far."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(32, 32)
    image = scenes.environment_image(tmp_path / "sky.exr", sky_with_sun(64, 32, sun_uv=(0.4, 0.6), sun_radiance=3.0))
    tex = scenes.environment_world(scene, image, rotation=(0.3, -0.4, 1.0))
    tex.inputs["Vector"].links[0].from_node.vector_type = vector_type
    scenes.add_camera((0, 0, 0), (1.0, 0.6, 0.5), lens=14.0)
    clrt = [render_clrt(bpy, scene, 16, seed, 1)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", 16, seed, bounces=1) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, f"sky through a {vector_type} mapping")


def test_glossy_spheres_under_the_hdr_sky_match_cycles(fresh, bpy_clrt, tmp_path):
    """Where the BSDF is sharp, BSDF sampling finds the sun as often as the table does, so the MIS weights of both
    (world_direction_pdf against sample_world) carry the sun's reflection: a rough metal (GGX, roughness 0.3) and a
    glossy dielectric (roughness 0.2) sphere under the same sky, CLRT against Cycles (GGX, Filter Glossy 0, as in
    test_principled), 256 samples, two seeds each, compare.py's bounds.

    Measured (PoCL, bpy 5.0.1): mean -0.10%, worst block 0.51 of its bound (7.3% apart in a block whose measured
    noise is high: the sun's fireflies via the metal on the ground), median block noise 1.3%."""
    bpy = bpy_clrt
    from .test_principled import principled
    scene = scenes.empty_scene(64, 32)
    scene.cycles.blur_glossy = 0.0
    v, f = scenes.quad(8.0)
    scenes.mesh_object("Ground", v, f, scenes.material("Ground", (0.5, 0.5, 0.5)))
    for x, mat in ((-0.7, principled("Metal", (0.9, 0.75, 0.55), 1.0, 0.3)),
                   (0.7, principled("Plastic", (0.1, 0.3, 0.7), 0.0, 0.2))):
        bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=0.6, location=(x, 0.0, 0.6))
        ball = bpy.context.object
        ball.data.shade_smooth()
        ball.data.materials.append(mat)
    scenes.add_camera((0.0, -4.0, 1.3), (0.0, 0.0, 0.6), lens=40.0)
    image = scenes.environment_image(tmp_path / "sky.exr", sky_with_sun())
    scenes.environment_world(scene, image, strength=1.0, rotation=(0.0, 0.0, math.radians(200)))
    samples, bounces = 256, 3
    clrt = [render_clrt(bpy, scene, samples, seed, bounces)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed, bounces=bounces) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, "glossy spheres under the HDR sky")
