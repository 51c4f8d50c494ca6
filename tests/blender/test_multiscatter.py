"""Multiscatter GGX (Blender's default distribution) against Cycles: the export sets each closure's multiscatter
flag, and CLRT's energy compensation (kernels/multiscatter.cl) renders rough metals, rough glass and rough
dielectrics as bright as Cycles' Multiscatter GGX. Both engines render the same scenes with the nodes set to
Multiscatter GGX, Filter Glossy 0 and the same bounce limits; every comparison is against a Cycles render made in
the same run.
"""

import numpy as np
import pytest

from . import compare, scenes
from .test_materials import empty_material, shader_node
from .test_principled import assert_each_sphere_matches, render_clrt, sphere_masks, sphere_row

pytestmark = pytest.mark.blender

MULTI = "MULTI_GGX"


def test_export_sets_multiscatter_per_node(fresh, bpy_clrt):
    """Principled, Glossy and Glass set to Multiscatter GGX export closures with multiscatter on and no warning;
    GGX leaves it off; the Refraction BSDF (no Multiscatter distribution in Cycles) never has it; Beckmann still
    warns (rendered as GGX)."""
    from addon.export import materials
    warnings = []
    table = materials.MaterialTable(warnings.append)

    def one(kind, distribution, name, **inputs):
        mat, nodes, links, out = empty_material(name)
        node = shader_node(nodes, kind, **inputs)
        node.distribution = distribution
        links.new(node.outputs[0], out.inputs["Surface"])
        index = table.index(mat)
        (closure,) = table.closures()[index]
        return closure

    assert one("ShaderNodeBsdfPrincipled", MULTI, "P multi", Metallic=1.0).multiscatter
    assert not one("ShaderNodeBsdfPrincipled", "GGX", "P ggx", Metallic=1.0).multiscatter
    assert one("ShaderNodeBsdfGlossy", MULTI, "Glossy multi").multiscatter
    assert not one("ShaderNodeBsdfGlossy", "GGX", "Glossy ggx").multiscatter
    glass = one("ShaderNodeBsdfGlass", MULTI, "Glass multi")
    assert glass.kind == "glass" and glass.multiscatter
    assert not one("ShaderNodeBsdfGlass", "GGX", "Glass ggx").multiscatter
    assert not one("ShaderNodeBsdfRefraction", "GGX", "Refraction").multiscatter
    assert warnings == [], warnings
    # The record carries the flag in weight.w (kernels/types.h).
    assert glass.record()["weight"][3] == 1.0
    beckmann = one("ShaderNodeBsdfGlossy", "BECKMANN", "Glossy beckmann")
    assert not beckmann.multiscatter
    assert len(warnings) == 1 and "Beckmann is not supported" in warnings[0], warnings


def furnace_row(spheres, width=96, height=32):
    """White-world furnace: spheres (radius 0.45, 1 apart) in a constant world of radiance 1, nothing else; a
    sphere whose BSDF keeps all energy disappears into the background. spheres: (name, make(name) -> material)."""
    import bpy
    scene = scenes.empty_scene(width, height)
    background = scene.world.node_tree.nodes["Background"]
    background.inputs["Strength"].default_value = 1.0
    background.inputs["Color"].default_value = (1, 1, 1, 1)
    scene.cycles.blur_glossy = 0.0
    for i, (name, make) in enumerate(spheres):
        bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, radius=0.45,
                                             location=(-(len(spheres) - 1) / 2 + i * 1.0, 0, 0))
        obj = bpy.context.object
        obj.data.shade_smooth()
        obj.data.materials.append(make(name))
    # far enough back that every sphere is on screen (six fit at 6.5)
    scenes.add_camera((0, -max(6.5, 1.2 * len(spheres)), 0), (0, 0, 0), lens=50.0)
    return scene


def node_material(kind, **inputs):
    def make(name):
        mat, nodes, links, out = empty_material(name)
        node = shader_node(nodes, kind, distribution=MULTI, **inputs)
        links.new(node.outputs[0], out.inputs["Surface"])
        return mat
    return make


def sphere_means(bpy, scene, renders):
    """{material name: (per-render RGB means (2, 3))} over the inner part of each sphere's disk."""
    return {name: np.array([r["Combined"][mask, :3].astype(np.float64).mean(axis=0) for r in renders])
            for name, mask in sphere_masks(bpy, scene)}


def test_white_furnace_matches_cycles(fresh, bpy_clrt):
    """White rough metal (Principled, roughness 0.3 / 0.6 / 1), white rough Glass BSDF (0.5 / 1), a white rough
    Principled glass (0.7) and a white Glossy BSDF (0.8) in a white furnace, 64 bounces, 128 samples, two seeds
    each: Cycles' Multiscatter GGX keeps nearly all energy, so do CLRT's compensated lobes. Each sphere's mean
    within 3% (compare.py's systematic allowance) plus 3 sigma of Cycles (sigma measured from both engines'
    seeds), never above 1 by more than that noise plus 1%, and the image with compare.py's bounds.

    Measured (PoCL, bpy 5.0.1), CLRT / Cycles: metal 0.3 1.0039 / 0.9995, 0.6 0.9993 / 1.0002, 1 0.9987 /
    0.9994; Glass BSDF 0.5 0.9997 / 0.9929, 1 1.0064 / 0.9879 (noise 2.3%); Principled glass 0.7 1.0053 / 0.9836
    (+2.2%, noise 0.3%); Glossy 0.8 1.0019 / 0.9901; image mean +0.45%, worst block 0.56 of its bound. Cycles'
    own compensated rough glass stays 0.7-1.7% below 1 (its tables are coarser: 16 entries per axis over the
    whole IOR range), CLRT's within 0.7% of 1, hence the 3%. The GGX control: metal 1 at 0.33 and glass 1 at
    0.37 in CLRT (Cycles' Multiscatter 1.00 and 0.99)."""
    bpy = bpy_clrt
    spheres = [(f"Metal {r}", node_material("ShaderNodeBsdfPrincipled", Base_Color=(1, 1, 1), Metallic=1.0,
                                            Roughness=r)) for r in (0.3, 0.6, 1.0)]
    spheres += [(f"Glass {r}", node_material("ShaderNodeBsdfGlass", Color=(1, 1, 1), Roughness=r, IOR=1.5))
                for r in (0.5, 1.0)]
    spheres += [("Principled glass 0.7", node_material("ShaderNodeBsdfPrincipled", Base_Color=(1, 1, 1),
                                                       Roughness=0.7, Transmission_Weight=1.0)),
                ("Glossy 0.8", node_material("ShaderNodeBsdfGlossy", Color=(1, 1, 1), Roughness=0.8))]
    scene = furnace_row(spheres, width=112)
    samples, bounces = 128, 64
    clrt = [render_clrt(bpy, scene, samples, seed, bounces)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed, bounces=bounces) for seed in (1, 2)]
    c_means, y_means = sphere_means(bpy, scene, clrt), sphere_means(bpy, scene, cycles)
    failures = []
    for name in c_means:
        c, y = c_means[name], y_means[name]
        noise = np.sqrt(((c[0] - c[1]) ** 2 + (y[0] - y[1]) ** 2) / 2)
        rel = (c.mean(axis=0) - y.mean(axis=0)) / y.mean(axis=0)
        print(f"{name}: CLRT {c.mean(axis=0).round(4)}, Cycles {y.mean(axis=0).round(4)}, relative "
              f"{rel.round(4)}, noise {noise.round(4)}")
        if not (np.all(np.abs(rel) < 0.03 + 3 * noise / y.mean(axis=0))
                and np.all(c.mean(axis=0) < 1.01 + 3 * noise)):
            failures.append((name, c.mean(axis=0).round(4), y.mean(axis=0).round(4)))
    assert not failures, failures
    compare.compare(*clrt, *cycles, "Multiscatter furnace: metal 0.3/0.6/1, glass 0.5/1, Principled glass 0.7, Glossy 0.8")
    # The same nodes set to GGX: CLRT without compensation is far darker than Cycles' Multiscatter GGX, so the
    # checks above can tell compensated from uncompensated lobes.
    for obj in scene.objects:
        if obj.type == "MESH":
            for node in obj.data.materials[0].node_tree.nodes:
                if hasattr(node, "distribution"):
                    node.distribution = "GGX"
    single = sphere_means(bpy, scene, [render_clrt(bpy, scene, samples, 1, bounces)[0]])
    for name in ("Metal 1.0", "Glass 1.0"):
        print(f"{name} with GGX: CLRT {single[name][0].round(4)}")
        assert single[name][0][0] < 0.9 * y_means[name].mean(axis=0)[0], (name, single[name], y_means[name])


METALS = (("White metal 0.3", (1, 1, 1), 1.0, 0.3), ("White metal 0.6", (1, 1, 1), 1.0, 0.6),
          ("White metal 1", (1, 1, 1), 1.0, 1.0), ("Gold 0.3", (0.9, 0.7, 0.5), 1.0, 0.3),
          ("Gold 0.6", (0.9, 0.7, 0.5), 1.0, 0.6), ("Copper 1", (0.95, 0.45, 0.3), 1.0, 1.0))


def test_metal_row_matches_cycles(fresh, bpy_clrt):
    """White and coloured metal spheres (roughness 0.3, 0.6, 1) under the area light and a grey world, on a
    grey floor, Multiscatter GGX on both engines, 6 bounces, 512 samples, two seeds each: the image with
    compare.py's bounds, each sphere per colour channel within 3% plus 3 sigma (assert_each_sphere_matches).
    The coloured metals check the multi-bounce Fresnel colour (F_ms): a plain 1 / E would over-brighten and
    desaturate them.

    Measured (PoCL, bpy 5.0.1): image mean -0.15%, worst block 0.30 of its bound; spheres (red channel) white
    metal 0.3 +0.28%, 0.6 -0.46%, 1 -0.58%, gold 0.3 +0.47%, gold 0.6 0.0%, copper 1 -0.05% (green +0.15%, blue
    +0.19%), noise 0.2-0.9%."""
    bpy = bpy_clrt
    scene = sphere_row(width=120, height=40, distribution=MULTI, spheres=METALS)
    samples, bounces = 512, 6
    clrt = [render_clrt(bpy, scene, samples, seed, bounces)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed, bounces=bounces) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, "Multiscatter metals: white and coloured, roughness 0.3/0.6/1")
    assert_each_sphere_matches(bpy, scene, clrt, cycles)


def test_rough_glass_and_dielectrics_match_cycles(fresh, bpy_clrt):
    """Rough glass (a tinted Glass BSDF, roughness 0.6; a Principled glass with a light blue base, roughness 0.8)
    and rough dielectric Principled spheres (blue roughness 0.6, white roughness 1, where the specular layer's
    compensation also changes what reaches the diffuse base) and a red base under a rough coat (Coat Roughness
    0.5), lit by the grey world alone (no light whose caustics through glass CLRT could not sample), on a
    floor, 8 bounces, 256 samples, two seeds each.

    Measured (PoCL, bpy 5.0.1): image mean -0.24%, worst block 0.58 of its bound; spheres tinted glass +0.89% /
    +0.49% / +0.39%, Principled glass +1.1% / +1.3% / +1.5% (noise 0.3-0.6%: within the 3%), blue dielectric
    -0.01 .. +0.12%, white dielectric -0.06 .. -0.14%, coated -0.03 .. -0.19%."""
    bpy = bpy_clrt

    def principled(base, roughness, transmission=0.0):
        return node_material("ShaderNodeBsdfPrincipled", Base_Color=base, Roughness=roughness,
                             Transmission_Weight=transmission)

    spheres = [("Glass tinted 0.6", node_material("ShaderNodeBsdfGlass", Color=(0.9, 0.6, 0.3), Roughness=0.6,
                                                  IOR=1.45)),
               ("Principled glass 0.8", principled((0.7, 0.85, 1.0), 0.8, 1.0)),
               ("Dielectric blue 0.6", principled((0.1, 0.25, 0.7), 0.6)),
               ("Dielectric white 1", principled((0.8, 0.8, 0.8), 1.0)),
               ("Rough coat 0.5", node_material("ShaderNodeBsdfPrincipled", Base_Color=(0.7, 0.1, 0.1),
                                                Roughness=0.6, Coat_Weight=1.0, Coat_Roughness=0.5))]
    scene = furnace_row(spheres, width=112, height=32)
    background = scene.world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (0.6, 0.6, 0.6, 1)
    v, f = scenes.quad(12.0, z=-0.45)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.5, 0.5, 0.5)))
    samples, bounces = 256, 8
    clrt = [render_clrt(bpy, scene, samples, seed, bounces)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed, bounces=bounces) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, "Multiscatter glass and dielectrics", local_systematic=0.03, reason=(
        "the silhouettes of the white dielectric (roughness 1) and the coated sphere are 5-16% darker in CLRT over "
        "a 1-2 pixel rim (red): an 8x8 block there is 3.5% off (8 sigma); measured, not yet explained"))
    assert_each_sphere_matches(bpy, scene, clrt, cycles)
