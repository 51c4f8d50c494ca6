#!/usr/bin/env python3
"""The determinism scenes: the guard that keeps refactors bit-identical.

Renders a fixed set of core scenes (no Blender) that between them reach every kernel path CLRT has: area, point,
spot and sun lights, emissive triangles, a textured world, Principled, metal, glass, coat, Transparent, Mix and
textured weights, normal maps, data passes. `--save DIR` writes each pass of each scene as .npy; `--check DIR`
renders again and says which differ, bit for bit (exit 1 if any). Run --save before a refactor and --check after
each step, on the same device:

    .venv/bin/python scripts/determinism.py --save out/determinism
    .venv/bin/python scripts/determinism.py --check out/determinism
"""

import argparse
import hashlib
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from addon.core import Renderer, RenderSettings, get_device  # noqa: E402
from addon.core import lights as L  # noqa: E402
from addon.core.camera import Camera, look_at  # noqa: E402
from addon.core.materials import Closure, TextureRef  # noqa: E402
from addon.core.procedural import cornell_box, quad, uv_sphere, _flat  # noqa: E402
from addon.core.scene import SceneArrays  # noqa: E402
from addon.core.textures import Texture  # noqa: E402


def _checker(n=8, a=(0.9, 0.2, 0.1, 1.0), b=(0.1, 0.3, 0.8, 0.3)):
    ij = np.add.outer(np.arange(n), np.arange(n)) % 2
    return np.where(ij[..., None] == 0, np.asarray(a, np.float32), np.asarray(b, np.float32)).astype(np.float32)


def _sky(w=32, h=16):
    v = np.linspace(0, 1, h)[:, None, None]
    px = np.concatenate([np.broadcast_to(0.2 + 0.8 * v, (h, w, 1)), np.broadcast_to(0.3 + 0.5 * v, (h, w, 1)),
                         np.broadcast_to(0.6 + 0.4 * v, (h, w, 1)), np.ones((h, w, 1))], axis=2).astype(np.float32)
    px[h - 4:h - 2, 5:7, :3] = 40.0  # a small bright sun in the map
    return px


def materials_scene():
    """Spheres of every closure kind on a textured floor under a textured world, lit by every analytic light."""
    tris, normals, mats, uvs = [], [], [], []

    def add(t, n, m, uv=None):
        tris.append(t)
        normals.append(_flat(t) if n is None else n)
        mats.append(np.full(len(t), m, np.int32))
        uvs.append(np.zeros((len(t), 3, 2), np.float32) if uv is None else uv)

    floor = quad((-3, -3, 0), (6, 0, 0), (0, 6, 0))
    add(floor, None, 0, np.array([[[0, 0], [4, 0], [4, 4]], [[0, 0], [4, 4], [0, 4]]], np.float32))
    for m, centre in enumerate(((-1.6, 0, 0.5), (-0.55, 0, 0.5), (0.55, 0, 0.5), (1.6, 0, 0.5), (0, 1.2, 0.5)), 1):
        t, n = uv_sphere(centre, 0.5, 12, 24)
        add(t, n, m)
    lamp = quad((-0.3, 2.5, 1.5), (0.6, 0, 0), (0, 0, 0.6))
    add(lamp, None, 6)
    textures = [Texture(_checker(), "Closest", "REPEAT", srgb=True),
                Texture(np.dstack([np.full((4, 4, 2), 0.5, np.float32), np.ones((4, 4, 2), np.float32)]) *
                        np.array([1, 1, 1, 1], np.float32), "Linear", "REPEAT"),
                Texture(_sky(), "Linear", "REPEAT")]
    closures = [
        [Closure(base_color_texture=TextureRef(0), specular_ior_level=0.5, roughness=0.4,
                 normal_texture=TextureRef(1), multiscatter=True)],
        [Closure(base_color=(0.9, 0.6, 0.2), metallic=1.0, roughness=0.3, multiscatter=True)],
        [Closure(kind="glass", base_color=(0.9, 1.0, 0.9), roughness=0.0, ior=1.45)],
        [Closure(base_color=(0.2, 0.5, 0.8), specular_ior_level=0.5, coat_weight=1.0, coat_roughness=0.1,
                 transmission=0.0, roughness=0.6),
         Closure(kind="transparent", weight=0.0, weight_texture=TextureRef(0, alpha=True), weight_invert=True)],
        [Closure(base_color=(0.8, 0.8, 0.8), weight=0.5),
         Closure(kind="refraction", base_color=(1, 1, 1), roughness=0.2, ior=1.3, weight=0.5)],
        [Closure(base_color=(0.8, 0.2, 0.2), transmission=1.0, roughness=0.25, ior=1.5)],
        [Closure(base_color=(0, 0, 0))],
    ]
    albedo = np.array([[0.5, 0.5, 0.5], [0.9, 0.6, 0.2], [0.9, 1, 0.9], [0.2, 0.5, 0.8], [0.8, 0.8, 0.8],
                       [0.8, 0.2, 0.2], [0, 0, 0]], np.float32)
    emission = np.zeros_like(albedo)
    emission[6] = (8, 7, 6)
    lights = L.light_table([
        L.point_light((2, -2, 3), (60, 50, 40), radius=0.2),
        L.spot_light((-2, -2, 3), (0.5, 0.5, -1), (80, 80, 100), np.radians(50), 0.2),
        L.sun_light((0.3, 0.4, -1), (2, 2, 1.8), angle=np.radians(3)),
        L.area_light((0, -1.5, 2.5), (0, 0.3, -1), (1, 0, 0), 0.8, 0.4, (5, 5, 5), shape="ELLIPSE"),
    ])
    cam = Camera(matrix_world=look_at((0, -5, 2.2), (0, 0, 0.5)), lens=40.0)
    return SceneArrays(triangles=np.concatenate(tris), normals=np.concatenate(normals),
                       uvs=np.concatenate(uvs), material_ids=np.concatenate(mats), material_albedo=albedo,
                       material_emission=emission, lights=lights, camera=cam, world_color=np.full(3, 0.5, np.float32),
                       closures=closures, textures=textures, world_texture=2)


SCENES = {
    "cornell": (cornell_box, dict(width=48, height=36, samples=4, seed=3)),
    "materials": (materials_scene, dict(width=48, height=32, samples=4, seed=5, filter_width=1.5)),
    "materials_clamped": (materials_scene, dict(width=32, height=24, samples=2, seed=7, max_bounces=3,
                                                max_glossy_bounces=2, clamp_direct=2.0, clamp_indirect=0.5,
                                                transparent_film=True, region=(4, 2, 28, 20))),
    "materials_caustics": (materials_scene, dict(width=32, height=24, samples=2, seed=9, filter_glossy=1.0,
                                                 caustics_reflective=False)),
}


def render_passes(device):
    out = {}
    for name, (make, opts) in SCENES.items():
        film = Renderer(make(), device).render(RenderSettings(**opts))
        out[name] = {"combined": film.read_combined(), "albedo": film.read_albedo(), "normal": film.read_normal(),
                     "depth": film.read_depth(1e10)}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", metavar="DIR")
    group.add_argument("--check", metavar="DIR")
    ap.add_argument("--device", default=None)
    args = ap.parse_args()
    device = get_device(args.device)
    passes = render_passes(device)
    folder = Path(args.save or args.check)
    bad = 0
    for scene, images in passes.items():
        for name, image in images.items():
            path = folder / f"{scene}.{name}.npy"
            digest = hashlib.sha256(np.ascontiguousarray(image).tobytes()).hexdigest()[:16]
            if args.save:
                folder.mkdir(parents=True, exist_ok=True)
                np.save(path, image)
                print(f"{scene:18s} {name:9s} {digest}  mean {float(np.mean(image[..., :3])):.6f}")
                continue
            ref = np.load(path)
            same = ref.shape == image.shape and ref.tobytes() == image.tobytes()
            if not same:
                bad += 1
                diff = np.abs(ref.astype(np.float64) - image) if ref.shape == image.shape else None
                where = f"{int((diff > 0).any(axis=-1).sum())} pixels, max {diff.max():.3g}" if diff is not None \
                    else f"shape {ref.shape} -> {image.shape}"
                print(f"DIFFERS {scene} {name}: {where}")
            else:
                print(f"same    {scene:18s} {name:9s} {digest}")
    print(f"on {device.name}: " + ("saved" if args.save else ("all bit-identical" if not bad else f"{bad} differ")))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
