"""Rough Principled glass (Transmission Weight 1) in a white furnace against Cycles, over roughness and IOR.

The scene of tests/blender/test_principled_furnace.py (a smooth UV sphere, orthographic camera, a uniform white
world), but light now crosses the sphere and bounces inside it, so each ring of view cosine mu shows the energy
the glass keeps over many interactions, not one directional albedo. A white Principled glass is the Glass BSDF
(Cycles and CLRT render them the same: tinted by sqrt(white) = 1).

The 0.92-0.97 of Cycles that issue #24 reported at roughness 0.5 was the comparison's own setup: the furnace scene
set Cycles' Filter Glossy to 0 and left CLRT's (scene.clrt.blur_glossy) at its default 1. Filter Glossy blurs the
lobes' shapes after the first rough bounce but keeps their energy compensation of the unblurred roughness (as
Cycles), so a blurred glass loses energy in both engines. Both engines are set alike here, at Filter Glossy 0 and 1.

Measured (PoCL, bpy 5.0.1, 16 samples x 2 seeds, 16 bounces), CLRT / Cycles per ring: roughness 0.3 0.996-1.005
at every IOR; roughness 0.5 and 0.7 0.999-1.045, CLRT brighter where light crosses the sphere at mu 0.3-0.7 and at
IOR 1.5-2.0 (0.5 / 1.5: 1.039 at mu 0.3-0.5, 4.5 standard deviations; 0.7 / 2.0: 1.045), with CLRT's rings at
0.96-1.011 of the world's radiance and Cycles' at 0.94-1.005. CLRT's single rough interface keeps 0.992-1.003 of
the light (tests/core/test_glass.py's probe, Multiscatter GGX, entering and leaving IOR 1.1-2.0, roughness 0.3-0.7),
so the difference is how much Cycles' multiscatter glass loses per crossing, not yet traced further. With Filter
Glossy 1 in both the same grid is 0.994-1.049 (the blur loses 2-25% in both engines alike). Tolerance: SIGMAS
standard deviations of both engines' noise plus SYSTEMATIC 3% of the value (the measured excess above, bounded);
the reported 0.92-0.97 (Filter Glossy 1 against 0, 11% at roughness 0.5 / IOR 1.5, mu 0.15-0.5) fails it.
"""

import numpy as np
import pytest

from . import scenes
from .test_principled_furnace import furnace_sphere, rings, view_cosines

pytestmark = pytest.mark.blender

SAMPLES = 16
BOUNCES = 16
SIGMAS = 5.0
SYSTEMATIC = 0.03
GRID = [(roughness, ior) for roughness in (0.3, 0.5, 0.7) for ior in (1.1, 1.5, 2.0)]


def principled_glass(ior):
    def make(roughness):
        import bpy
        mat = bpy.data.materials.new("Glass")
        mat.use_nodes = True
        node = mat.node_tree.nodes["Principled BSDF"]
        node.inputs["Base Color"].default_value = (1, 1, 1, 1)
        node.inputs["Transmission Weight"].default_value = 1.0
        node.inputs["Roughness"].default_value = roughness
        node.inputs["IOR"].default_value = ior
        return mat
    return make


def furnace_rings(roughness, ior, blur, engine):
    scene = furnace_sphere(principled_glass(ior), roughness)
    scene.cycles.blur_glossy = blur
    scene.clrt.blur_glossy = blur
    images = [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=BOUNCES)["Combined"][..., :3]
              for seed in (1, 2)]
    return rings(*images, view_cosines())


def check_grid(grid, blur):
    failures, ratios = [], []
    for roughness, ior in grid:
        clrt = furnace_rings(roughness, ior, blur, 'CLRT')
        cycles = furnace_rings(roughness, ior, blur, 'CYCLES')
        for (ring, c, cs), (_, y, ys) in zip(clrt, cycles):
            bound = SIGMAS * np.hypot(cs, ys) + SYSTEMATIC * np.maximum(c, y) + 1e-4
            ratio = float(c[0] / y[0])
            ratios.append(ratio)
            print(f"blur {blur} r{roughness} IOR {ior} mu {ring}: CLRT {c[0]:.4f} Cycles {y[0]:.4f} ratio {ratio:.4f} "
                  f"noise {np.hypot(cs, ys).max():.2g}")
            if np.any(np.abs(c - y) > bound):
                failures.append((roughness, ior, ring, c.round(4), y.round(4)))
    print(f"blur {blur}: CLRT / Cycles per ring {min(ratios):.4f} .. {max(ratios):.4f}")
    assert not failures, failures


def test_rough_glass_furnace_matches_cycles_without_filter_glossy(fresh):
    """Roughness {0.3, 0.5, 0.7} x IOR {1.1, 1.5, 2.0}, Filter Glossy 0 in both engines."""
    check_grid(GRID, 0.0)


def test_rough_glass_furnace_matches_cycles_with_filter_glossy(fresh):
    """The issue's roughness 0.5 over the IOR grid at both engines' default Filter Glossy 1: the blurred lobes lose
    the same energy in both (CLRT / Cycles 0.998-1.030 per ring)."""
    check_grid([(0.5, ior) for ior in (1.1, 1.5, 2.0)], 1.0)
