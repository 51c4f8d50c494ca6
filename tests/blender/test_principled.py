"""Principled BSDF metallic / roughness / specular against Cycles, and the export of those inputs.

These comparisons use the GGX distribution on both sides (Multiscatter GGX, Cycles' energy compensation, is
compared in test_multiscatter.py), Filter Glossy 0 (Cycles'
default 1 blurs glossy paths after a diffuse bounce) and the same bounce limits.
"""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender


def principled(name, base, metallic, roughness, ior=1.5, level=0.5, distribution="GGX"):
    import bpy
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    node = nodes.get("Principled BSDF") or nodes.new("ShaderNodeBsdfPrincipled")
    out = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    mat.node_tree.links.new(node.outputs[0], out.inputs["Surface"])
    node.distribution = distribution
    node.inputs["Base Color"].default_value = (*base, 1)
    node.inputs["Metallic"].default_value = metallic
    node.inputs["Roughness"].default_value = roughness
    node.inputs["IOR"].default_value = ior
    node.inputs["Specular IOR Level"].default_value = level
    return mat


def glossy(name, color, roughness):
    import bpy
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        if n.bl_idname != "ShaderNodeOutputMaterial":
            nodes.remove(n)
    out = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    node = nodes.new("ShaderNodeBsdfGlossy")
    node.distribution = "GGX"
    node.inputs["Color"].default_value = (*color, 1)
    node.inputs["Roughness"].default_value = roughness
    mat.node_tree.links.new(node.outputs[0], out.inputs["Surface"])
    return mat


FIVE_SPHERES = (("Metal 0.2", (0.9, 0.7, 0.5), 1.0, 0.2), ("Metal 0.5", (0.9, 0.7, 0.5), 1.0, 0.5),
                ("Metal 0.9", (0.9, 0.7, 0.5), 1.0, 0.9), ("Plastic blue", (0.1, 0.25, 0.7), 0.0, 0.3),
                ("Plastic white", (0.8, 0.8, 0.8), 0.0, 0.3))


def sphere_row(width=96, height=48, distribution="GGX", world=0.4, spheres=FIVE_SPHERES):
    """Smooth spheres (radius 0.45, 1 apart) on a grey floor, one per (name, base colour, metallic, roughness)
    Principled material of `spheres` (IOR 1.5, Specular IOR Level 0.5); by default metal (base colour 0.9, 0.7,
    0.5) at roughness 0.2, 0.5 and 0.9, and two dielectrics at roughness 0.3, one blue and one white. A square
    area light above (hidden from the camera), and a constant grey world that the camera and the reflections
    see."""
    import bpy
    scene = scenes.empty_scene(width, height)
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (world, world, world, 1)
    scene.cycles.blur_glossy = 0.0
    v, f = scenes.quad(12.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.5, 0.5, 0.5)))
    mats = [principled(name, base, metallic, roughness, distribution=distribution)
            for name, base, metallic, roughness in spheres]
    for i, mat in enumerate(mats):
        bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, radius=0.45,
                                             location=(-(len(mats) - 1) / 2 + i * 1.0, 0, 0.45))
        obj = bpy.context.object
        obj.data.shade_smooth()
        obj.data.materials.append(mat)
    scenes.add_light('AREA', (0.5, -1.0, 3.0), rotation=(math.radians(20), 0, 0), energy=150.0, size=3.0)
    scenes.add_camera((0, -4.5, 1.6), (0, 0, 0.45), lens=35.0)
    return scene


def render_clrt(bpy, scene, samples, seed, bounces):
    """Combined of a CLRT render of the scene, from the exporter's arrays through the core with the engine's
    settings."""
    from addon.core import RenderSettings, Renderer
    from addon.export import export_scene

    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    r = scene.render
    settings = RenderSettings(width=r.resolution_x, height=r.resolution_y, samples=samples, seed=seed,
                              max_bounces=bounces, filter_width=scene.clrt.filter_width)
    film = Renderer(arrays).render(settings)
    return {"Combined": film.read_combined()}, stats


def test_principled_spheres_match_cycles(fresh, bpy_clrt):
    """Metal at three roughnesses and two dielectrics under an area light and a grey world: CLRT against Cycles
    (GGX) at 4 bounces, 1024 samples, two seeds each; the image with compare.py's bounds (per channel, the image,
    quadrants and blocks within 5 sigma of the measured noise plus 1%; CLRT's noise within 1.5x its measured
    ratio to Cycles'), then each sphere's mean per colour channel within 3% plus 3 sigma of one render's mean,
    measured from the two seeds of both engines.

    Measured (PoCL, bpy 5.0.1, re-measured for issue 16): image mean -0.06/-0.08/-0.13% (R/G/B), worst region
    0.65 of its bound; spheres: metal 0.2 / 0.5 / 0.9 +0.09% / +0.09% / -0.24%, blue and white dielectric +0.2%
    (worst channel), sphere noise 0.1-0.5%; CLRT's pixel noise 5-6x Cycles' at equal samples. Against Cycles'
    default Multiscatter GGX the image mean is 4.1% darker (rough metal keeps energy there that single scattering
    loses), which is why the Cycles materials here are set to GGX."""
    bpy = bpy_clrt
    scene = sphere_row()
    samples, bounces = 1024, 4
    clrt = [render_clrt(bpy, scene, samples, seed, bounces)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed, bounces=bounces) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, "Principled spheres: metal r 0.2/0.5/0.9, dielectric r 0.3",
                    local_systematic=0.02, reason=(
                        "silhouettes of the rough spheres read darker in CLRT over a 1-2 pixel rim (see the rough-to-"
                        "smooth row): one 8x8 block 1.5% below Cycles (B); measured, not yet explained"))

    assert_each_sphere_matches(bpy, scene, clrt, cycles)


def assert_each_sphere_matches(bpy, scene, clrt, cycles):
    """Each sphere on its own (the inner part of its disk on screen): its mean per colour channel within 3% plus
    3 sigma of one render's mean, the sigma measured from the two seeds of both engines."""
    failures = []
    for name, mask in sphere_masks(bpy, scene):
        c = [r["Combined"][mask, :3].astype(np.float64).mean(axis=0) for r in clrt]
        y = [r["Combined"][mask, :3].astype(np.float64).mean(axis=0) for r in cycles]
        noise = np.sqrt(((c[0] - c[1]) ** 2 + (y[0] - y[1]) ** 2) / 2)  # of one render's mean, both engines
        rel = (np.mean(c, axis=0) - np.mean(y, axis=0)) / np.mean(y, axis=0)
        print(f"{name}: CLRT {np.mean(c, axis=0).round(4)}, Cycles {np.mean(y, axis=0).round(4)}, "
              f"relative {rel.round(4)}, noise {(noise / np.mean(y, axis=0)).round(4)} "
              f"(CLRT {(np.abs(c[0] - c[1]) / np.sqrt(2) / np.mean(y, axis=0)).round(4)}, "
              f"Cycles {(np.abs(y[0] - y[1]) / np.sqrt(2) / np.mean(y, axis=0)).round(4)})")
        if not np.all(np.abs(rel) < 0.03 + 3 * noise / np.mean(y, axis=0)):
            failures.append((name, rel.round(4)))
    assert not failures, failures


ROUGH_TO_SMOOTH = (1.0, 0.6, 0.3, 0.1)


@pytest.mark.parametrize("kind", ["metal", "dielectric"])
def test_rough_to_smooth_row_matches_cycles(fresh, bpy_clrt, kind):
    """Four spheres from rough to smooth (roughness 1, 0.6, 0.3, 0.1): gold-coloured metal, or a blue dielectric
    (IOR 1.5, Specular IOR Level 0.5), against Cycles (GGX), 6 bounces, 512 samples, two seeds each; the image
    with compare.py's bounds, then each sphere per colour channel (assert_each_sphere_matches).

    Measured (PoCL, bpy 5.0.1, re-measured for issue 16): metal image mean -0.08% (worst region 0.31 of its
    bound), spheres 1 -> 0.1: -0.46%, +0.71%, -0.67%, +0.18% (worst channel); dielectric image mean -0.58% in
    blue (worst region 0.75 at the 3% local allowance), spheres -0.17%, +0.74%, +0.42%, +0.29%; the noise of
    one render's sphere mean 0.1-1.4% (CLRT) against 0.03-0.15% (Cycles)."""
    bpy = bpy_clrt
    base, metallic = ((0.9, 0.7, 0.5), 1.0) if kind == "metal" else ((0.1, 0.25, 0.7), 0.0)
    scene = sphere_row(width=80, height=40, spheres=[(f"{kind} {r}", base, metallic, r) for r in ROUGH_TO_SMOOTH])
    samples, bounces = 512, 6
    clrt = [render_clrt(bpy, scene, samples, seed, bounces)[0] for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed, bounces=bounces) for seed in (1, 2)]
    wider = {} if kind == "metal" else dict(local_systematic=0.04, reason=(
        "the rough (1.0) sphere's silhouette against the grey world is 10-20% darker in CLRT over a 1-2 pixel "
        "rim (blue, 8.5 sigma): an 8x8 block there is 3.3-4% off; measured, not yet explained"))
    compare.compare(*clrt, *cycles, f"{kind} spheres, roughness 1 -> 0.1", **wider)
    assert_each_sphere_matches(bpy, scene, clrt, cycles)


def sphere_masks(bpy, scene):
    """(material name, boolean (H, W) mask) of the inner 70% of each sphere's disk on screen."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector
    w, h = scene.render.resolution_x, scene.render.resolution_y
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    out = []
    for obj in scene.objects:
        if obj.type != "MESH" or not obj.name.startswith("Sphere"):
            continue
        centre = world_to_camera_view(scene, scene.camera, obj.location)
        right = scene.camera.matrix_world.to_3x3() @ Vector((0.45, 0, 0))
        edge = world_to_camera_view(scene, scene.camera, obj.location + right)
        cx, cy = centre.x * w, (1 - centre.y) * h
        radius = abs(edge.x - centre.x) * w
        out.append((obj.data.materials[0].name, (xx - cx) ** 2 + (yy - cy) ** 2 < (0.7 * radius) ** 2))
    return out


def test_principled_and_glossy_inputs_are_exported(fresh, bpy_clrt):
    """The exported closures carry the values set on the nodes; Multiscatter GGX (rendered) warns nowhere."""
    bpy = bpy_clrt
    from addon.export import materials
    warnings = []
    table = materials.MaterialTable(warnings.append)
    metal = principled("M", (0.9, 0.7, 0.5), 1.0, 0.25, ior=1.45, level=0.7)
    diffuse = scenes.material("D", (0.3, 0.3, 0.3))
    gloss = glossy("G", (0.2, 0.4, 0.6), 0.35)
    glass = principled("T", (1, 1, 1), 0.0, 0.1)
    glass.node_tree.nodes["Principled BSDF"].inputs["Transmission Weight"].default_value = 1.0
    ids = [table.index(m) for m in (metal, diffuse, gloss, glass)]
    albedo, _ = table.arrays()
    closures = table.closures()
    (m,), (d,), (g,), (t,) = (closures[i] for i in ids)
    np.testing.assert_allclose(albedo[ids[0]], [0.9, 0.7, 0.5], rtol=1e-6)
    np.testing.assert_allclose(m.base_color, [0.9, 0.7, 0.5], rtol=1e-6)
    assert m.metallic == 1.0 and m.roughness == pytest.approx(0.25)
    assert m.ior == pytest.approx(1.45) and m.specular_ior_level == pytest.approx(0.7)
    # Diffuse BSDF: Lambertian, no specular layer.
    assert d.metallic == 0.0 and d.specular_ior_level == 0.0
    # Glossy BSDF: a GGX reflection of its colour at every angle (the glossy kind).
    assert g.kind == "glossy"
    np.testing.assert_allclose(g.base_color, [0.2, 0.4, 0.6], rtol=1e-6)
    assert g.metallic == 1.0 and g.roughness == pytest.approx(0.35)
    # Transmission Weight is a closure input now (rendered by the BSDF).
    assert t.transmission == 1.0 and t.roughness == pytest.approx(0.1)
    # The default material (index 0) is Lambertian too.
    (default_closure,) = closures[0]
    assert default_closure.specular_ior_level == 0.0 and default_closure.metallic == 0.0
    assert not any("'M'" in w or "'G'" in w or "'T'" in w for w in warnings), warnings
    # Blender's default distribution, Multiscatter GGX, is rendered (energy compensation: the closure's
    # multiscatter flag, tests/blender/test_multiscatter.py) and needs no warning.
    default = principled("Default", (0.5, 0.5, 0.5), 1.0, 0.5, distribution="MULTI_GGX")
    matte = principled("Matte", (0.5, 0.5, 0.5), 0.0, 0.5, level=0.0, distribution="MULTI_GGX")
    table.index(default), table.index(matte)
    assert not any("'Default'" in w or "'Matte'" in w for w in warnings), warnings
