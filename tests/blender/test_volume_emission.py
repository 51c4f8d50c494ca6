"""Volume emission against Cycles (issue 25): a volume-only cube (Material Output Volume, Surface unlinked) that
emits, over a grey floor in a black world with no lights, so everything in the image is the volume's emission:
seen directly through the medium (its integral, emission (1 - exp(-sigma_t d)) / sigma_t) and found by the
floor's bounce rays. A small grid of the emission inputs: the Principled Volume's Emission Strength / Color with
and without an absorbing and scattering Density, its Blackbody Intensity / Tint / Temperature (Cycles'
Stefan-Boltzmann scaling and blackbody colour) at two temperatures, and the Emission shader added to a Volume
Absorption in the Volume socket. Each is rendered by both engines with two seeds and compared by compare.py
(image, quadrants, 32/16/8-pixel blocks within 5 sigma of both engines' noise plus 1%; CLRT's noise against its
measured ratio to Cycles').

Measured (PoCL, bpy 5.0.1, 32x32, 64 samples, seeds 1 and 2; image mean CLRT / Cycles - 1 per channel, its
1-sigma noise, CLRT's noise over Cycles'): emission strength -0.24% (0.21%, 0.93x), in an absorbing and
scattering density -0.1% (0.3%, 0.99x), blackbody 2500 K -0.22% (0.28%, 0.90x), blackbody 4000 K at intensity 0.5
tinted -0.28% .. -0.19% (0.21%, 0.93x), Emission + Volume Absorption -0.24% (0.19%, 0.89x); the worst 8x8 block
at 0.59 of its bound. Not compared: blackbody below about 2000 K, where Cycles' fit of the blackbody colour
turns slightly negative in blue (1800 K: -0.0004 of the image where CLRT's Planck integral gives +0)."""

import pytest

from . import compare, scenes
from .test_volumes import SIZE, floor, render_volume

pytestmark = pytest.mark.blender

SAMPLES = 64


def principled(nodes, density=0.0, color=(0.5, 0.5, 0.5), strength=0.0, emission_color=(1, 1, 1),
               blackbody=0.0, tint=(1, 1, 1), temperature=1000.0):
    node = nodes.new("ShaderNodeVolumePrincipled")
    node.inputs["Color"].default_value = (*color, 1)
    node.inputs["Density"].default_value = density
    node.inputs["Emission Strength"].default_value = strength
    node.inputs["Emission Color"].default_value = (*emission_color, 1)
    node.inputs["Blackbody Intensity"].default_value = blackbody
    node.inputs["Blackbody Tint"].default_value = (*tint, 1)
    node.inputs["Temperature"].default_value = temperature
    return node


def emission_plus_absorption(nodes, links):
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = (0.3, 0.6, 1.0, 1)
    emission.inputs["Strength"].default_value = 1.5
    absorption = nodes.new("ShaderNodeVolumeAbsorption")
    absorption.inputs["Color"].default_value = (0.6, 0.4, 0.2, 1)
    absorption.inputs["Density"].default_value = 1.2
    add = nodes.new("ShaderNodeAddShader")
    links.new(emission.outputs[0], add.inputs[0])
    links.new(absorption.outputs[0], add.inputs[1])
    return add


def emitting_cube_scene(volume):
    scene = scenes.empty_scene(SIZE, SIZE)
    floor(scene)
    mat, nodes, links, out = scenes.blank_material("Emitting volume")
    links.new(volume(nodes, links).outputs[0], out.inputs["Volume"])
    h = 0.7
    verts = [(x, y, z) for z in (0.1, 0.1 + 2 * h) for y in (-h, h) for x in (-h, h)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    scenes.mesh_object("Cube", verts, faces, mat)
    scenes.add_camera((0, -5.0, 2.5), (0, 0, 0.6), lens=35.0)
    return scene


CASES = {
    "emission strength": lambda n, l: principled(n, strength=1.2, emission_color=(1.0, 0.5, 0.2)),
    "emission in absorbing scattering density": lambda n, l: principled(
        n, density=1.5, color=(0.8, 0.5, 0.3), strength=2.0, emission_color=(0.4, 0.8, 1.0)),
    "blackbody 2500 K": lambda n, l: principled(n, density=0.5, blackbody=1.0, temperature=2500.0),
    "blackbody 4000 K tinted half": lambda n, l: principled(n, blackbody=0.5, tint=(1.0, 0.7, 0.4),
                                                            temperature=4000.0),
    "emission shader plus absorption": emission_plus_absorption,
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_volume_emission_matches_cycles(fresh, case):
    scene = emitting_cube_scene(CASES[case])
    renders = [render_volume(scene, e, seed, 0) for e in ("CLRT", "CYCLES") for seed in (1, 2)]
    compare.compare(*renders, f"volume emission {case}")
