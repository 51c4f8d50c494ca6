"""The kernel interface table (core/kernel_interface.py) against what it describes: the generated header, the
compiled kernels' own parameter lists, the scene's and the tracer's arguments, and binding by name."""

import numpy as np
import pytest

from addon.core import kernel_interface as ki
from addon.core.device import Device


def test_the_generated_headers_are_their_sources():
    """Every header the generator writes is what its source generates now: kernels/kernel_interface.h the table's,
    kernels/light_kinds.h and light_dispatch.h the light kind modules' (core/lights). An edited table or a new kind
    without regenerated headers (or a hand edit of one) fails here. Regenerate with
    `scripts/generate_kernel_interface.py`."""
    import importlib.util
    from pathlib import Path
    from addon.core import lights
    script = Path(__file__).resolve().parents[2] / "scripts" / "generate_kernel_interface.py"
    spec = importlib.util.spec_from_file_location("generate_kernel_interface", script)
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    headers = generator.generated()
    assert {ki.HEADER_PATH, lights.KINDS_HEADER_PATH, lights.DISPATCH_HEADER_PATH} <= set(headers)
    assert headers[ki.HEADER_PATH] == ki.render_header()
    for path, text in headers.items():
        assert path.read_text(encoding="utf-8") == text, f"{path.name} is out of date"


def test_compiled_kernels_take_the_table_s_parameters(tmp_path, monkeypatch, device):
    """The OpenCL compiler's own account of every kernel (clGetKernelArgInfo, which needs -cl-kernel-arg-info and a
    fresh build): each parameter's name, address space and constness in the table's order, so the host's
    binding by name sets the argument the kernel means."""
    cl = device.cl
    monkeypatch.setenv("CLRT_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CLRT_BUILD_OPTIONS", "-cl-kernel-arg-info")
    fresh = Device(device.info)
    kernels = fresh.kernels(fresh.program({"BVH_STACK_SIZE": 8, "TLAS_STACK_SIZE": 8, "CLRT_FEATURE_SVM": 1}))
    info = cl.kernel_arg_info
    for name in ki.KERNELS:
        kernel = kernels[name]
        params = ki.kernel_params(name)
        assert kernel.num_args == len(params), name
        for i, p in enumerate(params):
            assert kernel.get_arg_info(i, info.NAME) == p.name, (name, i)
            space = kernel.get_arg_info(i, info.ADDRESS_QUALIFIER)
            qualifier = kernel.get_arg_info(i, info.TYPE_QUALIFIER)
            if p.is_buffer:
                assert space == cl.kernel_arg_address_qualifier.GLOBAL, (name, p.name)
                const = bool(qualifier & cl.kernel_arg_type_qualifier.CONST)
                assert const == (name not in p.writes), (name, p.name)
                assert kernel.get_arg_info(i, info.TYPE_NAME).rstrip("*").strip() == p.ctype, (name, p.name)
            else:
                assert space == cl.kernel_arg_address_qualifier.PRIVATE, (name, p.name)
                assert kernel.get_arg_info(i, info.TYPE_NAME) == p.ctype, (name, p.name)


def test_every_parameter_is_read_or_written_by_a_kernel():
    """A row that no kernel takes would be dead weight; a kernel the table names must exist in KERNELS."""
    for p in ki.PARAMS:
        assert p.kernels, p.name
        assert set(p.reads) | set(p.writes) <= set(ki.KERNELS), p.name
    assert len(ki.BY_NAME) == len(ki.PARAMS), "parameter names must be unique"


def test_scene_and_tracer_name_every_scene_parameter(device):
    """SceneOnDevice and the ray-query tracer bind the scene group by name: each names exactly the table's scene
    parameters (a buffer added to the table but not uploaded fails here, before any kernel runs)."""
    from addon.core.integrator import SceneOnDevice
    from addon.core.procedural import cornell_box
    from addon.core.tracer import Tracer
    names = {p.name for p in ki.SCENE_PARAMS}
    scene = cornell_box()
    assert set(SceneOnDevice(device, scene).scene_args()) == names
    tracer = Tracer(scene.triangles, device)
    assert names <= set(tracer.args)


def test_binding_by_name_refuses_unknown_and_missing_arguments(device):
    from addon.core.tracer import Tracer
    from addon.core.procedural import cornell_box
    kernel = Tracer(cornell_box().triangles, device).kernels["intersect_any"]
    args = ki.KernelArgs(kernel, "intersect_any")
    with pytest.raises(KeyError, match="no parameter 'hits'"):
        args.set(hits=None)
    args.set(alpha_seed=-1)  # a uint wraps to 32 bits, as the kernel reads it
    with pytest.raises(RuntimeError, match="never set"):
        args.check()
    with pytest.raises(KeyError, match="not a kernel"):
        ki.kernel_params("no_such_kernel")


def test_slot_bytes_follow_the_size_rules():
    """Bytes per path slot from the table, against the wave buffers counted by hand: rays and shadow rays (Ray),
    hits, path states, shadow samples, five int lists and flags (active, shadow_active, two live lists, the shadow
    list), the ray's time in the shutter (float, motion blur), the sampler state (uint4) and the first hit's albedo,
    normal, position, UV (float4), depth, pass indices (float2), mist and the three Cryptomatte ids (float), the
    light passes' three colours, ten sums (Volume Direct / Indirect among them) and the first bounce's two
    shares (float4) and each shadow ray's two splits (float4), the Ambient Occlusion value (float4) and its ray
    (Ray, held with it), the Shader AOV slots' values (float4), the Light Group slots' sums (float4, light
    passes: held with the others); split light groups add a second shadow ray, sample
    and split. Without a light pass asked for, none of the light passes' buffers."""
    from addon.core import gpu_types as gt
    light = 3 * 16 + 10 * 16 + 2 * 16 + 2 * 16 + gt.MAX_LIGHTGROUPS * 16
    ao = 16 + gt.RAY.itemsize
    aovs = gt.MAX_AOVS * 16  # the Shader AOV slots' values (float4)
    by_hand = ao + aovs + (2 * gt.RAY.itemsize + gt.HIT.itemsize + gt.PATH_STATE.itemsize + gt.SHADOW_SAMPLE.itemsize
               + 5 * 4 + 4 + 16 + 16 + 16 + 16 + 8 + 16 + 8 + 4 + 3 * 4 + light)
    assert ki.slot_bytes() == by_hand
    assert ki.slot_bytes(split_light_groups=True) == by_hand + gt.RAY.itemsize + gt.SHADOW_SAMPLE.itemsize + 2 * 16
    data = {"albedo", "normal", "depth", "position", "uv", "index", "mist"}
    assert ki.slot_bytes(first_hit=data) == by_hand - 3 * 4 - light - ao - aovs  # no Cryptomatte id, AO or AOV
    assert ki.slot_bytes(first_hit=data | {"diffuse_direct"}) == \
        by_hand - 3 * 4 - light - ao - aovs + 16 + 2 * 16 + 2 * 16
    assert ki.slot_bytes(first_hit=data | {"ao"}) == by_hand - 3 * 4 - light - aovs
    assert np.int32(ki._scalar("uint", -1).view(np.int32)) == -1


def helper_parameter_counts():
    """{function: parameter count} of every device function defined in addon/kernels (not the kernels, whose lists
    the table generates): a definition is a name and a balanced parameter list followed by its body."""
    import re
    from addon.core.device import KERNEL_DIR
    counts = {}
    start = re.compile(r"^(?:HOT_INLINE|inline|static|CLRT_BUILTIN)\b[^\n(;=]*?\b(\w+)\s*\(", re.M)
    for path in sorted(KERNEL_DIR.glob("*.cl")):
        text = path.read_text(encoding="utf-8")
        for m in start.finditer(text):
            depth, k, commas = 1, m.end(), 0
            while depth:
                c = text[k]
                depth += c == "("
                depth -= c == ")"
                commas += c == "," and depth == 1
                k += 1
            if text[k:].lstrip().startswith("{"):
                params = text[m.end():k - 1].strip()
                counts[m.group(1)] = 0 if params in ("", "void") else commas + 1
    return counts


def test_no_device_helper_takes_more_than_12_parameters():
    """What a helper needs of the scene travels as one const SceneBuffers *; a helper that grows past 12
    parameters should take a struct as well. The parser must see the helpers it is meant to bound."""
    counts = helper_parameter_counts()
    assert counts["shading_point"] == 8 and counts["next_event_estimation"] == 12 and counts["trace_ray"] == 9
    assert len(counts) > 100
    too_many = {name: n for name, n in counts.items() if n > 12}
    assert not too_many, too_many
