#!/usr/bin/env python3
"""Equal-error benchmark: CLRT against Cycles CPU, both through bpy in one process, on scenes built in bpy.

For every scene both engines render the same .blend state at the same resolution, samples and light paths
(8 bounces of each kind, no clamping, no denoising, no adaptive sampling), each with its own seed, and the error
of each image is measured against a high-sample Cycles reference (cached under out/equal_error/, keyed by the
scene, resolution and reference samples). Printed per scene: MSE (mean over pixels and RGB channels), seconds
per sample (wall time of the whole render after a warm-up render, so scene sync and kernel builds are not
counted twice; the warm-up absorbs CLRT's kernel compile) and the efficiency

    efficiency = (t_Cycles x MSE_Cycles) / (t_CLRT x MSE_CLRT)

(> 1: CLRT reaches a given error sooner). The reference's own noise adds the same amount to both MSEs and so
pulls the ratio towards 1; it is printed (MSE of the reference / (ref spp / spp)) so it can be judged.

Not a test: nothing is asserted. Timings on a shared machine are noisy: compare numbers from one run, alternate the
engines (--repeats), and read the CPU-time columns too (the process's CPU seconds, all threads: what the render
cost, which other processes' load disturbs less than wall time).

    .venv/bin/python scripts/equal_error.py                     # every scene, 160x120, 64 spp, 1024-spp refs
    .venv/bin/python scripts/equal_error.py --scenes cornell --json out/ee.json
"""

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402

from tests.blender import scenes as S  # noqa: E402

BOUNCES = 8
SCENES = {}


def scene(fn):
    SCENES[fn.__name__] = fn
    return fn


def _world_color(sc, color, strength=1.0):
    bg = sc.world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*color, 1.0)
    bg.inputs["Strength"].default_value = strength


def _node_material(name, kind, **inputs):
    """A material of one BSDF node (ShaderNodeBsdfGlossy, ShaderNodeBsdfGlass, ...) with the given inputs."""
    mat, nodes, links, out = S.blank_material(name)
    node = nodes.new(kind)
    for key, value in inputs.items():
        node.inputs[key].default_value = value
    if hasattr(node, "distribution"):
        node.distribution = "MULTI_GGX"
    links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def _subdivided(kind, location, size, material, levels=2):
    if kind == "cube":
        bpy.ops.mesh.primitive_cube_add(size=size, location=location)
    else:
        bpy.ops.mesh.primitive_uv_sphere_add(radius=size, location=location)
    obj = bpy.context.object
    obj.modifiers.new("Subdivision", 'SUBSURF').levels = levels
    obj.data.shade_smooth()
    obj.data.materials.append(material)
    return obj


@scene
def cornell(w, h):
    """Closed box, white/red/green diffuse walls, a 0.6 m square area light under the ceiling."""
    return S.box_with_area_light(w, h)


@scene
def outdoor(w, h):
    """Floor with subdivided meshes under a sun (angle 2 deg), a light-blue constant sky and an orange point
    light of radius 0.1."""
    sc = S.empty_scene(w, h)
    _world_color(sc, (0.45, 0.6, 0.9), 0.6)
    v, f = S.quad(12.0)
    S.mesh_object("Floor", v, f, S.material("Floor", (0.7, 0.7, 0.7)))
    _subdivided("cube", (0, 0, 0.6), 1.0, S.material("Blob", (0.8, 0.3, 0.2)))
    _subdivided("sphere", (-1.4, 0.8, 0.5), 0.5, S.material("Ball", (0.2, 0.5, 0.8)))
    _subdivided("cube", (1.3, 1.2, 0.35), 0.7, S.material("Box", (0.6, 0.7, 0.3)), levels=1)
    S.add_light('SUN', (0, 0, 5), rotation=(math.radians(40), 0, math.radians(30)), energy=3.0,
                angle=math.radians(2))
    pt = S.add_light('POINT', (1.2, -1.2, 1.6), energy=200.0, shadow_soft_size=0.1)
    pt.data.color = (1.0, 0.5, 0.2)
    S.add_camera((3.0, -4.2, 2.6), (0, 0, 0.4), lens=35.0)
    return sc


def _sky_pixels(width=256, height=128, sun_elevation=35.0, sun_azimuth=60.0):
    """An equirectangular HDR sky (row 0 at the bottom): blue gradient above, grey ground below, and a sun of
    about 2 deg radius and radiance 5000 (it carries most of the map's power)."""
    v = (np.arange(height) + 0.5) / height
    u = (np.arange(width) + 0.5) / width
    elev = (v - 0.5) * np.pi
    phi = (0.5 - u) * 2 * np.pi
    el, ph = np.meshgrid(elev, phi, indexing="ij")
    d = np.stack([np.cos(el) * np.cos(ph), np.cos(el) * np.sin(ph), np.sin(el)], -1)
    up = np.clip(np.sin(el), 0, 1)[..., None]
    sky = (1 - up) * np.array([0.9, 0.95, 1.0]) + up * np.array([0.25, 0.45, 0.95])
    ground = np.array([0.25, 0.22, 0.2]) * np.ones_like(sky)
    px = np.where(el[..., None] > 0, sky, ground)
    se, sa = math.radians(sun_elevation), math.radians(sun_azimuth)
    sun = np.array([math.cos(se) * math.cos(sa), math.cos(se) * math.sin(sa), math.sin(se)])
    px[(d @ sun) > math.cos(math.radians(2.0))] = 5000.0 * np.array([1.0, 0.9, 0.8])
    return px.astype(np.float32)


@scene
def hdri_glossy_glass(w, h):
    """A glossy metal sphere, a smooth glass sphere and a rough gold cube on a diffuse floor under an HDR sky
    with a bright sun in the map."""
    sc = S.empty_scene(w, h)
    path = ROOT / "out" / "equal_error" / "sky.exr"
    path.parent.mkdir(parents=True, exist_ok=True)
    S.environment_world(sc, S.environment_image(path, _sky_pixels()), strength=1.0)
    v, f = S.quad(12.0)
    S.mesh_object("Floor", v, f, S.material("Floor", (0.6, 0.6, 0.6)))
    _subdivided("sphere", (-0.8, 0, 0.6), 0.6,
                _node_material("Metal", "ShaderNodeBsdfGlossy", Color=(0.9, 0.9, 0.9, 1), Roughness=0.15))
    _subdivided("sphere", (0.6, -0.4, 0.5), 0.5,
                _node_material("Glass", "ShaderNodeBsdfGlass", Color=(1, 1, 1, 1), Roughness=0.0, IOR=1.45))
    _subdivided("cube", (0.9, 1.0, 0.4), 0.8,
                _node_material("Gold", "ShaderNodeBsdfGlossy", Color=(1.0, 0.75, 0.3, 1), Roughness=0.4), levels=1)
    S.add_camera((0.5, -4.0, 1.8), (0, 0, 0.5), lens=35.0)
    return sc


@scene
def many_lights(w, h):
    """100 small coloured point lights (radius 0.03) in a 10 x 10 grid low over a floor with a few blocks,
    no world light."""
    sc = S.empty_scene(w, h)
    v, f = S.quad(12.0)
    S.mesh_object("Floor", v, f, S.material("Floor", (0.7, 0.7, 0.7)))
    for i, (x, y) in enumerate([(-1.5, 0.5), (0.0, -0.5), (1.5, 1.0)]):
        _subdivided("cube", (x, y, 0.3), 0.6, S.material(f"Block{i}", (0.7, 0.7, 0.7)), levels=1)
    rng = np.random.default_rng(7)
    for j in range(10):
        for i in range(10):
            light = S.add_light('POINT', (-4.5 + i, -4.5 + j, 0.25 + 0.5 * rng.random()),
                                energy=float(2.0 + 8.0 * rng.random()), shadow_soft_size=0.03)
            light.data.color = tuple(0.3 + 0.7 * rng.random(3))
    S.add_camera((0, -7.0, 4.0), (0, 0, 0), lens=30.0)
    return sc


def configure(sc, engine, samples, seed):
    sc.render.engine = engine
    if engine == 'CYCLES':
        c = sc.cycles
        c.samples = samples
        c.seed = seed
        c.max_bounces = c.diffuse_bounces = c.glossy_bounces = BOUNCES
        c.transmission_bounces = c.transparent_max_bounces = BOUNCES
        c.volume_bounces = 0
        c.caustics_reflective = c.caustics_refractive = True
        c.blur_glossy = 0.0
        c.use_denoising = False
        c.use_adaptive_sampling = False
        c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
        c.device = 'CPU'
    else:
        s = sc.clrt
        s.samples = samples
        s.seed = seed
        s.max_bounces = s.diffuse_bounces = s.glossy_bounces = s.transmission_bounces = BOUNCES
        s.sample_clamp_direct = s.sample_clamp_indirect = 0.0
        s.caustics_reflective = s.caustics_refractive = True  # the same Light Paths > Caustics as Cycles' above
        s.blur_glossy = 0.0


def render(sc, engine, samples, seed, out_dir, tag):
    configure(sc, engine, samples, seed)
    path = str(out_dir / f"{tag}-{engine.lower()}-{samples}-{seed}.exr")
    t, cpu = time.perf_counter(), time.process_time()
    img = S.render_configured(sc, path)["Combined"][..., :3]
    return img, time.perf_counter() - t, time.process_time() - cpu


def reference(name, sc, w, h, ref_spp, out_dir):
    cache = out_dir / f"ref-{name}-{w}x{h}-{ref_spp}.npy"
    if cache.exists():
        return np.load(cache), None
    img, secs, _ = render(sc, 'CYCLES', ref_spp, 987654, out_dir, name)
    np.save(cache, img)
    return img, secs


def mse(img, ref):
    return float(np.mean((img.astype(np.float64) - ref) ** 2))


def measure(name, w, h, spp, ref_spp, seeds, out_dir, repeats=1):
    """One scene's row. With repeats > 1 the engines' renders alternate (Cycles, CLRT, CLRT, Cycles, ...) that many
    times and the times are medians, so that load from other processes on a shared machine falls on both; the
    MSE comes from the first round (the images repeat)."""
    sc = SCENES[name](w, h)
    ref, ref_secs = reference(name, sc, w, h, ref_spp, out_dir)
    row = {"scene": name, "width": w, "height": h, "spp": spp, "ref_spp": ref_spp,
           "ref_seconds": ref_secs, "ref_mean": float(ref.mean()), "repeats": repeats}
    engines = ('CYCLES', 'CLRT')
    for engine in engines:
        render(sc, engine, 1, 1, out_dir, name)  # warm-up: kernel build, caches
    errs, times, cpu_times, means = ({e: [] for e in engines} for _ in range(4))
    for round_ in range(repeats):
        for engine in (engines if round_ % 2 == 0 else engines[::-1]):
            for seed in seeds:
                img, secs, cpu = render(sc, engine, spp, seed, out_dir, name)
                times[engine].append(secs)
                cpu_times[engine].append(cpu)
                if round_ == 0:
                    errs[engine].append(mse(img, ref))
                    means[engine].append(float(img.mean()))
    for engine in engines:
        seconds, cpu = float(np.median(times[engine])), float(np.median(cpu_times[engine]))
        row[engine.lower()] = {"mse": float(np.mean(errs[engine])), "mse_runs": errs[engine], "seconds": seconds,
                               "seconds_runs": times[engine], "seconds_per_sample": seconds / spp,
                               "cpu_seconds": cpu, "cpu_seconds_runs": cpu_times[engine],
                               "cpu_seconds_per_sample": cpu / spp, "mean": float(np.mean(means[engine]))}
    c, l = row["cycles"], row["clrt"]
    row["mse_ratio"] = l["mse"] / c["mse"]
    row["time_ratio"] = l["seconds"] / c["seconds"]
    row["efficiency"] = (c["seconds"] * c["mse"]) / (l["seconds"] * l["mse"])
    # The same with the process's CPU time (all its threads), which load from other processes disturbs less.
    row["cpu_time_ratio"] = l["cpu_seconds"] / c["cpu_seconds"]
    row["cpu_efficiency"] = (c["cpu_seconds"] * c["mse"]) / (l["cpu_seconds"] * l["mse"])
    print(f"  {name:<18} MSE Cycles {c['mse']:.3e} CLRT {l['mse']:.3e} (x{row['mse_ratio']:.2f})  "
          f"s/spp Cycles {c['seconds_per_sample']:.4f} CLRT {l['seconds_per_sample']:.4f} "
          f"(x{row['time_ratio']:.2f})  mean ref {row['ref_mean']:.4f} Cycles {c['mean']:.4f} "
          f"CLRT {l['mean']:.4f}  efficiency {row['efficiency']:.3f}  CPU s/spp Cycles {c['cpu_seconds_per_sample']:.4f} "
          f"CLRT {l['cpu_seconds_per_sample']:.4f} (x{row['cpu_time_ratio']:.2f}) CPU efficiency "
          f"{row['cpu_efficiency']:.3f}", flush=True)
    return row


def run(names, w=160, h=120, spp=64, ref_spp=1024, seeds=(11,), out_dir=None, repeats=1):
    out_dir = Path(out_dir or ROOT / "out" / "equal_error")
    out_dir.mkdir(parents=True, exist_ok=True)
    import addon
    addon.register()
    try:
        print(f"Equal error against Cycles {bpy.app.version_string} CPU ({os.cpu_count()} CPU threads; load average "
              f"{os.getloadavg()}), "
              f"{w}x{h}, {spp} spp, {BOUNCES} bounces of each kind, references {ref_spp} spp:", flush=True)
        rows = [measure(n, w, h, spp, ref_spp, seeds, out_dir, repeats) for n in names]
        print(f"load average at the end: {os.getloadavg()}", flush=True)
    finally:
        addon.unregister()
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", default=",".join(SCENES), help=f"comma-separated, from {', '.join(SCENES)}")
    ap.add_argument("--size", default="160x120")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--seeds", default="11", help="comma-separated seeds; MSE and time are averaged over them")
    ap.add_argument("--repeats", type=int, default=1,
                    help="alternate the engines' renders this many times; times are medians (a shared machine)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--out-dir", default=None, help="renders and cached references (default out/equal_error)")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    rows = run(args.scenes.split(","), w, h, args.spp, args.ref_spp, tuple(int(s) for s in args.seeds.split(",")),
               args.out_dir, args.repeats)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M:%S"), "rows": rows}, indent=2))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
