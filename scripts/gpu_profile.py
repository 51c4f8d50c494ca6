#!/usr/bin/env python3
"""Where a GPU's time goes, per kernel program variant: the cold build time, NVIDIA's register and spill report
(-cl-nv-verbose, ptxas), each kernel's private memory, the time of each kernel per sample (profiling events), and
samples per second at 1920x1080, for the Cornell box and the bunny in it. Each variant runs in its own process
(a fresh context and an empty kernel cache), so nothing of one build serves another. Not a test.

Variants (--variants, comma-separated):
  auto      what the product builds: the shader interpreter only for scenes with shader programs (neither has one)
  svm       the interpreter built in regardless (the build every scene got before CLRT_FEATURE_SVM)
  outlined  as svm, with the interpreter kept out of line (CLRT_SVM_OUTLINED=1)
  fastmath  as auto, with -cl-unsafe-math-optimizations (PoCL's build options, on the GPU)

    CLRT_DEVICE=NVIDIA python3 scripts/gpu_profile.py --meshes .bench-meshes --json out/gpu-profile.json
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

VARIANTS = {
    "auto": {},
    "svm": {"force_svm": True},
    "outlined": {"force_svm": True, "env": {"CLRT_SVM_OUTLINED": "1"}},
    "fastmath": {"env": {"CLRT_BUILD_OPTIONS": "-cl-unsafe-math-optimizations"}},
}
PTXAS = re.compile(r"(Compiling entry function|Function properties for|Used \d+ registers|bytes stack frame|"
                   r"spill)", re.I)


def child(name, meshes, size, samples):
    spec = VARIANTS[name]
    from addon.core import Device, RenderSettings, Renderer, build_bvh, choose_device
    info = choose_device(None)
    if "nvidia" in info.platform.lower():  # ptxas' register and spill report in the build log
        os.environ["CLRT_BUILD_OPTIONS"] = " ".join(filter(None, [os.environ.get("CLRT_BUILD_OPTIONS", ""),
                                                                  "-cl-nv-verbose"]))
    from addon.core import integrator, kernel_launch
    from addon.core.integrator import SceneOnDevice
    from addon.core.procedural import cornell_box, load_obj
    from benchmark import fit_into_box, mesh_in_cornell_box  # noqa: F401
    # One program for both scenes: stacks rounded to 32 (the bunny's BVH is about 20 deep), so each variant
    # compiles once.
    kernel_launch.STACK_ROUNDING = 32
    if spec.get("force_svm"):
        original = integrator.program_for
        integrator.program_for = lambda device, bvh, shader_programs=True, **kw: original(device, bvh, True, **kw)
    device, profiling = Device(info), Device(info, profiling=True)
    scenes = {"cornell": cornell_box()}
    bunny = Path(meshes) / "stanford-bunny.obj"
    if bunny.exists():
        scenes["bunny-cornell"] = mesh_in_cornell_box(load_obj(bunny))
    out = {"variant": name, "device": info.label, "scenes": {}}
    for scene_name, scene in scenes.items():
        s = scene.normalized()
        bvh = build_bvh(s.triangles)
        t = time.perf_counter()
        sod = SceneOnDevice(device, s, bvh)
        setup = time.perf_counter() - t
        row = {"setup_s": setup, "build_source": device.last_build_source, "build_s": device.last_build_seconds}
        if "build_log" not in out:
            log = sod.kernel_program.get_build_info(device.device, device.cl.program_build_info.LOG) or ""
            out["build_log"] = [line.strip() for line in log.splitlines() if PTXAS.search(line)]
            out["kernels"] = {}
            for kname, kern in device.kernels(sod.kernel_program).items():
                wg = device.cl.kernel_work_group_info
                out["kernels"][kname] = {q: int(kern.get_work_group_info(getattr(wg, q), device.device))
                                         for q in ("PRIVATE_MEM_SIZE", "LOCAL_MEM_SIZE", "WORK_GROUP_SIZE")}
        w, h = size
        # Time per kernel: every launch's profiling event, summed by kernel name.
        events = []
        real_enqueue = integrator.enqueue

        def recording(dev, kernel, count):
            ev = real_enqueue(dev, kernel, count)
            events.append((kernel.function_name, ev))
            return ev
        prof = Renderer(SceneOnDevice(profiling, s, bvh), profiling)
        prof.render(RenderSettings(width=w, height=h, samples=1, max_bounces=4, seed=3))
        integrator.enqueue = recording
        prof.render(RenderSettings(width=w, height=h, samples=4, max_bounces=4, seed=4))
        integrator.enqueue = real_enqueue
        per_kernel = {}
        for kname, ev in events:
            ev.wait()
            per_kernel[kname] = per_kernel.get(kname, 0.0) + (ev.profile.end - ev.profile.start) * 1e-9 / 4
        row["kernel_ms_per_sample"] = {k: v * 1e3 for k, v in sorted(per_kernel.items(), key=lambda kv: -kv[1])}
        row["launches_per_sample"] = len(events) / 4
        r = Renderer(sod, device)
        r.render(RenderSettings(width=w, height=h, samples=1, max_bounces=4))
        t = time.perf_counter()
        r.render(RenderSettings(width=w, height=h, samples=samples, max_bounces=4))
        secs = time.perf_counter() - t
        row["samples_per_second"] = samples / secs
        row["kernel_sum_ms"] = sum(row["kernel_ms_per_sample"].values())
        row["wall_ms_per_sample"] = secs / samples * 1e3
        out["scenes"][scene_name] = row
        print(f"  {name:<9} {scene_name:<14} build {row['build_s']:6.2f} s ({row['build_source']}), "
              f"{row['samples_per_second']:7.2f} samples/s, kernels {row['kernel_sum_ms']:.2f} of "
              f"{row['wall_ms_per_sample']:.2f} ms/sample: " +
              ", ".join(f"{k} {v:.2f}" for k, v in row["kernel_ms_per_sample"].items()), flush=True)
    for line in out["build_log"]:
        print(f"    {name}: {line}")
    for kname, q in out["kernels"].items():
        print(f"    {name}: {kname}: private {q['PRIVATE_MEM_SIZE']} B, local {q['LOCAL_MEM_SIZE']} B, "
              f"max work group {q['WORK_GROUP_SIZE']}")
    print("RESULT " + json.dumps(out), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variants", default="auto,svm,outlined,fastmath")
    ap.add_argument("--meshes", default=str(ROOT.parent / "shared" / "meshes"))
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--timeout", type=float, default=150.0, help="seconds per variant")
    ap.add_argument("--json", default=None)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    if args.child:
        return child(args.child, args.meshes, size, args.samples)
    results = []
    for name in args.variants.split(","):
        env = dict(os.environ, **VARIANTS[name].get("env", {}))
        with tempfile.TemporaryDirectory() as cache:
            env["CLRT_CACHE_DIR"] = cache  # a cold build: nothing from another variant or an earlier run
            cmd = [sys.executable, __file__, "--child", name, "--meshes", args.meshes, "--size", args.size,
                   "--samples", str(args.samples)]
            try:
                proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=args.timeout)
                text, rc = proc.stdout + proc.stderr, proc.returncode
            except subprocess.TimeoutExpired as exc:
                out = exc.stdout or b""
                text, rc = (out.decode() if isinstance(out, bytes) else out), "timeout"
        lines = text.splitlines()
        print("\n".join(line for line in lines if not line.startswith("RESULT ")), flush=True)
        found = [json.loads(line[7:]) for line in lines if line.startswith("RESULT ")]
        results.append(found[0] if found else {"variant": name, "failed": str(rc), "tail": lines[-20:]})
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M:%S"), "variants": results},
                                              indent=2))


if __name__ == "__main__":
    main()
