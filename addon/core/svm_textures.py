"""The procedural texture opcodes of shader programs (kernels/types.h SVM_TEX_*, decoded by svm_texture in
kernels/svm_textures.cl): one instruction per used output of a texture node, from the input Values of a
core.svm.ProgramBuilder. export/texture_nodes.py calls these for Blender's nodes; tests call them directly.

Every input is a Value (a register), in the socket order types.h gives; settings (dimensions, type, ...) go in
the variant. Mode numbers are gpu_types' NOISE_*, VORONOI_*, WAVE_*, GRADIENT_* (types.h)."""

import numpy as np

from .svm import DEFINES

COLOR = 1 << DEFINES["SVM_TEX_COLOR_BIT"]
VORONOI_OUTPUTS = {"Distance": DEFINES["SVM_VORONOI_OUT_DISTANCE"], "Color": DEFINES["SVM_VORONOI_OUT_COLOR"],
                   "Position": DEFINES["SVM_VORONOI_OUT_POSITION"], "W": DEFINES["SVM_VORONOI_OUT_W"],
                   "Radius": DEFINES["SVM_VORONOI_OUT_RADIUS"]}


def _check(value, bits, what):
    if not 0 <= int(value) < (1 << bits):
        raise ValueError(f"{what} {value} does not fit the texture instruction")
    return int(value)


def emit(b, opcode, variant, vector, inputs=(), constants=None):
    """One texture instruction: Vector in b, inputs c..h then record 0's bytes, then constant records."""
    inputs = list(inputs)
    head, more = inputs[:6], inputs[6:]
    if len(more) > 16:
        raise ValueError("a texture instruction takes at most 22 inputs")
    records = [np.zeros(4, np.float32)]  # record 0: the extra inputs' registers, written by finish()
    if constants is not None:
        records.extend(np.asarray(constants, np.float32).reshape(-1, 4))
    return b.emit(opcode, variant, (vector, *head), records=np.asarray(records), extra_args=more)


def white_noise(b, vector, w, dims, color=False):
    variant = _check(dims, 3, "dimensions") | (COLOR if color else 0)
    return emit(b, DEFINES["SVM_TEX_WHITE_NOISE"], variant, vector, (w,))


def noise(b, vector, w, scale, detail, roughness, lacunarity, offset, gain, distortion, dims, kind, normalize,
          color=False):
    variant = (_check(dims, 3, "dimensions") | _check(kind, 3, "noise type") << 3 | (1 << 6 if normalize else 0)
               | (COLOR if color else 0))
    return emit(b, DEFINES["SVM_TEX_NOISE"], variant, vector,
                (w, scale, detail, roughness, lacunarity, offset, gain, distortion))


def voronoi(b, vector, w, scale, detail, roughness, lacunarity, smoothness, exponent, randomness, dims, feature,
            metric, normalize, output="Distance"):
    variant = (_check(dims, 3, "dimensions") | _check(feature, 3, "feature") << 3 | _check(metric, 2, "metric") << 6
               | (1 << 8 if normalize else 0) | VORONOI_OUTPUTS[output] << 9)
    return emit(b, DEFINES["SVM_TEX_VORONOI"], variant, vector,
                (w, scale, detail, roughness, lacunarity, smoothness, exponent, randomness))


def wave(b, vector, scale, distortion, detail, detail_scale, detail_roughness, phase, kind, direction, profile):
    variant = _check(kind, 1, "wave type") | _check(direction, 2, "direction") << 1 | _check(profile, 2, "profile") << 3
    return emit(b, DEFINES["SVM_TEX_WAVE"], variant, vector,
                (scale, distortion, detail, detail_scale, detail_roughness, phase))


def gradient(b, vector, kind):
    return emit(b, DEFINES["SVM_TEX_GRADIENT"], _check(kind, 3, "gradient type"), vector)


def checker(b, vector, color1, color2, scale, color=False):
    return emit(b, DEFINES["SVM_TEX_CHECKER"], COLOR if color else 0, vector, (color1, color2, scale))


def brick(b, vector, color1, color2, mortar, scale, mortar_size, mortar_smooth, bias, brick_width, row_height,
          offset_amount, offset_frequency, squash_amount, squash_frequency, color=False):
    variant = (_check(offset_frequency, 7, "offset frequency") | _check(squash_frequency, 7, "squash frequency") << 9
               | (COLOR if color else 0))
    return emit(b, DEFINES["SVM_TEX_BRICK"], variant, vector,
                (color1, color2, mortar, scale, mortar_size, mortar_smooth, bias, brick_width, row_height),
                constants=[offset_amount, squash_amount, 0.0, 0.0])


def magic(b, vector, scale, distortion, depth, color=False):
    variant = _check(depth, 4, "depth") | (COLOR if color else 0)
    return emit(b, DEFINES["SVM_TEX_MAGIC"], variant, vector, (scale, distortion))
