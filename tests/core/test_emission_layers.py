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


def test_an_instance_whose_material_emits_under_layers_is_never_picked():
    """A mesh of two quads (slots 0 and 1) in two instances: the first gives slot 0 a plainly emitting material and
    slot 1 a dark one, the second slot 0 a material emitting through a coat and slot 1 the plain one. Every
    triangle is then ranked among the mesh's emitters, and each instance lists all four; the entries whose
    material there emits under layers (the second's first quad) carry no energy in the light tree, so light
    sampling never picks them and their MIS weight for rays is 1."""
    from addon.core.scene import instance_table
    instances = np.concatenate([instance_table([0], [np.eye(4)], slot_offset=0, slot_count=2),
                                instance_table([0], [np.eye(4)], slot_offset=2, slot_count=2)])
    closures = [[Closure()], [Closure()], [Closure(coat_weight=1.0, emits_under_layers=True)]]
    tris = np.concatenate([quad((0, 0, 1), (1, 0, 0), (0, 1, 0)), quad((2, 0, 1), (1, 0, 0), (0, 1, 0))])
    scene = SceneArrays(triangles=tris, material_ids=[0, 0, 1, 1], material_albedo=[[0.5] * 3] * 3,
                        material_emission=[[1, 1, 1], [0, 0, 0], [1, 1, 1]], closures=closures,
                        meshes=[[0, 4]], instances=instances, material_slots=[0, 1, 2, 0])
    sampling = build_light_sampling(scene.normalized())
    assert sampling.emissive_rank.tolist() == [0, 1, 2, 3] and sampling.first_emitter.tolist() == [0, 4]
    refs = sampling.tree["bounds_max"][:, 3].view(np.int32)
    energy = {int(-r - 1): float(e) for r, e in zip(refs, sampling.tree["bounds_min"][:, 3]) if r < 0}
    emitting = [k for k in range(8) if energy.get(k, 0.0) > 0]
    assert emitting == [0, 1, 6, 7]  # the first's plain quad and the second's plain quad
