#!/usr/bin/env python3
"""Viewport edit-to-refresh latency: the time from an edit reaching the viewport session to its first refreshed
image (the coarse start level) and to its first full-resolution image, per kind of edit.

Edits: the view moved (VIEW: restart only), a material's colour, a light's power and the world's colour
(SHADING: new shading buffers), an object moved (GEOMETRY: its mesh BVH rebuilt, scene uploaded), or in the instanced scene an instance
moved (GEOMETRY: a new top level over the cached mesh BVHs). Scenes: the Cornell box, bunny-grid-1M (1.04 M
triangles, as in scripts/benchmark.py) and bunny-instances-1M (the same grid as 15 instances of one bunny). This is the core session only: in Blender the scene export for
SHADING and GEOMETRY edits comes on top (see docs/benchmarks.md). Not a test: nothing is asserted.

    .venv/bin/python scripts/benchmark_viewport.py --json out/viewport-cpu.json
"""

import argparse
import dataclasses
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchmark import fit_into_box, grid_of, grid_scene  # noqa: E402
from addon.core import RenderSettings, get_device, look_at  # noqa: E402
from addon.core import viewport as vp  # noqa: E402
from addon.core.procedural import cornell_box, load_obj  # noqa: E402
from addon.core.scene import instance_table  # noqa: E402


def edits(scene):
    """(name, action, scene after the edit or None, view change or None) for each kind of edit, applied to the
    scene as it is after the previous one (so each one is a real change)."""
    cam = scene.camera
    moved_cam = dataclasses.replace(cam, matrix_world=np.array(cam.matrix_world) @ _translation(0.05, 0.02, 0.0))
    recoloured = dataclasses.replace(scene, material_albedo=np.asarray(scene.material_albedo) * np.float32([0.5, 1, 1]))
    lights = scene.lights.copy()
    lights["color"][:, :3] *= 0.7
    relit = dataclasses.replace(recoloured, lights=lights)
    tris = relit.triangles.copy()
    n = len(tris)
    tris[n // 2:] += np.array([0.01, 0.0, 0.0], np.float32)  # half the triangles move a little
    # The world's colour changed (SHADING: the world is a shading buffer, as a material).
    reworlded = dataclasses.replace(relit, world_color=np.asarray(relit.world_color, np.float32) + 0.05)
    relit = reworlded
    out = [("view", vp.VIEW, None, moved_cam), ("material", vp.SHADING, recoloured, None),
           ("light", vp.SHADING, dataclasses.replace(reworlded, world_color=recoloured.world_color), None),
           ("world", vp.SHADING, reworlded, None)]
    if scene.instances is not None and len(scene.instances) > 1:
        # An instanced object moved: a new matrix, the same mesh (the top level alone is rebuilt).
        instances = relit.instances.copy()
        instances["matrix"][0] = instances["matrix"][0] @ _translation(0.01, 0.0, 0.0)
        return out + [("instance moved", vp.GEOMETRY, dataclasses.replace(relit, instances=instances), None)]
    moved = dataclasses.replace(relit, triangles=tris)
    return out + [("object moved", vp.GEOMETRY, moved, None)]


def _translation(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def measure(name, scene, device, width, height, repeats):
    settings = vp.ViewportSettings(RenderSettings(samples=4, max_bounces=4), pixel_size=1, start_resolution=64)
    session = vp.ViewportSession(device, settings)
    rows = []
    try:
        start = time.perf_counter()
        session.update(vp.GEOMETRY, scene)
        generation = session.set_view(vp.View(scene.camera, width, height))
        session.wait_for(lambda s: (s._image is not None and s._image.generation == generation) or s.error, 600)
        if session.error:
            raise RuntimeError(session.error)
        print(f"  {name}: first image after {time.perf_counter() - start:.3f} s (BVH, upload, kernels)")
        for edit, action, edited, view in edits(scene):
            firsts, fulls = [], []
            for r in range(repeats):
                # Alternate between the scene before and after the edit so that every repeat changes something.
                target_scene = edited if r % 2 == 0 else scene
                target_view = view if r % 2 == 0 else scene.camera
                session.wait_for(lambda s: s.phase in ("done", "sampling"), 600)
                t0 = time.perf_counter()
                if view is not None:
                    gen = session.set_view(vp.View(target_view, width, height))
                else:
                    gen = session.update(action, target_scene)
                seen = {}

                def progressed(s):
                    im = s._image
                    if im is not None and im.generation == gen:
                        seen.setdefault("first", time.perf_counter() - t0)
                        if im.final_level:
                            seen["full"] = time.perf_counter() - t0
                            return True
                    return bool(s.error)

                session.wait_for(progressed, 600)
                firsts.append(seen["first"])
                fulls.append(seen["full"])
            # The scene the session holds is `scene` again after an even number of repeats; keep going from it.
            row = {"scene": name, "edit": edit, "action": vp.ACTION_NAMES[action], "triangles": scene.triangle_count,
                   "region": [width, height], "first_image_s": statistics.median(firsts),
                   "full_resolution_s": statistics.median(fulls), "repeats": repeats}
            rows.append(row)
            print(f"  {name:<14} {edit:<13} ({row['action']:<8}) first image {row['first_image_s']*1e3:8.1f} ms"
                  f"   full resolution {row['full_resolution_s']*1e3:8.1f} ms")
    finally:
        session.stop()
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--repeats", type=int, default=4, help="even, so the scene ends as it began")
    ap.add_argument("--meshes", default=str(Path(__file__).resolve().parents[2] / "shared" / "meshes"))
    ap.add_argument("--quick", action="store_true", help="the Cornell box only")
    args = ap.parse_args()
    device = get_device()
    print(f"device: {device.info.label}; region {args.width}x{args.height}, start resolution 64")
    scenes = [("cornell", cornell_box())]
    bunny = Path(args.meshes) / "stanford-bunny.obj"
    if not args.quick and bunny.exists():
        one = fit_into_box(load_obj(bunny), np.zeros(3), 1.0)
        grid = grid_scene(grid_of(one, 15))
        scenes.append(("bunny-grid-1M", grid))
        # The same grid as 15 instances of one bunny mesh (grid_of's spacing and order).
        side = int(np.ceil(np.sqrt(15)))
        size = (one.reshape(-1, 3).max(0) - one.reshape(-1, 3).min(0)).max() * 1.1
        matrices = [_translation((i % side) * size, (i // side) * size, 0.0) for i in range(15)]
        scenes.append(("bunny-instances-1M", dataclasses.replace(
            grid, triangles=one, normals=None, uvs=None, material_ids=None, meshes=np.array([[0, len(one)]]),
            instances=instance_table([0] * 15, matrices))))
    rows = []
    for name, scene in scenes:
        rows += measure(name, scene, device, args.width, args.height, args.repeats)
    result = {"device": device.info.label, "host": platform.node(), "python": platform.python_version(),
              "numpy": np.__version__, "rows": rows}
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
