"""The camera, described with Blender's parameters, and its reduction to the image plane the kernels use.

Conventions follow Blender: the camera looks down its local -Z with +Y up; `lens` and the sensor sizes are in
millimetres; sensor fit AUTO fits the sensor width to the larger image dimension; lens shift is measured in units
of the fitted image dimension; an orthographic camera's `ortho_scale` is the fitted dimension in world units.

A panoramic camera (kind PANO) projects as Cycles does (kernel/camera/projection.h) one of PANORAMA_TYPES, with
Blender's parameters: latitude and longitude ranges (radians) for the equirectangular, `fisheye_fov` (radians) for
both fisheyes, `fisheye_lens` (mm) and the sensor for the equisolid one; lens shift moves Cycles' [0, 1]^2
viewplane. No image plane: the record keeps the camera's unit axes and the projection's numbers.
"""

from dataclasses import dataclass, field

import numpy as np

from . import gpu_types as gt
from . import motion

SENSOR_FITS = ("AUTO", "HORIZONTAL", "VERTICAL")
CAMERA_KINDS = ("PERSP", "ORTHO", "PANO")
PANORAMA_TYPES = ("EQUIRECTANGULAR", "FISHEYE_EQUIDISTANT", "FISHEYE_EQUISOLID", "MIRRORBALL")
_PANORAMA_KIND = {"EQUIRECTANGULAR": gt.CAMERA_EQUIRECTANGULAR, "FISHEYE_EQUIDISTANT": gt.CAMERA_FISHEYE_EQUIDISTANT,
                  "FISHEYE_EQUISOLID": gt.CAMERA_FISHEYE_EQUISOLID, "MIRRORBALL": gt.CAMERA_MIRRORBALL}


def _identity():
    return np.eye(4, dtype=np.float64)


@dataclass
class Camera:
    kind: str = "PERSP"
    matrix_world: np.ndarray = field(default_factory=_identity)  # camera-to-world, 4x4
    lens: float = 50.0
    sensor_width: float = 36.0
    sensor_height: float = 24.0
    sensor_fit: str = "AUTO"
    shift_x: float = 0.0
    shift_y: float = 0.0
    ortho_scale: float = 6.0
    clip_start: float = 0.1
    clip_end: float = 1000.0
    aperture_radius: float = 0.0  # world units; 0 is a pinhole (no depth of field)
    focus_distance: float = 10.0  # world units along the view axis
    # Panoramic cameras (kind PANO), Blender's defaults
    panorama_type: str = "EQUIRECTANGULAR"
    fisheye_fov: float = np.pi  # radians
    fisheye_lens: float = 10.5  # mm
    latitude_min: float = -0.5 * np.pi
    latitude_max: float = 0.5 * np.pi
    longitude_min: float = -np.pi
    longitude_max: float = np.pi
    # Camera motion blur (core/motion.py): (2, 4, 4) camera-to-world at the shutter's start and end; None: still.
    motion: np.ndarray = None
    # The shutter curve (Motion Blur > Shutter Curve): its values at evenly spaced times of [0, 1] (None or flat:
    # open evenly); rays' times follow it (core/motion.py shutter_table)
    shutter_curve: np.ndarray = None

    def validate(self):
        if self.kind not in CAMERA_KINDS:
            raise ValueError(f"camera kind must be one of {CAMERA_KINDS}, not {self.kind!r}")
        if self.kind == "PANO" and self.panorama_type not in PANORAMA_TYPES:
            raise ValueError(f"panorama type must be one of {PANORAMA_TYPES}, not {self.panorama_type!r}")
        if self.kind == "PANO" and self.panorama_type.startswith("FISHEYE") and not self.fisheye_fov > 0:
            raise ValueError("fisheye field of view must be positive")
        if self.kind == "PANO" and self.panorama_type == "FISHEYE_EQUISOLID" and not (
                self.fisheye_lens > 0 and self.sensor_width > 0 and self.sensor_height > 0):
            raise ValueError("equisolid fisheye lens and sensor sizes must be positive")
        if self.sensor_fit not in SENSOR_FITS:
            raise ValueError(f"sensor fit must be one of {SENSOR_FITS}, not {self.sensor_fit!r}")
        m = np.asarray(self.matrix_world, dtype=np.float64)
        if m.shape != (4, 4) or not np.isfinite(m).all():
            raise ValueError("camera matrix must be a finite 4x4 matrix")
        if self.kind == "PERSP" and not (self.lens > 0 and self.sensor_width > 0 and self.sensor_height > 0):
            raise ValueError("camera lens and sensor sizes must be positive")
        if self.kind == "ORTHO" and not self.ortho_scale > 0:
            raise ValueError("orthographic scale must be positive")
        if self.motion is not None:
            mm = np.asarray(self.motion, np.float64)
            if mm.shape != (2, 4, 4) or not np.isfinite(mm).all():
                raise ValueError("camera motion must be two finite 4x4 matrices (the shutter's start and end)")
        if not (0 <= self.clip_start < self.clip_end):
            raise ValueError("camera clip start must be below clip end")
        if self.aperture_radius < 0 or (self.aperture_radius > 0 and not self.focus_distance > 0):
            raise ValueError("depth of field needs a non-negative aperture and a positive focus distance")

    def fitted_axis(self, width, height, pixel_aspect=(1.0, 1.0)):
        """'HORIZONTAL' or 'VERTICAL': which image dimension the sensor (or ortho scale) spans."""
        if self.sensor_fit != "AUTO":
            return self.sensor_fit
        w, h = width * pixel_aspect[0], height * pixel_aspect[1]
        return "HORIZONTAL" if w >= h else "VERTICAL"

    def plane_half_extents(self, width, height, pixel_aspect=(1.0, 1.0)):
        """Half width and half height of the image plane: at distance 1 (perspective) or in world units (ortho),
        and the full size of the fitted dimension (the unit of lens shift)."""
        w, h = width * pixel_aspect[0], height * pixel_aspect[1]
        axis = self.fitted_axis(width, height, pixel_aspect)
        if self.kind == "ORTHO":
            fitted = self.ortho_scale
        else:
            sensor = self.sensor_height if self.sensor_fit == "VERTICAL" else self.sensor_width
            fitted = sensor / self.lens
        if axis == "HORIZONTAL":
            half_w = 0.5 * fitted
            half_h = half_w * h / w
        else:
            half_h = 0.5 * fitted
            half_w = half_h * w / h
        return half_w, half_h, fitted

    def to_device(self, width, height, pixel_aspect=(1.0, 1.0), ray_times=False):
        """The kernels' Camera record for an image of width x height pixels; `ray_times`: rays carry a time in the
        shutter (motion blur of the camera or of objects)."""
        self.validate()
        rec = self._panorama_record(width, height, pixel_aspect) if self.kind == "PANO" else \
            self._plane_record(width, height, pixel_aspect)
        moves = self.motion is not None and motion.moves(self.motion[0], self.motion[1])
        if moves:
            frame = motion.rigid(self.matrix_world)
            inverse = np.linalg.inv(frame)
            rec["from_frame"] = inverse[:3]
            rec["motion"] = motion.motion_record(motion.rigid(self.motion[0]), motion.rigid(self.motion[1]))
        times = moves or ray_times
        rec["motion_info"][:3] = (1.0 if moves else 0.0, 1.0 if times else 0.0,
                                  1.0 if times and not motion.curve_is_flat(self.shutter_curve) else 0.0)
        return rec

    def frame_tables(self, filter_table):
        """The camera kernel's table buffer: the pixel filter's, then the shutter curve's inverse CDF where the
        curve is not flat (Camera.motion_info.z)."""
        if motion.curve_is_flat(self.shutter_curve):
            return filter_table
        return np.concatenate([filter_table, motion.shutter_table(self.shutter_curve)]).astype(np.float32)

    def _plane_record(self, width, height, pixel_aspect):
        m = np.asarray(self.matrix_world, dtype=np.float64)
        # Remove scale from the basis: Blender cameras may be scaled, which must not change the view.
        x_axis = m[:3, 0] / np.linalg.norm(m[:3, 0])
        y_axis = m[:3, 1] / np.linalg.norm(m[:3, 1])
        z_axis = m[:3, 2] / np.linalg.norm(m[:3, 2])
        half_w, half_h, fitted = self.plane_half_extents(width, height, pixel_aspect)
        rec = np.zeros((), dtype=gt.CAMERA)
        rec["position"][:3] = m[:3, 3]
        kind = gt.CAMERA_ORTHOGRAPHIC if self.kind == "ORTHO" else gt.CAMERA_PERSPECTIVE
        rec["position"][3] = gt.int_bits_as_float([kind])[0]
        rec["right"][:3] = x_axis * half_w
        rec["up"][:3] = y_axis * half_h
        rec["right"][3] = self.aperture_radius if self.kind == "PERSP" else 0.0
        rec["up"][3] = self.focus_distance
        rec["forward"][:3] = -z_axis
        rec["forward"][3] = self.clip_start
        rec["shift"][:3] = (self.shift_x * x_axis + self.shift_y * y_axis) * fitted
        rec["shift"][3] = self.clip_end
        return rec

    def sensor_fitted(self, width, height, pixel_aspect=(1.0, 1.0)):
        """The sensor's (width, height) in mm as Cycles fits it to the image for the equisolid fisheye: the fitted
        sensor size spans the fitted dimension, the other follows the image's aspect."""
        w, h = width * pixel_aspect[0], height * pixel_aspect[1]
        size = self.sensor_height if self.sensor_fit == "VERTICAL" else self.sensor_width
        if self.fitted_axis(width, height, pixel_aspect) == "HORIZONTAL":
            return size, size * h / w
        return size * w / h, size

    def _panorama_record(self, width, height, pixel_aspect):
        m = np.asarray(self.matrix_world, dtype=np.float64)
        rec = np.zeros((), dtype=gt.CAMERA)
        rec["position"][:3] = m[:3, 3]
        rec["position"][3] = gt.int_bits_as_float([_PANORAMA_KIND[self.panorama_type]])[0]
        rec["right"][:3] = m[:3, 0] / np.linalg.norm(m[:3, 0])
        rec["up"][:3] = m[:3, 1] / np.linalg.norm(m[:3, 1])
        rec["forward"][:3] = -m[:3, 2] / np.linalg.norm(m[:3, 2])
        rec["forward"][3] = self.clip_start
        rec["shift"][:3] = (0.5 + self.shift_x, 0.5 + self.shift_y, 0.0)  # Cycles: the viewplane [0, 1]^2 + shift
        rec["shift"][3] = self.clip_end
        t = self.panorama_type
        if t == "EQUIRECTANGULAR":
            # The left edge (u = 0) at longitude_min, the bottom (v = 0) at latitude_min; Blender's longitude grows
            # to the right, Cycles' phi (about the panorama frame's up, from its view axis) to the left.
            rec["panorama"] = (self.longitude_min - self.longitude_max, -self.longitude_min,
                               self.latitude_min - self.latitude_max, 0.5 * np.pi - self.latitude_min)
        elif t == "FISHEYE_EQUIDISTANT":
            rec["panorama"] = (0.5 * self.fisheye_fov, 0.0, 0.0, 0.0)
        elif t == "FISHEYE_EQUISOLID":
            sensor_w, sensor_h = self.sensor_fitted(width, height, pixel_aspect)
            rec["panorama"] = (2.0 * self.fisheye_lens, 2.0 * self.fisheye_lens * np.sin(0.25 * self.fisheye_fov),
                               sensor_w, sensor_h)
        return rec


def look_at(eye, target, up=(0.0, 0.0, 1.0)):
    """A Blender-style camera-to-world matrix at `eye` looking at `target` (local -Z towards it, +Y up)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross(up, back)
    if np.linalg.norm(right) < 1e-9:  # looking along `up`: any perpendicular will do
        right = np.cross((1.0, 0.0, 0.0) if abs(back[0]) < 0.9 else (0.0, 1.0, 0.0), back)
    right /= np.linalg.norm(right)
    true_up = np.cross(back, right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, true_up, back, eye
    return m
