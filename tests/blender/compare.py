"""Comparing CLRT with Cycles within bounds measured from the noise of both.

Each engine renders the scene twice, with two seeds, at the same samples per pixel. The per-pixel variance of one
render is (a - b)^2 / 2 per colour channel; a region's mean over both seeds then has the variance of the sum of
its pixels' variances / (2 n^2) (pixels taken as independent: true of CLRT's per-pixel random streams, an
overestimate for Cycles, whose blue-noise pixels partly cancel). That estimate has n degrees of freedom where the
difference of two region means has one, so it is about as good in every block (a single pair's block difference
ranged 0.4x-4.6x a four-seed estimate). Every region is checked per colour channel, not only in luminance:

- the whole image, its four quadrants, the 32x32, 16x16 and 8x8 blocks (from the top left; a partial block at
  an edge is left out):
  |CLRT - Cycles| <= SIGMAS sigma + systematic x the larger of the two + FLOOR, sigma from both engines' noise;
- CLRT's pixel noise against Cycles' at equal samples: the median over 8x8 blocks of sqrt(CLRT's summed pixel
  variance / Cycles'), per channel, at most NOISE_MARGIN x the ratio measured for that comparison
  (MEASURED_NOISE_RATIO), so that a variance regression cannot widen its own bound unnoticed.

`systematic` is 1% by default: the image means of the two engines agree within 0.5% per channel in 44 of the
suite's 49 comparisons, within 0.62% in 47 (the other two: clamp indirect 1.1% and the coloured point light
1.8% in R, both inside their measured noise; clamp indirect agrees within 0.06% since CLRT's Russian roulette is
Cycles'). A test may widen it, or only the quadrants' and blocks'
(`local_systematic`), with a stated reason.

Checked by injection (scripts/inject_compare_bias.py on the suite's own renders, saved with CLRT_COMPARE_DUMP=DIR;
PoCL, bpy 5.0.1 and Blender 4.3 for tests/cli), over the suite's 49 comparisons at their stated allowances:
unmodified renders pass 49/49; CLRT x 1.03 (whole image) is caught in 49/49, x 1.05 in one quadrant in 190/196
quadrants, x 1.05 in one 8x8 block in 1561/1948 block positions (80%; the misses are in the noisiest scenes:
the small emissive quad's room, the coloured and the spot/area lights), R +3% at equal luminance in 49/49,
doubled noise in 49/49. The previous single-pair, luminance-only bound with a flat 3% let the first two and the
colour shift pass and caught the block at 11 of 64 positions of the box.

False failures: five scenes (box, smooth object, instances, emissive-quad room, spot/disk/rectangle lights),
each rendered with seeds 1-8 in both engines, compared as every pairing of a CLRT seed pair with a Cycles seed
pair (16 per scene, 4 of them independent): 0 of 80 failed (the old bound: 0 of 80 too); the largest excess was
0.86 of the bound. Seeds are fixed, so a given code state passes or fails the same way every run.
"""

import os
import re

import numpy as np

from addon.core.gpu_types import LUMINANCE

BLOCK = 8  # pixels per side of the smallest comparison block
SCALES = (8, 16, 32)  # block sizes checked, each on its own grid; and the whole image
SIGMAS = 5.0  # a region may differ by this many standard deviations of its measured noise ...
SYSTEMATIC = 0.01  # ... plus this fraction of its value (different samplers, filters, float paths), by default
FLOOR = 1e-4  # ... plus this (radiance): black regions in both
CHANNELS = "RGB"

# CLRT's noise over Cycles' at equal samples (noise_ratio, the largest of R, G, B) as measured on each comparison
# of the suite (PoCL, bpy 5.0.1, seeds 1 and 2), by key(label). It is not one number: Cycles' stratified
# (Sobol-Burley, blue-noise) samples converge faster than CLRT's independent random numbers where the integrand
# is smooth, so direct light alone (79x) or a sun on textured planes (84-167x) is far less noisy in Cycles, while
# in closed rooms and glass the two are close (1.3-2.4x). Over four seed pairs of five scenes the ratio moved by
# at most 9% (the spot/disk/rectangle lights: 74-81x). A comparison fails when CLRT's ratio exceeds NOISE_MARGIN x its measured value: doubled noise fails
# everywhere, an improvement passes (then lower the number). A new comparison must be measured and added here.
MEASURED_NOISE_RATIO = {
    # tests/blender/test_volumes.py: homogeneous volumes (direct light: distance and equiangular sampling, MIS;
    # distance sampling alone measured 7.33 (spot) and 2.42 (sun and point), above 1.5x these)
    "volume_fog_spot": 4.67,
    "volume_fog_sun_and_point": 1.06,
    "point_cloud_spheres": 1.19,  # tests/blender/test_round_primitives.py
    "hair_curves_on_a_sphere_side": 1.01,
    "hair_curves_on_a_sphere_bent": 1.03,
    "Point_Info_Radius_as_colour": 1.16,
    "Hair_Info_Intercept_as_colour": 1.16,
    "Point_Info_Position_as_colour": 1.14,
    "volume_scatter_cube": 1.71,
    "volume_scatter_cube_volume_bounces_4": 1.30,
    "volume_absorption_cube": 0.82,
    "volume_principled_cube": 1.38,
    # tests/blender/test_volume_emission.py: emitting volume cubes (the emission integral is deterministic)
    "volume_emission_emission_strength": 0.93,
    "volume_emission_emission_in_absorbing_scattering_density": 0.99,
    "volume_emission_blackbody_2500_K": 0.90,
    "volume_emission_blackbody_4000_K_tinted_half": 0.93,
    "volume_emission_emission_shader_plus_absorption": 0.89,
    "Attribute_driven_Principled": 1.27,  # tests/blender/test_attributes.py
    "Ramped_Principled_shader_program": 0.98,  # tests/blender/test_shader_nodes.py
    "Layer_Weight_mix_shader_program": 1.34,
    "Node_group_colour_shader_program": 1.0,
    "Bump_on_a_plane_shader_program": 0.49,
    "Texture_coordinates_shader_program": 0.82,
    "Mapped_image_texture_shader_program": 0.95,
    "World_program_shader_program": 1.39,
    "mapped_normal_map_shader_program": 1.92,
    "Color_Ramp_CONSTANT_and_RGB_Curves_shader_program": 0.82,
    "Color_Ramp_EASE_and_RGB_Curves_shader_program": 0.8,
    "Color_Ramp_CARDINAL_and_RGB_Curves_shader_program": 0.78,
    "Color_Ramp_B_SPLINE_and_RGB_Curves_shader_program": 0.8,
    "CLI_animation_frame_1": 1.61,  # tests/cli (Blender 4.3)
    "CLI_animation_frame_2": 1.56,
    "CLI_animation_frame_3": 1.5,
    "CLI_frame_Blender_4_3_PoCL": 1.61,
    "Add_Diffuse_Emission": 15.6,
    "box_with_area_light": 1.59,
    "checker_into_Metallic": 167.0,
    "checker_into_Roughness": 84.1,
    "clamp_indirect_0_05": 2.23,
    "Coat_area_light": 6.46,
    "Coat_world_light": 2.43,
    "coloured_point_and_area_normalize_off_spot": 6.12,
    "soft_falloff_point_and_spot_lights_near_the_floor": 1.37,  # test_addon.py: disks facing the point
    "dielectric_spheres_roughness_1_0_1": 10.3,
    "diffuse_bounces_1_of_6": 3.49,
    "generated_Color_Grid_Linear": 1.07,
    "Glass_roughness_0_0_colour_1_0_1_0_1_0": 1.87,
    "Glass_roughness_0_1_colour_0_9_0_5_0_2": 2.36,
    "Glass_roughness_0_3_colour_1_0_1_0_1_0": 1.74,
    "glossy_spheres_under_the_HDR_sky": 1.94,
    "HDR_sky_with_a_sun_sphere_on_ground": 6.4,
    "instances": 1.3,
    "lights_seen_by_the_camera": 7.23,
    "metal_spheres_roughness_1_0_1": 7.24,
    "Mix_Diffuse_Glossy": 6.89,
    "Mix_with_an_image_factor": 16.8,
    "Multiscatter_furnace_metal_0_3_0_6_1_glass_0_5_1_Principled_glass_0_7_Glossy_0_8": 1.48,
    "Multiscatter_glass_and_dielectrics": 1.61,
    "Multiscatter_metals_white_and_coloured_roughness_0_3_0_6_1": 4.52,
    "Non_Color_generated_checker_Closest_Extend": 8.04,
    "float_checker_with_NaN_and_infinite_texels": 1.85,  # tests/blender/test_textures.py
    "a_hundred_nested_groups": 1.77,  # tests/blender/test_nested_groups.py
    "negative_area_light": 0.964,  # tests/blender/test_negative_lights.py
    "negative_emission_light": 0.267,
    "negative_point_light": 1.01,
    "negative_spot_light": 1.03,
    "negative_sun_light": 0.928,
    "normal_map_strength_0_5": 29.5,
    "normal_map_strength_1_0": 28.9,
    "orthographic_with_a_render_border": 14.6,
    "perspective_shift_vertical_fit_DOF": 7.35,
    "pixel_aspect_1_5": 10.5,
    "Principled_Alpha_0_5": 12.5,
    "Principled_spheres_metal_r_0_2_0_5_0_9_dielectric_r_0_3": 6.07,
    "Principled_transmission": 1.94,
    "Refraction_BSDF": 2.04,
    "sky_through_a_POINT_mapping": 3.6,
    "sky_through_a_TEXTURE_mapping": 3.36,
    "sky_through_a_VECTOR_mapping": 3.6,
    "small_emissive_quad_lighting_a_room": 1.58,
    "smooth_object_sun_point": 11.3,
    "spot_disk_rectangle_area_lights": 79.0,
    "sRGB_checker_file_Closest_MIRROR": 7.06,
    "sRGB_checker_file_Closest_REPEAT": 7.02,
    "sRGB_checker_file_Linear_CLIP": 0.608,
    "sRGB_checker_file_Linear_REPEAT": 0.471,
    "Textured_Alpha": 12.2,
    # tests/blender/test_instances.py
    "collection_nested_geometry_nodes_and_duplicate_instances": 0.903,
    # tests/blender/test_caustics.py (forest.exr world, gold and plastic spheres; the glass variant)
    "filter_glossy_0": 1.92,
    "filter_glossy_1_default": 1.96,
    "filter_glossy_2": 1.96,
    "reflective_caustics_off": 2.09,
    "glass_caustics_on": 1.85,
    "glass_refractive_caustics_off": 1.95,
    # tests/blender/test_light_nodes.py (lights with node trees, folded once per export; direct light only)
    "point_light_with_a_Blackbody_colour": 0.685,
    "area_light_with_a_Math_strength": 0.81,
    "spot_light_with_an_RGB_colour_and_Light_Falloff": 0.652,
    "sun_with_an_Emission_strength_and_a_Mix_colour": 0.93,
    "point_light_with_mixed_and_added_shaders": 0.654,
    # tests/blender/test_texture_materials.py (procedural textures in shader programs)
    "Noise_Principled_texture_program": 0.992,
    "Ramped_Voronoi_texture_program": 1.03,
    "Noise_bump_texture_program": 0.788,
    "Noise_world_texture_program": 0.624,
    # tests/blender/test_panorama_camera.py (panoramic cameras in a closed room)
    "Equirectangular_camera_in_a_room": 1.03,
    "Equirectangular_ranges_camera_in_a_room": 1.02,
    "Equidistant_fisheye_in_a_room": 1.03,
    "Equisolid_fisheye_in_a_room": 1.03,
    "Mirror_ball_camera_in_a_room": 1.03,
    # tests/blender/test_motion_blur.py (shutter 0.5 at frame 2 of a linear animation)
    "Sliding_cube_with_motion_blur": 1.04,
    "Rotating_bar_with_motion_blur": 0.941,
    "Panning_camera_with_motion_blur": 1.02,
    "Sliding_cube_with_a_shutter_curve": 1.01,
    # tests/blender/test_subsurface.py, 32 samples (Cycles guides its walks, Dwivedi sampling, and picks the
    # subsurface closure by weight; CLRT walks classically and chooses the walk before its light sample)
    "subsurface_sphere_random_walk": 2.80,
    "subsurface_sphere_skin_anisotropic": 1.32,
    "subsurface_slab_random_walk": 2.12,
    "subsurface_slab_skin": 1.53,
    "subsurface_sphere_subsurface_node": 1.50,
    "subsurface_slab_half_subsurface": 2.37,
}
NOISE_MARGIN = 1.5


def key(label):
    """A comparison's name in MEASURED_NOISE_RATIO and in dump file names."""
    return re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_")


def luminance(rgb):
    return rgb[..., :3] @ LUMINANCE.astype(np.float32)


def blocks(image, block=BLOCK, reduce="mean"):
    """(H // block, W // block, ...) means (or sums) of the image's complete block x block tiles."""
    h, w = image.shape[:2]
    h2, w2 = h // block * block, w // block * block
    img = image[:h2, :w2]
    tiles = img.reshape(h2 // block, block, w2 // block, block, *img.shape[2:])
    return tiles.mean(axis=(1, 3)) if reduce == "mean" else tiles.sum(axis=(1, 3))


def pixel_variance(a, b):
    """Per-pixel, per-channel variance of one render, float64 (H, W, 3), from two that differ only in seed."""
    d = a[..., :3].astype(np.float64) - b[..., :3].astype(np.float64)
    return d * d / 2.0


def quadrants(image):
    """(2, 2, ...) means of the image's four quadrants (the middle row or column, if odd, goes to the bottom or
    right ones)."""
    h, w = image.shape[0] // 2, image.shape[1] // 2
    return np.array([[image[rows, cols].mean(axis=(0, 1)) for cols in (slice(0, w), slice(w, None))]
                     for rows in (slice(0, h), slice(h, None))])


def region_stats(a, b, region):
    """(mean of both seeds, variance of that mean) per region and channel: region "image", "quadrants" or a block
    size."""
    mean = (a[..., :3].astype(np.float64) + b[..., :3].astype(np.float64)) / 2.0
    var = pixel_variance(a, b) / 2.0  # the mean of two renders
    if region == "image":
        n = mean.shape[0] * mean.shape[1]
        return mean.mean(axis=(0, 1)), var.sum(axis=(0, 1)) / n ** 2
    if region == "quadrants":
        h, w = mean.shape[:2]
        rows, cols = (h // 2, h - h // 2), (w // 2, w - w // 2)
        n = np.array([[r * c for c in cols] for r in rows], np.float64)[..., None]
        return quadrants(mean), quadrants(var) / n  # mean of the variances / n = sum / n^2
    n = region * region
    return blocks(mean, region), blocks(var, region, reduce="sum") / n ** 2


def noise_ratio(clrt_a, clrt_b, cycles_a, cycles_b):
    """Per channel: the median over 8x8 blocks (where Cycles has any noise) of sqrt(CLRT's summed pixel variance
    / Cycles')."""
    vc = blocks(pixel_variance(clrt_a, clrt_b), BLOCK, reduce="sum")
    vy = blocks(pixel_variance(cycles_a, cycles_b), BLOCK, reduce="sum")
    out = []
    for ch in range(3):
        noisy = vy[..., ch] > 1e-12
        out.append(float(np.median(np.sqrt(vc[..., ch][noisy] / vy[..., ch][noisy]))) if noisy.any() else 0.0)
    return np.array(out)


def _dump(label, clrt_a, clrt_b, cycles_a, cycles_b):
    """With $CLRT_COMPARE_DUMP set, save the four Combined passes of each comparison there (DIR/key(label).npz),
    for measuring noise ratios and for scripts/inject_compare_bias.py."""
    folder = os.environ.get("CLRT_COMPARE_DUMP")
    if not folder:
        return
    name = key(label)
    arrays = {k: x["Combined"] for k, x in zip(("ca", "cb", "ya", "yb"), (clrt_a, clrt_b, cycles_a, cycles_b))}
    np.savez_compressed(os.path.join(folder, name + ".npz"), **arrays)


def check(ca, cb, ya, yb, systematic=SYSTEMATIC, noise_ratio_limit=None, sigmas=SIGMAS, local_systematic=None):
    """(failures, report) of the comparison of four Combined arrays (CLRT seed a, b, Cycles seed a, b);
    local_systematic (default: systematic) is the allowance of the quadrants and blocks, systematic the whole
    image's."""
    failures = []
    report = {}
    for block in ("image", "quadrants", *SCALES):
        mc, vc = region_stats(ca, cb, block)
        my, vy = region_stats(ya, yb, block)
        if mc.size == 0:
            continue
        sigma = np.sqrt(vc + vy)
        allowance = systematic if block == "image" or local_systematic is None else local_systematic
        bound = sigmas * sigma + allowance * np.maximum(np.abs(mc), np.abs(my)) + FLOOR
        excess = np.abs(mc - my) / bound
        where = block if isinstance(block, str) else f"{block}x{block} blocks"
        report[f"worst_{block}"] = float(excess.max())
        if block == "image":
            rel = (mc - my) / np.maximum(np.abs(my), 1e-9)
            report["rel_mean_diff"] = rel
            report["rel_noise"] = sigma / np.maximum(np.abs(my), 1e-9)
        if block == BLOCK:
            report["worst_block_rel_diff"] = float((np.abs(mc - my) / np.maximum(np.abs(my), 1e-6)).max())
        if excess.max() > 1.0:
            idx = np.unravel_index(excess.argmax(), excess.shape)
            ch = CHANNELS[idx[-1]]
            at = "" if block == "image" else f" {idx[:-1]}"
            failures.append(f"{where}{at} channel {ch}: CLRT {mc[idx]:.5g}, Cycles {my[idx]:.5g}, "
                            f"{excess.max():.2f}x its bound ({sigmas:g} sigma = {sigmas * sigma[idx]:.3g}, "
                            f"systematic {100 * allowance:g}%)")
    ratio = noise_ratio(ca, cb, ya, yb)
    report["noise_ratio"] = ratio
    if noise_ratio_limit is not None and ratio.max() > noise_ratio_limit:
        failures.append(f"CLRT's noise is {ratio.round(2)} x Cycles' (R, G, B) at equal samples, above "
                        f"{noise_ratio_limit:g}x")
    return failures, report


def compare(clrt_a, clrt_b, cycles_a, cycles_b, label, systematic=SYSTEMATIC, local_systematic=None, reason=None):
    """Assert the whole image, its quadrants and every 32x32, 16x16 and 8x8 block within the noise bound plus
    `systematic` (quadrants and blocks: `local_systematic`, by default the same), per channel, and CLRT's noise
    within NOISE_MARGIN x its measured ratio to Cycles'; returns a report dict. A test that widens either
    allowance past the default must say why in `reason`."""
    if max(systematic, local_systematic or 0.0) > SYSTEMATIC and not reason:
        raise ValueError(f"{label}: a wider systematic allowance than compare.py's 1% needs a stated reason")
    _dump(label, clrt_a, clrt_b, cycles_a, cycles_b)
    measured = MEASURED_NOISE_RATIO.get(key(label))
    failures, report = check(clrt_a["Combined"], clrt_b["Combined"], cycles_a["Combined"], cycles_b["Combined"],
                             systematic, None if measured is None else NOISE_MARGIN * measured,
                             local_systematic=local_systematic)
    if measured is None:
        failures.append(f"no measured noise ratio for {key(label)!r} in compare.MEASURED_NOISE_RATIO (this run: "
                        f"{report['noise_ratio'].max():.3g})")
    report["scene"] = label
    print(f"\n{label}: " + ", ".join(
        f"{k}={np.round(v, 4).tolist() if isinstance(v, np.ndarray) else (f'{v:.4g}' if isinstance(v, float) else v)}"
        for k, v in report.items()))
    assert not failures, f"{label}: " + "; ".join(failures)
    return report


def both_hit(clrt, cycles, far=1e9):
    """Pixels where every sample of both engines hit geometry (depth finite) and away from depth edges."""
    dc, dy = clrt["Depth"][..., 0], cycles["Depth"][..., 0]
    mask = (dc < far) & (dy < far)
    # Pixel-filter footprints straddling a silhouette average different surfaces: drop pixels where depth is not
    # locally linear (a plane seen at a grazing angle changes depth fast, but linearly).
    pad = np.pad(dy, 1, mode="edge")
    laplace = np.abs(pad[:-2, 1:-1] + pad[2:, 1:-1] + pad[1:-1, :-2] + pad[1:-1, 2:] - 4 * dy)
    smooth = laplace < 0.02 * np.maximum(dy, 1e-3)
    return mask & smooth
