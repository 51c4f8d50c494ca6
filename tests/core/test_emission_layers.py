"""The host side of a Principled BSDF's emission seen through its coat and sheen (Closure.emits_under_layers):
the material record names the closure for the kernels (Material.info.w, kernels/shade.cl emission_through_layers)
and light sampling leaves such a view-dependent emitter to the rays. The attenuation itself is tested against
Cycles in tests/blender/test_principled_emission.py."""

import numpy as np

from addon.core import SceneArrays
from addon.core.light_sampling import build_light_sampling
from addon.core.materials import Closure, pack_materials
from addon.core.procedural import quad


def test_the_material_record_names_the_covering_closure():
    closures = [[Closure()], [Closure(kind="transparent"), Closure(coat_weight=1.0, emits_under_layers=True)]]
    materials, records, _ = pack_materials(closures, np.ones((2, 3)))
    # material 1's closures are records 1 and 2; the covering one is its second
    assert materials["info"][:, 3].tolist() == [-1, 2]
    assert len(records) == 3


def test_light_sampling_leaves_out_emission_under_layers():
    """Two emissive quads, the second's emission under a coat: only the first's two triangles are emitters."""
    tris = np.concatenate([quad((0, 0, 1), (1, 0, 0), (0, 1, 0)), quad((2, 0, 1), (1, 0, 0), (0, 1, 0))])
    closures = [[Closure()], [Closure(coat_weight=1.0, emits_under_layers=True)]]
    scene = SceneArrays(triangles=tris, material_ids=[0, 0, 1, 1], material_albedo=[[0.5] * 3] * 2,
                        material_emission=[[1, 1, 1], [1, 1, 1]], closures=closures).normalized()
    sampling = build_light_sampling(scene)
    assert sampling.emissive_rank.tolist() == [0, 1, -1, -1]
    plain = SceneArrays(triangles=tris, material_ids=[0, 0, 1, 1], material_albedo=[[0.5] * 3] * 2,
                        material_emission=[[1, 1, 1], [1, 1, 1]],
                        closures=[[Closure()], [Closure(coat_weight=1.0)]]).normalized()
    assert build_light_sampling(plain).emissive_rank.tolist() == [0, 1, 2, 3]  # ranks within the one mesh
