#!/usr/bin/env python3
"""CLRT benchmark: BVH build speed and quality, kernel compile latency, Mrays/s for primary, shadow and diffuse
rays (kernel time from OpenCL profiling events, rays counted), and samples per second at 1920x1080; with
--instances, instancing instead: the two-level BVH at 1000 and 10,000 instances (build, device bytes per triangle
and per instance, render time) and the issue's Suzanne scene through bpy, Cycles and CLRT each in its own process
(render time, peak RSS).

Prints a table and writes JSON (--json). `--equal-error` runs scripts/equal_error.py (CLRT against Cycles through
bpy at equal error) and `--instances` the instancing rows (bpy for its Cycles comparison); otherwise it needs no
Blender: scenes are procedural or OBJ meshes from the shared mesh folder (../shared/meshes beside the repository,
or --meshes DIR). Not a test: nothing is asserted.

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

from addon.core import Camera, Device, RenderSettings, Renderer, SceneArrays, build_bvh, choose_device, list_devices  # noqa: E402
from addon.core import lights as L  # noqa: E402
from addon.core import native_bvh  # noqa: E402
from addon.core.bvh import chosen_builder  # noqa: E402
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


def time_bvh(name, tris, repeats=1, builder=None):
    best = cpu = np.inf
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        bvh = build_bvh(tris, builder=builder)
        best, cpu = min(best, time.perf_counter() - t), min(cpu, time.process_time() - c)
    stats = bvh.stats()
    # CPU seconds (all threads, user + system): on a machine shared with other work the wall time says how many
    # cores were free as much as how fast the build is.
    row = {"scene": name, "builder": chosen_builder(builder), "triangles": len(tris), "seconds": best,
           "seconds_per_million": best / (len(tris) / 1e6), "cpu_seconds": cpu, **stats}
    print(f"  bvh {name:<22} {row['builder']:<8} {len(tris):>9} tris  {best:7.3f} s  "
          f"({row['seconds_per_million']:.3f} s/M, CPU {cpu:6.3f} s)  SAH {stats['sah_cost']:8.2f}  "
          f"depth {stats['depth']:3d}  nodes {stats['nodes']}", flush=True)
    return row, bvh


def bvh_builders():
    """The builders to compare: both where the compiled one is installed (core.bvh.chosen_builder)."""
    return ["compiled", "numpy"] if native_bvh.library() is not None else ["numpy"]


def bvh_rows_for(meshes, big=True):
    """BVH build rows: every scene by each builder in turn (the same run, interleaved, so load drifts alike),
    each best of two builds (the first build of a process also pays for its fresh memory pages); with `big`, a
    10 M-triangle bunny grid by the compiled builder alone (the numpy builder needs minutes and ~10 GiB there).
    Returns (rows, {scene: BVH by the default builder}, the bunny grid or None)."""
    scenes = {"random-soup-1M": random_soup(1_000_000)}
    scenes.update(meshes)
    grid = None
    if "stanford-bunny" in meshes:
        bunny = fit_into_box(meshes["stanford-bunny"], np.zeros(3), 1.0)
        grid = grid_of(bunny, 15)  # 15 x 69,451 = 1.04 M triangles
        scenes["bunny-grid-1M"] = grid
    rows, bvhs = [], {}
    for name, tris in scenes.items():
        for builder in bvh_builders():
            row, bvh = time_bvh(name, tris, repeats=2, builder=builder)
            rows.append(row)
            if builder == chosen_builder():
                bvhs[name] = bvh
    if big and "stanford-bunny" in meshes and "compiled" in bvh_builders():
        huge = grid_of(fit_into_box(meshes["stanford-bunny"], np.zeros(3), 1.0), 144)  # 10.0 M triangles
        rows.append(time_bvh("bunny-grid-10M", huge, repeats=1, builder="compiled")[0])
        del huge
    return rows, bvhs, grid


def compile_latency(info):
    """Cold and cached build times of the render program, without the shader interpreter (a scene without
    shader programs) and with it (the first render of a scene with node trees), each into an empty cache."""
    out = {}
    for label, svm in (("", 0), ("svm_", 1)):
        defines = {"BVH_STACK_SIZE": 32, "TLAS_STACK_SIZE": 8, "CLRT_FEATURE_SVM": svm}
        with tempfile.TemporaryDirectory() as tmp:
            old = os.environ.get("CLRT_CACHE_DIR")
            os.environ["CLRT_CACHE_DIR"] = tmp
            try:
                cold = Device(info)
                t = time.perf_counter()
                cold.program(defines)
                first = time.perf_counter() - t
                warm = Device(info)  # a new context, as in a new Blender session: the disk cache answers
                t = time.perf_counter()
                warm.program(defines)
                cached = time.perf_counter() - t
            finally:
                if old is None:
                    os.environ.pop("CLRT_CACHE_DIR")
                else:
                    os.environ["CLRT_CACHE_DIR"] = old
        print(f"  kernel build {'with' if svm else 'without'} the shader interpreter: first {first:.2f} s, "
              f"from cache {cached:.3f} s", flush=True)
        out[f"{label}first_build_seconds"], out[f"{label}cached_build_seconds"] = first, cached
    return out


def ray_rates(name, scene, bvh, profiling_device, width, height, samples, max_bounces):
    """Mrays/s per ray kind from profiling events (kernel time only, rays counted by the lengths of the
    device's work lists, kernels/work_list.cl)."""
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


def multi_device_rates(name, scene, spec, width, height, samples, max_bounces):
    """Samples per second of whole frames through the session on one device and on the devices of `spec`
    (sharing each frame's samples), and the scaling efficiency rate(N) / (N x rate(1)); rate(1) is the first
    device of the list alone."""
    from addon.core import get_device, session
    from addon.core.device import choose_devices
    devices = [get_device(info) for info in choose_devices(spec)]
    settings = RenderSettings(width=width, height=height, samples=samples, max_bounces=max_bounces, seed=3)
    tiles = [(0, 0, width, height)]
    rates = {}
    for label, group in (("1", devices[:1]), (str(len(devices)), devices)):
        warm = RenderSettings(width=width, height=height, samples=len(group), max_bounces=max_bounces)
        session.render_frame(scene, warm, tiles, ["Combined"], group, session.FrameHost())  # kernels, BVH
        start = time.perf_counter()
        report = session.render_frame(scene, settings, tiles, ["Combined"], group, session.FrameHost())
        rates[label] = {"samples_per_second": samples / (time.perf_counter() - start), "shares": report.shares}
    n = len(devices)
    efficiency = rates[str(n)]["samples_per_second"] / (n * rates["1"]["samples_per_second"]) if n > 1 else 1.0
    print(f"  {name:16s} {n} devices ({', '.join(d.info.label for d in devices)}): "
          f"{rates['1']['samples_per_second']:.3f} -> {rates[str(n)]['samples_per_second']:.3f} samples/s, "
          f"scaling efficiency {efficiency:.2f}, shares {rates[str(n)]['shares']}", flush=True)
    return {"scene": name, "devices": [d.info.label for d in devices], "width": width, "height": height,
            "rates": rates, "scaling_efficiency": efficiency}


INSTANCE_CHILD = "--instance-child"


def suzanne_instance_scene(bpy, count, width=320, height=180):
    """The issue's instancing scene: `count` collection instances on a grid of one Suzanne with a level-2
    Subdivision Surface modifier (15,744 triangles each), a sun, a camera over the grid."""
    import math
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = width, height, 100
    bpy.ops.mesh.primitive_monkey_add(size=0.4)
    monkey = bpy.context.object
    monkey.modifiers.new("Subdivision", 'SUBSURF').levels = 2
    coll = bpy.data.collections.new("Monkey")
    scene.collection.objects.unlink(monkey)
    coll.objects.link(monkey)
    side = int(math.ceil(math.sqrt(count)))
    for i in range(count):
        empty = bpy.data.objects.new(f"M{i}", None)
        empty.instance_type, empty.instance_collection = 'COLLECTION', coll
        empty.location = ((i % side) - side / 2, (i // side) - side / 2, 0)
        empty.rotation_euler = (0, 0, 0.37 * i)
        scene.collection.objects.link(empty)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    sun.data.energy = 3.0
    sun.rotation_euler = (0.5, 0.2, 0)
    scene.collection.objects.link(sun)
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.location = (0, -0.9 * side, 0.7 * side)
    cam.rotation_euler = (math.radians(52), 0, 0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    world = bpy.data.worlds.new("World")
    scene.world = world
    return scene


def reset_peak_rss():
    """Reset this process's peak RSS (VmHWM) to its current RSS; False where the kernel does not allow it."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def peak_rss_mib():
    """VmHWM of /proc/self/status in MiB: the peak RSS since the process began or since reset_peak_rss."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return None


def instance_child(engine, count, samples):
    """In a fresh process (so that its peak RSS is its own): build the scene in bpy and render it once with
    `engine`; print one JSON line."""
    import resource
    import bpy
    if engine == "CLRT":
        import addon
        from addon.engine import CLRTRenderEngine
        addon.register()
        CLRTRenderEngine.keep_last_export = True  # the export's triangle counts, read after the render
    scene = suzanne_instance_scene(bpy, count)
    scene.render.engine = engine
    if engine == "CYCLES":
        scene.cycles.device = 'CPU'
        scene.cycles.samples = samples
        scene.cycles.use_denoising = False
        scene.cycles.use_adaptive_sampling = False
    else:
        scene.clrt.samples = samples
        scene.clrt.use_adaptive_sampling = False  # every sample, as Cycles' above (its Noise Threshold is on too)
    # The process's peak is often bpy's own (its import peaks above a small render): Linux can reset the peak
    # (clear_refs 5), so the render's own peak is measured too, where the kernel allows it.
    render_peak = reset_peak_rss()
    start = time.perf_counter()
    bpy.ops.render.render()
    seconds = time.perf_counter() - start
    out = {"engine": engine, "instances": count, "samples": samples, "render_s": seconds,
           "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           "render_peak_rss_mib": peak_rss_mib() if render_peak else None}
    if engine == "CLRT":
        from addon.engine import CLRTRenderEngine
        arrays, stats = CLRTRenderEngine.last_export
        out.update(triangles=stats.triangles, instanced_triangles=stats.instanced_triangles)
    print("RESULT " + json.dumps(out), flush=True)


def instancing_through_bpy(counts, samples):
    """Render time and peak RSS of the Suzanne instance scene per engine and count, each in its own process."""
    import subprocess
    rows = []
    for count in counts:
        for engine in ("CYCLES", "CLRT"):
            proc = subprocess.run([sys.executable, __file__, INSTANCE_CHILD, engine, str(count), str(samples)],
                                  capture_output=True, text=True, timeout=3600)
            line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")), None)
            if line is None:
                print(f"  {engine} x{count}: failed\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
                continue
            row = json.loads(line[7:])
            clrt_line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("CLRT: ")), "")
            row["clrt_log"] = clrt_line
            rows.append(row)
            during = row.get("render_peak_rss_mib")
            print(f"  {engine:6s} {count:6d} instances: render {row['render_s']:.2f} s, peak RSS "
                  f"{row['peak_rss_mib']:.0f} MiB" + ("" if during is None else f" ({during:.0f} MiB while rendering)"),
                  flush=True)
    return rows


def sphere_instance_scene(count):
    """The instancing rows' scene: one UV sphere of 15,624 triangles (about the subdivided Suzanne's 15,744) in
    `count` instances on a square grid, each turned about z, under a sun, seen from above one side."""
    from addon.core.procedural import uv_sphere
    from addon.core.scene import instance_table
    mesh, _ = uv_sphere((0, 0, 0), 0.4, 64, 124)
    side = int(np.ceil(np.sqrt(count)))
    m = np.tile(np.eye(4), (count, 1, 1))
    angle = 0.37 * np.arange(count)
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)
    m[:, 0, 3], m[:, 1, 3] = np.arange(count) % side - side / 2, np.arange(count) // side - side / 2
    cam = Camera(matrix_world=look_at((0, -0.9 * side, 0.7 * side), (0, 0, 0)), lens=35.0)
    return SceneArrays(triangles=mesh, meshes=[[0, len(mesh)]], instances=instance_table(np.zeros(count, int), m),
                       lights=L.light_table([L.sun_light((0.2, 0.5, -1), (3, 3, 3))]), camera=cam,
                       world_color=np.full(3, 0.05, np.float32)).normalized()


def instancing_core(device, counts, width=320, height=180, samples=4):
    """Without Blender: sphere_instance_scene with `count` instances; BVH build time (BLAS once, TLAS), device
    bytes per triangle and per instance, render time."""
    from addon.core.scene_bvh import build_scene_bvh
    rows = []
    for count in counts:
        scene = sphere_instance_scene(count)
        t0 = time.perf_counter()
        sbvh = build_scene_bvh(scene)
        build = time.perf_counter() - t0
        t0 = time.perf_counter()
        build_scene_bvh(scene, blas_for=lambda k, tris, b=sbvh.blas: b[k])
        tlas = time.perf_counter() - t0
        sod = SceneOnDevice(device, scene, sbvh)
        mem = sod.memory()
        renderer = Renderer(sod, device)
        renderer.render(RenderSettings(width=16, height=16, samples=1))  # warm-up: the driver's first launches
        t0 = time.perf_counter()
        renderer.render(RenderSettings(width=width, height=height, samples=samples, max_bounces=4))
        render_s = time.perf_counter() - t0
        row = {"instances": count, "triangles": mem["triangles"], "instanced_triangles": mem["instanced_triangles"],
               "build_s": build, "tlas_only_s": tlas, "render_s": render_s,
               "bytes_per_triangle": mem["bytes_per_triangle"], "bytes_per_instance": mem["bytes_per_instance"],
               "geometry_mib": mem["geometry_bytes"] / 2 ** 20, "device_mib": renderer.device_bytes(
                   RenderSettings(width=width, height=height)) / 2 ** 20}
        rows.append(row)
        print(f"  {count:6d} instances ({row['instanced_triangles'] / 1e6:.1f} M triangles): BVH {build:.2f} s "
              f"(TLAS alone {tlas * 1e3:.1f} ms), render {render_s:.2f} s, {row['bytes_per_triangle']:.0f} "
              f"B/triangle, {row['bytes_per_instance']:.0f} B/instance, geometry {row['geometry_mib']:.1f} MiB",
              flush=True)
    return rows


def flat_against_instanced(device, bunny, copies=15, width=320, height=180, samples=4):
    """The bunny grid as one flat mesh (one BVH over 1 M world-space triangles) and as `copies` instances of one
    bunny (a two-level BVH): the same image, rendered in the same run; the two-level cost of moving rays into
    object space against the smaller mesh BVH."""
    import dataclasses
    from addon.core.scene import instance_table
    flat = grid_scene(grid_of(bunny, copies)).normalized()
    side = int(np.ceil(np.sqrt(copies)))
    size = (bunny.reshape(-1, 3).max(0) - bunny.reshape(-1, 3).min(0)).max() * 1.1
    m = np.tile(np.eye(4), (copies, 1, 1))
    m[:, 0, 3], m[:, 1, 3] = (np.arange(copies) % side) * size, (np.arange(copies) // side) * size
    inst = dataclasses.replace(flat, triangles=bunny, normals=None, uvs=None, material_ids=None,
                               meshes=[[0, len(bunny)]], instances=instance_table(np.zeros(copies, int), m),
                               material_slots=None, instance_color=None, instance_random=None,
                               instance_attributes=None, corner_colors=None, corner_attributes=None).normalized()
    row = {}
    for name, scene in (("flat", flat), ("instanced", inst)):
        renderer = Renderer(scene, device)
        renderer.render(RenderSettings(width=16, height=16, samples=1))  # warm-up
        t0 = time.perf_counter()
        renderer.render(RenderSettings(width=width, height=height, samples=samples, max_bounces=4))
        row[name + "_render_s"] = time.perf_counter() - t0
    print(f"  bunny grid x{copies}: flat {row['flat_render_s']:.2f} s, instanced {row['instanced_render_s']:.2f} s "
          f"({row['instanced_render_s'] / row['flat_render_s']:.2f}x)", flush=True)
    return row


def main():
    if len(sys.argv) > 1 and sys.argv[1] == INSTANCE_CHILD:
        return instance_child(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None, help="OpenCL device (index, platform:device or name); default "
                                                   "$CLRT_DEVICE, else the first GPU")
    ap.add_argument("--meshes", default=str(Path(__file__).resolve().parents[2] / "shared" / "meshes"))
    ap.add_argument("--json", default=None, help="write the results here")
    ap.add_argument("--quick", action="store_true", help="smaller images and fewer samples (CPU drivers)")
    ap.add_argument("--multi", default=None, help="devices that share frames for the multi-device rows "
                    "(core.choose_devices syntax: 'all', '0:0,1:0', or '0:0/1' for a CPU's 1-unit sub-devices); "
                    "default: every GPU when there are several, else the chosen CPU device split in 1-unit parts")
    ap.add_argument("--only-multi", action="store_true", help="only the multi-device rows")
    ap.add_argument("--only-bvh", action="store_true", help="only the BVH build rows (both builders, same run)")
    ap.add_argument("--instances", action="store_true",
                    help="only the instancing benchmark: 1000 and 10,000 instances without Blender, and the "
                         "Suzanne scene through bpy with Cycles and CLRT (render time, peak RSS)")
    ap.add_argument("--no-bpy", action="store_true", help="with --instances: skip the bpy renders")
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

    if args.instances:
        print("Instancing without Blender (one 15,624-triangle mesh, 320x180, 4 spp):", flush=True)
        result["instancing_core"] = instancing_core(device, (1000, 10000))
        bunny_path = Path(args.meshes) / "stanford-bunny.obj"
        if bunny_path.exists():
            print("One flat BVH against instances (bunny grid, 320x180, 4 spp, same run):", flush=True)
            result["flat_vs_instanced"] = flat_against_instanced(device, fit_into_box(load_obj(bunny_path),
                                                                                      np.zeros(3), 1.0))
        if not args.no_bpy:
            print("Instancing through bpy (Suzanne level 2, 320x180, 4 spp, sun), each render its own process:",
                  flush=True)
            result["instancing_bpy"] = instancing_through_bpy((1000, 10000), 4)
        return _write(result, args.json)
    multi = None if args.only_bvh else args.multi
    if multi is None and not args.only_bvh:
        gpus = [d for d in list_devices() if d.kind == "GPU"]
        multi = "all" if len(gpus) > 1 else (f"{info.key}/1" if info.kind == "CPU" and info.compute_units > 1
                                              else None)
    if multi is not None:
        w, h, spp = (320, 180, 8) if args.quick or info.kind == "CPU" else (1920, 1080, 64)
        print(f"Several devices sharing each frame ({w}x{h}, {spp} spp, 4 bounces):", flush=True)
        result["multi_device"] = [multi_device_rates("cornell", cornell_box(), multi, w, h, spp, 4)]
    if args.only_multi:
        return _write(result, args.json)

    if not args.only_bvh:
        result["compile"] = compile_latency(info)

    meshes = {}
    for name in ("stanford-bunny", "nefertiti", "ogre", "beast"):
        path = Path(args.meshes) / f"{name}.obj"
        if path.exists():
            meshes[name] = load_obj(path)
    if "stanford-bunny" not in meshes:
        print(f"  (no meshes in {args.meshes}: real-mesh rows skipped)")
    result["missing_meshes"] = ["crytek-sponza (not in the shared mesh folder)"]

    print(f"BVH build (binned SAH, host CPU, {os.cpu_count()} cores; builders: {', '.join(bvh_builders())}):",
          flush=True)
    bvh_rows, built, grid = bvh_rows_for(meshes, big=not args.quick)
    result["bvh"] = bvh_rows
    if args.only_bvh:
        return _write(result, args.json)
    bvhs, scenes = {}, {}
    if grid is not None:
        bvhs["bunny-grid-1M"] = built["bunny-grid-1M"]
        scenes["bunny-grid-1M"] = grid_scene(grid)
        scenes["bunny-cornell"] = mesh_in_cornell_box(meshes["stanford-bunny"])
    scenes["cornell"] = cornell_box()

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

    _write(result, args.json)


def _write(result, path):
    if path:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(result, indent=2))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
