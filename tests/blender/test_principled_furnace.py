"""The Principled and Glossy BSDFs in a white furnace against Cycles, over a grid of their parameters (issue #24).

A smooth sphere seen by an orthographic camera in a uniform white world: the sphere never sees itself, so each
pixel shows the BSDF's directional albedo at that pixel's view angle (mu = cos between the normal and the view),
from normal incidence at the centre to grazing at the rim. The image is cut into rings of mu and each ring's mean
is compared with Cycles' render of the same scene in the same run.

Before 12-25 CLRT scaled the diffuse base under the dielectric specular layer by 1 - F(cos_o), the smooth surface's
reflectance; Cycles (and CLRT now) scale it by the rough layer's albedo (bsdf.cl's header). The default Principled
(base 0.5, IOR 1.5, Specular IOR Level 0.5) on a plane seen 17 degrees above grazing was 0.913 of Cycles at
roughness 0.9 and 0.941 at 0.5. Run on that code (dbb3cf2), this grid failed for 5 of its 6 materials (all but
the metal, which has no layer), 38 of its 180 rings more than 1% off, the worst 14.9% (level 0.25 tinted).

Tolerance: each ring may differ by SIGMAS standard deviations of the two engines' measured noise (each engine
renders twice, seeds 1 and 2; a pixel's variance is (a - b)^2 / 2) plus SYSTEMATIC of its value. SYSTEMATIC is 1%,
the issue's bound. Measured after the fix (PoCL, bpy 5.0.1): the largest ring differences per material 0.44% (IOR
2.0) to 0.73% (IOR 1.33), and 1.02% for the coat at roughness 0.5, mu 0.15-0.3 (noise 0.0014 there), where both
engines' tables of the layer albedo interpolate most. The Glossy BSDF (white, orange and blue; GGX and Multiscatter
GGX): at most 1.01% (blue at roughness 1, mu 0.15-0.3, in its dark red channel). Coat Tint (orange over a grey
base, half a blue tint over a metal): at most 0.94% (orange, the rim ring); ignored as before (white), the layers
under the orange coat keep 10x the blue that its tint (0.1) lets through at normal incidence.
"""

import math

import numpy as np
import pytest

from . import scenes

pytestmark = pytest.mark.blender

SIZE = 48
SAMPLES = 64
SIGMAS = 5.0
SYSTEMATIC = 0.01
RINGS = ((0.15, 0.3), (0.3, 0.5), (0.5, 0.7), (0.7, 0.9), (0.9, 1.0))
ROUGHNESS = (0.0, 0.05, 0.2, 0.5, 0.8, 1.0)
# (label, Principled inputs besides Roughness)
MATERIALS = (
    ("default", dict()),
    ("IOR 1.33 level 0.5", {"IOR": 1.33}),
    ("IOR 2.0 level 1.0 blue", {"IOR": 2.0, "Specular IOR Level": 1.0, "Base Color": (0.1, 0.3, 0.8, 1)}),
    ("level 0.25 tinted", {"Specular IOR Level": 0.25, "Specular Tint": (1.0, 0.6, 0.3, 1),
                           "Base Color": (0.8, 0.8, 0.8, 1)}),
    ("metallic", {"Metallic": 1.0, "Base Color": (0.9, 0.6, 0.3, 1)}),
    ("coat over default", {"Coat Weight": 1.0, "Coat Roughness": 0.5}),
    ("orange coat tint", {"Coat Weight": 1.0, "Coat Roughness": 0.2, "Coat Tint": (0.9, 0.35, 0.1, 1),
                          "Base Color": (0.8, 0.8, 0.8, 1)}),
    # Coat Roughness 0.2, not the default 0.03: a smooth coat over a smooth metal differs near the rim for a reason
    # of its own (Cycles bends a smooth lobe's normal so its mirror direction clears the mesh's facets,
    # ensure_valid_specular_reflection; CLRT does not): untinted 0.7% / 1.0% (R / B) at mu 0.15-0.3, which the
    # tint's 1 / cos_t exponent there magnifies to 10% in the strongly absorbed red
    ("half blue coat tint IOR 1.8 metallic", {"Coat Weight": 0.5, "Coat IOR": 1.8, "Coat Roughness": 0.2,
                                              "Coat Tint": (0.2, 0.5, 0.9, 1), "Metallic": 1.0,
                                              "Base Color": (0.9, 0.8, 0.6, 1)}),
)


def principled_material(inputs, roughness):
    import bpy
    mat = bpy.data.materials.new("Principled")
    mat.use_nodes = True
    node = mat.node_tree.nodes["Principled BSDF"]
    node.inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1)
    node.inputs["Roughness"].default_value = roughness
    for name, value in inputs.items():
        node.inputs[name].default_value = value
    return mat


def glossy_material(color, roughness, distribution):
    mat, nodes, links, out = scenes.blank_material("Glossy")
    node = nodes.new("ShaderNodeBsdfGlossy")
    node.distribution = distribution
    node.inputs["Color"].default_value = (*color, 1)
    node.inputs["Roughness"].default_value = roughness
    links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def furnace_sphere(make_material, roughness):
    """The furnace scene with make_material(roughness) on the sphere (made after the factory reset)."""
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    background = scene.world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (1, 1, 1, 1)
    background.inputs["Strength"].default_value = 1.0
    scene.cycles.blur_glossy = 0.0
    scene.clrt.blur_glossy = 0.0  # both engines alike (CLRT's own default is Cycles' 1: test_glass_furnace.py)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=128, ring_count=64, radius=1.0)
    obj = bpy.context.object
    obj.data.shade_smooth()
    obj.data.materials.append(make_material(roughness))
    scenes.add_camera((0, -10, 0), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    return scene


def view_cosines():
    """mu at each pixel centre of the orthographic view of the unit sphere (NaN off the sphere)."""
    c = (np.arange(SIZE) + 0.5) / SIZE * 2 - 1
    x, y = np.meshgrid(c, c)
    r2 = x * x + y * y
    return np.where(r2 < 1, np.sqrt(np.maximum(1 - r2, 0)), np.nan)


def rings(a, b, mu):
    """[(ring, mean of both seeds per channel, its standard deviation per channel)]."""
    out = []
    for lo, hi in RINGS:
        sel = (mu >= lo) & (mu < hi)
        pa, pb = a[sel].astype(np.float64), b[sel].astype(np.float64)
        var = np.sum((pa - pb) ** 2 / 2, axis=0) / (2 * sel.sum() ** 2)
        out.append(((lo, hi), (pa.mean(axis=0) + pb.mean(axis=0)) / 2, np.sqrt(var)))
    return out


def render_pair(scene, engine):
    return [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=2)["Combined"][..., :3] for seed in (1, 2)]


def check_furnace_grid(label, make_material):
    """Every roughness of ROUGHNESS: each ring of CLRT's furnace sphere against Cycles'."""
    mu = view_cosines()
    failures, worst = [], 0.0
    for roughness in ROUGHNESS:
        scene = furnace_sphere(make_material, roughness)
        clrt = rings(*render_pair(scene, 'CLRT'), mu)
        cycles = rings(*render_pair(scene, 'CYCLES'), mu)
        for (ring, c, cs), (_, y, ys) in zip(clrt, cycles):
            bound = SIGMAS * np.hypot(cs, ys) + SYSTEMATIC * np.maximum(c, y) + 1e-4
            diff = np.abs(c - y)
            worst = max(worst, float(np.max(diff / np.maximum(y, 1e-6))))
            print(f"{label} r{roughness} mu {ring}: CLRT {c.round(4)} Cycles {y.round(4)} "
                  f"ratio {(c / np.maximum(y, 1e-6)).round(4)} noise {np.hypot(cs, ys).max():.2g}")
            if np.any(diff > bound):
                failures.append((roughness, ring, c.round(4), y.round(4)))
    print(f"{label}: largest relative ring difference {worst:.4f}")
    assert not failures, failures


@pytest.mark.parametrize("label, inputs", MATERIALS, ids=[m[0] for m in MATERIALS])
def test_principled_furnace_matches_cycles_over_roughness_and_view_angle(fresh, label, inputs):
    check_furnace_grid(label, lambda roughness: principled_material(inputs, roughness))


GLOSSY = (("white GGX", (1.0, 1.0, 1.0), "GGX"), ("orange GGX", (0.9, 0.4, 0.1), "GGX"),
          ("orange Multiscatter", (0.9, 0.4, 0.1), "MULTI_GGX"), ("blue Multiscatter", (0.1, 0.3, 0.8), "MULTI_GGX"))


@pytest.mark.parametrize("label, color, distribution", GLOSSY, ids=[g[0] for g in GLOSSY])
def test_glossy_furnace_matches_cycles_over_roughness_and_view_angle(fresh, label, color, distribution):
    """The Glossy BSDF keeps its Color at every angle, as Cycles' (no Fresnel). Before 12-25 CLRT's Schlick conductor
    rose towards white at grazing angles."""
    check_furnace_grid(label, lambda roughness: glossy_material(color, roughness, distribution))
