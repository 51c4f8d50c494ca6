"""CLRT for deadline-cloud-for-blender's adaptor: `clrt-blender-openjd` is the stock `blender-openjd` (daemon
start/run/stop, the same init and run data) that also accepts `render_engine: clrt`; `clrt-blender-openjd
template` prints the adaptor's own job template with `clrt` added. Nothing here edits the installed package: the
adaptor is subclassed (adaptor.py) and the Blender side registers its handler before the stock client starts
(blender_client.py)."""

import sys

from ._version import version  # the runtime reads the adaptor's version from here when it is not pip-installed

__all__ = ["main", "version"]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["template"]:
        from .job_template import main as template_main
        return template_main(argv[1:])
    from openjd.adaptor_runtime import EntryPoint

    from .adaptor import ClrtBlenderAdaptor
    try:
        EntryPoint(ClrtBlenderAdaptor).start()
    except Exception as exc:  # as the stock entry point: the runtime has logged the details
        print(f"ERROR: Entrypoint failed: {exc}", file=sys.stderr)
        return 1
    return 0
