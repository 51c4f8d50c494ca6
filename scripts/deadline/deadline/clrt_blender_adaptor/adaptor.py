"""The stock BlenderAdaptor with CLRT: its init data schema accepts `render_engine: clrt`, Blender runs this
package's client (the stock one with the CLRT handler registered), and CLRT's status line moves the task's
progress."""

from __future__ import annotations

import json
import os
import re

from deadline.blender_adaptor.BlenderAdaptor import adaptor as stock
from openjd.adaptor_runtime.adaptors import AdaptorDataValidator, AdaptorDataValidators
from openjd.adaptor_runtime.app_handlers import RegexCallback

from .engines import ENGINE, PYTHONPATH_ENV

# CLRT's status line as Blender prints it in the background, once per poll (core/session.py _show_progress):
# "Fra:1 Mem:10.87M (Peak 11.14M) | Time:00:02.71 | Sample 3/64 | 0.2 s | <device> | ..." and, for a tiled frame,
# "... | Tile 2/4 | Sample 3/64 | ...". The stock Cycles pattern wants "Sample N/M" at the end of the line.
CLRT_PROGRESS = re.compile(r"^Fra:\d+ .*?\| (?:Tile (\d+)/(\d+) \| )?Sample (\d+)/(\d+) \|")


class _ValidatorsAcceptingClrt(AdaptorDataValidators):
    """The adaptor's own schemas, `clrt` added to the render engines of its init data."""

    @classmethod
    def for_adaptor(cls, schema_dir: str) -> AdaptorDataValidators:
        validators = AdaptorDataValidators.for_adaptor(schema_dir)
        with open(os.path.join(schema_dir, "init_data.schema.json"), encoding="utf-8") as f:
            schema = json.load(f)
        engines = schema["properties"]["render_engine"]["enum"]
        if ENGINE not in engines:
            engines.append(ENGINE)
        return AdaptorDataValidators(AdaptorDataValidator(schema), validators.run_data)


# BlenderAdaptor.on_start and on_run load their validators through this module global (from the schema files next
# to the stock adaptor.py); the name is rebound in the stock module, in this process only, not in its files.
stock.AdaptorDataValidators = _ValidatorsAcceptingClrt


def tile_progress(match: re.Match) -> float:
    """The frame's percentage from a CLRT status line: tiles render one after another, each all its samples."""
    tile, tiles, done, total = match.groups()
    tile, tiles = (int(tile), int(tiles)) if tile else (1, 1)
    return 100.0 * ((tile - 1) * int(total) + int(done)) / max(tiles * int(total), 1)


class ClrtBlenderAdaptor(stock.BlenderAdaptor):
    @property
    def blender_client_path(self) -> str:
        return os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_client.py")

    def _get_regex_callbacks(self) -> list[RegexCallback]:
        return [*super()._get_regex_callbacks(), RegexCallback([CLRT_PROGRESS], self._handle_clrt_progress)]

    @stock._check_for_exception
    def _handle_clrt_progress(self, match: re.Match) -> None:
        self.update_status(progress=int(tile_progress(match)))  # whole percent, as the stock Cycles pattern

    def _start_blender_client(self) -> None:
        # Blender must import openjd.adaptor_runtime_client and deadline.* (the stock client and this package):
        # their folders are the adaptor's own (a namespace package may have several).
        import deadline
        import openjd
        folders = [os.path.dirname(p) for p in [*openjd.__path__, *deadline.__path__]]
        os.environ[PYTHONPATH_ENV] = os.pathsep.join(dict.fromkeys(folders))
        super()._start_blender_client()
