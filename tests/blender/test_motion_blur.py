"""Motion blur against Cycles, rendered in the same run: a sliding cube, a rotating bar and a panning camera, each
animated linearly between keyframes at frames 1 and 3 and rendered at frame 2 with shutter 0.5 (Render Properties >
Motion Blur, position Center), so the shutter spans frames 1.75-2.25; and the sliding cube with a shutter curve
that opens over the first half. Compared with compare.py's bounds (the whole
image, its quadrants and every 8x8, 16x16 and 32x32 block per channel within 5 sigma of both engines' noise, two
seeds each, plus 1%), and against CLRT's own render without motion blur, which must fail those bounds (the test can
fail). Also: the export reads the shutter's two steps, and leaves a scene without motion blur without them."""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SAMPLES = 32
BOUNCES = 2
SIZE = (64, 48)


def _linear(obj):
    """Every keyframe of the object's action linear (keyframe_insert makes Bezier ones)."""
    from bpy_extras import anim_utils
    anim = obj.animation_data
    bag = anim_utils.action_get_channelbag_for_slot(anim.action, anim.action_slot)
    for fc in bag.fcurves:
        for k in fc.keyframe_points:
            k.interpolation = 'LINEAR'


def _cube(bpy, name, location, size, color):
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=location)
    obj = bpy.context.object
    obj.name = name
    obj.scale = size
    obj.data.materials.append(scenes.material(name, color))
    return obj


def _stage(bpy):
    scene = scenes.empty_scene(*SIZE)
    v, f = scenes.quad(12.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.6, 0.6, 0.6)))
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(30), math.radians(15), 0), energy=3.0)
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = 0.5
    scene.render.motion_blur_position = 'CENTER'  # Blender's own (shared by Cycles and EEVEE since 4.2)
    return scene


def sliding_cube(bpy):
    scene = _stage(bpy)
    cube = _cube(bpy, "Cube", (-3.2, 0, 0.5), (1, 1, 1), (0.8, 0.2, 0.1))
    cube.keyframe_insert("location", frame=1)
    cube.location = (3.2, 0, 0.5)
    cube.keyframe_insert("location", frame=3)
    _linear(cube)
    scenes.add_camera((0, -6, 3), (0, 0, 0.4), lens=35.0)
    return scene


def rotating_bar(bpy):
    scene = _stage(bpy)
    bar = _cube(bpy, "Bar", (0, 0, 0.3), (2.6, 0.5, 0.6), (0.1, 0.3, 0.8))
    bar.rotation_euler = (0, 0, 0)
    bar.keyframe_insert("rotation_euler", frame=1)
    bar.rotation_euler = (0, 0, math.radians(180))  # 45 degrees over the shutter
    bar.keyframe_insert("rotation_euler", frame=3)
    _linear(bar)
    scenes.add_camera((0, -5, 4), (0, 0, 0.3), lens=35.0)
    return scene


def panning_camera(bpy):
    scene = _stage(bpy)
    for i, (x, color) in enumerate(((-1.5, (0.8, 0.2, 0.1)), (0, (0.1, 0.7, 0.2)), (1.5, (0.1, 0.3, 0.8)))):
        _cube(bpy, f"Cube{i}", (x, 0.5 * i, 0.4), (0.8, 0.8, 0.8), color)
    cam = scenes.add_camera((0, -6, 3), (0, 0, 0.4), lens=35.0)
    base = cam.rotation_euler.copy()
    cam.rotation_euler = (base.x, base.y, base.z - math.radians(16))
    cam.location = (-0.8, -6, 3)
    cam.keyframe_insert("rotation_euler", frame=1)
    cam.keyframe_insert("location", frame=1)
    cam.rotation_euler = (base.x, base.y, base.z + math.radians(16))  # 8 degrees of pan over the shutter
    cam.location = (0.8, -6, 3)
    cam.keyframe_insert("rotation_euler", frame=3)
    cam.keyframe_insert("location", frame=3)
    _linear(cam)
    return scene


def sliding_cube_shutter_curve(bpy):
    """The sliding cube with a shutter that opens over the first half of the interval (the curve from 0 at the
    start, through 1 at the middle, to 1 at the end)."""
    scene = sliding_cube(bpy)
    curve = scene.render.motion_blur_shutter_curve
    curve.curves[0].points[0].location = (0.0, 0.0)
    curve.update()
    return scene


CASES = [(sliding_cube, "Sliding cube with motion blur"),
         (sliding_cube_shutter_curve, "Sliding cube with a shutter curve"), (rotating_bar, "Rotating bar with motion blur"),
         (panning_camera, "Panning camera with motion blur")]


@pytest.mark.parametrize("build, label", CASES, ids=[c[1] for c in CASES])
def test_motion_blur_matches_cycles(fresh, build, label):
    """Each scene at frame 2 against Cycles' within compare.py's bounds; CLRT without motion blur fails them."""
    import bpy
    scene = build(bpy)
    scene.frame_set(2)
    clrt = [scenes.render(scene, 'CLRT', SAMPLES, seed=seed, bounces=BOUNCES) for seed in (1, 2)]
    cycles = [scenes.render(scene, 'CYCLES', SAMPLES, seed=seed, bounces=BOUNCES) for seed in (1, 2)]
    compare.compare(*clrt, *cycles, label)
    if build is sliding_cube_shutter_curve:  # an even shutter fails as well: the curve is applied
        curve = scene.render.motion_blur_shutter_curve
        curve.curves[0].points[0].location = (0.0, 1.0)
        curve.update()
        even = [scenes.render(scene, 'CLRT', SAMPLES, seed=seed, bounces=BOUNCES) for seed in (1, 2)]
        failures, report = compare.check(*(x["Combined"] for x in even), *(y["Combined"] for y in cycles))
        assert failures, "the render with an even shutter passed as well: the comparison cannot see the curve"
        print(f"{label}, with an even shutter: worst 8x8 block at {report['worst_8']:.3g}x its bound")
    scene.render.use_motion_blur = False
    sharp = [scenes.render(scene, 'CLRT', SAMPLES, seed=seed, bounces=BOUNCES) for seed in (1, 2)]
    failures, report = compare.check(*(x["Combined"] for x in sharp), *(y["Combined"] for y in cycles))
    assert failures, "the render without motion blur passed as well: the comparison cannot see the blur"
    print(f"{label}, without motion blur: worst 8x8 block at {report['worst_8']:.3g}x its bound, "
          f"{len(failures)} failures, the first: {failures[0]}")


def test_export_reads_the_shutter_steps(fresh):
    """The export's instance matrices at the shutter's start and end (frames 1.75 and 2.25 of the sliding cube:
    x = -0.8 and +0.8), the camera's (still), Position Start and End (frames 2-2.5 and 1.5-2), and nothing with motion
    blur off; a deforming mesh warns (only with motion blur on)."""
    import bpy
    from addon.engine import CLRTRenderEngine
    scene = sliding_cube(bpy)
    scene.frame_set(2)
    scenes.render(scene, 'CLRT', 1)
    arrays, stats = CLRTRenderEngine.last_export
    motion = arrays.instance_motion
    assert motion is not None
    moving = [i for i in range(motion.shape[0]) if not np.array_equal(motion[i, 0], motion[i, 1])]
    assert len(moving) == 1
    np.testing.assert_allclose(motion[moving[0], :, 0, 3], (-0.8, 0.8), atol=1e-5)
    np.testing.assert_allclose(arrays.camera.motion[0], arrays.camera.motion[1])
    assert scene.frame_current == 2 and scene.frame_subframe == 0.0
    scene.render.motion_blur_position = 'START'  # the shutter opens at the frame: 2 .. 2.5
    scenes.render(scene, 'CLRT', 1)
    arrays, _ = CLRTRenderEngine.last_export
    np.testing.assert_allclose(arrays.instance_motion[moving[0], :, 0, 3], (0.0, 1.6), atol=1e-5)
    scene.render.motion_blur_position = 'END'  # closes at it: 1.5 .. 2
    scenes.render(scene, 'CLRT', 1)
    arrays, _ = CLRTRenderEngine.last_export
    np.testing.assert_allclose(arrays.instance_motion[moving[0], :, 0, 3], (-1.6, 0.0), atol=1e-5)
    assert not any("deformation" in w for w in stats.warnings)
    bpy.data.objects["Cube"].modifiers.new("Wave", 'WAVE')  # a deforming mesh: one warning names it
    scenes.render(scene, 'CLRT', 1)
    _, stats = CLRTRenderEngine.last_export
    assert [w for w in stats.warnings if "deformation" in w and "'Cube'" in w]
    scene.render.use_motion_blur = False
    scenes.render(scene, 'CLRT', 1)
    arrays, stats = CLRTRenderEngine.last_export
    assert arrays.instance_motion is None and arrays.camera.motion is None
    assert not any("deformation" in w for w in stats.warnings)
