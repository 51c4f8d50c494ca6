"""Adaptive sampling (Render Properties > Sampling > Noise Threshold) through bpy, against Cycles' adaptive
sampling on the same scene: a plane with a sphere under an area light (soft shadows, indirect light: noisy) and
a black world above the horizon (flat: every sample 0)."""

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SAMPLES = 128


def _scene():
    import bpy
    scene = scenes.empty_scene(48, 36)
    floor = scenes.material("Floor", (0.7, 0.7, 0.7))
    v, f = scenes.quad(6.0)
    scenes.mesh_object("Floor", v, f, floor)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(0, 0, 0.6), segments=32, ring_count=16)
    bpy.context.object.data.materials.append(scenes.material("Ball", (0.8, 0.3, 0.2)))
    scenes.add_light('AREA', (0.8, -0.6, 2.2), size=1.0, energy=120.0)
    scenes.add_camera((0, -5.0, 1.0), (0, 0, 0.9), lens=30.0)  # the horizon across the frame: black above
    scene.view_layers[0].cycles.pass_debug_sample_count = True
    scene.view_layers[0].clrt.pass_debug_sample_count = True
    return scene


def _render(scene, engine, seed, threshold=0.01, min_samples=4):
    scenes.configure(scene, engine, SAMPLES, seed, bounces=4)
    s = scene.cycles if engine == "CYCLES" else scene.clrt
    s.use_adaptive_sampling = True
    s.adaptive_threshold = threshold
    s.adaptive_min_samples = min_samples
    return scenes.render_configured(scene)


def test_adaptive_sampling_matches_cycles(fresh):
    """Both engines with Noise Threshold 0.01, Min Samples 4 (the first check after 16 samples), at most 128:

    - Debug Sample Count, Cycles' name, channel and units (samples taken / max samples): black pixels (every
      sample 0 in all four renders) whose 8 neighbours are black too stop at the first check in both engines,
      16 / 128 = 0.125;
    - the noisy pixels take more, in both engines, and CLRT takes as many samples as Cycles within 10%;
    - the image means (per channel, two seeds per engine) agree within 4 sigma of both renders' noise + 1%."""
    scene = _scene()
    renders = {(engine, seed): _render(scene, engine, seed) for engine in ("CLRT", "CYCLES") for seed in (1, 2)}
    counts = {}
    for (engine, seed), passes in renders.items():
        assert "Debug Sample Count" in passes, (engine, sorted(passes))
        counts[engine, seed] = passes["Debug Sample Count"][..., 0]
    # black in every render: each sample those pixels took was 0 (radiance is never negative)
    world = np.all([np.all(r["Combined"][..., :3] == 0, axis=-1) for r in renders.values()], axis=0)
    pad = np.pad(world, 1, constant_values=True)
    h, w = world.shape
    flat = np.all([pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
    noisy = ~world
    for (engine, seed), c in counts.items():
        print(f"\n{engine} seed {seed}: flat pixels {flat.sum()} at {np.unique(c[flat])}; the rest: mean "
              f"{c[noisy].mean() * SAMPLES:.1f} samples, median {np.median(c[noisy]) * SAMPLES:.0f}, max "
              f"{c.max() * SAMPLES:.0f}; whole image {c.mean() * SAMPLES:.1f} of {SAMPLES}")
        assert flat.sum() > 200 and noisy.sum() > 400
        np.testing.assert_allclose(c[flat], 16 / SAMPLES, rtol=1e-6)
        assert c[noisy].mean() > 2 * 16 / SAMPLES and c.max() == 1.0
    # the samples taken: 39.1 and 40.5 per pixel (CLRT, seeds 1 and 2) against Cycles' 40.1 and 39.1 (PoCL, bpy
    # 5.0.1): the same error estimate, threshold scale and check cadence stop the same pixels at the same counts
    taken = {e: np.mean([counts[e, s].mean() for s in (1, 2)]) for e in ("CLRT", "CYCLES")}
    assert 0.9 < taken["CLRT"] / taken["CYCLES"] < 1.1, taken
    ca, cb = (renders["CLRT", s]["Combined"] for s in (1, 2))
    ya, yb = (renders["CYCLES", s]["Combined"] for s in (1, 2))
    mc, vc = compare.region_stats(ca, cb, "image")
    my, vy = compare.region_stats(ya, yb, "image")
    sigma = np.sqrt(vc + vy)
    bound = 4 * sigma + 0.01 * np.maximum(mc, my)
    print(f"image means CLRT {mc}, Cycles {my}: relative {(mc - my) / my}, sigma {sigma / my} (relative)")
    assert np.all(np.abs(mc - my) <= bound)
