"""Run by Blender (`blender --background --python blender_client.py`): the stock BlenderClient, with the CLRT render
handler among the engines it knows. The stock client then talks to the adaptor as it always does."""

import os
import sys

# The adaptor's packages go after Blender's own (appended): Blender's numpy and the add-on's wheels stay first.
for folder in os.environ.get("CLRT_DEADLINE_PYTHONPATH", "").split(os.pathsep):
    if folder and folder not in sys.path:
        sys.path.append(folder)

from deadline.blender_adaptor.BlenderClient import blender_client, render_handlers  # noqa: E402

from deadline.clrt_blender_adaptor.clrt_handler import ClrtHandler  # noqa: E402
from deadline.clrt_blender_adaptor.engines import ENGINE  # noqa: E402

_stock_handler = render_handlers.get_render_handler


def get_render_handler(renderer: str = "eevee"):
    return ClrtHandler() if renderer == ENGINE else _stock_handler(renderer)


blender_client.get_render_handler = get_render_handler  # the name BlenderClient.set_renderer calls
blender_client.main()
