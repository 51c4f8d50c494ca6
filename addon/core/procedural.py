"""Procedural geometry and scenes built from core arrays: the demo, tests and benchmarks use them."""

from pathlib import Path

import numpy as np

from . import lights as L
from .camera import Camera, look_at
from .scene import SceneArrays


def quad(corner, edge_u, edge_v):
    """Two triangles spanning the parallelogram corner + [0,1] edge_u + [0,1] edge_v (normal edge_u x edge_v)."""
    c, u, v = (np.asarray(a, np.float32) for a in (corner, edge_u, edge_v))
    return np.array([[c, c + u, c + u + v], [c, c + u + v, c + v]], np.float32)


def uv_sphere(centre=(0, 0, 0), radius=1.0, rings=32, segments=64):
    """(N, 3, 3) triangles of a UV sphere and (N, 3, 3) smooth per-corner normals."""
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    n = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    a, b = n[:-1, :-1], n[1:, :-1]
    c, d = n[1:, 1:], n[:-1, 1:]
    normals = np.concatenate([np.stack([a, b, c], axis=2).reshape(-1, 3, 3),
                              np.stack([a, c, d], axis=2).reshape(-1, 3, 3)])
    # Drop the zero-area triangles at the poles.
    tris = normals * radius + np.asarray(centre, np.float64)
    area = np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    keep = area > 1e-12 * radius * radius
    return tris[keep].astype(np.float32), normals[keep].astype(np.float32)


def load_obj(path):
    """(N, 3, 3) float32 triangles of an OBJ file's faces (polygons fanned), ignoring everything but v and f."""
    verts, faces = [], []
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith("v "):
                verts.append(line.split()[1:4])
            elif line.startswith("f "):
                idx = [int(tok.split("/")[0]) for tok in line.split()[1:]]
                for k in range(1, len(idx) - 1):
                    faces.append((idx[0], idx[k], idx[k + 1]))
    v = np.asarray(verts, np.float64)
    f = np.asarray(faces, np.int64)
    f = np.where(f < 0, f + len(v), f - 1)  # OBJ indices are 1-based; negatives count from the end
    return v[f].astype(np.float32)


def cornell_box(with_spheres=True):
    """A Cornell-like box (2 units wide, floor at z=0) lit by a ceiling area light, camera looking in along +y."""
    white, red, green, black = 0, 1, 2, 3
    parts = [  # (triangles, material)
        (quad((-1, -1, 0), (2, 0, 0), (0, 2, 0)), white),  # floor
        (quad((-1, -1, 2), (0, 2, 0), (2, 0, 0)), white),  # ceiling
        (quad((-1, 1, 0), (2, 0, 0), (0, 0, 2)), white),  # back wall
        (quad((-1, -1, 0), (0, 2, 0), (0, 0, 2)), red),  # left wall
        (quad((1, -1, 0), (0, 0, 2), (0, 2, 0)), green),  # right wall
    ]
    tris = [p[0] for p in parts]
    normals = [None] * len(parts)
    mats = [np.full(len(p[0]), p[1], np.int32) for p in parts]
    if with_spheres:
        for centre, radius in (((-0.4, 0.3, 0.35), 0.35), ((0.45, -0.2, 0.3), 0.3)):
            t, n = uv_sphere(centre, radius, 24, 48)
            tris.append(t)
            normals.append(n)
            mats.append(np.full(len(t), white, np.int32))
    # A small emitting quad just under the ceiling: mesh emission as well as the analytic area light.
    lamp = quad((-0.25, -0.25, 1.999), (0, 0.5, 0), (0.5, 0, 0))
    tris.append(lamp)
    normals.append(None)
    mats.append(np.full(len(lamp), black, np.int32))
    all_tris = np.concatenate(tris)
    all_normals = np.concatenate([n if n is not None else _flat(t) for t, n in zip(tris, normals)])
    albedo = np.array([[0.73, 0.73, 0.73], [0.63, 0.065, 0.05], [0.14, 0.45, 0.091], [0, 0, 0]], np.float32)
    emission = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [6, 5, 4]], np.float32)  # the lamp matches the light
    light = L.area_light((0, 0, 1.99), (0, 0, -1), (1, 0, 0), 0.5, 0.5, (6, 5, 4))
    cam = Camera(matrix_world=look_at((0, -3.6, 1.0), (0, 0, 1.0)), lens=35.0)
    return SceneArrays(triangles=all_tris, normals=all_normals, material_ids=np.concatenate(mats),
                       material_albedo=albedo, material_emission=emission, lights=L.light_table([light]),
                       camera=cam, world_color=np.zeros(3, np.float32))


def _flat(tris):
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return np.repeat(n[:, None, :], 3, axis=1).astype(np.float32)


def shared_mesh(name):
    """Path of a mesh in the project's shared folder (../shared/meshes beside the repository), or None."""
    root = Path(__file__).resolve().parents[3]
    path = root / "shared" / "meshes" / name
    return path if path.exists() else None
