# `python -m deadline.clrt_blender_adaptor`: how the adaptor runtime starts the daemon's background process.
import sys

from . import main

sys.exit(main())
