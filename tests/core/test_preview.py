"""core/preview.py without Blender: a thumbnail's settings and Blender's preview floor taken out of camera rays.
(The previews themselves, through Blender's preview system, are tests/cli/test_preview.py's.)"""

import dataclasses

import numpy as np

from addon.core import RenderSettings, gpu_types as gt, preview
from addon.core.procedural import cornell_box
from addon.core.scene import instance_table


def _scene(names):
    instances = instance_table(np.zeros(len(names), np.int32), np.repeat(np.eye(4)[None], len(names), axis=0))
    return dataclasses.replace(cornell_box(), instances=instances, object_names=list(names))


def test_the_floor_of_a_thumbnail_is_hidden_from_camera_rays_only():
    scene = _scene(["preview_sphere", "Floor", "Floor.001"])
    hidden = preview.hide_icon_floor(scene)
    bits = hidden.instances["visibility"]
    assert bits[1] == gt.INSTANCE_VISIBLE_ALL & ~gt.INSTANCE_VISIBLE_CAMERA  # still in reflections and shadows
    assert bits[0] == bits[2] == gt.INSTANCE_VISIBLE_ALL  # only the preview file's own "Floor"
    assert scene.instances["visibility"][1] == gt.INSTANCE_VISIBLE_ALL  # the exported scene is left as it was
    plain = _scene(["preview_sphere"])
    assert preview.hide_icon_floor(plain) is plain


def test_a_preview_takes_its_fixed_samples_whatever_the_scene_asks():
    scene_settings = RenderSettings(width=128, height=128, samples=4096, use_adaptive_sampling=True,
                                    time_limit=30.0, region=(0, 0, 64, 64), passes=("Normal",), max_bounces=3)
    s = preview.preview_settings(scene_settings)
    assert (s.samples, s.use_adaptive_sampling, s.time_limit, s.region, s.passes) == \
        (preview.PREVIEW_SAMPLES, False, 0.0, None, ())
    assert s.max_bounces == 3 and (s.width, s.height) == (128, 128)  # the rest is the scene's
