"""Light Groups against Cycles (bpy 5.0.1): the view layer's groups, each light's, emissive object's and the
world's group, one "Combined_<group>" pass (RGB) per group holding its share of Combined, as Cycles writes them;
a light in no group is in no pass."""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender
SIZE, SAMPLES = 32, 64
GROUPS = ("key", "fill", "glow", "sky")


def lightgroup_scene():
    """A diffuse floor and sphere lit by a point light with a radius ("key"), an area light ("fill"), an emissive
    quad the camera sees ("glow"), a constant world ("sky") and a sun in no group."""
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    background = scene.world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (0.3, 0.4, 0.6, 1.0)
    background.inputs["Strength"].default_value = 0.5
    scene.world.lightgroup = "sky"
    v, f = scenes.quad(8.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.7, 0.6, 0.5)))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(0.2, 0.3, 0.6), segments=24, ring_count=12)
    ball = bpy.context.object
    ball.data.shade_smooth()
    ball.data.materials.append(scenes.material("Ball", (0.4, 0.7, 0.5)))
    lamp = scenes.mesh_object("Lamp", [(-0.4, 0, 0), (0.4, 0, 0), (0.4, 0, 0.5), (-0.4, 0, 0.5)], [(0, 1, 2, 3)],
                              scenes.material("Lamp", (1.0, 0.8, 0.6), emission=5.0, kind="EMISSION"),
                              location=(-1.2, 1.5, 0.2))
    lamp.lightgroup = "glow"
    scenes.add_light('POINT', (1.5, -0.5, 2.0), energy=150.0, shadow_soft_size=0.2).lightgroup = "key"
    scenes.add_light('AREA', (-1.0, -1.0, 2.5), rotation=(math.radians(20), 0, 0), energy=80.0,
                     size=1.0).lightgroup = "fill"
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(40), 0, math.radians(30)), energy=1.0)
    scenes.add_camera((0, -4.2, 2.6), (0, 0.3, 0.4), lens=35.0)
    layer = scene.view_layers[0]
    for name in GROUPS:
        layer.lightgroups.add(name=name)
    return scene


def test_light_groups_match_cycles(fresh):
    """Two seeds per engine at 64 samples. Asserted: each group's pass under Cycles' name with Cycles' channels
    (RGB), and the ungrouped rest (Combined less every group: the sun's light) as well: each within compare.check's
    bound (5 sigma of both engines' noise + 1 % + 1e-4, per channel, whole image, quadrants and 8x8 to 32x32
    blocks) and its mean within 3 % + both engines' noise. Measured (32x32, seeds 1 and 2; PoCL, bpy 5.0.1): means
    CLRT / Cycles key 0.1340 / 0.1348, fill 0.2111 / 0.2110, glow 0.0468 / 0.0472, sky 0.1528 / 0.1528,
    ungrouped 0.0915 / 0.0915); worst 8x8 block 0.33 of its bound; the test takes about 4 s."""
    scene = lightgroup_scene()
    clrt = [scenes.render(scene, "CLRT", SAMPLES, seed) for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", SAMPLES, seed) for seed in (1, 2)]
    lines = []
    for out in clrt + cycles:
        for group in GROUPS:
            assert "Combined_" + group in out and out["Combined_" + group].shape == (SIZE, SIZE, 3), sorted(out)
        out["ungrouped"] = out["Combined"][..., :3] - sum(out["Combined_" + group] for group in GROUPS)
    for name in ["Combined_" + group for group in GROUPS] + ["ungrouped"]:
        images = [o[name].astype(np.float64) for o in clrt + cycles]
        failures, report = compare.check(*images)
        ours, theirs = images[0].mean(), images[2].mean()
        noise = abs(images[0].mean() - images[1].mean()) + abs(images[2].mean() - images[3].mean())
        lines.append(f"{name}: means CLRT {ours:.4f} Cycles {theirs:.4f} (noise {noise:.4f}), worst 8x8 block "
                     f"{report['worst_8']:.3f} of its bound")
        assert ours > 1e-3, lines[-1]
        assert abs(ours - theirs) <= 0.03 * theirs + noise, lines[-1]
        assert not failures, f"{name}: {failures}"
    print("\n" + "\n".join(lines))


def test_what_light_groups_leave_out_is_named(fresh):
    """A world volume in a scene with Light Groups: the render report says which light is in no group there; a
    group name the view layer lacks puts its object in none, without a warning (as Cycles)."""
    import bpy
    from addon.engine import CLRTRenderEngine
    scene = lightgroup_scene()
    bpy.data.objects["Lamp"].lightgroup = "no such group"
    tree = scene.world.node_tree
    scatter = tree.nodes.new("ShaderNodeVolumeScatter")
    scatter.inputs["Density"].default_value = 0.01
    tree.links.new(scatter.outputs[0], tree.nodes["World Output"].inputs["Volume"])
    scenes.configure(scene, "CLRT", 1, bounces=1)
    scene.render.resolution_x = scene.render.resolution_y = 8
    bpy.ops.render.render()
    warnings = CLRTRenderEngine.last_export[1].warnings
    assert any("Light Groups hold only" in w for w in warnings), warnings
    assert not any("no such group" in w for w in warnings), warnings
    lamp = [i for i, name in enumerate(CLRTRenderEngine.last_export[0].object_names or []) if name == "Lamp"]
    assert lamp and not CLRTRenderEngine.last_export[0].instances["visibility"][lamp[0]] >> 8 & 15, lamp
