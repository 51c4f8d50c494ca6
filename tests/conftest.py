import os

import pytest


@pytest.fixture(scope="session")
def device():
    """The OpenCL device the core tests run on: $CLRT_DEVICE, else the first GPU, else the first device (PoCL in
    CI)."""
    from addon.core import get_device
    dev = get_device(os.environ.get("CLRT_DEVICE"))
    print(f"\nCLRT tests on OpenCL device: {dev.info.label}")
    return dev
