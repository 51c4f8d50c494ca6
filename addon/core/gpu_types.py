"""Host mirrors of the structs in addon/kernels/types.h, as numpy structured dtypes.

Kept in one place so that a change to the header has exactly one counterpart here; tests/core/test_layout.py asks
the OpenCL compiler for sizeof/offsetof of each struct and compares them with these dtypes.
"""

import re
from pathlib import Path

import numpy as np


def _header_float3(name):
    """The three floats of `#define name (float3)(a, b, c)` in kernels/types.h: constants both sides share."""
    text = (Path(__file__).resolve().parent.parent / "kernels" / "types.h").read_text(encoding="utf-8")
    m = re.search(rf"#define {name} \(float3\)\(([^)]*)\)", text)
    return np.array([float(v.strip().rstrip("f")) for v in m.group(1).split(",")])


LUMINANCE = _header_float3("CLRT_LUMINANCE")  # Rec.709 weights, float64 on the host

LEAF_FLAG = 0x80000000
LEAF_COUNT_BITS = 3
MAX_LEAF_SIZE = 8

LIGHT_POINT, LIGHT_SUN, LIGHT_SPOT, LIGHT_AREA = 0, 1, 2, 3
LIGHT_TYPE_MASK, LIGHT_VISIBLE_TO_CAMERA, LIGHT_SOFT_FALLOFF = 0xFF, 0x100, 0x200
EMITTER_LIGHT, EMITTER_TRIANGLE, EMITTER_WORLD, EMITTER_SUN = 0, 1, 2, 3
AREA_RECTANGLE, AREA_ELLIPSE = 0, 1
CAMERA_PERSPECTIVE, CAMERA_ORTHOGRAPHIC = 0, 1
PATH_ALIVE, PATH_PRIMARY_HIT, PATH_AFTER_DIFFUSE = 1, 2, 4
CAUSTICS_REFLECTIVE, CAUSTICS_REFRACTIVE = 1, 2
LOBE_DIFFUSE, LOBE_GLOSSY, LOBE_TRANSMISSION = 0, 1, 2
MATERIAL_MAY_BE_TRANSPARENT = 1
INSTANCE_IDENTITY, INSTANCE_MIRRORED = 1, 2
INSTANCE_VISIBLE_CAMERA, INSTANCE_VISIBLE_BOUNCE, INSTANCE_VISIBLE_SHADOW = 4, 8, 16
INSTANCE_VISIBLE_ALL = INSTANCE_VISIBLE_CAMERA | INSTANCE_VISIBLE_BOUNCE | INSTANCE_VISIBLE_SHADOW
CLOSURE_BSDF, CLOSURE_TRANSPARENT, CLOSURE_REFRACTION, CLOSURE_GLASS, CLOSURE_GLOSSY = 0, 1, 2, 3, 4
TEXREF_NONE, TEXREF_ALPHA = -1, 1
TEXTURE_LINEAR, TEXTURE_CLOSEST = 0, 1
TEXTURE_REPEAT, TEXTURE_EXTEND, TEXTURE_CLIP, TEXTURE_MIRROR = 0, 1, 2, 3
# Procedural texture node modes (kernels/svm_textures.cl)
NOISE_FBM, NOISE_MULTIFRACTAL, NOISE_HYBRID_MULTIFRACTAL, NOISE_RIDGED_MULTIFRACTAL, NOISE_HETERO_TERRAIN = range(5)
VORONOI_F1, VORONOI_F2, VORONOI_SMOOTH_F1, VORONOI_DISTANCE_TO_EDGE, VORONOI_N_SPHERE_RADIUS = range(5)
VORONOI_EUCLIDEAN, VORONOI_MANHATTAN, VORONOI_CHEBYCHEV, VORONOI_MINKOWSKI = range(4)
WAVE_BANDS, WAVE_RINGS = 0, 1
WAVE_DIRECTION_X, WAVE_DIRECTION_Y, WAVE_DIRECTION_Z, WAVE_DIRECTION_DIAGONAL = range(4)
WAVE_DIRECTION_SPHERICAL = 3
WAVE_SINE, WAVE_SAW, WAVE_TRIANGLE = range(3)
(GRADIENT_LINEAR, GRADIENT_QUADRATIC, GRADIENT_EASING, GRADIENT_DIAGONAL, GRADIENT_SPHERICAL,
 GRADIENT_QUADRATIC_SPHERE, GRADIENT_RADIAL) = range(7)

_f4 = (np.float32, 4)
_i4 = np.int32
_f = np.float32

BVH_NODE = np.dtype([("left_min", _f4), ("left_max", _f4), ("right_min", _f4), ("right_max", _f4)])
PACKED_TRIANGLE = np.dtype([("v0", _f4), ("e1", _f4), ("e2", _f4), ("plane", _f4)])
RAY = np.dtype([("origin", _f4), ("direction", _f4)])
HIT = np.dtype([("t", _f), ("u", _f), ("v", _f), ("prim", _i4), ("instance", _i4), ("pad0", _i4), ("pad1", _i4),
                ("pad2", _i4)])
INSTANCE = np.dtype([("to_object_x", _f4), ("to_object_y", _f4), ("to_object_z", _f4), ("to_world_x", _f4),
                     ("to_world_y", _f4), ("to_world_z", _f4), ("info", (np.int32, 4)), ("scale", _f4)])
TRIANGLE_SHADING = np.dtype([("n0", _f4), ("n1", _f4), ("n2", _f4), ("ng", _f4), ("uv01", _f4), ("uv2", _f4)])
MATERIAL = np.dtype([("emission", _f4), ("closures", (np.int32, 4))])
CLOSURE = np.dtype([("base", _f4), ("specular", _f4), ("tint", _f4), ("coat", _f4), ("weight", _f4),
                    ("textures", (np.int32, 4)), ("inputs", (np.int32, 4))])
OBJECT_SHADING = np.dtype([("texspace_center", _f4), ("texspace_inv_size", _f4), ("color", _f4)])
TEXTURE_INFO = np.dtype([("layout", (np.int32, 4))])
EMITTER = np.dtype([("v0", _f4), ("e1", _f4), ("e2", _f4)])
LIGHT_TREE_NODE = np.dtype([("bounds_min", _f4), ("bounds_max", _f4), ("cone", _f4), ("spread", _f4)])
LIGHT = np.dtype([("position", _f4), ("direction", _f4), ("color", _f4), ("axis_u", _f4), ("axis_v", _f4)])
CAMERA = np.dtype([("position", _f4), ("right", _f4), ("up", _f4), ("forward", _f4), ("shift", _f4)])
PATH_STATE = np.dtype([("throughput", _f4), ("radiance", _f4), ("pixel", _i4), ("bounce", _i4), ("flags", _i4),
                       ("world_pdf", _f), ("lobe_bounces", (np.int32, 4)), ("light_normal", _f4),
                       ("min_ray_pdf", _f), ("last_bounce", _i4), ("pad1", _i4), ("pad2", _i4)])
SHADOW_SAMPLE = np.dtype([("contribution", _f4)])
RENDER_PARAMS = np.dtype([("world", _f4), ("world_x", _f4), ("world_y", _f4), ("world_z", _f4),
                          ("world_map", (np.int32, 4)), ("max_lobe_bounces", (np.int32, 4)),
                          ("world_program", (np.int32, 4)), ("distant_cone", _f4),
                          ("emitter_count", _i4), ("max_bounces", _i4), ("rr_start_bounce", _i4),
                          ("transparent_film", _i4), ("image_width", _i4), ("image_height", _i4),
                          ("pixel_offset", _i4), ("slot_count", _i4), ("region_x", _i4), ("region_y", _i4),
                          ("region_width", _i4), ("region_height", _i4), ("filter_width", _f),
                          ("clamp_direct", _f), ("clamp_indirect", _f), ("analytic_light_count", _i4),
                          ("filter_glossy", _f), ("caustics_off", _i4), ("distant_importance", _f),
                          ("light_tree_nodes", _i4), ("corner_color_triangles", _i4),
                          ("attribute_triangles", _i4), ("instance_attribute_channels", _i4),
                          ("split_light_groups", _i4), ("sample_slots", _i4), ("wave_slots", _i4),
                          ("pad0", _i4), ("pad1", _i4)])

# Every mirrored struct, by its C name: the layout test walks this table.
ALL_STRUCTS = {
    "BVHNode": BVH_NODE,
    "PackedTriangle": PACKED_TRIANGLE,
    "Ray": RAY,
    "Hit": HIT,
    "Instance": INSTANCE,
    "TriangleShading": TRIANGLE_SHADING,
    "Material": MATERIAL,
    "Closure": CLOSURE,
    "ObjectShading": OBJECT_SHADING,
    "TextureInfo": TEXTURE_INFO,
    "Light": LIGHT,
    "Emitter": EMITTER,
    "LightTreeNode": LIGHT_TREE_NODE,
    "Camera": CAMERA,
    "PathState": PATH_STATE,
    "ShadowSample": SHADOW_SAMPLE,
    "RenderParams": RENDER_PARAMS,
}


def int_bits_as_float(values):
    """Reinterpret int32 values as float32 bits, the way the kernels read `as_int(x.w)`."""
    return np.asarray(values, dtype=np.int64).astype(np.uint32).view(np.int32).view(np.float32)
