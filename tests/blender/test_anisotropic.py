"""Anisotropic GGX (issue #24) against Cycles: a metal plane seen straight down by an orthographic camera, lit by a
small sphere light above one side, so its highlight sits where the plane's default tangent (Cycles' radial tangent
about the object's Z, unlinked Tangent input) runs along the image's y. The Principled BSDF (Metallic 1) and the
Glossy BSDF over Anisotropic / Anisotropy {0.5, 0.9}, Rotation {0, 0.25} and Roughness {0.2, 0.5}; plus a Tangent
node (radial about X) and the UV map's tangent, each rendered by both engines in the same run.

Checked: the whole image, its quadrants and its 8x8, 16x16 blocks per channel (compare.check: SIGMAS standard
deviations of both engines' noise plus SYSTEMATIC of the value), and the highlight's shape, its luminance second
moments about its centroid: the elongation (the ratio of the principal axes) and the orientation of the long axis
in both engines' images. Measured (PoCL, bpy 5.0.1, 64 samples, seeds 1 and 2): image means within 0.46% of Cycles
at roughness 0.5 and for the Tangent-node cases (their noise <= 0.6%); at roughness 0.2, where the sharp highlight
is noisy in both engines at 64 samples, within 1.5% for the Principled metal (noise 1.0%) and 3.4% for the Glossy
BSDF at Anisotropy 0.9 (alpha_x = 0.004; noise 2.3-3.5%); every case at most 0.27 of its image bound and 0.66 of
its worst 8x8 block's. Elongation within 3.9% (that Glossy case; 0.1-1.5% elsewhere), long axis within 1.9 degrees.
The highlights' elongations run 1.1-20 and Rotation 0.25 turns the long axis by about 90 degrees, so an isotropic
or unrotated lobe would fail most cases (not run as a mutation).
The sanity bound on noise (5% of the image mean) only guards the scene itself.
"""

import math

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SIZE = 48
SAMPLES = 64
SYSTEMATIC = 0.01
ELONGATION_TOLERANCE = 0.05  # relative, of the principal axes' ratio
ANGLE_TOLERANCE = 3.0  # degrees, of the long axis (where the highlight is elongated, ratio > 1.2)


def plane_scene(kind, roughness, aniso, rotation, tangent=None):
    scene = scenes.empty_scene(SIZE, SIZE)
    mat, nodes, links, out = scenes.blank_material("Aniso")
    if kind == "principled":
        node = nodes.new("ShaderNodeBsdfPrincipled")
        node.inputs["Base Color"].default_value = (0.9, 0.6, 0.3, 1)
        node.inputs["Metallic"].default_value = 1.0
        node.inputs["Roughness"].default_value = roughness
        node.inputs["Anisotropic"].default_value = aniso
        node.inputs["Anisotropic Rotation"].default_value = rotation
    else:
        node = nodes.new("ShaderNodeBsdfGlossy")
        node.inputs["Color"].default_value = (0.9, 0.6, 0.3, 1)
        node.inputs["Roughness"].default_value = roughness
        node.inputs["Anisotropy"].default_value = aniso
        node.inputs["Rotation"].default_value = rotation
    if tangent is not None:
        t = nodes.new("ShaderNodeTangent")
        if tangent == "uv":
            t.direction_type = 'UV_MAP'
        else:
            t.direction_type = 'RADIAL'
            t.axis = tangent
        links.new(t.outputs["Tangent"], node.inputs["Tangent"])
    links.new(node.outputs[0], out.inputs["Surface"])
    if tangent in ("X", "Y", "Z"):
        # radial about X needs a plane across the object's X axis (on the XY plane the radial X tangent is the
        # normal, degenerate in both engines): the object's YZ plane, turned so its X faces the camera
        verts = [(0.0, y, z) for y, z in ((-2, -2), (2, -2), (2, 2), (-2, 2))]
        obj = scenes.mesh_object("Plane", verts, [(0, 1, 2, 3)], mat=mat)
        obj.rotation_euler = (0.0, -math.pi / 2, 0.0)
    else:
        obj = scenes.mesh_object("Plane", *scenes.quad(4.0), mat=mat)
    if tangent == "uv":  # a UV map turned by 30 degrees: dp/du along (cos 30, sin 30, 0)
        uv = obj.data.uv_layers.new(name="UVMap")
        c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
        for loop in obj.data.loops:
            x, y, _ = obj.data.vertices[loop.vertex_index].co
            uv.data[loop.index].uv = (0.25 * (c * x + s * y) + 0.5, 0.25 * (-s * x + c * y) + 0.5)
    scenes.add_camera((0, 0, 4), (0, 0, 0), kind='ORTHO', ortho_scale=4.0)
    scenes.add_light('POINT', (0.8, 0.3, 1.5), energy=60.0, shadow_soft_size=0.05)
    return scene


def shape(image):
    """(elongation, long-axis angle in degrees in [0, 180)) of the luminance's second moments about its centroid,
    over the pixels above 5% of the brightest (the highlight)."""
    lum = compare.luminance(image).astype(np.float64)
    w = np.where(lum > 0.05 * lum.max(), lum, 0.0)
    y, x = np.mgrid[0:lum.shape[0], 0:lum.shape[1]].astype(np.float64)
    y = -y  # image rows go down
    m = w.sum()
    cx, cy = (w * x).sum() / m, (w * y).sum() / m
    cov = np.array([[(w * (x - cx) ** 2).sum(), (w * (x - cx) * (y - cy)).sum()],
                    [(w * (x - cx) * (y - cy)).sum(), (w * (y - cy) ** 2).sum()]]) / m
    vals, vecs = np.linalg.eigh(cov)
    long = vecs[:, 1]
    return float(np.sqrt(vals[1] / max(vals[0], 1e-12))), float(np.degrees(np.arctan2(long[1], long[0])) % 180.0)


def renders(scene, engine):
    return [scenes.render(scene, engine, SAMPLES, seed=seed, bounces=1)["Combined"] for seed in (1, 2)]


CASES = [(kind, r, a, t) for kind in ("principled", "glossy") for r in (0.2, 0.5) for a in (0.5, 0.9)
         for t in (0.0, 0.25)]
CASES += [("principled", 0.3, 0.8, 0.0, "X"), ("glossy", 0.3, 0.8, 0.1, "X"), ("principled", 0.3, 0.8, 0.0, "uv")]


def _id(case):
    return "-".join(str(v) for v in case)


@pytest.mark.parametrize("case", CASES, ids=[_id(c) for c in CASES])
def test_anisotropic_highlight_matches_cycles(fresh, case):
    """The CLRT image against Cycles' by region, and the highlight's elongation and orientation."""
    scene = plane_scene(*case)
    ca, cb = renders(scene, 'CLRT')
    ya, yb = renders(scene, 'CYCLES')
    failures, report = compare.check(ca, cb, ya, yb, systematic=SYSTEMATIC)
    ec, ac = shape((ca + cb) / 2)
    ey, ay = shape((ya + yb) / 2)
    da = (ac - ay + 90.0) % 180.0 - 90.0
    print(f"\n{case}: image rel diff {np.round(report['rel_mean_diff'], 4).tolist()} (noise "
          f"{np.round(report['rel_noise'], 4).tolist()}), worst image/quadrant/8x8 excess "
          f"{report['worst_image']:.2f}/{report['worst_quadrants']:.2f}/{report['worst_8']:.2f}; elongation CLRT "
          f"{ec:.3f} Cycles {ey:.3f}, long axis CLRT {ac:.1f} Cycles {ay:.1f} deg")
    assert report["rel_noise"].max() < 0.05, "the highlight is too noisy for the comparison"
    assert abs(ec - ey) <= ELONGATION_TOLERANCE * ey, (ec, ey)
    if ey > 1.2:
        assert abs(da) <= ANGLE_TOLERANCE, (ac, ay)
    assert not failures, failures


def test_export_of_anisotropy_and_tangents(fresh):
    """The Principled and Glossy BSDFs' anisotropy, rotation and tangent source reach the closure; a Tangent node
    gives its axis or UV map; a linked Anisotropic becomes a program input; another node in Tangent warns."""
    from addon.export import materials

    warnings = []
    table = materials.MaterialTable(warnings.append)

    def one(kind, inputs, tangent=None, linked=None):
        mat, nodes, links, out = scenes.blank_material(f"{kind}{len(warnings)}{inputs}{tangent}{linked}")
        node = nodes.new(kind)
        for name, value in inputs.items():
            node.inputs[name].default_value = value
        if tangent is not None:
            t = nodes.new(tangent[0])
            if tangent[0] == "ShaderNodeTangent":
                t.direction_type, t.axis = tangent[1], tangent[2]
            links.new(t.outputs[0], node.inputs["Tangent"])
        if linked is not None:
            value = nodes.new("ShaderNodeValue")
            value.outputs[0].default_value = 0.9
            links.new(value.outputs[0], node.inputs[linked])
        links.new(node.outputs[0], out.inputs["Surface"])
        index = table.index(mat)
        (closure,) = table.closures()[index]
        return closure

    c = one("ShaderNodeBsdfPrincipled", {"Anisotropic": 0.7, "Anisotropic Rotation": 0.1, "Metallic": 1.0})
    assert (c.anisotropy, c.anisotropic_rotation, c.tangent) == (pytest.approx(0.7), pytest.approx(0.1), "radial_z")
    c = one("ShaderNodeBsdfPrincipled", {"Anisotropic": 0.5}, tangent=("ShaderNodeTangent", 'RADIAL', 'X'))
    assert c.tangent == "radial_x"
    c = one("ShaderNodeBsdfGlossy", {"Anisotropy": -0.4, "Rotation": 0.3},
            tangent=("ShaderNodeTangent", 'UV_MAP', 'Z'))
    assert (c.kind, c.anisotropy, c.anisotropic_rotation, c.tangent) == ("glossy", pytest.approx(-0.4),
                                                                         pytest.approx(0.3), "uv_map")
    assert warnings == [], warnings
    c = one("ShaderNodeBsdfGlossy", {"Anisotropy": 0.5}, tangent=("ShaderNodeNewGeometry",))
    assert c.tangent == "radial_z" and any("Tangent" in w for w in warnings), warnings
    before = len(warnings)
    c = one("ShaderNodeBsdfPrincipled", {"Anisotropic": 0.0}, tangent=("ShaderNodeTangent", 'RADIAL', 'Y'),
            linked="Anisotropic")
    # a linked Anisotropic is the program's input (no warning); the tangent is kept though the constant is 0
    assert c.anisotropy == 0.0 and c.tangent == "radial_y" and len(warnings) == before, warnings
    program = table.surfaces[-1].program
    assert program is not None and "anisotropic" in program.bindings[0], program


def linked_plane_scene(kind):
    """plane_scene's metal with its anisotropy from the shader program: the Generated X across the plane (0 to 1
    from left to right, so the highlight's stretch changes across it) into Anisotropic / Anisotropy, and a Math
    node's 0.1 + 0.15 into the Rotation."""
    scene = plane_scene(kind, 0.4, 0.0, 0.0)
    mat = bpy_material()
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    out = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    node = out.inputs["Surface"].links[0].from_node
    coords, split, add = nodes.new("ShaderNodeTexCoord"), nodes.new("ShaderNodeSeparateXYZ"), nodes.new("ShaderNodeMath")
    links.new(coords.outputs["Generated"], split.inputs[0])
    links.new(split.outputs["X"], node.inputs["Anisotropic" if kind == "principled" else "Anisotropy"])
    add.operation = 'ADD'
    add.inputs[0].default_value, add.inputs[1].default_value = 0.1, 0.15
    links.new(add.outputs[0], node.inputs["Anisotropic Rotation" if kind == "principled" else "Rotation"])
    return scene


def bpy_material():
    import bpy
    return bpy.data.materials["Aniso"]


@pytest.mark.parametrize("kind", ("principled", "glossy"))
def test_linked_anisotropy_matches_cycles(fresh, kind):
    """Anisotropic and its Rotation from a node graph (the shader program's SVM_INPUT_ANISOTROPIC(_ROTATION)),
    varying across the plane, against Cycles by region (compare.check, as above) and the highlight's elongation.
    Before, CLRT warned and rendered the inputs' own values (0: isotropic, where Cycles' highlights are stretched
    1.84x (Principled) and 1.27x (Glossy)). Measured: image means within 0.04% / 0.09%, worst 8x8 block at 0.12 /
    0.39 of its bound, elongation within 0.3%, long axis within 0.4 degrees."""
    scene = linked_plane_scene(kind)
    ca, cb = renders(scene, 'CLRT')
    ya, yb = renders(scene, 'CYCLES')
    failures, report = compare.check(ca, cb, ya, yb, systematic=SYSTEMATIC)
    ec, ac = shape((ca + cb) / 2)
    ey, ay = shape((ya + yb) / 2)
    print(f"\nlinked {kind}: image rel diff {np.round(report['rel_mean_diff'], 4).tolist()} (noise "
          f"{np.round(report['rel_noise'], 4).tolist()}), worst image/quadrant/8x8 excess "
          f"{report['worst_image']:.2f}/{report['worst_quadrants']:.2f}/{report['worst_8']:.2f}; elongation CLRT "
          f"{ec:.3f} Cycles {ey:.3f}, long axis CLRT {ac:.1f} Cycles {ay:.1f} deg")
    assert abs(ec - ey) <= ELONGATION_TOLERANCE * ey, (ec, ey)
    assert not failures, failures
