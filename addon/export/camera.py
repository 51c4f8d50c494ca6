"""The scene camera and render dimensions -> core Camera and image geometry (size, pixel aspect, border)."""

import numpy as np

from ..core import Camera
from ..core.camera import PANORAMA_TYPES


def frame_size(render):
    """Full frame (width, height) in pixels after the resolution percentage, as Blender computes it."""
    scale = render.resolution_percentage / 100.0
    return max(int(render.resolution_x * scale), 1), max(int(render.resolution_y * scale), 1)


def border_region(render, width, height):
    """The render border as the core's (x0, y0, x1, y1) window (top-left origin), or None for the whole frame.
    Blender's border is in [0, 1] fractions from the bottom-left corner."""
    if not render.use_border:
        return None
    x0, x1 = int(render.border_min_x * width), int(render.border_max_x * width)
    y0_up, y1_up = int(render.border_min_y * height), int(render.border_max_y * height)
    x1, y1_up = max(x1, x0 + 1), max(y1_up, y0_up + 1)
    if (x0, y0_up, x1, y1_up) == (0, 0, width, height):
        return None
    return (x0, height - y1_up, x1, height - y0_up)


def focus_distance(cam_obj, cam):
    """Distance to the focus plane along the view axis: the focus object's if set, else the focus distance."""
    dof = cam.dof
    target = dof.focus_object
    if target is None:
        return float(dof.focus_distance)
    m = np.asarray(cam_obj.matrix_world, np.float64)
    forward = -m[:3, 2] / np.linalg.norm(m[:3, 2])
    target_pos = np.asarray(target.matrix_world.translation, np.float64)
    return float(abs(np.dot(target_pos - m[:3, 3], forward)))


def export_camera(cam_obj, warn):
    """A core Camera for a camera object (a default camera when the scene has none)."""
    if cam_obj is None:
        raise ValueError("The scene has no active camera")
    if cam_obj.type != "CAMERA":
        warn(f"The active camera {cam_obj.name!r} is not a camera object; looking down its -Z with defaults")
        return Camera(matrix_world=np.asarray(cam_obj.matrix_world, np.float64))
    cam = cam_obj.data
    kind = cam.type
    panorama = {}
    if kind == "PANO":
        pano_type = cam.panorama_type
        if pano_type in PANORAMA_TYPES:
            panorama = dict(panorama_type=pano_type, fisheye_fov=float(cam.fisheye_fov),
                            fisheye_lens=float(cam.fisheye_lens), latitude_min=float(cam.latitude_min),
                            latitude_max=float(cam.latitude_max), longitude_min=float(cam.longitude_min),
                            longitude_max=float(cam.longitude_max))
        else:
            warn(f"Camera {cam.name!r}: the {pano_type} panorama is not supported yet; rendering it as perspective")
            kind = "PERSP"
    elif kind not in {"PERSP", "ORTHO"}:
        warn(f"Camera {cam.name!r}: {kind} cameras are not supported yet; rendering it as perspective")
        kind = "PERSP"
    aperture, focus = 0.0, 10.0
    if cam.dof.use_dof:
        fstop = max(float(cam.dof.aperture_fstop), 1e-5)
        # Cycles: the lens (mm) over twice the f-number, in scene units without the unit scale.
        aperture = cam.lens * 1e-3 / (2.0 * fstop) if kind == "PERSP" else 0.0
        focus = max(focus_distance(cam_obj, cam), 1e-6)
        if kind in {"ORTHO", "PANO"}:
            warn(f"Camera {cam.name!r}: depth of field of {'orthographic' if kind == 'ORTHO' else 'panoramic'} "
                 "cameras is not supported yet")
        if cam.dof.aperture_blades >= 3:
            warn(f"Camera {cam.name!r}: aperture blades are not supported yet (round aperture)")
    return Camera(kind=kind, matrix_world=np.asarray(cam_obj.matrix_world, np.float64), lens=float(cam.lens),
                  sensor_width=float(cam.sensor_width), sensor_height=float(cam.sensor_height),
                  sensor_fit=cam.sensor_fit, shift_x=float(cam.shift_x), shift_y=float(cam.shift_y),
                  ortho_scale=float(cam.ortho_scale), clip_start=float(cam.clip_start),
                  clip_end=float(cam.clip_end), aperture_radius=float(aperture), focus_distance=float(focus),
                  **panorama)
