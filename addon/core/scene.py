"""SceneArrays: everything a render needs, as plain numpy arrays with fixed dtypes.

This is what the Blender exporter produces, what tests build by hand and what benchmarks load from `.npz`, so the
renderer core runs with no Blender at all.
"""

import json
from dataclasses import dataclass, field, fields, replace

import numpy as np

from . import gpu_types as gt
from .camera import Camera
from .errors import SceneError
from . import round_primitives as rp
from .materials import closures_from_json, closures_to_json, principled_closures, validate_closures
from .svm import Program
from .textures import Texture


def _zeros(shape, dtype=np.float32):
    return lambda: np.zeros(shape, dtype=dtype)


# One row per instance of a mesh (SceneArrays.instances): which mesh, its object-to-world matrix, its material
# slots (material_slots[slot_offset : slot_offset + slot_count]: a triangle's material_ids entry is a slot) and
# the ray kinds that see it (gpu_types.INSTANCE_VISIBLE_*).
INSTANCE_INPUT = np.dtype([("mesh", np.int32), ("matrix", np.float64, (4, 4)), ("slot_offset", np.int32),
                           ("slot_count", np.int32), ("visibility", np.int32)])


def instance_table(meshes, matrices, slot_offset=0, slot_count=None, visibility=gt.INSTANCE_VISIBLE_ALL):
    """An INSTANCE_INPUT table from per-instance mesh indices and (I, 4, 4) matrices; slot_count None: every
    material (with the default material_slots, a triangle's material_ids entry is then its material)."""
    matrices = np.asarray(matrices, np.float64).reshape(-1, 4, 4)
    table = np.zeros(matrices.shape[0], INSTANCE_INPUT)
    table["mesh"] = meshes
    table["matrix"] = matrices
    table["slot_offset"] = slot_offset
    table["slot_count"] = -1 if slot_count is None else slot_count
    table["visibility"] = visibility
    return table


@dataclass
class SceneArrays:
    # (N, 3, 3) float32: world space when there are no instances; with instances, the object-space triangles of
    # every mesh, one run (`meshes`) after another.
    triangles: np.ndarray = field(default_factory=_zeros((0, 3, 3)))
    normals: np.ndarray = None  # (N, 3, 3) float32 shading normal per corner; None: flat (geometric)
    uvs: np.ndarray = None  # (N, 3, 2) float32 per corner; None: zeros
    material_ids: np.ndarray = None  # (N,) int32 index into the material table; None: all 0
    material_albedo: np.ndarray = field(default_factory=lambda: np.full((1, 3), 0.8, np.float32))  # (M, 3)
    material_emission: np.ndarray = field(default_factory=_zeros((1, 3)))  # (M, 3) radiance
    lights: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=gt.LIGHT))  # (L,) gpu_types.LIGHT
    camera: Camera = field(default_factory=Camera)
    world_color: np.ndarray = field(default_factory=_zeros(3))  # (3,) constant world radiance
    # Principled BSDF parameters per material, (M,) float32 each; None: the defaults below. The defaults make a
    # pure Lambertian surface (Specular IOR Level 0: no specular layer), so scenes built without them keep the
    # analytic Lambert answers; the Blender export sets every one explicitly.
    material_metallic: np.ndarray = None  # 0 dielectric .. 1 conductor (F0 = albedo)
    material_roughness: np.ndarray = None  # Blender's roughness; GGX alpha = roughness^2
    material_ior: np.ndarray = None  # the dielectric specular layer's IOR
    material_specular_ior_level: np.ndarray = None  # Blender 4.x Specular IOR Level: 0.5 means F0 from the IOR

    # Node-tree materials (core.materials): per material, a list of Closures; None: one Principled closure per
    # material from the material_* arrays above, made by normalized(), so everything downstream of it sees
    # closures only. material_albedo stays the material's albedo for the Albedo pass and material_emission its
    # emission either way.
    closures: list = None
    textures: list = None  # core.textures.Texture images that closures and the world refer to by index
    world_texture: int = -1  # index into textures of an equirectangular environment (x world_color); -1: none
    world_rotation: np.ndarray = None  # (3, 3) rotation from world directions to the environment's frame

    # Instancing: meshes (K, 2) int64 rows of (first triangle, triangle count); instances an INSTANCE_INPUT table;
    # material_slots (S,) int32 material indices the instances' slot ranges point into. None: one mesh holding
    # every triangle, one identity instance of it, and material_slots = every material in order (a scene without
    # instances is exactly that).
    meshes: np.ndarray = None
    instances: np.ndarray = None
    material_slots: np.ndarray = None
    # Shader programs (core.svm.Program) per material, None where a material has none (its closures are constant
    # or image-textured); None: no programs at all. Object Info per instance: colour (I, 4) RGBA and random (I,)
    # in [0, 1); None: white, and a hash of the instance's index.
    programs: list = None
    world_program: object = None  # core.svm.Program whose emission register is the world's radiance; None: none
    instance_color: np.ndarray = None
    instance_random: np.ndarray = None
    # The Object Index and Material Index passes: each instance's object pass_index (I,) and each material's
    # pass_index (M,); None: 0. The Mist pass: World > Mist Pass (start, depth, falloff exponent: 2 quadratic, 1
    # linear, 0.5 inverse quadratic); None: Blender's defaults (5, 25, quadratic).
    instance_pass_index: np.ndarray = None
    material_pass_index: np.ndarray = None
    mist: np.ndarray = None
    # The Ambient Occlusion pass: World > Ambient Occlusion > Distance, the reach of its rays; None: Blender's 10
    ao_distance: float = None
    # Light Groups (core/lightgroups.py): the world's group slot (-1: none); lights and instances carry theirs in
    # their flag bits
    world_lightgroup: int = -1
    # Cryptomatte (core/cryptomatte.py): each instance's object name and asset name (its object's top parent's)
    # (I,), each material's name (M,): the IDs are their hashes; None (or a None entry): no ID (0)
    object_names: list = None
    asset_names: list = None
    material_names: list = None
    # Color Attribute: (N, 3, 4) float32 RGBA per triangle corner (each mesh's render colour attribute, zero for a
    # mesh without one); None: no triangle has colours (the node then reads zero, as in Cycles).
    corner_colors: np.ndarray = None
    # Named attributes (Attribute node, a named Color Attribute; kernels/svm.cl svm_attribute): (C, N, 3, 4) float32,
    # per channel a value per triangle corner as types.h "SVM_ATTRIBUTE" encodes it (xyz the value, w the alpha; a
    # triangle of a mesh without the attribute: zeros, its first corner's w -0.0; a 2D value: its second corner's
    # w -0.0); attribute_names (C,) the names
    # the channels were exported for. None: no channels.
    corner_attributes: np.ndarray = None
    attribute_names: list = None
    # Object and Instancer attributes (SVM_ATTRIBUTE_INSTANCE): (I, K, 4) float32, per instance the RGBA of each
    # property Blender finds for it (zero where it finds none); instance_attribute_names (K,) what each channel was
    # exported for. None: no such channels. flattened() drops them (they are per instance).
    instance_attributes: np.ndarray = None
    instance_attribute_names: list = None
    # Transform motion blur (core/motion.py): (I, 2, 4, 4) float64, each instance's object-to-world matrix at the
    # shutter's start and end (a static instance's are its matrix twice). None: nothing moves.
    instance_motion: np.ndarray = None
    # Homogeneous participating media (kernels/volume.cl), each three rows of four: (sigma_s rgb, HG anisotropy g),
    # (sigma_a rgb, 0), (emission rgb per unit length, boundary): world_volume (3, 4) the World's Volume filling all space;
    # material_volume (M, 3, 4) each material's Volume inside its closed meshes, a zero record where it has none,
    # boundary 1 where its Surface is unlinked (the mesh only bounds the volume: rays pass it). None: no volume.
    world_volume: np.ndarray = None
    material_volume: np.ndarray = None
    # Round primitives (core/round_primitives.py: point clouds as spheres, curves as round cone segments):
    # mesh_kinds (K,) int32 per mesh, MESH_TRIANGLES or MESH_ROUND; round_primitives (N, 8) float32, for each
    # triangle row of a round mesh its (a.xyz, ra, b.xyz, rb) (other rows: zeros). normalized() makes a round
    # mesh's triangle rows the stand-ins (lo, hi, hi) of the primitives' boxes. None: every mesh is triangles.
    # A round row's uvs hold no UV map: corners 1 and 2 are its info_uvs (core/round_primitives.py).
    mesh_kinds: np.ndarray = None
    round_primitives: np.ndarray = None

    PRINCIPLED_DEFAULTS = {"material_metallic": 0.0, "material_roughness": 0.5, "material_ior": 1.5,
                           "material_specular_ior_level": 0.0}

    @property
    def triangle_count(self):
        return int(self.triangles.shape[0])

    @property
    def material_count(self):
        return int(self.material_albedo.shape[0])

    def normalized(self):
        """A copy with every optional array filled in and every dtype fixed; validates as it goes."""
        tris = np.ascontiguousarray(self.triangles, dtype=np.float32)
        if tris.ndim != 3 or tris.shape[1:] != (3, 3):
            raise SceneError(f"triangles must have shape (N, 3, 3), not {tris.shape}")
        kinds, prims, round_rows = self._normalized_round(tris)
        if round_rows is not None:
            tris = tris.copy()
            tris[round_rows] = rp.proxy_triangles(prims[round_rows])
        check_finite_triangles(tris)
        n = tris.shape[0]
        normals = geometric_normals(tris) if self.normals is None else np.asarray(self.normals, np.float32)
        if normals.shape != (n, 3, 3):
            raise SceneError(f"normals must have shape ({n}, 3, 3), not {normals.shape}")
        uvs = np.zeros((n, 3, 2), np.float32) if self.uvs is None else np.asarray(self.uvs, np.float32)
        if uvs.shape != (n, 3, 2):
            raise SceneError(f"uvs must have shape ({n}, 3, 2), not {uvs.shape}")
        if round_rows is not None:  # the device computes a round primitive's normal at the hit; UV is 0
            normals, uvs = normals.copy(), uvs.copy()
            normals[round_rows] = 0.0
            uvs[round_rows, 0] = 0.0  # corners 1 and 2 carry its Point / Hair Info (core/round_primitives.py)
        albedo = np.atleast_2d(np.asarray(self.material_albedo, np.float32))
        emission = np.atleast_2d(np.asarray(self.material_emission, np.float32))
        if albedo.shape[1:] != (3,) or emission.shape != albedo.shape or albedo.shape[0] == 0:
            raise SceneError("material_albedo and material_emission must both have shape (M, 3) with M >= 1")
        mat = np.zeros(n, np.int32) if self.material_ids is None else np.asarray(self.material_ids, np.int32)
        if mat.shape != (n,):
            raise SceneError(f"material_ids must have shape ({n},), not {mat.shape}")
        if n and mat.min() < 0:
            raise SceneError(f"triangle {int(np.argmin(mat))} has a negative material index")
        if n and self.instances is None and self.material_slots is None and mat.max() >= albedo.shape[0]:
            bad = int(np.flatnonzero((mat < 0) | (mat >= albedo.shape[0]))[0])
            raise SceneError(f"triangle {bad} uses material {mat[bad]}, but there are {albedo.shape[0]} materials")
        # (with instances, material_ids are slots, checked against each instance's slot count below)
        lights = np.asarray(self.lights)
        if lights.dtype != gt.LIGHT:
            raise SceneError("lights must be a gpu_types.LIGHT table (see core/lights/)")
        world = np.asarray(self.world_color, np.float32).reshape(3)
        m = albedo.shape[0]
        principled = {}
        for name, default in self.PRINCIPLED_DEFAULTS.items():
            value = getattr(self, name)
            arr = np.full(m, default, np.float32) if value is None else np.asarray(value, np.float32).reshape(-1)
            if arr.shape != (m,):
                raise SceneError(f"{name} must have shape ({m},), one value per material, not {arr.shape}")
            principled[name] = arr
        for name, arr in (("normals", normals), ("uvs", uvs), ("material albedo", albedo),
                          ("material emission", emission), ("world colour", world),
                          *((n.replace("_", " "), a) for n, a in principled.items())):
            if not np.isfinite(arr).all():
                raise SceneError(f"{name} contain NaN or infinite values")
        if (principled["material_ior"] <= 0).any():
            raise SceneError("material_ior must be positive")
        self.camera.validate()
        try:
            textures = [t.validated() for t in (self.textures or [])]
        except ValueError as e:
            raise SceneError(str(e)) from None
        if not -1 <= int(self.world_texture) < len(textures):
            raise SceneError(f"world_texture {self.world_texture} is not one of the {len(textures)} textures")
        rotation = np.eye(3) if self.world_rotation is None else np.asarray(self.world_rotation, np.float64)
        if rotation.shape != (3, 3) or not np.isfinite(rotation).all():
            raise SceneError("world_rotation must be a finite 3x3 matrix")
        meshes, instances, slots = self._normalized_instances(n, mat, m)
        normalized = SceneArrays(tris, normals, uvs, mat, albedo, emission, lights, self.camera, world, **principled,
                                 textures=textures, world_texture=int(self.world_texture),
                                 world_rotation=rotation.astype(np.float32), meshes=meshes, instances=instances,
                                 material_slots=slots)
        if self.closures is not None:
            try:
                validate_closures(self.closures, m, len(textures))
            except ValueError as e:
                raise SceneError(str(e)) from None
            normalized.closures = list(self.closures)
        else:  # one material model downstream: the material_* arrays become one Principled closure each
            normalized.closures = principled_closures(normalized)
        normalized.programs = self._normalized_programs(m, normalized.closures)
        if self.world_program is not None:
            try:
                self.world_program.validate()
            except ValueError as e:
                raise SceneError(f"world: {e}") from None
            if self.world_program.emission < 0:
                raise SceneError("world: its shader program gives no radiance (emission register)")
        normalized.world_program = self.world_program
        normalized.mesh_kinds, normalized.round_primitives = kinds, prims
        if self.corner_colors is not None:
            colors = np.ascontiguousarray(self.corner_colors, np.float32)
            if colors.shape != (n, 3, 4):
                raise SceneError(f"corner_colors must have shape ({n}, 3, 4), not {colors.shape}")
            if not np.isfinite(colors).all():
                raise SceneError("corner colors contain NaN or infinite values")
            normalized.corner_colors = colors
        if self.corner_attributes is not None:
            channels = np.ascontiguousarray(self.corner_attributes, np.float32)
            names = list(self.attribute_names or [])
            if channels.ndim != 4 or channels.shape[1:] != (n, 3, 4) or channels.shape[0] != len(names):
                raise SceneError(f"corner_attributes must have shape (channels, {n}, 3, 4), one channel per "
                                 f"attribute name ({len(names)}), not {channels.shape}")
            if not np.isfinite(channels).all():
                raise SceneError("corner attributes contain NaN or infinite values")
            normalized.corner_attributes, normalized.attribute_names = channels, names
        count = instances.shape[0]
        color = np.ones((count, 4), np.float32) if self.instance_color is None else \
            np.asarray(self.instance_color, np.float32).reshape(-1, 4)
        rand = default_instance_random(count) if self.instance_random is None else \
            np.asarray(self.instance_random, np.float32).reshape(-1)
        if color.shape[0] != count or rand.shape[0] != count or not (np.isfinite(color).all() and
                                                                      np.isfinite(rand).all()):
            raise SceneError(f"instance_color and instance_random must give {count} finite rows, one per instance")
        normalized.instance_color, normalized.instance_random = color, rand
        normalized.instance_pass_index = _pass_indices(self.instance_pass_index, count, "instance_pass_index")
        normalized.material_pass_index = _pass_indices(self.material_pass_index, m, "material_pass_index")
        for name, n in (("object_names", count), ("asset_names", count), ("material_names", m)):
            values = getattr(self, name)
            values = [None] * n if values is None else [None if v is None else str(v) for v in values]
            if len(values) != n:
                raise SceneError(f"{name} must give {n} names, not {len(values)}")
            setattr(normalized, name, values)
        mist = np.asarray(DEFAULT_MIST if self.mist is None else self.mist, np.float32).reshape(-1)
        if mist.shape != (3,) or not np.isfinite(mist).all() or mist[1] < 0 or mist[2] <= 0:
            raise SceneError(f"mist must be (start, depth >= 0, falloff exponent > 0), not {self.mist}")
        normalized.mist = mist
        ao_distance = DEFAULT_AO_DISTANCE if self.ao_distance is None else float(self.ao_distance)
        if not (np.isfinite(ao_distance) and ao_distance >= 0):
            raise SceneError(f"ao_distance must be a finite distance >= 0, not {self.ao_distance}")
        normalized.ao_distance = ao_distance
        group = -1 if self.world_lightgroup is None else int(self.world_lightgroup)
        if not -1 <= group < gt.MAX_LIGHTGROUPS:
            raise SceneError(f"world_lightgroup must be -1 (none) or a Light Group slot below {gt.MAX_LIGHTGROUPS}, "
                             f"not {self.world_lightgroup}")
        normalized.world_lightgroup = group
        if self.instance_attributes is not None:
            values = np.ascontiguousarray(self.instance_attributes, np.float32)
            names = list(self.instance_attribute_names or [])
            if values.ndim != 3 or values.shape != (count, len(names), 4):
                raise SceneError(f"instance_attributes must have shape ({count}, {len(names)}, 4): one row per "
                                 f"instance, one channel per instance attribute name; not {values.shape}")
            if not np.isfinite(values).all():
                raise SceneError("instance attributes contain NaN or infinite values")
            normalized.instance_attributes, normalized.instance_attribute_names = values, names
        if self.instance_motion is not None:
            motion = np.asarray(self.instance_motion, np.float64)
            if motion.shape != (count, 2, 4, 4) or not np.isfinite(motion).all():
                raise SceneError(f"instance_motion must be ({count}, 2, 4, 4) finite matrices: each instance's at "
                                 f"the shutter's start and end; not {motion.shape}")
            if np.abs(np.linalg.det(motion[:, :, :3, :3])).min(initial=1.0) < 1e-12:
                raise SceneError("instance_motion holds a singular matrix")
            normalized.instance_motion = motion
        for name, shape in (("world_volume", (3, 4)), ("material_volume", (m, 3, 4))):
            value = getattr(self, name)
            if value is None:
                continue
            value = np.ascontiguousarray(value, np.float32)
            if value.shape != shape or not np.isfinite(value).all():
                raise SceneError(f"{name} must be finite with shape {shape}, not {value.shape}")
            if (value[..., :2, :3] < 0).any() or (np.abs(value[..., 0, 3]) >= 1).any():
                raise SceneError(f"{name}: coefficients must not be negative, anisotropy within (-1, 1)")
            setattr(normalized, name, value)
        return normalized

    def _normalized_round(self, tris):
        """(mesh_kinds or None, round_primitives or None, a boolean mask of the round meshes' triangle rows or
        None), checked."""
        if self.mesh_kinds is None:
            if self.round_primitives is not None:
                raise SceneError("round_primitives need mesh_kinds saying which meshes hold them")
            return None, None, None
        kinds = np.asarray(self.mesh_kinds, np.int32).reshape(-1)
        meshes = np.array([[0, tris.shape[0]]], np.int64) if self.meshes is None else np.asarray(self.meshes,
                                                                                                  np.int64)
        if kinds.shape[0] != meshes.shape[0] or not np.isin(kinds, rp.MESH_KINDS).all():
            raise SceneError(f"mesh_kinds must give one of {rp.MESH_KINDS} for each of the {meshes.shape[0]} meshes")
        if not (kinds == rp.MESH_ROUND).any():
            return kinds, None, None
        if self.round_primitives is None:
            raise SceneError("a round mesh (mesh_kinds) needs round_primitives")
        prims = np.ascontiguousarray(self.round_primitives, np.float32)
        try:
            rp.check_round_primitives(prims)
        except ValueError as e:
            raise SceneError(str(e)) from None
        if prims.shape[0] != tris.shape[0]:
            raise SceneError(f"round_primitives must have one row per triangle row ({tris.shape[0]}), "
                             f"not {prims.shape[0]}")
        rows = np.zeros(tris.shape[0], bool)
        for (first, count), kind in zip(meshes, kinds):
            if kind == rp.MESH_ROUND:
                rows[first:first + count] = True
        return kinds, prims, rows

    @property
    def has_round_primitives(self):
        """Whether a mesh holds round primitives (the kernels then build with CLRT_FEATURE_ROUND)."""
        return self.mesh_kinds is not None and bool((np.asarray(self.mesh_kinds) == rp.MESH_ROUND).any())

    @property
    def has_volumes(self):
        """Whether any medium scatters, absorbs or emits (the kernels then build with CLRT_FEATURE_VOLUME)."""
        return any(v is not None and ((v[..., :2, :3] > 0).any() or (v[..., 2, :3] != 0).any())
                   for v in (self.world_volume, self.material_volume))

    @property
    def has_subsurface(self):
        """Whether a closure scatters below its surface: a Subsurface Weight above 0, or one a shader program
        computes (the kernels then build with CLRT_FEATURE_SUBSURFACE)."""
        closures = self.closures or []
        if any(c.subsurface_weight > 0 for entries in closures for c in entries):
            return True
        programs = self.programs or []
        return any(p is not None and any("subsurface_weight" in b for b in p.bindings.values()) for p in programs)

    @property
    def has_sheen(self):
        """Whether any closure may have a sheen lobe (the kernels then build with CLRT_FEATURE_SHEEN); on a
        normalized scene."""
        from .materials import has_sheen
        programs = self.programs or [None] * len(self.closures or [])
        return any(has_sheen(c, program, k) for entries, program in zip(self.closures or [], programs)
                   for k, c in enumerate(entries))

    @property
    def has_thin_film(self):
        """Whether any closure may have a Thin Film (the kernels then build with CLRT_FEATURE_THIN_FILM): a Thin
        Film Thickness above the cutoff, or one a shader program computes; on a normalized scene."""
        from .materials import has_thin_film
        programs = self.programs or [None] * len(self.closures or [])
        return any(has_thin_film(c, program, k) for entries, program in zip(self.closures or [], programs)
                   for k, c in enumerate(entries))

    @property
    def has_coat_normal(self):
        """Whether a material's program computes a Coat Normal (the kernels then build with
        CLRT_FEATURE_COAT_NORMAL)."""
        from .materials import has_coat_normal
        return any(has_coat_normal(p) for p in self.programs or [])

    def volume_records(self):
        """(M + 1, 3, 4) float32: the world's medium, then each material's (kernels/types.h VOLUME_ROWS)."""
        records = np.zeros((self.material_count + 1, 3, 4), np.float32)
        if self.world_volume is not None:
            records[0] = self.world_volume
        if self.material_volume is not None:
            records[1:] = self.material_volume
        records[0, 2, 3] = 0.0
        return records

    def material_volume_flags(self):
        """(M,) int32 kernels/types.h MATERIAL_VOLUME* flags of each material."""
        flags = np.zeros(self.material_count, np.int32)
        if self.material_volume is not None:
            v = self.material_volume
            present = (v[:, :2, :3] > 0).any(axis=(1, 2)) | (v[:, 2, :3] != 0).any(axis=1)
            flags |= np.where(present, 1, 0).astype(np.int32)
            flags |= np.where(v[:, 2, 3] > 0, 2, 0).astype(np.int32)
        return flags

    def _normalized_programs(self, m, closures):
        if self.programs is None:
            return [None] * m
        if len(self.programs) != m:
            raise SceneError(f"programs must list {m} materials (None for those without), not {len(self.programs)}")
        for k, program in enumerate(self.programs):
            if program is None:
                continue
            try:
                program.validate()
            except ValueError as e:
                raise SceneError(f"material {k}: {e}") from None
            if any(not 0 <= c < len(closures[k]) for c in program.bindings):
                raise SceneError(f"material {k}: its program binds a closure it does not have")
        return list(self.programs)

    def _normalized_instances(self, n, mat, m):
        """(meshes, instances, material_slots), filled in and checked."""
        meshes = np.array([[0, n]], np.int64) if self.meshes is None else np.asarray(self.meshes, np.int64)
        if meshes.ndim != 2 or meshes.shape[1] != 2:
            raise SceneError(f"meshes must have shape (K, 2) (first triangle, count), not {meshes.shape}")
        if meshes.size and (meshes.min() < 0 or (meshes[:, 0] + meshes[:, 1]).max() > n):
            raise SceneError(f"a mesh's triangle range lies outside the {n} triangles")
        slots = np.arange(m, dtype=np.int32) if self.material_slots is None else \
            np.asarray(self.material_slots, np.int32).reshape(-1)
        if slots.size and (slots.min() < 0 or slots.max() >= m):
            raise SceneError(f"material_slots must index the {m} materials")
        if self.instances is None:
            instances = instance_table(0, np.eye(4)) if meshes.shape[0] == 1 else \
                instance_table(np.arange(meshes.shape[0]), np.broadcast_to(np.eye(4), (meshes.shape[0], 4, 4)))
        else:
            instances = np.array(self.instances, dtype=INSTANCE_INPUT).reshape(-1)
        instances["slot_count"] = np.where(instances["slot_count"] < 0, slots.size - instances["slot_offset"],
                                           instances["slot_count"])
        if instances.size == 0:
            return meshes, instances, slots
        if instances["mesh"].min() < 0 or instances["mesh"].max() >= meshes.shape[0]:
            raise SceneError(f"an instance refers to a mesh that is not one of the {meshes.shape[0]} meshes")
        matrices = instances["matrix"]
        if not np.isfinite(matrices).all():
            bad = int(np.flatnonzero(~np.isfinite(matrices).all(axis=(1, 2)))[0])
            raise SceneError(f"instance {bad} has a NaN or infinite matrix")
        det = np.linalg.det(matrices[:, :3, :3])
        if not (np.abs(det) > 0).all() or not np.allclose(matrices[:, 3], (0, 0, 0, 1)):
            bad = int(np.flatnonzero(~(np.abs(det) > 0) | ~np.isclose(matrices[:, 3], (0, 0, 0, 1)).all(axis=1))[0])
            raise SceneError(f"instance {bad} has a singular or projective matrix (only affine, invertible "
                             f"transforms can be instanced)")
        lo, count = instances["slot_offset"], instances["slot_count"]
        if lo.min() < 0 or (lo + count).max() > slots.size or count.min() < 1:
            raise SceneError("an instance's material slots lie outside material_slots")
        # Every triangle's slot must exist in every instance of its mesh.
        top = np.full(meshes.shape[0], -1, np.int64)
        for k, (first, cnt) in enumerate(meshes):
            if cnt:
                top[k] = int(mat[first:first + cnt].max())
        short = top[instances["mesh"]] >= count
        if short.any():
            bad = int(np.flatnonzero(short)[0])
            raise SceneError(f"instance {bad} has {count[bad]} material slots, but its mesh uses slot "
                             f"{top[instances['mesh'][bad]]}")
        return meshes, instances, slots

    def flattened(self):
        """A normalized copy without instances: every instance's triangles moved into world space (float64, then
        float32), normals by the inverse transpose, material slots resolved to materials. For tests and tools that
        want world-space triangles; the renderer itself never needs it."""
        s = self.normalized()
        if s.has_round_primitives:
            raise SceneError("a scene with round primitives (point clouds, curves) cannot be flattened to triangles")
        parts = {"t": [], "n": [], "uv": [], "m": [], "c": [], "a": []}
        for row in s.instances:
            first, count = (int(v) for v in s.meshes[row["mesh"]])
            lin, offset = row["matrix"][:3, :3], row["matrix"][:3, 3]
            parts["t"].append((s.triangles[first:first + count].reshape(-1, 3) @ lin.T + offset)
                              .astype(np.float32).reshape(-1, 3, 3))
            n = s.normals[first:first + count].reshape(-1, 3) @ np.linalg.inv(lin)  # rows: (inv^T n)^T
            length = np.linalg.norm(n, axis=1, keepdims=True)
            n = np.where(length > 0, n / np.where(length > 0, length, 1), 0.0)
            parts["n"].append(n.astype(np.float32).reshape(-1, 3, 3))
            parts["uv"].append(s.uvs[first:first + count])
            if s.corner_colors is not None:
                parts["c"].append(s.corner_colors[first:first + count])
            if s.corner_attributes is not None:
                parts["a"].append(s.corner_attributes[:, first:first + count])
            parts["m"].append(s.material_slots[row["slot_offset"] + s.material_ids[first:first + count]])
        join = lambda k, shape, dtype: np.concatenate(parts[k]) if parts[k] else np.zeros(shape, dtype)
        return replace(s, triangles=join("t", (0, 3, 3), np.float32), normals=join("n", (0, 3, 3), np.float32),
                       uvs=join("uv", (0, 3, 2), np.float32), material_ids=join("m", (0,), np.int32).astype(np.int32),
                       meshes=None, instances=None, material_slots=None, instance_color=None,
                       instance_random=None, instance_pass_index=None, instance_attributes=None,
                       object_names=None, asset_names=None,
                       instance_attribute_names=None,
                       corner_colors=None if s.corner_colors is None else join("c", (0, 3, 4), np.float32),
                       corner_attributes=None if s.corner_attributes is None else
                       (np.concatenate(parts["a"], axis=1) if parts["a"] else
                        np.zeros((len(s.attribute_names), 0, 3, 4), np.float32))).normalized()

    def material_closures(self):
        """Per material, its closures: the explicit ones, or one Principled closure from the material_* arrays."""
        return self.closures if self.closures is not None else principled_closures(self.normalized())

    # --- .npz round trip -------------------------------------------------------------------------------------
    def save(self, path):
        """Write the scene to a .npz file (plain arrays and JSON text, no pickles): closures, textures and the
        world map included, so benchmarks and machines without Blender can load any exported scene."""
        s = self.normalized()
        cam = s.camera
        texture_meta = [{"interpolation": t.interpolation, "extension": t.extension, "name": t.name, "srgb": t.srgb}
                        for t in s.textures]
        np.savez_compressed(
            path, triangles=s.triangles, normals=s.normals, uvs=s.uvs, material_ids=s.material_ids,
            material_albedo=s.material_albedo, material_emission=s.material_emission, lights=s.lights,
            world_color=s.world_color,
            **{name: getattr(s, name) for name in self.PRINCIPLED_DEFAULTS},
            camera_kind=np.array(cam.kind), camera_sensor_fit=np.array(cam.sensor_fit),
            camera_panorama_type=np.array(cam.panorama_type),
            camera_matrix_world=np.asarray(cam.matrix_world, np.float64),
            camera_numbers=np.array([getattr(cam, f.name) for f in fields(Camera) if f.name in _CAMERA_NUMBERS]),
            closures_json=np.array(closures_to_json(s.closures)),
            textures_json=np.array(json.dumps(texture_meta)),
            **{f"texture_{i}": t.pixels for i, t in enumerate(s.textures)},
            world_texture=np.array(s.world_texture), world_rotation=s.world_rotation,
            meshes=s.meshes, instances=s.instances, material_slots=s.material_slots,
            programs_json=np.array(json.dumps([None if p is None else p.to_json() for p in s.programs])),
            world_program_json=np.array(json.dumps(None if s.world_program is None else s.world_program.to_json())),
            instance_color=s.instance_color, instance_random=s.instance_random,
            instance_pass_index=s.instance_pass_index, material_pass_index=s.material_pass_index, mist=s.mist,
            ao_distance=np.array(s.ao_distance if s.ao_distance is not None else DEFAULT_AO_DISTANCE),
            world_lightgroup=np.array(int(s.world_lightgroup)),
            cryptomatte_names_json=np.array(json.dumps({"object_names": s.object_names, "asset_names": s.asset_names,
                                                        "material_names": s.material_names})),
            **({} if s.corner_colors is None else {"corner_colors": s.corner_colors}),
            **({} if s.world_volume is None else {"world_volume": s.world_volume}),
            **({} if s.material_volume is None else {"material_volume": s.material_volume}),
            **({} if s.corner_attributes is None else {
                "corner_attributes": s.corner_attributes,
                "attribute_names_json": np.array(json.dumps(s.attribute_names))}),
            **({} if s.instance_motion is None else {"instance_motion": s.instance_motion}),
            **({} if s.mesh_kinds is None else {"mesh_kinds": s.mesh_kinds}),
            **({} if s.round_primitives is None else {"round_primitives": s.round_primitives}),
            **({} if cam.motion is None else {"camera_motion": np.asarray(cam.motion, np.float64)}),
            **({} if cam.shutter_curve is None else {"camera_shutter_curve": np.asarray(cam.shutter_curve)}),
            **({} if s.instance_attributes is None else {
                "instance_attributes": s.instance_attributes,
                "instance_attribute_names_json": np.array(json.dumps(s.instance_attribute_names))}),
        )

    @classmethod
    def load(cls, path):
        with np.load(path, allow_pickle=False) as z:
            numbers = dict(zip([f.name for f in fields(Camera) if f.name in _CAMERA_NUMBERS],
                               z["camera_numbers"].tolist()))
            if "camera_panorama_type" in z.files:
                numbers["panorama_type"] = str(z["camera_panorama_type"])
            cam = Camera(kind=str(z["camera_kind"]), sensor_fit=str(z["camera_sensor_fit"]),
                         matrix_world=z["camera_matrix_world"], **numbers,
                         motion=z["camera_motion"] if "camera_motion" in z.files else None,
                         shutter_curve=z["camera_shutter_curve"] if "camera_shutter_curve" in z.files else None)
            # files written before closures, textures and world maps were saved load without them
            meta = json.loads(str(z["textures_json"])) if "textures_json" in z.files else []
            textures = [Texture(z[f"texture_{i}"], **m) for i, m in enumerate(meta)]
            closures_text = str(z["closures_json"]) if "closures_json" in z.files else ""
            return cls(triangles=z["triangles"], normals=z["normals"], uvs=z["uvs"],
                       material_ids=z["material_ids"], material_albedo=z["material_albedo"],
                       material_emission=z["material_emission"], lights=z["lights"], camera=cam,
                       world_color=z["world_color"],
                       **{name: z[name] for name in cls.PRINCIPLED_DEFAULTS if name in z.files},
                       closures=closures_from_json(closures_text) if closures_text else None,
                       textures=textures,
                       world_texture=int(z["world_texture"]) if "world_texture" in z.files else -1,
                       world_rotation=z["world_rotation"] if "world_rotation" in z.files else None,
                       programs=([None if p is None else Program.from_json(p)
                                  for p in json.loads(str(z["programs_json"]))] if "programs_json" in z.files
                                 else None),
                       world_program=(Program.from_json(json.loads(str(z["world_program_json"])))
                                      if "world_program_json" in z.files and
                                      json.loads(str(z["world_program_json"])) is not None else None),
                       **{name: z[name] for name in ("meshes", "instances", "material_slots", "instance_color",
                                                     "instance_random", "corner_colors", "corner_attributes",
                                                     "instance_attributes", "instance_pass_index",
                                                     "material_pass_index", "mist", "instance_motion",
                                                     "world_volume", "material_volume", "mesh_kinds",
                                                     "round_primitives") if name in z.files},
                       ao_distance=float(z["ao_distance"]) if "ao_distance" in z.files else None,
                       world_lightgroup=int(z["world_lightgroup"]) if "world_lightgroup" in z.files else -1,
                       attribute_names=(json.loads(str(z["attribute_names_json"])) if "attribute_names_json" in z.files
                                        else None),
                       **(json.loads(str(z["cryptomatte_names_json"])) if "cryptomatte_names_json" in z.files
                          else {}),
                       instance_attribute_names=(json.loads(str(z["instance_attribute_names_json"]))
                                                 if "instance_attribute_names_json" in z.files else None)
                       ).normalized()


# (files written before panoramic cameras hold the first ten)
_CAMERA_NUMBERS = ("lens", "sensor_width", "sensor_height", "shift_x", "shift_y", "ortho_scale", "clip_start",
                   "clip_end", "aperture_radius", "focus_distance", "fisheye_fov", "fisheye_lens", "latitude_min",
                   "latitude_max", "longitude_min", "longitude_max")


DEFAULT_AO_DISTANCE = 10.0  # Blender's World > Ambient Occlusion > Distance default
DEFAULT_MIST = (5.0, 25.0, 2.0)  # Blender's World > Mist Pass defaults: start 5, depth 25, quadratic falloff


def _pass_indices(values, count, name):
    out = np.zeros(count, np.int32) if values is None else np.asarray(values, np.int32).reshape(-1)
    if out.shape != (count,):
        raise SceneError(f"{name} must give {count} values, not {out.shape[0]}")
    return out


def default_instance_random(count):
    """Object Info > Random of instances the export gave none: a hash of the instance index in [0, 1)."""
    k = np.arange(count, dtype=np.uint64)
    h = (k * np.uint64(0x9E3779B97F4A7C15) + np.uint64(0x632BE59BD9B4E019)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    h ^= h >> np.uint64(31)
    return ((h >> np.uint64(40)).astype(np.float64) / float(1 << 24)).astype(np.float32)


def check_finite_triangles(tris):
    """Raise a SceneError naming the first triangles with NaN or infinite coordinates."""
    finite = np.isfinite(tris).all(axis=(1, 2))
    if not finite.all():
        bad = np.flatnonzero(~finite)
        listed = ", ".join(str(i) for i in bad[:5]) + (" ..." if bad.size > 5 else "")
        raise SceneError(f"{bad.size} triangle(s) have NaN or infinite vertex coordinates: triangle {listed}")


def geometric_normals(tris):
    """(N, 3, 3) per-corner copies of each face's unit normal; zero-area faces get +Z so shading stays finite."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.where(length > 0, length, 1), np.array([0, 0, 1], np.float32))
    return np.repeat(n[:, None, :], 3, axis=1).astype(np.float32)
