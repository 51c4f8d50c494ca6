"""Holdout against Cycles (bpy 5.0.1): a sphere whose material mixes a Diffuse BSDF with the Holdout node and a
cube in a collection whose Holdout checkbox is on in the view layer (LayerCollection.holdout), on a lit floor,
over a grid of the mix factor and Film > Transparent. Combined's rgb and its alpha, each against Cycles' within
the noise of two seeds per engine (compare.check, per region down to 8x8 blocks)."""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender
SIZE, SAMPLES = 32, 32


def holdout_scene(fac, transparent):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.5, 0.6, 0.8, 1.0)
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.5
    v, f = scenes.quad(8.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.7, 0.6, 0.5)))
    mat, nodes, links, out = scenes.blank_material("Held")
    diffuse, holdout, mix = (nodes.new(k) for k in ("ShaderNodeBsdfDiffuse", "ShaderNodeHoldout",
                                                    "ShaderNodeMixShader"))
    diffuse.inputs["Color"].default_value = (0.2, 0.5, 0.8, 1.0)
    mix.inputs["Fac"].default_value = fac
    links.new(diffuse.outputs[0], mix.inputs[1])
    links.new(holdout.outputs[0], mix.inputs[2])
    links.new(mix.outputs[0], out.inputs["Surface"])
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.7, location=(-0.6, 0, 0.7), segments=24, ring_count=12)
    sphere = bpy.context.object
    sphere.data.shade_smooth()
    sphere.data.materials.append(mat)
    bpy.ops.mesh.primitive_cube_add(size=0.9, location=(0.9, 0.3, 0.45))
    cube = bpy.context.object
    cube.data.materials.append(scenes.material("Cube", (0.8, 0.3, 0.2)))
    held = bpy.data.collections.new("Held Out")
    scene.collection.children.link(held)
    for c in list(cube.users_collection):
        c.objects.unlink(cube)
    held.objects.link(cube)
    scene.view_layers[0].layer_collection.children["Held Out"].holdout = True
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(35), 0, math.radians(30)), energy=2.0)
    scenes.add_camera((0, -4.2, 2.6), (0.1, 0, 0.5), lens=40.0)
    scene.render.film_transparent = transparent
    return scene


@pytest.mark.parametrize("fac, transparent", [(0.4, False), (0.4, True), (1.0, False), (1.0, True)])
def test_holdout_matches_cycles(fresh, fac, transparent):
    """Measured (32x32, 32 samples, seeds 1 and 2; PoCL, bpy 5.0.1): alpha means CLRT / Cycles 0.9020 / 0.9020
    (fac 0.4, opaque film), 0.5833 / 0.5838 (0.4, transparent), 0.8467 / 0.8468 (1.0, opaque), 0.5280 / 0.5286
    (1.0, transparent); rgb means within 0.03 % per channel (the floor lit by sun and world, the sphere's diffuse
    at 1 - fac, the cube black, and the shadows both still cast). Asserted: compare.check's bound (5 sigma of both
    engines' noise + 1 % + 1e-4, every region down to 8x8 blocks) on the rgb and on alpha; where both of Cycles'
    seeds give alpha 0 or 1 - fac exactly (a held-out surface, no silhouette), CLRT's two seeds give the same
    within 1e-6 in at least 85 % of those pixels (measured 92.3-97.8 %; the rest are filter-footprint edges)."""
    scene = holdout_scene(fac, transparent)
    clrt = [scenes.render(scene, "CLRT", SAMPLES, seed)["Combined"] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", SAMPLES, seed)["Combined"] for seed in (1, 2)]
    label = f"holdout fac {fac} transparent {transparent}"
    failures, report = compare.check(*(c[..., :3] for c in clrt + cycles))
    assert not failures, f"{label} rgb: {failures}"
    alpha = [np.repeat(c[..., 3:4], 3, axis=-1) for c in clrt + cycles]
    failures, alpha_report = compare.check(*alpha)
    assert not failures, f"{label} alpha: {failures}"
    a_clrt, a_cycles = clrt[0][..., 3], cycles[0][..., 3]
    print(f"\n{label}: alpha means CLRT {a_clrt.mean():.4f} Cycles {a_cycles.mean():.4f}; rgb rel mean diff "
          f"{np.round(report['rel_mean_diff'], 4).tolist()}")
    for level in ((0.0, 1.0 - fac) if fac < 1.0 else (0.0,)):  # the held-out surfaces, away from silhouettes
        inside = np.all([np.abs(c[..., 3] - level) < 1e-6 for c in cycles], axis=0)
        same = np.all([np.abs(c[..., 3] - level) < 1e-6 for c in clrt], axis=0)
        assert inside.sum() > 10, (level, inside.sum())
        print(f"alpha {level:g}: {inside.sum()} whole pixels in Cycles, {100 * same[inside].mean():.1f}% in CLRT")
        assert same[inside].mean() >= 0.85, (level, inside.sum(), same[inside].mean())


def test_what_is_not_supported_yet_is_named(fresh):
    """A shadow catcher object, the Vector and Shadow Catcher passes, a ninth Light Group and a fifth Shader AOV
    render without them, each named in the render report."""
    import bpy
    from addon.engine import CLRTRenderEngine
    scene = holdout_scene(0.4, False)
    bpy.data.objects["Floor"].is_shadow_catcher = True
    layer = scene.view_layers[0]
    layer.use_pass_vector = True
    layer.cycles.use_pass_shadow_catcher = True
    for k in range(9):
        layer.lightgroups.add(name=f"group{k}")
    for k in range(5):
        layer.aovs.add().name = f"aov{k}"
    scenes.configure(scene, "CLRT", 1, bounces=0)
    scene.render.resolution_x = scene.render.resolution_y = 8
    bpy.ops.render.render()
    warnings = CLRTRenderEngine.last_export[1].warnings
    for said in ("'Floor': Shadow Catcher", "Vector pass", "Shadow Catcher pass", "'group8' left out", "'aov4' left out"):
        assert any(said in w for w in warnings), (said, warnings)
