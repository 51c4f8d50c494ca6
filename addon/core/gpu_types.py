"""Host mirrors of the structs in addon/kernels/types.h, as numpy structured dtypes.

Kept in one place so that a change to the header has exactly one counterpart here; tests/core/test_layout.py asks
the OpenCL compiler for sizeof/offsetof of each struct and compares them with these dtypes. The constants are not
copied: they are read from the header (core/header_constants.py).
"""

import numpy as np

from .header_constants import header_constants, integer_constants

# Every integer constant of kernels/types.h, as a module constant: LEAF_*, LIGHT_*, EMITTER_*, AREA_*, CAMERA_*,
# PATH_*, CAUSTICS_*, LOBE_*, MATERIAL_*, INSTANCE_*, CLOSURE_*, TEXREF_*, TEXTURE_*, the procedural texture modes
# (NOISE_*, VORONOI_*, WAVE_*, GRADIENT_*), ALPHA_SEED_SAMPLE_STRIDE, SVM_* (core/svm.py names those). The header is
# their one definition (core/header_constants.py); tests/core/test_layout.py checks the parsed values against the
# compiler's.
globals().update(integer_constants())
LUMINANCE = np.array(header_constants()["CLRT_LUMINANCE"])  # Rec.709 weights, float64 on the host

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
MATERIAL = np.dtype([("emission", _f4), ("closures", (np.int32, 4)), ("info", (np.int32, 4))])
CLOSURE = np.dtype([("base", _f4), ("specular", _f4), ("tint", _f4), ("coat", _f4), ("weight", _f4),
                    ("textures", (np.int32, 4)), ("inputs", (np.int32, 4)), ("coat_tint", _f4),
                    ("diffuse", _f4), ("thin_film", _f4), ("aniso", _f4), ("inputs_hi", (np.int32, 4)),
                    ("sheen", _f4), ("sheen_tint", _f4), ("subsurface", _f4), ("subsurface_radius", _f4)])
OBJECT_SHADING = np.dtype([("texspace_center", _f4), ("texspace_inv_size", _f4), ("color", _f4)])
TEXTURE_INFO = np.dtype([("layout", (np.int32, 4))])
EMITTER = np.dtype([("v0", _f4), ("e1", _f4), ("e2", _f4)])
LIGHT_TREE_NODE = np.dtype([("bounds_min", _f4), ("bounds_max", _f4), ("cone", _f4), ("spread", _f4)])
LIGHT = np.dtype([("position", _f4), ("direction", _f4), ("color", _f4), ("axis_u", _f4), ("axis_v", _f4)])
CAMERA = np.dtype([("position", _f4), ("right", _f4), ("up", _f4), ("forward", _f4), ("shift", _f4),
                   ("panorama", _f4), ("motion_info", _f4), ("motion", np.float32, (8, 4)),
                   ("from_frame", np.float32, (3, 4))])
PATH_STATE = np.dtype([("throughput", _f4), ("radiance", _f4), ("pixel", _i4), ("bounce", _i4), ("flags", _i4),
                       ("world_pdf", _f), ("lobe_bounces", (np.int32, 4)), ("light_normal", _f4),
                       ("min_ray_pdf", _f), ("last_bounce", _i4), ("medium", _i4), ("volume_bounces", _i4)])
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
                          ("mist_start", _f), ("mist_inv_depth", _f), ("mist_falloff", _f),
                          ("first_hit_passes", _i4), ("light_passes", _i4), ("adaptive_threshold", _f),
                          ("count_samples", _i4), ("cryptomatte_object_slots", _i4),
                          ("cryptomatte_material_slots", _i4), ("cryptomatte_asset_slots", _i4),
                          ("max_volume_bounces", _i4), ("ao_distance", _f), ("aov_mask", _i4), ("transparent_glass", _f),
                          ("lightgroups", _i4), ("world_lightgroup", _i4), ("pad_lightgroups_0", _i4),
                          ("pad_lightgroups_1", _i4)])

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
