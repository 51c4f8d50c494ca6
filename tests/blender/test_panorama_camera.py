"""Panoramic cameras against Cycles, rendered in the same run: Cycles is the truth.

A closed room with six distinct walls (white floor, grey ceiling, red, green, blue and yellow sides) lit by an area
light under the ceiling, seen by a panoramic camera standing off the centre and turned off the room's axes, so a
projection that put any direction on the wrong pixel (a mirrored longitude, a fisheye's axes swapped, a wrong
field of view, sensor fit or lens) moves a wall's colour into other blocks. Each image is compared with
compare.py's bounds: the whole image, its quadrants and every 8x8, 16x16 and 32x32 block per colour channel within
5 sigma of both engines' noise (two seeds each) plus 1%, and CLRT's noise ratio to Cycles' guarded. Outside the
fisheye circle and the mirror ball Cycles traces nothing: both engines must be black there with the same alpha.
"""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SAMPLES = 32
BOUNCES = 3
WALLS = (("Floor", (0.75, 0.75, 0.75)), ("Ceiling", (0.45, 0.45, 0.45)), ("Red", (0.7, 0.08, 0.06)),
         ("Green", (0.12, 0.55, 0.1)), ("Blue", (0.1, 0.15, 0.7)), ("Yellow", (0.75, 0.65, 0.08)))

CASES = [
    ("EQUIRECTANGULAR", (64, 32), {}, "Equirectangular camera in a room"),
    ("EQUIRECTANGULAR", (64, 32), dict(latitude_min=-0.7, latitude_max=1.1, longitude_min=-2.3, longitude_max=1.2),
     "Equirectangular ranges camera in a room"),
    ("FISHEYE_EQUIDISTANT", (48, 48), dict(fisheye_fov=math.radians(200.0)), "Equidistant fisheye in a room"),
    ("FISHEYE_EQUISOLID", (48, 48), dict(fisheye_fov=math.radians(180.0), fisheye_lens=10.5, sensor_width=36.0),
     "Equisolid fisheye in a room"),
    ("MIRRORBALL", (48, 48), {}, "Mirror ball camera in a room"),
]


def room(width, height, panorama_type, props):
    """The room, 4 x 3 x 2.5, and its panoramic camera."""
    scene = scenes.empty_scene(width, height)
    v = [(-2, -1.5, 0), (2, -1.5, 0), (2, 1.5, 0), (-2, 1.5, 0),
         (-2, -1.5, 2.5), (2, -1.5, 2.5), (2, 1.5, 2.5), (-2, 1.5, 2.5)]
    # floor, ceiling, -x, +x, +y, -y
    faces = [(0, 1, 2, 3), (4, 7, 6, 5), (0, 3, 7, 4), (1, 5, 6, 2), (3, 2, 6, 7), (0, 4, 5, 1)]
    box = scenes.mesh_object("Room", v, faces)
    for name, colour in WALLS:
        box.data.materials.append(scenes.material(name, colour))
    box.data.polygons.foreach_set("material_index", list(range(6)))
    scenes.add_light('AREA', (0.4, 0.3, 2.45), energy=120.0, size=0.8)
    cam = scenes.add_camera((0.3, -0.4, 1.1), (1.5, 0.8, 1.5))
    cam.data.type = 'PANO'
    cam.data.panorama_type = panorama_type
    for key, value in props.items():
        setattr(cam.data, key, value)
    return scene


def no_ray_pixels(panorama_type, width, height, props):
    """Pixels whose whole pixel-filter footprint lies outside the fisheye circle or the mirror ball: Blender's
    Blackman-Harris of width 1.5 reaches 1.5 px each way (Cycles doubles that filter's width; measured: lit pixels
    up to 1.35 px outside the circle in Cycles, 1.52 in CLRT), 2.12 px along a diagonal; 2.2 px kept clear."""
    px, py = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    u, v = px / width, 1 - py / height
    margin = 2.2 / min(width, height)
    if panorama_type in ("FISHEYE_EQUIDISTANT", "MIRRORBALL"):
        return np.hypot(2 * u - 1, 2 * v - 1) > 1 + 2 * margin
    if panorama_type == "FISHEYE_EQUISOLID":  # a square image: the sensor width both ways
        s = props["sensor_width"]
        r = np.hypot((u - 0.5) * s, (v - 0.5) * s)
        return r > 2 * props["fisheye_lens"] * math.sin(props["fisheye_fov"] / 4) + margin * s
    return np.zeros(u.shape, bool)


@pytest.mark.parametrize("panorama_type, size, props, label", CASES, ids=[c[3] for c in CASES])
def test_panoramic_camera_matches_cycles(fresh, panorama_type, size, props, label):
    """The panorama of the room against Cycles' within compare.py's bounds; outside the fisheye circle or the
    mirror ball both black with Cycles' alpha (1: the film is opaque). Measured (PoCL, bpy 5.0.1, 32 samples,
    seeds 1 and 2): image means within 0.26% per channel (equirectangular), 0.14% (its ranges), 0.07%
    (equidistant), 0.12% (equisolid), 0.08% (mirror ball); the worst region at 0.47 of its bound; noise ratio
    0.97-1.03. Checked by injection: the equirectangular's longitude mirrored and the fisheyes' image axes swapped
    fail at 25x and 36x the bound."""
    scene = room(*size, panorama_type, props)
    clrt = [scenes.render(scene, 'CLRT', SAMPLES, seed=seed, bounces=BOUNCES) for seed in (1, 2)]
    cycles = [scenes.render(scene, 'CYCLES', SAMPLES, seed=seed, bounces=BOUNCES) for seed in (1, 2)]
    outside = no_ray_pixels(panorama_type, *size, props)
    if panorama_type != "EQUIRECTANGULAR":
        assert outside.sum() > 100
        for c, y in zip(clrt, cycles):
            assert np.all(y["Combined"][outside][:, :3] == 0), "Cycles traced rays outside the circle"
            assert np.all(c["Combined"][outside][:, :3] == 0)
            np.testing.assert_array_equal(c["Combined"][outside][:, 3], y["Combined"][outside][:, 3])
    compare.compare(*clrt, *cycles, label)


def test_export_reads_panorama_settings_and_refuses_the_others_with_a_warning(fresh):
    """Blender 4.x / 5.0 keep the panorama settings on the Camera itself: the export reads them; the cubemap face,
    lens polynomial and central cylindrical projections warn and render as perspective."""
    from addon.export.camera import export_camera
    obj = scenes.add_camera((0, 0, 1), (0, 1, 1))
    cam = obj.data
    cam.type = 'PANO'
    cam.panorama_type = 'FISHEYE_EQUISOLID'
    cam.fisheye_fov, cam.fisheye_lens = 2.5, 8.0
    cam.latitude_min, cam.longitude_max = -0.4, 1.3
    warnings = []
    core = export_camera(obj, warnings.append)
    assert not warnings and core.kind == "PANO" and core.panorama_type == "FISHEYE_EQUISOLID"
    assert math.isclose(core.fisheye_fov, 2.5, rel_tol=1e-6) and math.isclose(core.fisheye_lens, 8.0, rel_tol=1e-6)
    assert math.isclose(core.latitude_min, -0.4, rel_tol=1e-6)
    assert math.isclose(core.longitude_max, 1.3, rel_tol=1e-6)
    for refused in ('EQUIANGULAR_CUBEMAP_FACE', 'FISHEYE_LENS_POLYNOMIAL', 'CENTRAL_CYLINDRICAL'):
        cam.panorama_type = refused
        warnings.clear()
        core = export_camera(obj, warnings.append)
        assert core.kind == "PERSP" and len(warnings) == 1 and refused in warnings[0], warnings
