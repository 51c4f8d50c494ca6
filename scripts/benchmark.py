#!/usr/bin/env python3
"""CLRT benchmark: BVH build speed and quality, kernel compile latency, Mrays/s for primary, shadow and diffuse
rays (kernel time from OpenCL profiling events, rays counted), and samples per second at 1920x1080.

Prints a table and writes JSON (--json). `--equal-error` instead runs scripts/equal_error.py (CLRT against Cycles
through bpy at equal error). Otherwise needs no Blender: scenes are procedural or OBJ meshes from the shared
mesh folder (../shared/meshes beside the repository, or --meshes DIR). Not a test: nothing is asserted.

    .venv/bin/python scripts/benchmark.py --json out/bench-cpu.json            # this machine's default device
    .venv/bin/python scripts/benchmark.py --equal-error --json out/ee.json     # against Cycles (needs bpy)
    CLRT_DEVICE=nvidia .venv/bin/python scripts/benchmark.py --json bench.json  # pick a device by name
"""

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# Measure our own kernel cache, not PoCL's (set before the driver loads; NVIDIA's cache is cold on a new machine).
os.environ.setdefault("POCL_KERNEL_CACHE", "0")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from addon.core import Camera, Device, RenderSettings, Renderer, SceneArrays, build_bvh, choose_device  # noqa: E402
from addon.core import lights as L  # noqa: E402
from addon.core.camera import look_at  # noqa: E402
from addon.core.integrator import SceneOnDevice  # noqa: E402
from addon.core.procedural import cornell_box, load_obj  # noqa: E402


def random_soup(n, seed=0):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, 100, (n, 1, 3))
    return (c + rng.normal(0, 0.3, (n, 3, 3))).astype(np.float32)


def fit_into_box(tris, centre, size):
    lo, hi = tris.reshape(-1, 3).min(0), tris.reshape(-1, 3).max(0)
    scale = size / (hi - lo).max()
    return ((tris - 0.5 * (lo + hi)) * scale + centre).astype(np.float32)


def mesh_in_cornell_box(tris):
    """The Cornell box with the mesh standing on its floor (material 0, white)."""
    box = cornell_box(with_spheres=False)
    mesh = fit_into_box(tris, np.array([0.0, 0.0, 0.0]), 1.2)
    mesh[..., 2] -= mesh[..., 2].min()
    t = np.concatenate([box.triangles, mesh])
    mats = np.concatenate([box.material_ids, np.zeros(len(mesh), np.int32)])
    return SceneArrays(triangles=t, material_ids=mats, material_albedo=box.material_albedo,
                       material_emission=box.material_emission, lights=box.lights, camera=box.camera)


def grid_of(tris, copies):
    """`copies` translated copies of a mesh on a square grid (a million-triangle scene from a 70k mesh)."""
    side = int(np.ceil(np.sqrt(copies)))
    size = (tris.reshape(-1, 3).max(0) - tris.reshape(-1, 3).min(0)).max() * 1.1
    out = [tris + np.array([(i % side) * size, (i // side) * size, 0], np.float32) for i in range(copies)]
    return np.concatenate(out)


def grid_scene(tris):
    lo, hi = tris.reshape(-1, 3).min(0), tris.reshape(-1, 3).max(0)
    centre = 0.5 * (lo + hi)
    extent = (hi - lo).max()
    cam = Camera(matrix_world=look_at(centre + np.array([0.0, -0.9, 0.6]) * extent, centre), lens=30,
                 clip_end=10 * extent)
    sun = L.sun_light((0.3, 0.5, -1.0), (3.0, 3.0, 3.0), angle=0.05)
    return SceneArrays(triangles=tris, lights=L.light_table([sun]), camera=cam,
                       world_color=np.full(3, 0.3, np.float32))


def time_bvh(name, tris, repeats=1):
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        bvh = build_bvh(tris)
        best = min(best, time.perf_counter() - t)
    stats = bvh.stats()
    row = {"scene": name, "triangles": len(tris), "seconds": best,
           "seconds_per_million": best / (len(tris) / 1e6), **stats}
    print(f"  bvh {name:<22} {len(tris):>9} tris  {best:7.3f} s  ({row['seconds_per_million']:.3f} s/M)  "
          f"SAH {stats['sah_cost']:8.2f}  depth {stats['depth']:3d}  nodes {stats['nodes']}", flush=True)
    return row, bvh


def compile_latency(info):
    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("CLRT_CACHE_DIR")
        os.environ["CLRT_CACHE_DIR"] = tmp
        try:
            cold = Device(info)
            t = time.perf_counter()
            cold.program({"BVH_STACK_SIZE": 32})
            first = time.perf_counter() - t
            warm = Device(info)  # a new context, as in a new Blender session: the disk cache answers
            t = time.perf_counter()
            warm.program({"BVH_STACK_SIZE": 32})
            cached = time.perf_counter() - t
        finally:
            if old is None:
                os.environ.pop("CLRT_CACHE_DIR")
            else:
                os.environ["CLRT_CACHE_DIR"] = old
    print(f"  kernel build: first {first:.2f} s, from cache {cached:.3f} s", flush=True)
    return {"first_build_seconds": first, "cached_build_seconds": cached}


def ray_rates(name, scene, bvh, profiling_device, width, height, samples, max_bounces):
    """Mrays/s per ray kind from profiling events (kernel time only, rays counted from the validity flags)."""
    r = Renderer(SceneOnDevice(profiling_device, scene, bvh), profiling_device)
    r.render(RenderSettings(width=width, height=height, samples=1, max_bounces=max_bounces, seed=9))  # warm-up
    r.stats.rays = dict.fromkeys(r.stats.rays, 0)
    r.stats.seconds = dict.fromkeys(r.stats.seconds, 0.0)
    r.render(RenderSettings(width=width, height=height, samples=samples, max_bounces=max_bounces, seed=1))
    out = {"scene": name, "width": width, "height": height, "samples": samples, "max_bounces": max_bounces}
    parts = []
    for kind in ("primary", "shadow", "diffuse"):
        rays, secs = r.stats.rays[kind], r.stats.seconds[kind]
        out[kind] = {"rays": rays, "kernel_seconds": secs, "mrays_per_s": rays / secs / 1e6 if secs else None}
        parts.append(f"{kind} {out[kind]['mrays_per_s'] or 0:8.2f}")
    print(f"  rays {name:<22} Mrays/s: " + "  ".join(parts), flush=True)
    return out


def sample_rate(name, scene, bvh, device, width, height, samples, max_bounces):
    r = Renderer(SceneOnDevice(device, scene, bvh), device)
    r.render(RenderSettings(width=width, height=height, samples=1, max_bounces=max_bounces))  # warm-up
    t = time.perf_counter()
    r.render(RenderSettings(width=width, height=height, samples=samples, max_bounces=max_bounces))
    secs = time.perf_counter() - t
    rate = samples / secs
    print(f"  spp  {name:<22} {width}x{height}, {max_bounces} bounces: {rate:.3f} samples/s "
          f"({width * height * rate / 1e6:.2f} Mpaths/s)", flush=True)
    return {"scene": name, "width": width, "height": height, "samples": samples, "max_bounces": max_bounces,
            "seconds": secs, "samples_per_second": rate}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None, help="OpenCL device (index, platform:device or name); default "
                                                   "$CLRT_DEVICE, else the first GPU")
    ap.add_argument("--meshes", default=str(Path(__file__).resolve().parents[2] / "shared" / "meshes"))
    ap.add_argument("--json", default=None, help="write the results here")
    ap.add_argument("--quick", action="store_true", help="smaller images and fewer samples (CPU drivers)")
    ap.add_argument("--equal-error", action="store_true",
                    help="only the equal-error comparison with Cycles through bpy (scripts/equal_error.py, its "
                         "defaults: 160x120, 64 spp, 1024-spp references cached under out/equal_error)")
    args = ap.parse_args()
    if args.equal_error:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import equal_error
        rows = equal_error.run(list(equal_error.SCENES))
        if args.json:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M:%S"),
                                                   "equal_error": rows}, indent=2))
            print(f"wrote {args.json}")
        return

    info = choose_device(args.device)
    device = Device(info)
    profiling = Device(info, profiling=True)
    print(f"CLRT benchmark on {info.label}", flush=True)
    result = {"device": info.name, "platform": info.platform, "device_kind": info.kind,
              "compute_units": info.compute_units, "host": platform.node(), "python": platform.python_version(),
              "numpy": np.__version__, "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick}

    result["compile"] = compile_latency(info)

    meshes = {}
    for name in ("stanford-bunny", "nefertiti", "ogre", "beast"):
        path = Path(args.meshes) / f"{name}.obj"
        if path.exists():
            meshes[name] = load_obj(path)
    if "stanford-bunny" not in meshes:
        print(f"  (no meshes in {args.meshes}: real-mesh rows skipped)")
    result["missing_meshes"] = ["crytek-sponza (not in the shared mesh folder)"]

    print("BVH build (binned SAH, numpy, host CPU):", flush=True)
    bvh_rows, bvhs, scenes = [], {}, {}
    row, _ = time_bvh("random-soup-1M", random_soup(1_000_000))
    bvh_rows.append(row)
    for name, tris in meshes.items():
        row, _ = time_bvh(name, tris)
        bvh_rows.append(row)
    if "stanford-bunny" in meshes:
        bunny = meshes["stanford-bunny"]
        grid = grid_of(fit_into_box(bunny, np.zeros(3), 1.0), 15)  # 15 x 69,451 = 1.04 M triangles
        row, bvhs["bunny-grid-1M"] = time_bvh("bunny-grid-1M", grid)
        bvh_rows.append(row)
        scenes["bunny-grid-1M"] = grid_scene(grid)
        scenes["bunny-cornell"] = mesh_in_cornell_box(bunny)
    scenes["cornell"] = cornell_box()
    result["bvh"] = bvh_rows

    width, height = (640, 360) if args.quick else (1920, 1080)
    ray_samples = 1 if args.quick else 4
    print(f"Ray throughput ({width}x{height}, {ray_samples} spp, 4 bounces):", flush=True)
    result["rays"] = []
    for name, scene in scenes.items():
        s = scene.normalized()
        bvh = bvhs.get(name) or build_bvh(s.triangles)
        bvhs[name] = bvh
        scenes[name] = s
        result["rays"].append(ray_rates(name, s, bvh, profiling, width, height, ray_samples, 4))

    spp_samples = 2 if args.quick else 16
    print(f"Samples per second at 1920x1080 ({spp_samples} spp timed after a warm-up sample):", flush=True)
    result["samples"] = [sample_rate(name, scenes[name], bvhs[name], device, 1920, 1080, spp_samples, 4)
                         for name in scenes]

    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
