"""The Principled material arrays of SceneArrays: defaults (a pure Lambertian surface), validation, the .npz round
trip and the device records they become."""

import numpy as np
import pytest

from addon.core import SceneArrays, SceneError
from addon.core.integrator import material_records
from addon.core.procedural import cornell_box, quad

NAMES = ("material_metallic", "material_roughness", "material_ior", "material_specular_ior_level")


def test_defaults_are_pure_lambert():
    s = SceneArrays(triangles=quad((0, 0, 0), (1, 0, 0), (0, 1, 0)), material_albedo=[[0.5] * 3, [0.2] * 3],
                    material_emission=[[0] * 3] * 2).normalized()
    for name in NAMES:
        assert getattr(s, name).shape == (2,) and getattr(s, name).dtype == np.float32
    assert np.all(s.material_metallic == 0) and np.all(s.material_specular_ior_level == 0)
    assert np.all(s.material_ior == 1.5)


def test_round_trip_and_records(tmp_path):
    scene = cornell_box()
    m = scene.material_count
    scene.material_metallic = np.linspace(0, 1, m)
    scene.material_roughness = np.linspace(0.1, 0.9, m)
    scene.material_ior = np.linspace(1.3, 2.0, m)
    scene.material_specular_ior_level = np.linspace(0, 1, m)
    scene.save(tmp_path / "s.npz")
    back = SceneArrays.load(tmp_path / "s.npz")
    ref = scene.normalized()
    for name in NAMES:
        assert np.array_equal(getattr(back, name), getattr(ref, name)), name
    materials, closures, _ = material_records(back)
    np.testing.assert_array_equal(materials["closures"][:, :2], np.stack([np.arange(m), np.ones(m)], axis=1))
    np.testing.assert_array_equal(materials["emission"][:, :3], ref.material_emission)
    np.testing.assert_array_equal(closures["base"][:, 3], ref.material_metallic)
    np.testing.assert_array_equal(closures["specular"][:, 0], ref.material_roughness)
    np.testing.assert_array_equal(closures["specular"][:, 1], ref.material_ior)
    np.testing.assert_array_equal(closures["specular"][:, 2], ref.material_specular_ior_level)
    np.testing.assert_array_equal(closures["base"][:, :3], ref.material_albedo)


def test_files_without_the_arrays_load_with_defaults(tmp_path):
    scene = cornell_box()
    scene.save(tmp_path / "s.npz")
    with np.load(tmp_path / "s.npz") as z:
        old = {k: z[k] for k in z.files if k not in NAMES}
    np.savez(tmp_path / "old.npz", **old)
    back = SceneArrays.load(tmp_path / "old.npz")
    assert np.all(back.material_specular_ior_level == 0)


def test_validation():
    tris = quad((0, 0, 0), (1, 0, 0), (0, 1, 0))
    with pytest.raises(SceneError, match="material_metallic must have shape"):
        SceneArrays(triangles=tris, material_metallic=[0.0, 1.0]).normalized()
    with pytest.raises(SceneError, match="NaN"):
        SceneArrays(triangles=tris, material_roughness=[np.nan]).normalized()
    with pytest.raises(SceneError, match="positive"):
        SceneArrays(triangles=tris, material_ior=[0.0]).normalized()
