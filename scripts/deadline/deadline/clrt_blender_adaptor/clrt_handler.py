"""The Blender side of the CLRT engine for the stock BlenderClient: the stock handler's actions (open the scene,
pick scene, view layer, camera, output; render a frame and say so) with CLRT as the engine and the job's GPU
setting as CLRT_DEVICE."""

import logging
import os

import bpy
from deadline.blender_adaptor.BlenderClient.render_handlers import DefaultBlenderHandler

from .engines import BLENDER_ENGINE, clrt_device_spec

NOT_INSTALLED = ("The CLRT render engine is not installed in this Blender ({blender}): install the CLRT extension "
                 "in the workers' Blender (README: Install; docs/farm.md)")

_logger = logging.getLogger(__name__)


class ClrtHandler(DefaultBlenderHandler):
    RENDER_ENGINE_NAME = BLENDER_ENGINE

    def set_gpu_device(self, data: dict) -> None:
        spec = clrt_device_spec(data.get("gpu_device"))
        if spec is not None:
            os.environ["CLRT_DEVICE"] = spec  # read by CLRT at every render (addon/settings.py device_spec)
        print(f"BlenderClient: CLRT devices: {os.environ.get('CLRT_DEVICE') or 'default'}", flush=True)

    def set_render_scene(self, data: dict) -> None:
        try:
            super().set_render_scene(data)  # ends with scene.render.engine = 'CLRT'
        except TypeError as exc:  # Blender's: enum "CLRT" not found in ('BLENDER_EEVEE_NEXT', ...)
            if f'"{BLENDER_ENGINE}" not found' not in str(exc):
                raise
            raise RuntimeError(NOT_INSTALLED.format(blender=bpy.app.version_string)) from exc
