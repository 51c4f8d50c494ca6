"""The Blender side of the CLRT engine for the stock BlenderClient: the stock handler's actions (open the scene,
pick scene, view layer, camera, output; render a frame and say so) with CLRT as the engine and the job's GPU
setting as CLRT_DEVICE."""

import logging
import os

from deadline.blender_adaptor.BlenderClient.render_handlers import DefaultBlenderHandler

from .engines import BLENDER_ENGINE, clrt_device_spec

_logger = logging.getLogger(__name__)


class ClrtHandler(DefaultBlenderHandler):
    RENDER_ENGINE_NAME = BLENDER_ENGINE

    def set_gpu_device(self, data: dict) -> None:
        spec = clrt_device_spec(data.get("gpu_device"))
        if spec is not None:
            os.environ["CLRT_DEVICE"] = spec  # read by CLRT at every render (addon/settings.py device_spec)
        print(f"BlenderClient: CLRT devices: {os.environ.get('CLRT_DEVICE') or 'default'}", flush=True)
