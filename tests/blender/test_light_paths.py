"""Light Paths settings (per-kind bounce limits, direct/indirect clamping) against Cycles, set the same way in
both engines on the same scene."""

import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender


@pytest.mark.parametrize("setting, value, label", [
    # Total 6 but Diffuse 1 in a closed diffuse box: both engines stop diffuse paths at the same vertex (the box
    # is noticeably darker than with 6 diffuse bounces, so a miscount shows as a mean difference).
    ("diffuse_bounces", 1, "diffuse bounces 1 of 6"),
    # Clamp Indirect 0.05 (far below the box's indirect light per sample) darkens the indirect light in both
    # engines alike: the limit applies to each contribution's component sum, after the first bounce.
    ("sample_clamp_indirect", 0.05, "clamp indirect 0.05"),
])
def test_light_path_setting_matches_cycles(fresh, setting, value, label):
    """One Light Paths setting, set by the same name on Cycles' and CLRT's settings, on the same box scene."""
    scene = scenes.box_with_area_light(40, 40)
    renders = []
    for engine in ("CLRT", "CYCLES"):
        for seed in (1, 2):
            scenes.configure(scene, engine, 128, seed, bounces=6)
            setattr(scene.clrt if engine == "CLRT" else scene.cycles, setting, value)
            renders.append(scenes.render_configured(scene))
    # Clamping is a biased estimator whose expectation depends on the contributions it clamps, and so on Russian
    # roulette's odds (a survivor's throughput is divided by them): with Cycles' roulette (kernels/shade.cl) clamp
    # indirect agrees within 0.06% on the image mean (1% off, and a 2.5% block allowance, before).
    compare.compare(*renders, label)


def test_small_emissive_quad_lights_a_room_like_cycles(fresh):
    """The closed box lit only by a small emissive mesh quad under the ceiling (no lamp): the quad is found by
    light sampling (emissive triangles are lights, picked by power) and by bounces, weighed by MIS, in both
    engines; 4 bounces of indirect light fill the room."""
    # The panel hangs 3 cm under the ceiling: the ceiling around it is lit by its back face from very close, which
    # light sampling missed before shadow rays measured their length from the moved origin (5% darker here).
    import bpy
    scene = scenes.box_with_area_light(40, 40)
    for obj in [o for o in bpy.data.objects if o.type == 'LIGHT']:
        bpy.data.objects.remove(obj)
    v, f = scenes.quad(0.3, z=1.97)
    f = [tuple(reversed(face)) for face in f]  # facing down, into the room
    scenes.mesh_object("Panel", v, f, scenes.material("Panel", (1.0, 1.0, 1.0), emission=60.0, kind="EMISSION"))
    # 512 samples: at 128 a x1.05 quadrant was caught in only two of the four (block noise 4%)
    renders = [scenes.render(scene, e, 512, seed, bounces=4) for e in ("CLRT", "CYCLES") for seed in (1, 2)]
    compare.compare(*renders, "small emissive quad lighting a room")
