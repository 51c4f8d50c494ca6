#!/usr/bin/env python3
"""The GPU peer of the benchmark: Mitsuba 3's path integrator on the benchmark's own scenes, same resolution, spp
and path depth, timed the way scripts/benchmark.py times CLRT (a warm-up render with the same spp, so Mitsuba's
JIT kernels are compiled and cached, then the timed one). Not a test; prints and writes JSON.

    python3 scripts/peer_mitsuba.py --variant cuda_ad_rgb --json out/gpu/mitsuba.json [--meshes DIR]

Scenes are converted from CLRT's SceneArrays: triangles grouped by material into binary PLY meshes with a
diffuse BSDF of the material's base colour (the benchmark scenes are diffuse) and an area emitter where the
material emits; area lights become rectangles, suns directional emitters, the constant world a constant
emitter; the camera keeps its position, direction and horizontal field of view. Mitsuba's max_depth counts
path segments: CLRT's Max Bounces B (direct light at the first B + 1 hits) is max_depth B + 2.
"""

import argparse
import importlib.util
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from addon.core import gpu_types as gt  # noqa: E402


def _benchmark_module():
    spec = importlib.util.spec_from_file_location("clrt_benchmark", ROOT / "scripts" / "benchmark.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_ply(path, triangles):
    """Binary little-endian PLY of unindexed triangles (3 vertices each)."""
    n = len(triangles)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {3 * n}\nproperty float x\nproperty float y\n"
              f"property float z\nelement face {n}\nproperty list uchar int vertex_indices\nend_header\n")
    faces = np.zeros(n, np.dtype([("count", "u1"), ("idx", "<i4", 3)]))
    faces["count"] = 3
    faces["idx"] = np.arange(3 * n, dtype=np.int32).reshape(n, 3)
    with open(path, "wb") as f:
        f.write(header.encode())
        f.write(np.ascontiguousarray(triangles, "<f4").tobytes())
        f.write(faces.tobytes())


def to_mitsuba(scene, width, height, spp, max_bounces, folder):
    """A Mitsuba scene dict for a normalized SceneArrays."""
    import mitsuba as mi
    T = mi.ScalarTransform4f
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": max_bounces + 2, "rr_depth": 3 + 2}}
    closures = scene.closures
    for m in np.unique(scene.material_ids):
        tris = scene.triangles[scene.material_ids == m]
        path = Path(folder) / f"material_{m}.ply"
        write_ply(path, tris)
        colour = [float(c) for c in closures[m][0].base_color]
        shape = {"type": "ply", "filename": str(path), "face_normals": True,
                 "bsdf": {"type": "twosided", "bsdf": {"type": "diffuse",
                                                       "reflectance": {"type": "rgb", "value": colour}}}}
        emission = scene.material_emission[m]
        if emission.max() > 0:
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": emission.tolist()}}
        d[f"mesh_{m}"] = shape
    for k, light in enumerate(scene.lights):
        kind = int(light["position"][3:4].view(np.int32)[0]) & gt.LIGHT_TYPE_MASK
        colour = {"type": "rgb", "value": light["color"][:3].astype(float).tolist()}
        if kind == gt.LIGHT_AREA:
            p, n = light["position"][:3].astype(float), light["direction"][:3].astype(float)
            u, v = light["axis_u"][:3].astype(float), light["axis_v"][:3].astype(float)
            frame = np.eye(4)
            frame[:3, 0], frame[:3, 1], frame[:3, 2], frame[:3, 3] = u, v, n / np.linalg.norm(n), p
            d[f"light_{k}"] = {"type": "rectangle", "to_world": T(frame.tolist()),
                               "emitter": {"type": "area", "radiance": colour}}
        elif kind == gt.LIGHT_SUN:
            d[f"light_{k}"] = {"type": "directional", "direction": light["direction"][:3].astype(float).tolist(),
                               "irradiance": colour}
        else:
            d[f"light_{k}"] = {"type": "point", "position": light["position"][:3].astype(float).tolist(),
                               "intensity": colour}
    if scene.world_color.max() > 0:
        d["world"] = {"type": "constant", "radiance": {"type": "rgb", "value": scene.world_color.tolist()}}
    cam = scene.camera
    m = np.asarray(cam.matrix_world, np.float64)
    origin, forward, up = m[:3, 3], -m[:3, 2], m[:3, 1]
    fov = float(np.degrees(2 * np.arctan(0.5 * cam.sensor_width / cam.lens)))
    d["sensor"] = {"type": "perspective", "fov": fov, "fov_axis": "x", "near_clip": float(cam.clip_start),
                   "far_clip": float(cam.clip_end),
                   "to_world": T.look_at(origin=origin.tolist(), target=(origin + forward).tolist(), up=up.tolist()),
                   "sampler": {"type": "independent", "sample_count": spp},
                   "film": {"type": "hdrfilm", "width": width, "height": height, "pixel_format": "rgb"}}
    return d


def time_render(scene_dict, spp):
    import drjit as dr
    import mitsuba as mi
    scene = mi.load_dict(scene_dict)
    image = mi.render(scene, spp=spp)  # warm-up: JIT compilation and its cache
    dr.eval(image)
    dr.sync_thread()
    start = time.perf_counter()
    image = mi.render(scene, spp=spp, seed=1)
    dr.eval(image)
    dr.sync_thread()
    seconds = time.perf_counter() - start
    return seconds, np.array(image)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variant", default="cuda_ad_rgb")
    ap.add_argument("--meshes", default=str(ROOT.parent / "shared" / "meshes"))
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--bounces", type=int, default=4)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    import mitsuba as mi
    mi.set_variant(args.variant)
    bench = _benchmark_module()
    scenes = {"cornell": bench.cornell_box()}
    bunny_path = Path(args.meshes) / "stanford-bunny.obj"
    if bunny_path.exists():
        bunny = bench.load_obj(bunny_path)
        scenes["bunny-grid-1M"] = bench.grid_scene(bench.grid_of(bench.fit_into_box(bunny, np.zeros(3), 1.0), 15))
        scenes["bunny-cornell"] = bench.mesh_in_cornell_box(bunny)
    rows = []
    print(f"Mitsuba {mi.__version__} {args.variant}, {args.width}x{args.height}, {args.spp} spp, "
          f"{args.bounces} bounces (max_depth {args.bounces + 2})", flush=True)
    with tempfile.TemporaryDirectory() as folder:
        for name, scene in scenes.items():
            s = scene.normalized()
            seconds, image = time_render(to_mitsuba(s, args.width, args.height, args.spp, args.bounces, folder),
                                         args.spp)
            rate = args.spp / seconds
            print(f"  spp  {name:<22} {rate:.3f} samples/s ({args.width * args.height * rate / 1e6:.2f} Mpaths/s), "
                  f"image mean {float(image.mean()):.4f}", flush=True)
            rows.append({"scene": name, "samples_per_second": rate, "seconds": seconds, "mean": float(image.mean())})
    result = {"peer": f"mitsuba {mi.__version__} {args.variant}", "width": args.width, "height": args.height,
              "spp": args.spp, "max_bounces": args.bounces, "rows": rows}
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
