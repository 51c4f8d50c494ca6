"""The Ambient Occlusion pass against Cycles' (bpy 5.0.1): View Layer > Passes > Light > Ambient Occlusion with
World > Ambient Occlusion > Distance, on a floor with a cube and a sphere, over a grid of distances."""

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender
SIZE, SAMPLES = 32, 32


def ao_scene(distance):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    v, f = scenes.quad(8.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.7, 0.6, 0.5)))
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0.6, 0.3, 0.5))
    bpy.context.object.data.materials.append(scenes.material("Cube", (0.3, 0.5, 0.7)))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, location=(-0.7, -0.2, 0.5), segments=24, ring_count=12)
    sphere = bpy.context.object
    sphere.data.shade_smooth()
    sphere.data.materials.append(scenes.material("Sphere", (0.8, 0.8, 0.8)))
    scenes.add_camera((0, -3.6, 2.8), (0, 0, 0.3), lens=35.0)
    scene.world.light_settings.distance = distance
    scene.view_layers[0].use_pass_ambient_occlusion = True
    return scene


@pytest.mark.parametrize("distance", [0.3, 1.0, 10.0])
def test_the_ao_pass_matches_cycles(fresh, distance):
    """Two seeds per engine. Measured (32x32, 32 samples, seeds 1 and 2; PoCL, bpy 5.0.1): image means CLRT /
    Cycles 0.7389 / 0.7381 at distance 0.3, 0.7019 / 0.7000 at 1, 0.6646 / 0.6625 at 10 (0.3 % apart at most; the
    distance moves them by 10 %). Asserted: compare.check's bound (5 sigma of both engines' noise + 1 % + 1e-4,
    per channel, over the image, its quadrants and every 32, 16 and 8-pixel block)."""
    scene = ao_scene(distance)
    clrt = [scenes.render(scene, "CLRT", SAMPLES, seed)["Ambient Occlusion"] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", SAMPLES, seed)["Ambient Occlusion"] for seed in (1, 2)]
    assert clrt[0].shape == cycles[0].shape == (SIZE, SIZE, 3)
    means = [float(np.mean(a)) for a in clrt + cycles]
    print(f"\nAO distance {distance}: means CLRT {means[0]:.4f} {means[1]:.4f}, Cycles {means[2]:.4f} {means[3]:.4f}")
    failures, report = compare.check(*clrt, *cycles)
    assert not failures, f"AO distance {distance}: {failures}"
