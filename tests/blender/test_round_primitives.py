"""Point clouds and hair curves (issue #28) against Cycles in the same run.

- A Point Cloud (a geometry-nodes Mesh to Points whose radius is a per-point attribute) of spheres of four radii on
  a floor, under a sun and a grey world, Principled BSDF (diffuse and glossy).
- A grid of straight hair curves on a sphere (a Curves object, each hair along the sphere's normal, radius tapering
  along it), as Cycles' 3D curves, with a Principled BSDF.

The straight hairs (side) leave the curve's interpolation out: only the round tube, its radius along the
curve and its shading normal enter. The bent ones (each hair's two middle points pushed 0.3 sideways, a hook)
test the tessellation: Catmull-Rom through the points, 8 pieces per span, passes (worst block 0.68 of its bound),
while straight pieces between the points fail (an 8x8 block at 1.07x its bound).

Tolerance: compare.py's bound (whole image, quadrants, 32/16/8-pixel blocks per channel within 5 sigma of both
engines' noise + 1%); the noise ratios are measured into compare.MEASURED_NOISE_RATIO.
"""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SIZE = 48
SAMPLES = 32


def _principled(name, colour, roughness, metallic=0.0, info=None):
    """A Principled BSDF material; `info` (node type, output name) drives its Base Color (a float: grey)."""
    mat, nodes, links, out = scenes.blank_material(name)
    node = nodes.new("ShaderNodeBsdfPrincipled")
    node.inputs["Base Color"].default_value = (*colour, 1)
    node.inputs["Roughness"].default_value = roughness
    node.inputs["Metallic"].default_value = metallic
    if info is not None:
        source = nodes.new(info[0])
        links.new(source.outputs[info[1]], node.inputs["Base Color"])
    links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def _lighting(scene):
    scenes.add_light('SUN', (0, 0, 5), rotation=(math.radians(35), 0, math.radians(25)), energy=3.0, angle=0.1)
    background = scene.world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (0.4, 0.45, 0.5, 1)
    background.inputs["Strength"].default_value = 1.0


def point_cloud_scene(info=None):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    _lighting(scene)
    scenes.mesh_object("Floor", *scenes.quad(8.0), mat=_principled("Floor", (0.6, 0.6, 0.6), 0.8))
    grid = [(x, y, 0.0) for y in np.linspace(-1.2, 1.2, 4) for x in np.linspace(-1.2, 1.2, 4)]
    radii = [0.12 + 0.08 * (k % 4) for k in range(len(grid))]
    mesh = bpy.data.meshes.new("Points")
    mesh.from_pydata([(x, y, r) for (x, y, _), r in zip(grid, radii)], [], [])
    attr = mesh.attributes.new("point_radius", 'FLOAT', 'POINT')
    attr.data.foreach_set("value", radii)
    obj = bpy.data.objects.new("Points", mesh)
    scene.collection.objects.link(obj)
    tree = bpy.data.node_groups.new("MeshToPoints", 'GeometryNodeTree')
    tree.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
    tree.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    nodes, links = tree.nodes, tree.links
    gin, gout = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    to_points = nodes.new("GeometryNodeMeshToPoints")
    radius = nodes.new("GeometryNodeInputNamedAttribute")
    radius.data_type = 'FLOAT'
    radius.inputs["Name"].default_value = "point_radius"
    set_material = nodes.new("GeometryNodeSetMaterial")
    set_material.inputs["Material"].default_value = _principled("Points", (0.8, 0.3, 0.1), 0.35, info=info)
    links.new(gin.outputs[0], to_points.inputs["Mesh"])
    links.new(radius.outputs["Attribute"], to_points.inputs["Radius"])
    links.new(to_points.outputs["Points"], set_material.inputs["Geometry"])
    links.new(set_material.outputs["Geometry"], gout.inputs[0])
    modifier = obj.modifiers.new("Points", 'NODES')
    modifier.node_group = tree
    scenes.add_camera((0.0, -4.5, 3.2), (0, 0, 0.1), lens=40.0)
    return scene


def hair_scene(view, info=None):
    import bpy
    scene = scenes.empty_scene(SIZE, SIZE)
    _lighting(scene)
    scene.cycles_curves.shape = 'THICK'  # Cycles' 3D curves: round tubes, as CLRT's
    scenes.mesh_object("Floor", *scenes.quad(8.0, z=-1.0), mat=_principled("Floor", (0.5, 0.5, 0.5), 0.8))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, segments=32, ring_count=16)
    sphere = bpy.context.active_object
    sphere.data.shade_smooth()
    sphere.data.materials.append(_principled("Skin", (0.7, 0.6, 0.5), 0.6))
    # roots on a latitude/longitude grid of the upper part of the sphere, each hair straight along its normal
    roots = []
    for theta in np.linspace(0.25, 2.0, 8):
        for phi in np.linspace(0.0, 2 * np.pi, 16, endpoint=False):
            roots.append((np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)))
    roots = np.array(roots)
    along = np.linspace(0, 1, 4)
    points = roots[:, None] * (0.6 + 0.45 * along)[None, :, None]
    if view == "bent":  # each hair's middle points pushed sideways (around Z): a hook, far from its polyline
        side = np.cross(roots, (0.0, 0.0, 1.0))
        side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-9)
        points = points + 0.3 * np.array([0.0, 1.0, 1.0, 0.0])[None, :, None] * side[:, None]
    points = points.reshape(-1, 3)
    radius = np.tile(np.linspace(0.03, 0.012, 4), roots.shape[0])
    curves = bpy.data.hair_curves.new("Hair")
    curves.add_curves([4] * roots.shape[0])
    curves.position_data.foreach_set("vector", points.astype(np.float32).ravel())
    attr = curves.attributes.get("radius") or curves.attributes.new("radius", 'FLOAT', 'POINT')
    attr.data.foreach_set("value", radius.astype(np.float32))
    curves.materials.append(_principled("Hair", (0.25, 0.12, 0.05), 0.4, info=info))
    obj = bpy.data.objects.new("Hair", curves)
    scene.collection.objects.link(obj)
    if view == "side":
        scenes.add_camera((0.0, -4.0, 0.4), (0, 0, 0.1), lens=45.0)
    elif view == "bent":
        scenes.add_camera((0.0, -2.2, 2.0), (0, 0, 0.4), lens=40.0)
    else:
        scenes.add_camera((0.0, -2.0, 3.8), (0, 0, 0.2), lens=45.0)
    return scene


def _renders(scene):
    return [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=3)
            for engine in ('CLRT', 'CYCLES') for seed in (1, 2)]


def _exported_round(bpy):
    """(round primitives, the mesh's material) of the one round mesh the export holds."""
    from addon.core import round_primitives as rp
    from addon.export import export_scene
    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    s = arrays.normalized()
    assert s.has_round_primitives, "the export holds no point cloud or curves"
    (k,) = np.flatnonzero(s.mesh_kinds == rp.MESH_ROUND)
    first, count = s.meshes[k]
    return s.round_primitives[first:first + count], s, stats


def test_point_cloud_spheres_match_cycles(fresh, bpy_clrt):
    scene = point_cloud_scene()
    prims, _, _ = _exported_round(bpy_clrt)
    # 16 spheres (a == b) with the four per-point radii, centred where the points are
    assert prims.shape == (16, 8) and np.array_equal(prims[:, 0:4], prims[:, 4:8])
    assert np.allclose(sorted(set(np.round(prims[:, 3], 4))), [0.12, 0.2, 0.28, 0.36])
    assert np.allclose(prims[:, 2], prims[:, 3])
    ca, cb, ya, yb = _renders(scene)
    compare.compare(ca, cb, ya, yb, "point cloud spheres")


@pytest.mark.parametrize("view", ["side", "bent"])
def test_hair_curves_on_a_sphere_match_cycles(fresh, bpy_clrt, view):
    scene = hair_scene(view)
    prims, _, _ = _exported_round(bpy_clrt)
    # 128 hairs of 3 spans, each span CURVE_SEGMENTS_PER_SPAN straight pieces joined end to end, radius 0.03 -> 0.012
    from addon.core.round_primitives import CURVE_SEGMENTS_PER_SPAN
    assert prims.shape == (128 * 3 * CURVE_SEGMENTS_PER_SPAN, 8)
    assert np.isclose(prims[:, 3].max(), 0.03) and np.isclose(prims[:, 7].min(), 0.012)
    ca, cb, ya, yb = _renders(scene)
    compare.compare(ca, cb, ya, yb, f"hair curves on a sphere {view}")


def test_point_info_and_hair_info_match_cycles(fresh, bpy_clrt):
    """Point Info > Radius as the spheres' Base Color (grey 0.12 to 0.36 by point), Point Info > Position as it (each
    sphere the colour of its centre, constant over it) and Hair Info > Intercept as the
    hairs' (black at the root to white at the tip; bent hairs, so the intercept follows the tessellated curve)."""
    scene = point_cloud_scene(info=("ShaderNodePointInfo", "Radius"))
    compare.compare(*_renders(scene), "Point Info Radius as colour")
    scene = point_cloud_scene(info=("ShaderNodePointInfo", "Position"))
    compare.compare(*_renders(scene), "Point Info Position as colour")
    scene = hair_scene("bent", info=("ShaderNodeHairInfo", "Intercept"))
    compare.compare(*_renders(scene), "Hair Info Intercept as colour")


def test_particle_hair_and_ribbons_warn(fresh, bpy_clrt):
    """Particle-system hair is not exported (the depsgraph gives no Curves for it): the report says so; and curves
    under Cycles' default Rounded Ribbons shape say they render as 3D curves."""
    import bpy
    from addon.export import export_scene
    scene = hair_scene("side")
    scene.cycles_curves.shape = 'RIBBONS'
    bpy.ops.mesh.primitive_plane_add(size=1.0, location=(0, 0, -0.9))
    plane = bpy.context.active_object
    modifier = plane.modifiers.new("Hair", 'PARTICLE_SYSTEM')
    modifier.particle_system.settings.type = 'HAIR'
    _, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert any("particle hair" in w and plane.name in w for w in stats.warnings), stats.warnings
    assert any("Rounded Ribbons" in w for w in stats.warnings), stats.warnings
    scene.cycles_curves.shape = 'THICK'
    _, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert not any("Rounded Ribbons" in w for w in stats.warnings), stats.warnings
