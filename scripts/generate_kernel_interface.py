#!/usr/bin/env python3
"""Writes the generated kernel headers: addon/kernels/kernel_interface.h from the table in
addon/core/kernel_interface.py, and addon/kernels/light_kinds.h and light_dispatch.h from the light kind modules
addon/core/lights/<kind>.py. Run it after editing the table or adding a light kind;
tests/core/test_kernel_interface.py fails while a header and its source disagree.

    .venv/bin/python scripts/generate_kernel_interface.py
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from addon.core import kernel_interface, lights  # noqa: E402


def generated():
    """{path: text} of every header this script writes."""
    headers = {kernel_interface.HEADER_PATH: kernel_interface.render_header()}
    headers.update({path: render() for path, render in lights.GENERATED_HEADERS.items()})
    return headers


if __name__ == "__main__":
    for path, text in generated().items():
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path}")
