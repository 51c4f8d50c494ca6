#!/usr/bin/env python3
"""Writes addon/kernels/kernel_interface.h from the table in addon/core/kernel_interface.py. Run it after editing
the table; tests/core/test_kernel_interface.py fails while the two disagree.

    .venv/bin/python scripts/generate_kernel_interface.py
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from addon.core.kernel_interface import HEADER_PATH, render_header  # noqa: E402

if __name__ == "__main__":
    HEADER_PATH.write_text(render_header(), encoding="utf-8")
    print(f"wrote {HEADER_PATH}")
