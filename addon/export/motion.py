"""Motion blur's two transform steps from Blender: the camera's and every instance's matrix at the shutter's start
and end (core/motion.py interpolates them on the device), read by evaluating the render's depsgraph at those
times through RenderEngine.frame_set, as Cycles' sync does (blender/sync.cpp sync_motion), and the frame put back.

Cycles' settings, Blender's own since 4.2 (Cycles and EEVEE share them): Render Properties > Motion Blur
(scene.render.use_motion_blur, motion_blur_shutter in frames, motion_blur_position): CENTER takes [frame - shutter / 2, frame + shutter / 2], START [frame, frame + shutter], END
[frame - shutter, frame]. Only transforms move: a mesh that deforms keeps its shape at the frame (deformation motion
is not done; warn_deforming names such objects once); the shutter curve (Motion Blur > Shutter Curve) weighs the rays' times as Cycles' does (read at 256
evenly spaced times, as Cycles' curvemapping_to_array); lights and emissive triangles' light samples stay where
they are at the frame.
"""

from dataclasses import dataclass, field

import numpy as np

from ..core.motion import shutter_interval
from . import meshes


@dataclass
class ShutterMotion:
    """The transforms at the shutter's start and end: `camera` (2, 4, 4) or None, `instances` instance key ->
    (2, 4, 4) (instance_key)."""
    camera: np.ndarray = None
    instances: dict = field(default_factory=dict)
    shutter_curve: np.ndarray = None  # the shutter curve's values on [0, 1] where it is not flat

    def instance(self, key, matrix):
        """An instance's two matrices; one not seen at both steps keeps its frame matrix (it does not move)."""
        steps = self.instances.get(key)
        return np.stack([matrix, matrix]) if steps is None else steps


def instance_key(inst):
    """What names one depsgraph instance across evaluations at other times: its object (the original's name), and,
    for an instance an instancer made, its persistent id."""
    obj = inst.object
    original = getattr(obj, "original", None) or obj
    pid = tuple(inst.persistent_id) if inst.is_instance else ()
    parent = inst.parent.original.name if inst.is_instance and inst.parent is not None else ""
    return original.name, parent, pid


def _matrices(depsgraph, camera_object):
    cam = None
    if camera_object is not None:
        cam = np.asarray(camera_object.evaluated_get(depsgraph).matrix_world, np.float64)
    out = {}
    for inst in depsgraph.object_instances:
        if inst.object.type not in meshes.GEOMETRY_TYPES:
            continue
        out[instance_key(inst)] = meshes.matrix_to_numpy(inst.matrix_world)
    return cam, out


CURVE_POINTS = 256  # Cycles' RAMP_TABLE_SIZE


def shutter_curve(render, warn):
    """The shutter curve's values at CURVE_POINTS evenly spaced times of [0, 1], None where it is flat or
    cannot be read."""
    curve = getattr(render, "motion_blur_shutter_curve", None)
    if curve is None:
        return None
    try:
        curve.initialize()
        values = np.array([curve.evaluate(curve.curves[0], i / (CURVE_POINTS - 1)) for i in range(CURVE_POINTS)],
                          np.float64)
    except (AttributeError, TypeError, IndexError, RuntimeError) as exc:
        warn(f"Motion Blur: the shutter curve could not be read ({exc}); the shutter is open evenly")
        return None
    return None if np.all(values == values[0]) else values


def warn_deforming(depsgraph, warn):
    """One warning naming the objects whose mesh deforms (Blender's is_deform_modified, as Cycles asks it before it
    takes deformation motion): their shape stays the frame's."""
    names = []
    for obj in depsgraph.objects:
        if obj.type not in meshes.GEOMETRY_TYPES:
            continue
        original = getattr(obj, "original", None) or obj
        try:
            if original.is_deform_modified(depsgraph.scene, 'RENDER'):
                names.append(original.name)
        except (AttributeError, TypeError, RuntimeError):
            continue
    if names:
        listed = ", ".join(repr(n) for n in sorted(names)[:5]) + (" ..." if len(names) > 5 else "")
        warn(f"Motion Blur: deformation motion is not done; {len(names)} object(s) keep the frame's shape: {listed}")


def sample_shutter(engine, depsgraph, camera_object, warn):
    """ShutterMotion of a final render with motion blur on (None when off): the depsgraph evaluated at the
    shutter's start and end through engine.frame_set, then put back at the frame."""
    scene = depsgraph.scene
    render = scene.render
    if not render.use_motion_blur or render.motion_blur_shutter <= 0:
        return None
    position = getattr(render, "motion_blur_position", "CENTER")
    frame, subframe = scene.frame_current, scene.frame_subframe
    times = shutter_interval(frame + subframe, float(render.motion_blur_shutter), position)
    steps = []
    try:
        for t in times:
            whole = int(np.floor(t))
            engine.frame_set(whole, float(t - whole))
            steps.append(_matrices(depsgraph, camera_object))
    finally:
        engine.frame_set(frame, subframe)
    motion = ShutterMotion(shutter_curve=shutter_curve(render, warn))
    warn_deforming(depsgraph, warn)
    if camera_object is not None:
        motion.camera = np.stack([steps[0][0], steps[1][0]])
    for key, m0 in steps[0][1].items():
        m1 = steps[1][1].get(key)
        if m1 is not None:
            motion.instances[key] = np.stack([m0, m1])
    return motion
