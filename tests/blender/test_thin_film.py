"""Thin Film (issue #24) against Cycles: the Principled BSDF's Thin Film Thickness / IOR over its specular layer and
over a metal, in the white furnace of test_principled_furnace (a sphere in a uniform white world seen by an
orthographic camera; rings of view angle mu, each ring's mean against Cycles' render in the same run).

Both materials are grey (base 0.5 under the default IOR 1.5 layer; a metal of 0.8), so every colour in the
renders is the film's: the test also asserts that the rings' channels part (the colour shift), by at least 0.02
somewhere for each film.

Tolerance: as test_principled_furnace, SIGMAS standard deviations of the two engines' noise plus SYSTEMATIC (1%)
of the value. Measured (PoCL, bpy 5.0.1, 250 / 500 / 800 nm at roughness 0.2 and 0.5): the largest relative ring
difference 0.23% for the dielectric (film IOR 1.33), 0.13% with film IOR 1.8, 0.10% for the metal; Cycles' rings
part by 0.035-0.13 between channels (no film: 0).
"""

import numpy as np
import pytest

from . import scenes
from .test_principled_furnace import SAMPLES, furnace_sphere, principled_material, rings, view_cosines

pytestmark = pytest.mark.blender

SIGMAS = 5.0
SYSTEMATIC = 0.01
THICKNESSES = (250.0, 500.0, 800.0)
ROUGHNESS = (0.2, 0.5)
MATERIALS = (
    ("dielectric", {"Base Color": (0.5, 0.5, 0.5, 1)}),
    ("metallic", {"Metallic": 1.0, "Base Color": (0.8, 0.8, 0.8, 1)}),
    ("dielectric film IOR 1.8", {"Base Color": (0.5, 0.5, 0.5, 1), "Thin Film IOR": 1.8}),
)
# Not here: a Principled glass (Transmission 1, grey base 0.5) in this furnace at 12 bounces already differs from
# Cycles without a film (CLRT 0.924-0.973 of Cycles over the rings at roughness 0.5), so its rings cannot hold the
# film to 1%; the film's own effect there (each engine's filmed render over its unfilmed one) agreed within 1.1%
# at 250 nm, roughness 0.5.
BOUNCES = {}


def render_pair(scene, engine, bounces):
    return [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=bounces)["Combined"][..., :3] for seed in (1, 2)]


@pytest.mark.parametrize("label, inputs", MATERIALS, ids=[m[0] for m in MATERIALS])
def test_thin_film_furnace_matches_cycles(fresh, label, inputs):
    mu = view_cosines()
    failures, worst = [], 0.0
    for thickness in THICKNESSES:
        spread = 0.0
        for roughness in ROUGHNESS:
            scene = furnace_sphere(
                lambda r: principled_material({**inputs, "Thin Film Thickness": thickness}, r), roughness)
            bounces = BOUNCES.get(label, 2)
            clrt = rings(*render_pair(scene, 'CLRT', bounces), mu)
            cycles = rings(*render_pair(scene, 'CYCLES', bounces), mu)
            for (ring, c, cs), (_, y, ys) in zip(clrt, cycles):
                bound = SIGMAS * np.hypot(cs, ys) + SYSTEMATIC * np.maximum(c, y) + 1e-4
                diff = np.abs(c - y)
                worst = max(worst, float(np.max(diff / np.maximum(y, 1e-6))))
                spread = max(spread, float(np.ptp(y)))
                print(f"{label} {thickness:g} nm r{roughness} mu {ring}: CLRT {c.round(4)} Cycles {y.round(4)} "
                      f"ratio {(c / np.maximum(y, 1e-6)).round(4)} noise {np.hypot(cs, ys).max():.2g}")
                if np.any(diff > bound):
                    failures.append((thickness, roughness, ring, c.round(4), y.round(4)))
        print(f"{label} {thickness:g} nm: Cycles' largest channel spread {spread:.4f}")
        assert spread > 0.02, f"{thickness} nm: no colour shift in Cycles' render"
    print(f"{label}: largest relative ring difference {worst:.4f}")
    assert not failures, failures


def test_export_reads_thin_film_on_principled_and_glass(fresh, bpy_clrt):
    """Thin Film Thickness / IOR reach the closure for the Principled and Glass BSDFs, without the old warning;
    a shader program may compute them (a Math node into the thickness)."""
    from addon.export import materials
    from .test_materials import empty_material, shader_node
    warnings = []
    table = materials.MaterialTable(warnings.append)

    def one(kind, name, **inputs):
        mat, nodes, links, out = empty_material(name)
        node = shader_node(nodes, kind, **inputs)
        links.new(node.outputs[0], out.inputs["Surface"])
        index = table.index(mat)
        (closure,) = table.closures()[index]
        return closure, mat, node

    for kind in ("ShaderNodeBsdfPrincipled", "ShaderNodeBsdfGlass"):
        closure, _, _ = one(kind, kind, **{"Thin Film Thickness": 420.0, "Thin Film IOR": 1.6})
        assert (closure.thin_film_thickness, closure.thin_film_ior) == pytest.approx((420.0, 1.6))
    mat, nodes, links, out = empty_material("programmed")
    node = shader_node(nodes, "ShaderNodeBsdfPrincipled")
    math = nodes.new("ShaderNodeMath")
    math.operation = 'MULTIPLY'
    math.inputs[0].default_value, math.inputs[1].default_value = 100.0, 3.0
    links.new(math.outputs[0], node.inputs["Thin Film Thickness"])
    links.new(node.outputs[0], out.inputs["Surface"])
    table.index(mat)
    assert table.program_bytes(), "the thickness compiles into a shader program"
    assert warnings == [], warnings
