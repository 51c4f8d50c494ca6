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


@pytest.fixture(scope="module", params=["numpy", "compiled"])
def bvh_builder(request):
    """Runs a module's tests once per BVH builder (core.bvh.chosen_builder through $CLRT_BVH_BUILDER). Without
    the compiled builder's library the compiled run is skipped, unless $CLRT_REQUIRE_COMPILED_BVH is set (by
    scripts/test.sh, after scripts/setup.sh built and installed it): a missing library then fails."""
    from addon.core import native_bvh
    if request.param == "compiled" and native_bvh.library() is None:
        if os.environ.get("CLRT_REQUIRE_COMPILED_BVH"):
            pytest.fail("the compiled BVH builder is not installed (scripts/build_native.py)")
        pytest.skip("the compiled BVH builder is not installed (scripts/build_native.py)")
    before = os.environ.get("CLRT_BVH_BUILDER")
    os.environ["CLRT_BVH_BUILDER"] = request.param
    yield request.param
    if before is None:
        del os.environ["CLRT_BVH_BUILDER"]
    else:
        os.environ["CLRT_BVH_BUILDER"] = before


@pytest.fixture(params=["strict", "reassociating"])
def math_build(request, device, monkeypatch):
    """Runs a test once per build of the programs: strict IEEE float32 (CLRT_STRICT_MATH=1), whose rounding the
    references' float32 emulation reproduces exactly, and the default -cl-unsafe-math-optimizations build
    (core/device.py), in which the compiler may reassociate and contract, so intermediate values round
    differently. Yields True for the latter, whose bounds the test then widens by what it measured."""
    from addon.core.device import STRICT_MATH_ENV
    if request.param == "strict":
        monkeypatch.setenv(STRICT_MATH_ENV, "1")
        return False
    monkeypatch.delenv(STRICT_MATH_ENV, raising=False)
    return True
