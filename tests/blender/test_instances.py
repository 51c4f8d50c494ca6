"""Instancing in bpy: collection instances (nested), geometry-nodes Instance on Points, an array of linked
duplicates and mirrored, non-uniformly scaled copies, exported as meshes read once plus instances, against
Cycles; hair particles as instances; and the host memory of 1000 instances of one mesh."""

import math
import tracemalloc

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender


def _collection(bpy, name, objects=()):
    coll = bpy.data.collections.new(name)
    for obj in objects:
        for c in list(obj.users_collection):
            c.objects.unlink(obj)
        coll.objects.link(obj)
    return coll


def _collection_instance(bpy, name, coll, location, rotation=(0, 0, 0), scale=(1, 1, 1), into=None):
    empty = bpy.data.objects.new(name, None)
    empty.instance_type = 'COLLECTION'
    empty.instance_collection = coll
    empty.location, empty.rotation_euler, empty.scale = location, rotation, scale
    (into or bpy.context.scene.collection).objects.link(empty)
    return empty


def _scatter(bpy, host_name, location, count_x, count_y, size, radius, mat=None):
    """A host object whose geometry nodes put an ico sphere on every point of a grid (Instance on Points)."""
    v, f = scenes.quad(0.1)
    host = scenes.mesh_object(host_name, v, f, location=location)
    tree = bpy.data.node_groups.new(host_name + "Tree", "GeometryNodeTree")
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes = tree.nodes
    grid = nodes.new("GeometryNodeMeshGrid")
    grid.inputs["Vertices X"].default_value, grid.inputs["Vertices Y"].default_value = count_x, count_y
    grid.inputs["Size X"].default_value = grid.inputs["Size Y"].default_value = size
    ico = nodes.new("GeometryNodeMeshIcoSphere")
    ico.inputs["Radius"].default_value = radius
    ico.inputs["Subdivisions"].default_value = 2
    inst = nodes.new("GeometryNodeInstanceOnPoints")
    out = nodes.new("NodeGroupOutput")
    last = ico.outputs["Mesh"]
    if mat is not None:
        setmat = nodes.new("GeometryNodeSetMaterial")
        setmat.inputs["Material"].default_value = mat
        tree.links.new(ico.outputs["Mesh"], setmat.inputs["Geometry"])
        last = setmat.outputs["Geometry"]
    tree.links.new(grid.outputs["Mesh"], inst.inputs["Points"])
    tree.links.new(last, inst.inputs["Instance"])
    tree.links.new(inst.outputs["Instances"], out.inputs[0])
    host.modifiers.new("Scatter", 'NODES').node_group = tree
    return host


def instanced_scene(bpy):
    """Measured against Cycles (two seeds each, 128 samples): means within 0.1%, worst block at 0.29 of its
    bound. A floor; a collection of a smooth ball, its mirrored squashed linked duplicate and a small emissive panel,
    instanced inside another collection that is itself instanced twice (nested, rotated, scaled); a row of five
    linked duplicates; a grid of geometry-nodes ico spheres."""
    scene = scenes.empty_scene(64, 48)
    v, f = scenes.quad(10.0)
    scenes.mesh_object("Floor", v, f, scenes.material("Floor", (0.6, 0.6, 0.6)))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.35, segments=24, ring_count=12, location=(0, 0, 0.35))
    ball = bpy.context.object
    ball.data.shade_smooth()
    ball.data.materials.append(scenes.material("Ball", (0.2, 0.4, 0.8)))
    mirrored = ball.copy()
    mirrored.location, mirrored.scale = (0.8, 0.0, 0.3), (-0.8, 1.2, 0.85)
    bpy.context.scene.collection.objects.link(mirrored)
    pv, pf = scenes.quad(0.3)
    panel = scenes.mesh_object("Panel", pv, pf, scenes.material("Glow", (1.0, 0.8, 0.6), emission=6.0,
                                                                   kind="EMISSION"), location=(0.4, -0.3, 1.0))
    parts = _collection(bpy, "Parts", [ball, mirrored, panel])
    group = _collection(bpy, "Group")
    _collection_instance(bpy, "PartsInGroup", parts, (0, 0, 0), rotation=(0, 0, math.radians(30)),
                         scale=(0.9, 0.9, 0.9), into=group)
    _collection_instance(bpy, "G1", group, (-1.6, 0.6, 0))
    _collection_instance(bpy, "G2", group, (1.3, 0.9, 0), rotation=(0, 0, math.radians(-50)),
                         scale=(1.1, 0.8, 1.2))
    for i, x in enumerate(np.linspace(-2.0, 2.0, 5)):  # an array of linked duplicates
        dup = ball.copy()
        dup.location, dup.scale = (x, -1.4, 0.2), (0.55, 0.55, 0.55)
        bpy.context.scene.collection.objects.link(dup)
    _scatter(bpy, "Scatter", (0, 2.3, 0.12), 4, 3, 2.4, 0.12, scenes.material("Dots", (0.8, 0.3, 0.2)))
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(30), math.radians(15), 0), energy=2.5)
    scenes.add_camera((0, -6.0, 3.6), (0, 0.4, 0.3), lens=32.0)
    return scene


def test_instanced_scene_is_exported_once_per_mesh_and_matches_cycles(fresh, bpy_clrt):
    bpy = bpy_clrt
    from addon import export
    scene = instanced_scene(bpy)
    arrays, stats = export.export_scene(bpy.context.evaluated_depsgraph_get())
    s = arrays.normalized()
    # floor, ball, panel, the ico sphere, and the scatter host's own (empty: it outputs only instances) mesh:
    # each read once; four have triangles
    assert stats.meshes_read == 5 and len(s.meshes) == 4, stats
    # 2 groups x (ball + mirrored + panel) + 5 duplicates + 12 ico spheres + floor
    assert stats.objects == len(s.instances) == 2 * 3 + 5 + 12 + 1, stats
    dets = np.linalg.det(s.instances["matrix"][:, :3, :3])
    assert (dets < 0).sum() == 2  # the mirrored duplicate, in both groups
    assert stats.instanced_triangles > 3 * stats.triangles
    renders = [scenes.render(scene, e, 128, seed, bounces=2) for e in ("CLRT", "CYCLES") for seed in (1, 2)]
    compare.compare(*renders, "collection, nested, geometry-nodes and duplicate instances")


def _suzanne_instances(bpy, count):
    """`count` collection instances (on a grid) of one subdivided Suzanne (level 2: 15,744 triangles)."""
    scenes.empty_scene(32, 18)
    bpy.ops.mesh.primitive_monkey_add(size=0.4)
    monkey = bpy.context.object
    monkey.modifiers.new("Subdivision", 'SUBSURF').levels = 2
    coll = _collection(bpy, "Monkey", [monkey])
    side = int(math.ceil(math.sqrt(count)))
    for i in range(count):
        _collection_instance(bpy, f"M{i}", coll, ((i % side) - side / 2, (i // side) - side / 2, 0),
                             rotation=(0, 0, 0.1 * i))
    scenes.add_light('SUN', (0, 0, 5), energy=3.0)
    scenes.add_camera((0, -side, side), (0, 0, 0), lens=30.0)


def test_1000_instances_of_one_mesh_stay_within_a_memory_bound(fresh, bpy_clrt):
    """Export, normalisation and the two-level BVH of 1000 instances of a 15,744-triangle mesh (15.7 M instanced
    triangles) allocate little more than the one mesh: Python/numpy peak (tracemalloc) below 64 MiB, measured 10
    MiB; flattened, the triangles alone would take 15.7 M x 36 B = 540 MiB, the old export several GiB."""
    bpy = bpy_clrt
    from addon import export
    from addon.core.light_sampling import build_light_sampling
    from addon.core.scene_bvh import build_scene_bvh
    _suzanne_instances(bpy, 1000)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    tracemalloc.start()
    try:
        arrays, stats = export.export_scene(depsgraph)
        scene = arrays.normalized()
        sbvh = build_scene_bvh(scene)
        build_light_sampling(scene)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    print(f"\n1000 instances: peak {peak / 2 ** 20:.1f} MiB traced, {stats.triangles} triangles, "
          f"{stats.instanced_triangles} instanced")
    assert stats.triangles == 15744 and stats.instanced_triangles == 1000 * 15744
    assert sbvh.instance_count == 1000
    assert peak < 64 * 2 ** 20


def test_particle_instances_share_the_instanced_mesh(fresh, bpy_clrt):
    """Hair particles rendered as an object: every particle is an instance of the one instanced mesh, placed
    on the emitter's surface."""
    bpy = bpy_clrt
    from addon import export
    v, f = scenes.quad(4.0)
    emitter = scenes.mesh_object("Ground", v, f, scenes.material("Ground", (0.5, 0.5, 0.5)))
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=1, radius=0.1, location=(0, 0, -5))
    pebble = bpy.context.object
    emitter.modifiers.new("Pebbles", 'PARTICLE_SYSTEM')
    settings = emitter.particle_systems[0].settings
    settings.type = 'HAIR'
    settings.count = 40
    settings.render_type = 'OBJECT'
    settings.instance_object = pebble
    settings.particle_size = 1.0
    scenes.add_camera((0, -6, 4), (0, 0, 0))
    arrays, stats = export.export_scene(bpy.context.evaluated_depsgraph_get())
    s = arrays.normalized()
    pebble_mesh = [k for k, (first, count) in enumerate(s.meshes) if count == 20]
    assert len(pebble_mesh) == 1, s.meshes
    placed = s.instances[s.instances["mesh"] == pebble_mesh[0]]
    # the 40 particles, and the pebble object itself (below the ground, at z = -5)
    assert len(placed) == 41, len(placed)
    on_ground = placed[np.abs(placed["matrix"][:, 2, 3]) < 0.2]
    assert len(on_ground) == 40
    assert np.abs(on_ground["matrix"][:, :2, 3]).max() <= 2.0 + 1e-4  # on the 4 x 4 ground
    assert stats.meshes_read <= 3
