"""The Principled BSDF's emission under its coat and sheen, against Cycles (issue #24).

Cycles (svm_node_closure_principled) scales a Principled BSDF's emission by what its layers let through towards
the viewer: the sheen's 1 - max(albedo at the view), the coat's 1 - its albedo at the view and Coat Tint's
absorption along the refracted view (kernels/shade.cl emission_through_layers). A smooth emissive sphere in a black
world under an orthographic camera shows that factor at every view cosine mu (a convex sphere sees nothing of
itself, so each pixel is the emission it sends to the camera); the image is cut into rings of mu
(tests/blender/test_principled_furnace.py) and each ring's mean compared with Cycles' render in the same run.

Tolerance: SIGMAS standard deviations of both engines' noise (two seeds each; only the pixel filter's mix of the
sphere's rim with the black world is noisy here) plus SYSTEMATIC, 1%. Measured: rings mu 0.3-1 within 0.22% of
Cycles in every case (the program's Coat Weight 0.8 included: 0.21%); the rim ring (mu 0.15-0.3) 2.8-4.3% darker in every case, the plain emission (no coat, no
sheen) included (0.957 of Cycles: the silhouette's pixel coverage, not the layers), inside its 5-sigma bound.
Unattenuated (CLRT before this), a white coat of weight 1 was 1.04-1.07x Cycles (mu 1 to 0.5), coat and sheen
1.07-2.26x, the orange Coat Tint 1.16-11.5x in blue.
"""

import numpy as np
import pytest

from . import scenes
from .test_principled_furnace import rings, view_cosines

pytestmark = pytest.mark.blender

SIZE = 48
SAMPLES = 4
SIGMAS = 5.0
SYSTEMATIC = 0.01
EMISSION = (1.0, 0.8, 0.6)
TINTS = {"white": (1.0, 1.0, 1.0), "orange": (0.9, 0.5, 0.2)}


def emissive_sphere(inputs, procedural_coat=None):
    """procedural_coat: a Coat Weight computed by a Math node (Add of its halves), so the shader program gives it."""
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    bpy.ops.mesh.primitive_uv_sphere_add(segments=128, ring_count=64, radius=1.0)
    obj = bpy.context.object
    obj.data.shade_smooth()
    mat = bpy.data.materials.new("Emissive")
    mat.use_nodes = True
    node = mat.node_tree.nodes["Principled BSDF"]
    node.inputs["Emission Color"].default_value = (*EMISSION, 1)
    node.inputs["Emission Strength"].default_value = 1.0
    for name, value in inputs.items():
        node.inputs[name].default_value = value
    if procedural_coat is not None:
        add = mat.node_tree.nodes.new("ShaderNodeMath")
        add.operation = 'ADD'
        add.inputs[0].default_value = add.inputs[1].default_value = procedural_coat / 2
        mat.node_tree.links.new(add.outputs[0], node.inputs["Coat Weight"])
    obj.data.materials.append(mat)
    scenes.add_camera((0, -10, 0), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    return scene


def render_pair(scene, engine):
    return [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=1)["Combined"][..., :3] for seed in (1, 2)]


# (Coat Weight, Coat Tint, Sheen Weight, the Coat Weight computed by the shader program)
GRID = [(coat, tint, sheen, False) for coat in (0.0, 0.5, 1.0) for tint in TINTS for sheen in (0.0, 1.0)]
GRID.append((0.8, "orange", 1.0, True))


def test_emission_under_coat_and_sheen_matches_cycles(fresh):
    """Coat Weight {0, 0.5, 1} x Coat Tint {white, orange} x Sheen Weight {0, 1}, every view angle from the normal
    (mu 0.9-1) to grazing (the rim ring mu 0.15-0.3); and a Coat Weight of 0.8 from the shader program (a Math
    node), the closure's layers then built from the program's inputs."""
    mu = view_cosines()
    failures, worst = [], 0.0
    for coat, tint, sheen, procedural in GRID:
        inputs = {"Coat Tint": (*TINTS[tint], 1), "Sheen Weight": sheen}
        if not procedural:
            inputs["Coat Weight"] = coat
        scene = emissive_sphere(inputs, procedural_coat=coat if procedural else None)
        clrt = rings(*render_pair(scene, 'CLRT'), mu)
        cycles = rings(*render_pair(scene, 'CYCLES'), mu)
        for (ring, c, cs), (_, y, ys) in zip(clrt, cycles):
            bound = SIGMAS * np.hypot(cs, ys) + SYSTEMATIC * np.maximum(c, y) + 1e-4
            worst = max(worst, float(np.max(np.abs(c - y) / np.maximum(y, 1e-3))))
            print(f"coat {coat}{' (program)' if procedural else ''} {tint} sheen {sheen} mu {ring}: CLRT {c.round(4)} Cycles {y.round(4)} "
                  f"ratio {(c / np.maximum(y, 1e-6)).round(4)} noise {np.hypot(cs, ys).max():.2g}")
            if np.any(np.abs(c - y) > bound):
                failures.append((coat, tint, sheen, procedural, ring, c.round(4), y.round(4)))
    print(f"largest relative ring difference {worst:.4f}")
    assert not failures, failures


def test_only_a_principled_emission_of_its_own_is_marked(fresh):
    """A coated emissive Principled BSDF alone marks its closure (the kernels attenuate the material's emission
    through it); one without coat or sheen does not; mixed with an Emission shader the material's emission is
    more than that closure's, so nothing is marked and the render report says the coat does not attenuate it."""
    import bpy
    from .test_materials import convert
    scenes.empty_scene(8, 8)

    def principled(coat, emission=1.0):
        mat = bpy.data.materials.new(f"Coat {coat}")
        mat.use_nodes = True
        node = mat.node_tree.nodes["Principled BSDF"]
        node.inputs["Coat Weight"].default_value = coat
        node.inputs["Emission Strength"].default_value = emission
        return mat

    surface, warnings, _ = convert(principled(1.0))
    assert [c.emits_under_layers for c in surface.closures] == [True] and warnings == []
    surface, warnings, _ = convert(principled(0.0))
    assert [c.emits_under_layers for c in surface.closures] == [False] and warnings == []
    surface, warnings, _ = convert(principled(1.0, emission=0.0))  # nothing to attenuate
    assert [c.emits_under_layers for c in surface.closures] == [False] and warnings == []

    mat = principled(1.0)
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    emission, add = nodes.new("ShaderNodeEmission"), nodes.new("ShaderNodeAddShader")
    links.new(nodes["Principled BSDF"].outputs[0], add.inputs[0])
    links.new(emission.outputs[0], add.inputs[1])
    links.new(add.outputs[0], nodes["Material Output"].inputs["Surface"])
    surface, warnings, _ = convert(mat)
    assert not any(c.emits_under_layers for c in surface.closures)
    assert len(warnings) == 1 and "not attenuated" in warnings[0]
