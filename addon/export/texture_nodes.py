"""Blender's procedural texture nodes -> the texture opcodes of shader programs (core/svm_textures.py encodes,
kernels/svm_textures.cl evaluates with Cycles' definitions). Each node's function is registered with
@texture_node in TEXTURE_NODES, the table export/shader_graph.py's GraphCompiler looks nodes up in; it gets the
compiler, the node and the output socket asked for and returns (Value, kind), one instruction per used output.

Inputs the node's dimensions do not use (W in 2D/3D, Vector in 1D) are not read: Blender 5 does not expose
unavailable sockets by name. A node's own Texture Mapping panel (Cycles' TextureMapping: translation, rotation,
scale as Point, Texture, Vector or Normal; axis remapping) becomes instructions before the texture; its Min/Max
are ignored, as in Cycles."""

import numpy as np

from ..core import gpu_types as G
from ..core import svm
from ..core import svm_textures as T
from .unsupported import Unsupported

# bl_idname -> function(compiler, node, output socket) -> (Value, kind)
TEXTURE_NODES = {}


def texture_node(*kinds):
    """Register a procedural texture's compiler function under the nodes' bl_idnames."""
    def register(function):
        for kind in kinds:
            TEXTURE_NODES[kind] = function
        return function
    return register

DIMENSIONS = {"1D": 1, "2D": 2, "3D": 3, "4D": 4}
NOISE_TYPES = {"FBM": G.NOISE_FBM, "MULTIFRACTAL": G.NOISE_MULTIFRACTAL,
               "HYBRID_MULTIFRACTAL": G.NOISE_HYBRID_MULTIFRACTAL,
               "RIDGED_MULTIFRACTAL": G.NOISE_RIDGED_MULTIFRACTAL, "HETERO_TERRAIN": G.NOISE_HETERO_TERRAIN}
VORONOI_FEATURES = {"F1": G.VORONOI_F1, "F2": G.VORONOI_F2, "SMOOTH_F1": G.VORONOI_SMOOTH_F1,
                    "DISTANCE_TO_EDGE": G.VORONOI_DISTANCE_TO_EDGE, "N_SPHERE_RADIUS": G.VORONOI_N_SPHERE_RADIUS}
VORONOI_METRICS = {"EUCLIDEAN": G.VORONOI_EUCLIDEAN, "MANHATTAN": G.VORONOI_MANHATTAN,
                   "CHEBYCHEV": G.VORONOI_CHEBYCHEV, "MINKOWSKI": G.VORONOI_MINKOWSKI}
WAVE_DIRECTIONS = {"X": G.WAVE_DIRECTION_X, "Y": G.WAVE_DIRECTION_Y, "Z": G.WAVE_DIRECTION_Z,
                   "DIAGONAL": G.WAVE_DIRECTION_DIAGONAL, "SPHERICAL": G.WAVE_DIRECTION_SPHERICAL}
WAVE_PROFILES = {"SIN": G.WAVE_SINE, "SAW": G.WAVE_SAW, "TRI": G.WAVE_TRIANGLE}
GRADIENT_TYPES = {"LINEAR": G.GRADIENT_LINEAR, "QUADRATIC": G.GRADIENT_QUADRATIC, "EASING": G.GRADIENT_EASING,
                  "DIAGONAL": G.GRADIENT_DIAGONAL, "SPHERICAL": G.GRADIENT_SPHERICAL,
                  "QUADRATIC_SPHERE": G.GRADIENT_QUADRATIC_SPHERE, "RADIAL": G.GRADIENT_RADIAL}


def _setting(node, table, attribute):
    value = getattr(node, attribute)
    if value not in table:
        raise Unsupported(node, f"{attribute} {value}")
    return table[value]


_AXES = {"X": 0, "Y": 1, "Z": 2}


def _vector(c, node, dims=3):
    """The node's Vector (Generated coordinates when unlinked, as Cycles), through its Texture Mapping as Cycles'
    TextureMapping applies it: the axis remapping first (output x = input `mapping_x`, NONE: 0), then the
    transform (a Normal mapping normalized). The panel's Min/Max clamps are ignored, as Cycles ignores them for
    texture nodes (its Blender sync does not pass them: tests/blender/test_svm_textures.py renders them)."""
    if dims == 1:
        return None
    vector = c.texture_vector(node)
    mapping = getattr(node, "texture_mapping", None)
    if mapping is None:
        return vector
    translation, rotation = np.asarray(mapping.translation, np.float64), np.asarray(mapping.rotation, np.float64)
    scale = np.asarray(mapping.scale, np.float64)
    axes = (mapping.mapping_x, mapping.mapping_y, mapping.mapping_z)
    kind = mapping.vector_type
    transform = translation.any() or rotation.any() or not np.all(scale == 1.0)
    if not transform and axes == ("X", "Y", "Z"):
        return vector  # Cycles skips the identity too
    if axes != ("X", "Y", "Z"):
        zero = c.b.const(0.0)
        parts = [zero if a == "NONE" else c.b.emit(svm.SVM_SEPARATE, _AXES[a] << 2 | svm.SVM_COLOR_RGB, (vector,))
                 for a in axes]
        vector = c.b.emit(svm.SVM_COMBINE, svm.SVM_COLOR_RGB, tuple(parts))
    if transform or kind == "NORMAL":
        if kind in ("TEXTURE", "NORMAL"):
            # Cycles keeps the matrix invertible: |scale| at least 1e-5 (signf(0) = +1)
            scale = np.where(np.abs(scale) < 1e-5, np.where(scale < 0, -1e-5, 1e-5), scale)
        args = (vector, c.b.const(translation), c.b.const(rotation), c.b.const(scale))
        vector = c.b.emit(svm.SVM_MAPPING, getattr(svm, f"SVM_MAPPING_{kind}"), args)
    return vector


def _w(c, node, dims):
    return c.inp(node, "W", "float") if dims in (1, 4) else None


def _floats(c, node, *names):
    return [c.inp(node, name, "float") for name in names]


@texture_node("ShaderNodeTexWhiteNoise")
def _white_noise(c, node, out):
    dims = _setting(node, DIMENSIONS, "noise_dimensions")
    color = out.name == "Color"
    return T.white_noise(c.b, _vector(c, node, dims), _w(c, node, dims), dims, color), "color" if color else "float"


@texture_node("ShaderNodeTexNoise")
def _noise(c, node, out):
    dims = _setting(node, DIMENSIONS, "noise_dimensions")
    kind = _setting(node, NOISE_TYPES, "noise_type")
    color = out.name == "Color"
    vector, w = _vector(c, node, dims), _w(c, node, dims)
    values = _floats(c, node, "Scale", "Detail", "Roughness", "Lacunarity")
    # Offset and Gain exist only for the types that read them
    values.append(c.inp(node, "Offset", "float") if kind in (G.NOISE_HYBRID_MULTIFRACTAL, G.NOISE_RIDGED_MULTIFRACTAL,
                                                             G.NOISE_HETERO_TERRAIN) else None)
    values.append(c.inp(node, "Gain", "float") if kind in (G.NOISE_HYBRID_MULTIFRACTAL,
                                                           G.NOISE_RIDGED_MULTIFRACTAL) else None)
    values.append(c.inp(node, "Distortion", "float"))
    value = T.noise(c.b, vector, w, *values, dims, kind, bool(node.normalize) and kind == G.NOISE_FBM, color)
    return value, "color" if color else "float"


@texture_node("ShaderNodeTexVoronoi")
def _voronoi(c, node, out):
    dims = _setting(node, DIMENSIONS, "voronoi_dimensions")
    feature = _setting(node, VORONOI_FEATURES, "feature")
    metric = _setting(node, VORONOI_METRICS, "distance")
    if out.name not in T.VORONOI_OUTPUTS:
        raise Unsupported(node, f"output {out.name}")
    fractal = feature in (G.VORONOI_F1, G.VORONOI_F2, G.VORONOI_SMOOTH_F1, G.VORONOI_DISTANCE_TO_EDGE)
    scale = c.inp(node, "Scale", "float")
    detail, roughness, lacunarity = (_floats(c, node, "Detail", "Roughness", "Lacunarity") if fractal
                                     else (c.b.const(0.0), None, None))
    smoothness = c.inp(node, "Smoothness", "float") if feature == G.VORONOI_SMOOTH_F1 else None
    exponent = c.inp(node, "Exponent", "float") if metric == G.VORONOI_MINKOWSKI and dims > 1 else None
    randomness = c.inp(node, "Randomness", "float")
    value = T.voronoi(c.b, _vector(c, node, dims), _w(c, node, dims), scale, detail, roughness, lacunarity,
                      smoothness, exponent, randomness, dims, feature, metric, bool(node.normalize), out.name)
    kind = {"Color": "color", "Position": "vector"}.get(out.name, "float")
    return value, kind


@texture_node("ShaderNodeTexWave")
def _wave(c, node, out):
    bands = node.wave_type == "BANDS"
    if node.wave_type not in ("BANDS", "RINGS"):
        raise Unsupported(node, f"wave type {node.wave_type}")
    direction = _setting(node, WAVE_DIRECTIONS, "bands_direction" if bands else "rings_direction")
    profile = _setting(node, WAVE_PROFILES, "wave_profile")
    values = _floats(c, node, "Scale", "Distortion", "Detail", "Detail Scale", "Detail Roughness", "Phase Offset")
    value = T.wave(c.b, _vector(c, node), *values, G.WAVE_BANDS if bands else G.WAVE_RINGS, direction, profile)
    return value, "float" if out.name == "Fac" else "color"  # Color is Fac in grey: a splat register is both


@texture_node("ShaderNodeTexGradient")
def _gradient(c, node, out):
    value = T.gradient(c.b, _vector(c, node), _setting(node, GRADIENT_TYPES, "gradient_type"))
    return value, "float" if out.name == "Fac" else "color"


@texture_node("ShaderNodeTexChecker")
def _checker(c, node, out):
    color = out.name == "Color"
    value = T.checker(c.b, _vector(c, node), c.inp(node, "Color1", "color"), c.inp(node, "Color2", "color"),
                      c.inp(node, "Scale", "float"), color)
    return value, "color" if color else "float"


@texture_node("ShaderNodeTexBrick")
def _brick(c, node, out):
    color = out.name == "Color"
    colors = [c.inp(node, name, "color") for name in ("Color1", "Color2", "Mortar")]
    values = _floats(c, node, "Scale", "Mortar Size", "Mortar Smooth", "Bias", "Brick Width", "Row Height")
    value = T.brick(c.b, _vector(c, node), *colors, *values, float(node.offset), int(node.offset_frequency),
                    float(node.squash), int(node.squash_frequency), color)
    return value, "color" if color else "float"


@texture_node("ShaderNodeTexMagic")
def _magic(c, node, out):
    color = out.name == "Color"
    value = T.magic(c.b, _vector(c, node), *_floats(c, node, "Scale", "Distortion"), int(node.turbulence_depth),
                    color)
    return value, "color" if color else "float"
