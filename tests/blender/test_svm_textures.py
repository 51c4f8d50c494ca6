"""The numpy reference of the procedural texture nodes (tests/core/svm_texture_reference.py, which
tests/core/test_svm_textures.py holds the device to) against Cycles itself: what proves the definitions are
Cycles' and not only self-consistent.

Each case renders, with Cycles in bpy, an orthographic camera looking straight down on a 2 x 2 plane at z = 0.37
whose material is an Emission of strength 1 coloured by texture nodes driven by Object coordinates (three scalar
outputs combined into R, G, B, or one Color output). No light, a black world, no bounces, 1 sample, Standard view
transform, a multilayer EXR (linear float): every pixel is the texture at the point its one camera ray hits.

That point is the pixel centre's plane point, moved by the pixel filter's jitter: the filter width is 0.01 pixel
(Cycles' smallest) and its window spans twice that, so the sample lies within 0.01 pixel = 3.1e-4 plane units
of the centre. The tolerance per
pixel is therefore the reference's own variation over that square (evaluated at its corners), times 1.5, plus
2e-5 for float32 arithmetic (Cycles' SSE noise rounds differently from the reference's float64); discontinuous
outputs (cell colours, saw waves, checker squares) are compared only where the reference shows no jump within the
square. 64 x 64 pixels, 24 renders per engine.
"""

import numpy as np
import pytest

from addon.core import gpu_types as G
from tests.core import svm_texture_reference as ref

from . import scenes

pytestmark = pytest.mark.blender

SIZE = 64
PLANE_Z = 0.37
FILTER_WIDTH = 0.01  # pixels
# plane units: Cycles' Blackman-Harris window spans twice the Filter Width (core/pixel_filter.py), so a sample lies
# within one Filter Width of the pixel centre; 2 units over SIZE pixels
JITTER = FILTER_WIDTH * 2.0 / SIZE


def pixel_points(offset=(0.0, 0.0)):
    """(SIZE*SIZE, 3) float32 Object coordinates of the pixel centres, row 0 at the top (+y), plus `offset`."""
    c = (np.arange(SIZE) + 0.5) * (2.0 / SIZE) - 1.0
    x, y = np.meshgrid(c, -c)
    pts = np.stack([x.ravel() + offset[0], y.ravel() + offset[1], np.full(x.size, PLANE_Z)], 1)
    return pts.astype(np.float32)


def render_emission(bpy, build, engine="CYCLES"):
    """The image of the plane whose Emission colour `build(nodes, links, coords_socket)` returns a socket for:
    (SIZE*SIZE, 3), rendered by Cycles or (engine "CLRT") by CLRT from its own export, which must compile the
    texture nodes into the material's shader program without a warning."""
    scene = scenes.empty_scene(SIZE, SIZE)
    mat, nodes, links, out = scenes.blank_material("Texture")
    coords = nodes.new("ShaderNodeTexCoord")
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    links.new(build(nodes, links, coords.outputs["Object"]), emission.inputs["Color"])
    links.new(emission.outputs[0], out.inputs["Surface"])
    verts, faces = scenes.quad(2.0, z=PLANE_Z)
    scenes.mesh_object("Plane", verts, faces, mat)
    scenes.add_camera((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), kind='ORTHO', ortho_scale=2.0)
    scene.cycles.filter_width = FILTER_WIDTH
    if engine == "CYCLES":
        image = scenes.render(scene, "CYCLES", samples=1, seed=0, bounces=0)["Combined"]
    else:
        from addon.core import RenderSettings, Renderer
        from addon.export import export_scene
        scenes.configure(scene, "CLRT", 1, 0, 0)
        arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
        assert stats.warnings == [], stats.warnings
        assert arrays.programs and any(p is not None for p in arrays.programs), "no shader program exported"
        settings = RenderSettings(width=SIZE, height=SIZE, samples=1, seed=0, max_bounces=0,
                                  filter_width=FILTER_WIDTH)
        image = Renderer(arrays).render(settings).read_combined()
    return image[..., :3].reshape(-1, 3).astype(np.float64)


def combine(nodes, links, r, g, b):
    node = nodes.new("ShaderNodeCombineColor")
    for socket, name in ((r, "Red"), (g, "Green"), (b, "Blue")):
        links.new(socket, node.inputs[name])
    return node.outputs["Color"]


def texture(nodes, links, coords, kind, props=None, inputs=None, w_from_x=False):
    """A texture node of `kind` with its Vector from `coords` (and, with w_from_x, its W from coords.x)."""
    node = nodes.new(kind)
    for key, value in (props or {}).items():
        setattr(node, key, value)
    for key, value in (inputs or {}).items():
        node.inputs[key].default_value = value
    if not w_from_x:  # a 1D node has no Vector socket in Blender 5
        links.new(coords, node.inputs["Vector"])
    else:
        sep = nodes.new("ShaderNodeSeparateXYZ")
        links.new(coords, sep.inputs[0])
        links.new(sep.outputs["X"], node.inputs["W"])
    return node


def check(cycles, reference, label, continuous=(True, True, True)):
    """cycles (N, 3) against reference(points (N, 3)) -> (N, 3), with the jitter-square tolerance."""
    centre = reference(pixel_points())
    corners = [reference(pixel_points((sx * JITTER, sy * JITTER))) for sx in (-1, 1) for sy in (-1, 1)]
    spread = np.max([np.abs(c - centre) for c in corners], axis=0)
    tol = 1.5 * spread + 2e-5 * (1 + np.abs(centre))
    for ch in range(3):
        keep = np.ones(len(centre), bool)
        if not continuous[ch]:
            # a jump inside the square shows as a corner value far from the centre's: leave those pixels out
            keep = spread[:, ch] < 0.05
            assert keep.mean() > 0.8, f"{label}: too few pixels away from discontinuities"
        err = np.abs(cycles[keep, ch] - centre[keep, ch])
        bound = tol[keep, ch]
        worst = int(np.argmax(err - bound))
        assert np.all(err <= bound), (
            f"{label} channel {ch}: {int((err > bound).sum())} of {keep.sum()} pixels outside; worst "
            f"|Cycles - reference| {err[worst]:.3g} (Cycles {cycles[keep, ch][worst]:.6g}, reference "
            f"{centre[keep, ch][worst]:.6g}, bound {bound[worst]:.3g})")
        # the comparison must see the texture vary, or it proves nothing
        assert np.ptp(centre[keep, ch]) > 0.05, f"{label} channel {ch} is flat"


def rows(n, **values):
    return {k: np.full(n, float(v)) for k, v in values.items()}


# ---- the cases ----

def noise_case(nodes, links, coords):
    a = texture(nodes, links, coords, "ShaderNodeTexNoise",
                dict(noise_dimensions='3D', noise_type='FBM', normalize=True),
                {"Scale": 3.0, "Detail": 4.5, "Roughness": 0.6, "Lacunarity": 2.1, "Distortion": 0.3})
    b = texture(nodes, links, coords, "ShaderNodeTexNoise",
                dict(noise_dimensions='4D', noise_type='RIDGED_MULTIFRACTAL'),
                {"W": 0.7, "Scale": 2.0, "Detail": 3.0, "Roughness": 0.5, "Lacunarity": 2.0, "Offset": 1.0,
                 "Gain": 1.5})
    c = texture(nodes, links, coords, "ShaderNodeTexNoise",
                dict(noise_dimensions='2D', noise_type='HYBRID_MULTIFRACTAL'),
                {"Scale": 4.0, "Detail": 2.7, "Roughness": 0.5, "Lacunarity": 2.3, "Offset": 0.8, "Gain": 1.2})
    return combine(nodes, links, a.outputs["Fac"], b.outputs["Fac"], c.outputs["Fac"])


def noise_reference(p):
    n = len(p)
    w = np.zeros(n)
    a, _ = ref.noise_texture(3, G.NOISE_FBM, True, p, w, *rows(n, s=3, d=4.5, r=0.6, l=2.1, o=0, g=1,
                                                                  t=0.3).values())
    b, _ = ref.noise_texture(4, G.NOISE_RIDGED_MULTIFRACTAL, False, p, np.full(n, 0.7),
                             *rows(n, s=2, d=3, r=0.5, l=2, o=1, g=1.5, t=0).values())
    c, _ = ref.noise_texture(2, G.NOISE_HYBRID_MULTIFRACTAL, False, p, w,
                             *rows(n, s=4, d=2.7, r=0.5, l=2.3, o=0.8, g=1.2, t=0).values())
    return np.stack([a, b, c], 1)


def noise_more_case(nodes, links, coords):
    a = texture(nodes, links, coords, "ShaderNodeTexNoise", dict(noise_dimensions='1D', noise_type='MULTIFRACTAL'),
                {"Scale": 2.5, "Detail": 3.6, "Roughness": 0.45, "Lacunarity": 1.9}, w_from_x=True)
    b = texture(nodes, links, coords, "ShaderNodeTexNoise", dict(noise_dimensions='3D', noise_type='HETERO_TERRAIN'),
                {"Scale": 2.0, "Detail": 2.5, "Roughness": 0.5, "Lacunarity": 2.0, "Offset": 0.6})
    c = texture(nodes, links, coords, "ShaderNodeTexNoise", dict(noise_dimensions='4D', noise_type='FBM',
                                                                  normalize=False),
                {"W": -1.3, "Scale": 2.0, "Detail": 2.0, "Roughness": 0.5, "Lacunarity": 2.0, "Distortion": 0.8})
    return combine(nodes, links, a.outputs["Fac"], b.outputs["Fac"], c.outputs["Fac"])


def noise_more_reference(p):
    n = len(p)
    a, _ = ref.noise_texture(1, G.NOISE_MULTIFRACTAL, False, p, p[:, 0].astype(np.float64),
                             *rows(n, s=2.5, d=3.6, r=0.45, l=1.9, o=0, g=1, t=0).values())
    b, _ = ref.noise_texture(3, G.NOISE_HETERO_TERRAIN, False, p, np.zeros(n),
                             *rows(n, s=2, d=2.5, r=0.5, l=2, o=0.6, g=1, t=0).values())
    c, _ = ref.noise_texture(4, G.NOISE_FBM, False, p, np.full(n, -1.3),
                             *rows(n, s=2, d=2, r=0.5, l=2, o=0, g=1, t=0.8).values())
    return np.stack([a, b, c], 1)


def noise_color_case(nodes, links, coords):
    return texture(nodes, links, coords, "ShaderNodeTexNoise", dict(noise_dimensions='3D', noise_type='FBM'),
                   {"Scale": 2.0, "Detail": 3.0, "Roughness": 0.55, "Lacunarity": 2.0,
                    "Distortion": 0.5}).outputs["Color"]


def noise_color_reference(p):
    n = len(p)
    _, color = ref.noise_texture(3, G.NOISE_FBM, True, p, np.zeros(n),
                                 *rows(n, s=2, d=3, r=0.55, l=2, o=0, g=1, t=0.5).values())
    return color


VORONOI = dict(s="Scale", d="Detail", r="Roughness", l="Lacunarity", m="Smoothness", e="Exponent", x="Randomness")


def voronoi_node(nodes, links, coords, dims, feature, metric, values, normalize=False, w=None, w_from_x=False):
    inputs = {VORONOI[k]: v for k, v in values.items() if VORONOI[k] in ("Scale", "Detail", "Roughness",
                                                                         "Lacunarity", "Randomness")}
    if feature in ('F1', 'F2', 'SMOOTH_F1', 'DISTANCE_TO_EDGE'):
        inputs.setdefault("Detail", 0.0)  # the node's default is 0 as well; said here so both sides agree
    if feature == 'SMOOTH_F1':
        inputs["Smoothness"] = values["m"]
    if metric == 'MINKOWSKI' and dims != '1D':  # 1D has no Exponent socket (every metric is |a - b| there)
        inputs["Exponent"] = values["e"]
    if w is not None:
        inputs["W"] = w
    return texture(nodes, links, coords, "ShaderNodeTexVoronoi",
                   dict(voronoi_dimensions=dims, feature=feature, distance=metric, normalize=normalize), inputs,
                   w_from_x=w_from_x)


def voronoi_ref(p, dims, feature, metric, values, normalize=False, w=0.0, w_from_x=False):
    n = len(p)
    v = dict(s=1, d=0, r=0.5, l=2, m=1, e=0.5, x=1)
    v.update(values)
    ww = p[:, 0].astype(np.float64) if w_from_x else np.full(n, w)
    return ref.voronoi(dims, feature, metric, normalize, p, ww, *rows(n, **v).values())


V1 = dict(s=5, x=1.0)
V2 = dict(s=4, x=0.8, d=2.5, r=0.5, l=2.0)
V3 = dict(s=3, x=1.0, m=0.7)


def voronoi_case(nodes, links, coords):
    a = voronoi_node(nodes, links, coords, '3D', 'F1', 'EUCLIDEAN', V1)
    b = voronoi_node(nodes, links, coords, '2D', 'F2', 'MANHATTAN', V2, normalize=True)
    c = voronoi_node(nodes, links, coords, '4D', 'SMOOTH_F1', 'CHEBYCHEV', V3, w=0.3)
    return combine(nodes, links, a.outputs["Distance"], b.outputs["Distance"], c.outputs["Distance"])


def voronoi_reference(p):
    return np.stack([voronoi_ref(p, 3, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, V1)["distance"],
                     voronoi_ref(p, 2, G.VORONOI_F2, G.VORONOI_MANHATTAN, V2, True)["distance"],
                     voronoi_ref(p, 4, G.VORONOI_SMOOTH_F1, G.VORONOI_CHEBYCHEV, V3, w=0.3)["distance"]], 1)


E1 = dict(s=4, x=1.0, d=1.5, r=0.6, l=2.0)
E2 = dict(s=5, x=0.9)
E3 = dict(s=6, x=1.0, e=1.5, d=1.0, r=0.5, l=2.0)


def voronoi_edges_case(nodes, links, coords):
    a = voronoi_node(nodes, links, coords, '3D', 'DISTANCE_TO_EDGE', 'EUCLIDEAN', E1)
    b = voronoi_node(nodes, links, coords, '2D', 'N_SPHERE_RADIUS', 'EUCLIDEAN', E2)
    c = voronoi_node(nodes, links, coords, '1D', 'F1', 'MINKOWSKI', E3, w_from_x=True)
    return combine(nodes, links, a.outputs["Distance"], b.outputs["Radius"], c.outputs["Distance"])


def voronoi_edges_reference(p):
    return np.stack([voronoi_ref(p, 3, G.VORONOI_DISTANCE_TO_EDGE, G.VORONOI_EUCLIDEAN, E1)["distance"],
                     voronoi_ref(p, 2, G.VORONOI_N_SPHERE_RADIUS, G.VORONOI_EUCLIDEAN, E2)["radius"],
                     voronoi_ref(p, 1, G.VORONOI_F1, G.VORONOI_MINKOWSKI, E3, w_from_x=True)["distance"]], 1)


L1 = dict(s=4, x=1.0, d=2.0, r=0.5, l=0.0)
L2 = dict(s=4, x=1.0, m=0.0)
L3 = dict(s=4, x=0.7, d=1.5, r=0.0, l=2.0)


def voronoi_limits_case(nodes, links, coords):
    """Lacunarity 0 (Blender 4.5+ still sums the octaves, the later ones at the origin), Smooth F1 with smoothness
    0 (Cycles takes F1), roughness 0 (one octave)."""
    a = voronoi_node(nodes, links, coords, '3D', 'F1', 'EUCLIDEAN', L1)
    b = voronoi_node(nodes, links, coords, '3D', 'SMOOTH_F1', 'EUCLIDEAN', L2)
    c = voronoi_node(nodes, links, coords, '2D', 'F2', 'EUCLIDEAN', L3)
    return combine(nodes, links, a.outputs["Distance"], b.outputs["Distance"], c.outputs["Distance"])


def voronoi_limits_reference(p):
    return np.stack([voronoi_ref(p, 3, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, L1)["distance"],
                     voronoi_ref(p, 3, G.VORONOI_SMOOTH_F1, G.VORONOI_EUCLIDEAN, L2)["distance"],
                     voronoi_ref(p, 2, G.VORONOI_F2, G.VORONOI_EUCLIDEAN, L3)["distance"]], 1)


C1 = dict(s=4, x=0.9, d=1.0, r=0.5, l=2.0)


def voronoi_color_case(nodes, links, coords):
    return voronoi_node(nodes, links, coords, '3D', 'F1', 'EUCLIDEAN', C1, normalize=True).outputs["Color"]


def voronoi_color_reference(p):
    return voronoi_ref(p, 3, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, C1, True)["color"]


P1 = dict(s=3, x=1.0)


def voronoi_position_case(nodes, links, coords):
    # Position lies in about [-1.2, 1.2]: shifted by +1.5 (Vector Math Add) to stay a positive emission
    node = voronoi_node(nodes, links, coords, '3D', 'SMOOTH_F1', 'EUCLIDEAN', dict(P1, m=0.5))
    add = nodes.new("ShaderNodeVectorMath")
    add.operation = 'ADD'
    add.inputs[1].default_value = (1.5, 1.5, 1.5)
    links.new(node.outputs["Position"], add.inputs[0])
    return add.outputs[0]


def voronoi_position_reference(p):
    return voronoi_ref(p, 3, G.VORONOI_SMOOTH_F1, G.VORONOI_EUCLIDEAN, dict(P1, m=0.5))["position"] + 1.5


def wave_case(nodes, links, coords):
    a = texture(nodes, links, coords, "ShaderNodeTexWave", dict(wave_type='BANDS', bands_direction='X',
                                                                 wave_profile='SIN'),
                {"Scale": 2.0, "Distortion": 2.0, "Detail": 3.0, "Detail Scale": 1.5, "Detail Roughness": 0.6,
                 "Phase Offset": 0.5})
    b = texture(nodes, links, coords, "ShaderNodeTexWave", dict(wave_type='RINGS', rings_direction='SPHERICAL',
                                                                 wave_profile='TRI'),
                {"Scale": 1.5, "Distortion": 0.0})
    c = texture(nodes, links, coords, "ShaderNodeTexWave", dict(wave_type='BANDS', bands_direction='DIAGONAL',
                                                                 wave_profile='SAW'),
                {"Scale": 1.2, "Distortion": 1.0, "Detail": 1.5, "Detail Scale": 2.0, "Detail Roughness": 0.5})
    return combine(nodes, links, a.outputs["Fac"], b.outputs["Fac"], c.outputs["Fac"])


def wave_reference(p):
    n = len(p)
    return np.stack([
        ref.wave(G.WAVE_BANDS, G.WAVE_DIRECTION_X, G.WAVE_SINE, p, *rows(n, s=2, t=2, d=3, ds=1.5, dr=0.6,
                                                                       ph=0.5).values()),
        ref.wave(G.WAVE_RINGS, G.WAVE_DIRECTION_SPHERICAL, G.WAVE_TRIANGLE, p,
                 *rows(n, s=1.5, t=0, d=2, ds=1, dr=0.5, ph=0).values()),
        ref.wave(G.WAVE_BANDS, G.WAVE_DIRECTION_DIAGONAL, G.WAVE_SAW, p,
                 *rows(n, s=1.2, t=1, d=1.5, ds=2, dr=0.5, ph=0).values())], 1)


GRADIENTS = {'LINEAR': G.GRADIENT_LINEAR, 'QUADRATIC': G.GRADIENT_QUADRATIC, 'EASING': G.GRADIENT_EASING,
             'DIAGONAL': G.GRADIENT_DIAGONAL, 'SPHERICAL': G.GRADIENT_SPHERICAL,
             'QUADRATIC_SPHERE': G.GRADIENT_QUADRATIC_SPHERE, 'RADIAL': G.GRADIENT_RADIAL}


def gradient_case(kinds):
    def build(nodes, links, coords):
        outs = [texture(nodes, links, coords, "ShaderNodeTexGradient", dict(gradient_type=k)).outputs["Fac"]
                for k in kinds]
        return combine(nodes, links, *outs)

    def reference(p):
        return np.stack([ref.gradient(GRADIENTS[k], p) for k in kinds], 1)
    return build, reference


BRICK = dict(scale=3.0, mortar=0.04, smooth=0.3, bias=0.1, width=0.6, height=0.25, offset=0.5, squash=1.2)


def patterns_case(nodes, links, coords):
    a = texture(nodes, links, coords, "ShaderNodeTexChecker", None, {"Scale": 5.0})
    b = texture(nodes, links, coords, "ShaderNodeTexBrick", dict(offset=BRICK["offset"], offset_frequency=2,
                                                                  squash=BRICK["squash"], squash_frequency=3),
                {"Scale": BRICK["scale"], "Mortar Size": BRICK["mortar"], "Mortar Smooth": BRICK["smooth"],
                 "Bias": BRICK["bias"], "Brick Width": BRICK["width"], "Row Height": BRICK["height"]})
    c = texture(nodes, links, coords, "ShaderNodeTexMagic", dict(turbulence_depth=3),
                {"Scale": 2.0, "Distortion": 1.3})
    return combine(nodes, links, a.outputs["Fac"], b.outputs["Fac"], c.outputs["Fac"])


def patterns_reference(p):
    n = len(p)
    a, _ = ref.checker(p, np.full(n, 5.0))
    b = BRICK
    b, _, _ = ref.brick(p, np.full(n, b["scale"]), np.full(n, b["mortar"]), np.full(n, b["smooth"]),
                        np.full(n, b["bias"]), np.full(n, b["width"]), np.full(n, b["height"]), b["offset"], 2,
                        b["squash"], 3)
    c, _ = ref.magic(3, p.astype(np.float64), np.full(n, 2.0), np.full(n, 1.3))
    return np.stack([a, b, c], 1)


def white_noise_case(nodes, links, coords):
    # coordinates snapped to multiples of 1/8 (exact in float32, and pixel centres are never on a multiple), so
    # Cycles hashes exactly the bits the reference does
    snap = nodes.new("ShaderNodeVectorMath")
    snap.operation = 'SNAP'
    snap.inputs[1].default_value = (0.125, 0.125, 0.125)
    links.new(coords, snap.inputs[0])
    a = texture(nodes, links, snap.outputs[0], "ShaderNodeTexWhiteNoise", dict(noise_dimensions='3D'))
    b = texture(nodes, links, snap.outputs[0], "ShaderNodeTexWhiteNoise", dict(noise_dimensions='2D'))
    c = texture(nodes, links, snap.outputs[0], "ShaderNodeTexWhiteNoise", dict(noise_dimensions='4D'),
                {"W": 0.25})
    return combine(nodes, links, a.outputs["Value"], b.outputs["Value"], c.outputs["Value"])


def white_noise_reference(p):
    snapped = np.floor(p.astype(np.float64) / 0.125) * 0.125
    n = len(p)
    return np.stack([ref.white_noise(3, snapped, np.zeros(n))[0], ref.white_noise(2, snapped, np.zeros(n))[0],
                     ref.white_noise(4, snapped, np.full(n, 0.25))[0]], 1)


def channel(nodes, links, color_socket, index):
    sep = nodes.new("ShaderNodeSeparateColor")
    links.new(color_socket, sep.inputs[0])
    return sep.outputs[index]


K1, K2, K4 = dict(s=6, x=1.0), dict(s=5, x=0.8), dict(s=4, x=1.0)


def voronoi_colors_case(nodes, links, coords):
    a = voronoi_node(nodes, links, coords, '1D', 'F1', 'EUCLIDEAN', K1, w_from_x=True)
    b = voronoi_node(nodes, links, coords, '2D', 'F2', 'EUCLIDEAN', K2)
    c = voronoi_node(nodes, links, coords, '4D', 'F1', 'EUCLIDEAN', K4, w=0.3)
    return combine(nodes, links, channel(nodes, links, a.outputs["Color"], 1),
                   channel(nodes, links, b.outputs["Color"], 2), channel(nodes, links, c.outputs["Color"], 1))


def voronoi_colors_reference(p):
    return np.stack([voronoi_ref(p, 1, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, K1, w_from_x=True)["color"][:, 1],
                     voronoi_ref(p, 2, G.VORONOI_F2, G.VORONOI_EUCLIDEAN, K2)["color"][:, 2],
                     voronoi_ref(p, 4, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, K4, w=0.3)["color"][:, 1]], 1)


def snapped(nodes, links, coords):
    snap = nodes.new("ShaderNodeVectorMath")
    snap.operation = 'SNAP'
    snap.inputs[1].default_value = (0.125, 0.125, 0.125)
    links.new(coords, snap.inputs[0])
    return snap.outputs[0]


def white_noise_colors_case(nodes, links, coords):
    v = snapped(nodes, links, coords)
    a = texture(nodes, links, v, "ShaderNodeTexWhiteNoise", dict(noise_dimensions='1D'), w_from_x=True)
    b = texture(nodes, links, v, "ShaderNodeTexWhiteNoise", dict(noise_dimensions='2D'))
    c = texture(nodes, links, v, "ShaderNodeTexWhiteNoise", dict(noise_dimensions='4D'), {"W": 0.25})
    return combine(nodes, links, channel(nodes, links, a.outputs["Color"], 2),
                   channel(nodes, links, b.outputs["Color"], 1), channel(nodes, links, c.outputs["Color"], 2))


def white_noise_colors_reference(p):
    v = np.floor(p.astype(np.float64) / 0.125) * 0.125
    n = len(p)
    return np.stack([ref.white_noise(1, v, v[:, 0])[1][:, 2], ref.white_noise(2, v, np.zeros(n))[1][:, 1],
                     ref.white_noise(4, v, np.full(n, 0.25))[1][:, 2]], 1)


def white_noise_color_3d_case(nodes, links, coords):
    v = snapped(nodes, links, coords)
    return texture(nodes, links, v, "ShaderNodeTexWhiteNoise", dict(noise_dimensions='3D')).outputs["Color"]


def white_noise_color_3d_reference(p):
    v = np.floor(p.astype(np.float64) / 0.125) * 0.125
    return ref.white_noise(3, v, np.zeros(len(p)))[1]


BRICK_COLORS = ((0.8, 0.1, 0.1), (0.2, 0.6, 0.3), (0.05, 0.05, 0.5))


def brick_magic_colors_case(nodes, links, coords):
    b = texture(nodes, links, coords, "ShaderNodeTexBrick", dict(offset=BRICK["offset"], offset_frequency=2,
                                                                  squash=BRICK["squash"], squash_frequency=3),
                {"Scale": BRICK["scale"], "Mortar Size": BRICK["mortar"], "Mortar Smooth": BRICK["smooth"],
                 "Bias": BRICK["bias"], "Brick Width": BRICK["width"], "Row Height": BRICK["height"],
                 "Color1": (*BRICK_COLORS[0], 1), "Color2": (*BRICK_COLORS[1], 1),
                 "Mortar": (*BRICK_COLORS[2], 1)})
    m = texture(nodes, links, coords, "ShaderNodeTexMagic", dict(turbulence_depth=2), {"Scale": 1.5,
                                                                                       "Distortion": 2.0})
    return combine(nodes, links, channel(nodes, links, b.outputs["Color"], 0),
                   channel(nodes, links, b.outputs["Color"], 1), channel(nodes, links, m.outputs["Color"], 2))


def brick_magic_colors_reference(p):
    n = len(p)
    b = BRICK
    f, tint, _ = ref.brick(p, np.full(n, b["scale"]), np.full(n, b["mortar"]), np.full(n, b["smooth"]),
                           np.full(n, b["bias"]), np.full(n, b["width"]), np.full(n, b["height"]), b["offset"], 2,
                           b["squash"], 3)
    color = ref.brick_color(f, tint, *(np.array(c) for c in BRICK_COLORS))
    _, magic = ref.magic(2, p.astype(np.float64), np.full(n, 1.5), np.full(n, 2.0))
    return np.stack([color[:, 0], color[:, 1], magic[:, 2]], 1)


NC = dict(Scale=2.5, Detail=2.0, Roughness=0.5, Lacunarity=2.0, Distortion=0.4)


def noise_colors_case(nodes, links, coords):
    a = texture(nodes, links, coords, "ShaderNodeTexNoise", dict(noise_dimensions='1D'), NC, w_from_x=True)
    b = texture(nodes, links, coords, "ShaderNodeTexNoise", dict(noise_dimensions='2D'), NC)
    c = texture(nodes, links, coords, "ShaderNodeTexNoise", dict(noise_dimensions='4D'), dict(NC, W=0.6))
    return combine(nodes, links, channel(nodes, links, a.outputs["Color"], 1),
                   channel(nodes, links, b.outputs["Color"], 2), channel(nodes, links, c.outputs["Color"], 1))


def noise_colors_reference(p):
    n = len(p)
    v = rows(n, s=2.5, d=2, r=0.5, l=2, o=0, g=1, t=0.4).values()
    return np.stack([ref.noise_texture(1, G.NOISE_FBM, True, p, p[:, 0].astype(np.float64), *v)[1][:, 1],
                     ref.noise_texture(2, G.NOISE_FBM, True, p, np.zeros(n), *v)[1][:, 2],
                     ref.noise_texture(4, G.NOISE_FBM, True, p, np.full(n, 0.6), *v)[1][:, 1]], 1)


M1, M2, M3 = dict(s=3, x=0.9, d=1.0, r=0.5, l=2.0), dict(s=4, x=1.0, e=1.5), dict(s=4, x=0.8)


def voronoi_more_case(nodes, links, coords):
    a = voronoi_node(nodes, links, coords, '4D', 'DISTANCE_TO_EDGE', 'EUCLIDEAN', M1, w=0.4)
    b = voronoi_node(nodes, links, coords, '2D', 'F1', 'MINKOWSKI', M2)
    c = voronoi_node(nodes, links, coords, '3D', 'N_SPHERE_RADIUS', 'EUCLIDEAN', M3)
    return combine(nodes, links, a.outputs["Distance"], b.outputs["Distance"], c.outputs["Radius"])


def voronoi_more_reference(p):
    return np.stack([voronoi_ref(p, 4, G.VORONOI_DISTANCE_TO_EDGE, G.VORONOI_EUCLIDEAN, M1, w=0.4)["distance"],
                     voronoi_ref(p, 2, G.VORONOI_F1, G.VORONOI_MINKOWSKI, M2)["distance"],
                     voronoi_ref(p, 3, G.VORONOI_N_SPHERE_RADIUS, G.VORONOI_EUCLIDEAN, M3)["radius"]], 1)


WAVES = (('BANDS', 'Y', 'TRI', G.WAVE_BANDS, G.WAVE_DIRECTION_Y, G.WAVE_TRIANGLE),
         ('RINGS', 'Y', 'SIN', G.WAVE_RINGS, G.WAVE_DIRECTION_Y, G.WAVE_SINE),
         ('RINGS', 'Z', 'TRI', G.WAVE_RINGS, G.WAVE_DIRECTION_Z, G.WAVE_TRIANGLE))


def wave_more_case(nodes, links, coords):
    outs = []
    for kind, direction, profile, *_ in WAVES:
        props = dict(wave_type=kind, wave_profile=profile)
        props['bands_direction' if kind == 'BANDS' else 'rings_direction'] = direction
        outs.append(texture(nodes, links, coords, "ShaderNodeTexWave", props,
                            {"Scale": 1.5, "Distortion": 1.5, "Detail": 1.0, "Phase Offset": 1.0}).outputs["Fac"])
    return combine(nodes, links, *outs)


def wave_more_reference(p):
    n = len(p)
    return np.stack([ref.wave(k, d, pr, p, *rows(n, s=1.5, t=1.5, d=1, ds=1, dr=0.5, ph=1).values())
                     for *_, k, d, pr in WAVES], 1)


MAPPINGS = {"POINT": ((0.3, -0.2, 0.1), (0.4, 0.2, 0.7), (1.5, 0.8, 1.2)),
            "TEXTURE": ((0.2, 0.1, -0.3), (-0.3, 0.5, 0.2), (0.7, 1.3, 0.9)),
            "VECTOR": ((0.5, 0.5, 0.5), (0.0, 0.0, 0.6), (1.2, 0.9, 1.0)),
            "NORMAL": ((0.2, -0.1, 0.3), (0.3, -0.4, 0.5), (1.4, 0.7, 1.1))}


def mapped(p, kind):
    """Cycles' TextureMapping of the points: Point R (S p) + T, Texture its inverse, Vector R (S p), Normal
    normalize(R (p / S)), with R the XYZ Euler rotation (mathutils, not CLRT's code)."""
    from mathutils import Euler
    t, r, sc = (np.asarray(v, np.float64) for v in MAPPINGS[kind])
    rot = np.array(Euler(r, 'XYZ').to_matrix())
    p = p.astype(np.float64)
    if kind == "POINT":
        q = (p * sc) @ rot.T + t
    elif kind == "TEXTURE":
        q = ((p - t) @ rot) / sc
    elif kind == "VECTOR":
        q = (p * sc) @ rot.T
    else:
        q = (p / sc) @ rot.T
        q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.astype(np.float32)


def with_mapping(node, kind):
    m = node.texture_mapping
    m.vector_type = kind
    m.translation, m.rotation, m.scale = MAPPINGS[kind]
    return node


def mapping_case(nodes, links, coords):
    a = with_mapping(texture(nodes, links, coords, "ShaderNodeTexNoise", dict(noise_dimensions='3D'),
                             {"Scale": 3.0, "Detail": 2.0}), "POINT")
    b = with_mapping(voronoi_node(nodes, links, coords, '3D', 'F1', 'EUCLIDEAN', dict(s=4, x=1.0)), "TEXTURE")
    c = with_mapping(texture(nodes, links, coords, "ShaderNodeTexWave", dict(wave_type='BANDS', bands_direction='X'),
                             {"Scale": 1.0, "Distortion": 0.0}), "VECTOR")
    return combine(nodes, links, a.outputs["Fac"], b.outputs["Distance"], c.outputs["Fac"])


def mapping_reference(p):
    n = len(p)
    a, _ = ref.noise_texture(3, G.NOISE_FBM, True, mapped(p, "POINT"), np.zeros(n),
                             *rows(n, s=3, d=2, r=0.5, l=2, o=0, g=1, t=0).values())
    b = voronoi_ref(mapped(p, "TEXTURE"), 3, G.VORONOI_F1, G.VORONOI_EUCLIDEAN, dict(s=4, x=1.0))["distance"]
    c = ref.wave(G.WAVE_BANDS, G.WAVE_DIRECTION_X, G.WAVE_SINE, mapped(p, "VECTOR"),
                 *rows(n, s=1, t=0, d=2, ds=1, dr=0.5, ph=0).values())
    return np.stack([a, b, c], 1)


def remap_case(nodes, links, coords):
    """Axis remapping (x <- z, y <- x, z <- none) under a Point transform, with the panel's Min and Max set: Cycles
    ignores those for texture nodes (its Blender sync does not pass them; measured here: clamping at Max would be
    0.3 off), and so does CLRT."""
    outs = []
    for k in ('LINEAR', 'DIAGONAL', 'RADIAL'):
        g = with_mapping(texture(nodes, links, coords, "ShaderNodeTexGradient", dict(gradient_type=k)), "POINT")
        m = g.texture_mapping
        m.mapping_x, m.mapping_y, m.mapping_z = 'Z', 'X', 'NONE'
        m.use_min, m.use_max = True, True
        m.min, m.max = (-0.4, -0.6, -1.0), (0.7, 0.5, 1.0)
        outs.append(g.outputs["Fac"])
    return combine(nodes, links, *outs)


def remap_reference(p):
    q = np.stack([p[:, 2], p[:, 0], np.zeros(len(p), np.float32)], 1)  # the remap comes before the transform
    q = mapped(q, "POINT")  # no Min/Max clamp
    return np.stack([ref.gradient(GRADIENTS[k], q) for k in ('LINEAR', 'DIAGONAL', 'RADIAL')], 1)


NORMAL_GRADIENTS = ('LINEAR', 'DIAGONAL', 'RADIAL')


def normal_mapping_case(nodes, links, coords):
    outs = [with_mapping(texture(nodes, links, coords, "ShaderNodeTexGradient", dict(gradient_type=k)), "NORMAL")
            for k in NORMAL_GRADIENTS]
    return combine(nodes, links, *(o.outputs["Fac"] for o in outs))


def normal_mapping_reference(p):
    q = mapped(p, "NORMAL")
    return np.stack([ref.gradient(GRADIENTS[k], q) for k in NORMAL_GRADIENTS], 1)


CASES = {
    "noise fBm 3D, ridged 4D, hybrid 2D": (noise_case, noise_reference, (True, True, True)),
    "noise multifractal 1D, hetero 3D, fBm 4D": (noise_more_case, noise_more_reference, (True, True, True)),
    "noise colour": (noise_color_case, noise_color_reference, (True, True, True)),
    "voronoi F1, F2, smooth F1": (voronoi_case, voronoi_reference, (True, True, True)),
    "voronoi edge, radius, 1D": (voronoi_edges_case, voronoi_edges_reference, (True, False, True)),
    "voronoi lacunarity 0, smoothness 0, roughness 0": (voronoi_limits_case, voronoi_limits_reference,
                                                          (True, True, True)),
    "voronoi colour": (voronoi_color_case, voronoi_color_reference, (False, False, False)),
    "voronoi position": (voronoi_position_case, voronoi_position_reference, (True, True, True)),
    "wave": (wave_case, wave_reference, (True, True, False)),
    "gradient linear, easing, radial": (*gradient_case(['LINEAR', 'EASING', 'RADIAL']), (True, True, True)),
    "gradient quadratic, diagonal, spherical": (*gradient_case(['QUADRATIC', 'DIAGONAL', 'SPHERICAL']),
                                                (True, True, True)),
    "gradient quadratic sphere": (*gradient_case(['QUADRATIC_SPHERE', 'LINEAR', 'EASING']), (True, True, True)),
    "checker, brick, magic": (patterns_case, patterns_reference, (False, False, True)),
    "white noise": (white_noise_case, white_noise_reference, (False, False, False)),
    "white noise colours 1D, 2D, 4D": (white_noise_colors_case, white_noise_colors_reference, (False,) * 3),
    "white noise colour 3D": (white_noise_color_3d_case, white_noise_color_3d_reference, (False,) * 3),
    "voronoi colours 1D, 2D, 4D": (voronoi_colors_case, voronoi_colors_reference, (False,) * 3),
    "brick and magic colours": (brick_magic_colors_case, brick_magic_colors_reference, (False, False, True)),
    "noise colours 1D, 2D, 4D": (noise_colors_case, noise_colors_reference, (True, True, True)),
    "voronoi edge 4D, Minkowski 2D, radius 3D": (voronoi_more_case, voronoi_more_reference, (True, True, False)),
    "wave bands Y, rings Y and Z": (wave_more_case, wave_more_reference, (True, True, True)),
    "texture mapping point, texture, vector": (mapping_case, mapping_reference, (True, True, True)),
    "texture mapping normal": (normal_mapping_case, normal_mapping_reference, (True, True, True)),
    "texture mapping axes, min/max ignored": (remap_case, remap_reference, (True, True, True)),
}


@pytest.mark.parametrize("label", list(CASES))
def test_reference_matches_cycles(bpy_clrt, label):
    build, reference, continuous = CASES[label]
    cycles = render_emission(bpy_clrt, build)
    check(cycles, reference, label, continuous)


@pytest.mark.parametrize("label", list(CASES))
def test_clrt_matches_reference(bpy_clrt, label):
    """The same scenes rendered by CLRT: export -> shader program (export/texture_nodes.py) -> interpreter ->
    kernels/svm_textures.cl, against the reference with the same jitter-square bound. With the Cycles test above
    this is CLRT against Cycles, pixel by pixel, without sampling noise."""
    build, reference, continuous = CASES[label]
    clrt = render_emission(bpy_clrt, build, engine="CLRT")
    # Negative colours (the non-normalized fractals go below 0 here) are emitted as they are, as in Cycles.
    check(clrt, reference, label + " (CLRT)", continuous)
