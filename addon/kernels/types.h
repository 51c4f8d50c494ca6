/* CLRT shared device types.
 *
 * Every struct that crosses the host/device boundary is declared here, once, and mirrored once on the host in
 * addon/core/gpu_types.py (tests/core/test_layout.py checks that both agree). Only float4/int4-sized members,
 * so the layout is the same on every OpenCL 1.2 driver.
 */
#ifndef CLRT_TYPES_H
#define CLRT_TYPES_H

/* Rec.709 luminance weights (Blender's default colour management): colour-to-float conversion, light power
 * estimates and the environment's importance table. The host reads this very line (core/gpu_types.py LUMINANCE),
 * so host and kernels share one definition. */
#define CLRT_LUMINANCE (float3)(0.2126f, 0.7152f, 0.0722f)

/* A BVH child reference: a node index, or (with LEAF_FLAG set) a range of primitives: triangles in a bottom-level
 * BVH (one per mesh, object space), instances in the top-level BVH (world space). Both levels use BVHNode. */
#define LEAF_FLAG 0x80000000u
#define LEAF_COUNT_BITS 3
#define LEAF_COUNT_MASK 7u
#define MAX_LEAF_SIZE 8
#define IS_LEAF(ref) (((uint)(ref)) & LEAF_FLAG)
#define LEAF_FIRST(ref) ((int)((((uint)(ref)) & ~LEAF_FLAG) >> LEAF_COUNT_BITS))
#define LEAF_COUNT(ref) ((int)((((uint)(ref)) & LEAF_COUNT_MASK) + 1u))

/* One inner node: the bounds of both children, so a visit tests both boxes and orders them. */
typedef struct {
    float4 left_min;   /* xyz: left child's box min, w: left child reference (int bits) */
    float4 left_max;   /* xyz: left child's box max */
    float4 right_min;  /* xyz: right child's box min, w: right child reference (int bits) */
    float4 right_max;  /* xyz: right child's box max */
} BVHNode;

/* A triangle in BVH order: one vertex and two edges for Moller-Trumbore's inside test, and its plane (computed
 * on the host in double precision) for the hit distance, which stays accurate on slivers where the edges'
 * cross product loses most of its digits in single precision. */
typedef struct {
    float4 v0;     /* xyz: vertex 0, w: original triangle index (int bits) */
    float4 e1;     /* v1 - v0 */
    float4 e2;     /* v2 - v0 */
    float4 plane;  /* xyz: unit normal (zero if degenerate), w: its dot product with v0 */
} PackedTriangle;

typedef struct {
    float4 origin;     /* xyz, w: tmin */
    float4 direction;  /* xyz, w: tmax */
} Ray;

typedef struct {
    float t;
    float u;
    float v;
    int prim;      /* original triangle index (into TriangleShading), -1 on a miss */
    int instance;  /* index of the instance hit (into the Instance table) */
    int pad0;
    int pad1;
    int pad2;
} Hit;

/* Instance flags; the INSTANCE_VISIBLE_* bits double as the ray kinds the traversal kernels are given. */
#define INSTANCE_IDENTITY 1        /* the matrix is exactly the identity: no transform at all (bit-exact) */
#define INSTANCE_MIRRORED 2        /* negative determinant: the UV frame's handedness flips */
#define INSTANCE_VISIBLE_CAMERA 4  /* camera rays see it */
#define INSTANCE_VISIBLE_BOUNCE 8  /* bounce rays (diffuse, glossy, transmission) see it */
#define INSTANCE_VISIBLE_SHADOW 16 /* it casts shadows */
#define INSTANCE_VISIBLE_ALL (INSTANCE_VISIBLE_CAMERA | INSTANCE_VISIBLE_BOUNCE | INSTANCE_VISIBLE_SHADOW)
#define INSTANCE_MOTION 32         /* transform motion blur: the matrices follow the ray's time (kernels/motion.cl) */
#define INSTANCE_ROUND 64          /* its mesh holds round primitives, not triangles (kernels/round.cl) */
#define INSTANCE_HOLDOUT 128       /* a holdout object (Object > Visibility > Holdout, or a collection's Holdout in
                                      the view layer): camera rays that hit it leave alpha 0 and no light, as
                                      Cycles' SD_OBJECT_HOLDOUT_MASK; other rays see it as it is */
/* Light Groups (the view layer's, core/passes.py): the group of an instance's emission, of a light, of an
 * emitter entry, stored as group + 1 (0: in no group) in LIGHTGROUP_BITS bits of their flags at these shifts. */
#define MAX_LIGHTGROUPS 8
#define LIGHTGROUP_BITS 15
#define INSTANCE_LIGHTGROUP_SHIFT 8
#define LIGHT_LIGHTGROUP_SHIFT 12
#define EMITTER_LIGHTGROUP_SHIFT 8
#define INSTANCE_LIGHTGROUP(inst) ((((inst).info.z) >> INSTANCE_LIGHTGROUP_SHIFT & LIGHTGROUP_BITS) - 1)

/* One instance of a mesh: a leaf entry of the top-level BVH. The ray moves into object space with to_object
 * (the parameter t is the same in both spaces: the direction is transformed, not normalised); normals come back
 * with the transpose of to_object's 3x3 (the inverse transpose of to_world's), vectors with to_world. */
typedef struct {
    float4 to_object_x;  /* rows of the world-to-object 3x4 matrix */
    float4 to_object_y;
    float4 to_object_z;
    float4 to_world_x;   /* rows of the object-to-world 3x4 matrix */
    float4 to_world_y;
    float4 to_world_z;
    int4 info;           /* x: root node of the mesh's BVH, y: first material slot (material_slots), z: flags
                            (INSTANCE_*), w: first Emitter of this instance's emissive triangles (-1: none) */
    float4 scale;        /* x: |det| of the 3x3 (world area = object area x |det| x |to_world^-T n|), y: with
                            INSTANCE_MOTION, the first float4 of its record in the scene's motion buffer (int bits;
                            core/motion.py), zw: unused */
} Instance;

/* Per-triangle shading data, in original triangle order, in the mesh's own (object) space; hit_shading() in
 * instance.cl returns a hit's record in world space. */
typedef struct {
    float4 n0;    /* xyz: shading normal at vertex 0, w: material slot (int bits; the instance maps it to a material) */
    float4 n1;    /* w: triangle area */
    float4 n2;    /* w: the triangle's rank among its mesh's emissive triangles (int bits; -1: never emits): its
                     Emitter is instance.info.w + rank. hit_shading() puts the pick probability here instead */
    float4 ng;    /* xyz: unit geometric normal (zero for degenerate triangles), w: tangent z (see uv2) */
    float4 uv01;  /* xy: UV at vertex 0, zw: UV at vertex 1 */
    float4 uv2;   /* xy: UV at vertex 2, zw: x and y of the unit tangent dp/du (z in ng.w; zero: no UVs) */
} TriangleShading;

/* The packed fields of TriangleShading, by name. */
#define SHADING_MATERIAL(sh) as_int((sh).n0.w)    /* a material slot as stored; the material after hit_shading */
#define SHADING_AREA(sh) ((sh).n1.w)              /* the triangle's area (world space after hit_shading) */
#define SHADING_EMITTER(sh) as_int((sh).n2.w)     /* emissive rank in its mesh; the emitter entry after hit_shading */

/* Next-event estimation picks one entry of the light distribution (core/light_sampling.py): a distant emitter
 * (a sun or the world) by its share of the distant irradiance, or a local one (a point, spot or area light, an
 * emissive triangle) by walking the light tree (kernels/lights.cl). */
#define EMITTER_LIGHT 0    /* a local analytic light: point, spot or area */
#define EMITTER_TRIANGLE 1
#define EMITTER_WORLD 2
#define EMITTER_SUN 3      /* a distant analytic light */

typedef struct {
    float4 v0;  /* xyz: vertex 0, w: kind (EMITTER_*) as int bits */
    float4 e1;  /* triangles: v1 - v0 (world space), w: light table index, or a triangle's material, as int bits */
    float4 e2;  /* triangles: v2 - v0, w: local emitters: their trail in the light tree (uint bits: bit d set = the
                   right child at depth d); distant ones: their probability within the distant group */
} Emitter;

/* The packed fields of Emitter, by name. */
#define EMITTER_KIND(em) (as_int((em).v0.w) & 0xFF) /* EMITTER_* */
/* the Light Group of its light, emissive triangle or world (-1: none) */
#define EMITTER_LIGHTGROUP(em) ((as_int((em).v0.w) >> EMITTER_LIGHTGROUP_SHIFT & LIGHTGROUP_BITS) - 1)
#define EMITTER_INDEX(em) as_int((em).e1.w)       /* a light's table index, a triangle's material */

/* A node of the light tree over the local emitters: where they are, which way they emit and how much. */
typedef struct {
    float4 bounds_min;  /* xyz: box of the emitters, w: energy (luminance of I for point and spot lights, of L x
                           area for area lights and triangles: irradiance x distance^2 at normal incidence) */
    float4 bounds_max;  /* xyz: box, w: int bits: >= 0 the first child (the second follows it), < 0 a leaf of
                           emitter -w - 1 */
    float4 cone;        /* xyz: unit axis of the emitters' normals, w: theta_o, the half-angle about it (pi: any) */
    float4 spread;      /* x: theta_e, how far past its normal an emitter still emits (pi/2 for a surface),
                           y, z: cos and sin of theta_o, w: cos of theta_e (light_tree_importance works in cosines) */
} LightTreeNode;

/* A material is its emission and a range of closures. Where a material mixes shaders (Mix/Add Shader, Principled
Alpha), every shading point picks one closure with probability proportional to its weight (kernels/material.cl),
so a mix costs no more than one BSDF. Plain data: editing a value never rebuilds a kernel. */
#define MATERIAL_MAY_BE_TRANSPARENT 1 /* has a Transparent closure: traversal lets rays through it (alpha) */
#define MATERIAL_HAS_HOLDOUT 2        /* has a Holdout closure: a camera ray's hit drops the pixel's alpha by its
                                         weight (shade.cl, ShadingPoint.holdout) */

typedef struct {
    float4 emission;  /* rgb: emitted radiance (two-sided), w: SVM register holding the emission instead (int bits;
                         -1: the constant rgb); see kernels/svm.cl */
    int4 closures;    /* x: first closure, y: closure count (>= 1), z: flags (MATERIAL_*), w: first record of the
                         material's shader program in the program buffer (-1: no program) */
    int4 info;        /* x: the material's pass index (Material Index pass), y: MATERIAL_VOLUME* flags, z: the
                         registers of its program's AOV Output values, byte k AOV slot k's (SVM_UNBOUND: none; Shader
                         AOVs, shade.cl), w: the closure (its record index) whose coat and sheen the whole
                         emission is seen through, as Cycles attenuates a Principled BSDF's emission by its layers
                         (shade.cl emission_through_layers; such a material is left out of light sampling); -1: none */
} Material;

/* Shader AOVs (the view layer's AOVs, core/passes.py): the first MAX_AOVS of them get a film buffer each. */
#define MAX_AOVS 4

/* Material.info.y: the material has a homogeneous Volume (its medium is volumes[VOLUME_ROWS * (index + 1)]); its
 * Surface is unlinked, so the mesh is only the volume's boundary, which rays pass (Cycles' volume-only material). */
#define MATERIAL_VOLUME 1
#define MATERIAL_VOLUME_BOUNDARY 2
/* A homogeneous medium in the volumes buffer: three float4 (xyz sigma_s, w the HG anisotropy g; xyz sigma_a;
 * xyz emission, unused), medium 0 the world's (all zero: none), medium m + 1 material m's. */
#define VOLUME_ROWS 3
#define VOLUME_MAX_CROSSINGS 16 /* boundary crossings a shadow ray follows, and the bounce loop's extra rounds */

#define CLOSURE_BSDF 0        /* the Principled-style surface of kernels/bsdf.cl */
#define CLOSURE_TRANSPARENT 1 /* straight through, untinted: handled by traversal, never shaded */
#define CLOSURE_REFRACTION 2  /* the surface's refraction alone (Refraction BSDF): no reflection lobe */
#define CLOSURE_GLASS 3       /* Cycles' Glass BSDF: reflection F * Color and refraction (1 - F) * Color */
#define CLOSURE_GLOSSY 4      /* Cycles' Glossy BSDF: a GGX reflection of Color at every angle (no Fresnel) */
#define CLOSURE_TRANSLUCENT 5 /* Cycles' Translucent BSDF: Lambertian transmission of Color to the other side */
#define CLOSURE_SHEEN 6       /* Cycles' Sheen BSDF (Microfiber): the sheen lobe alone, of Color (base) and sheen.y roughness */
#define CLOSURE_HOLDOUT 7     /* Cycles' Holdout: never shaded (no light, no bounce); at a camera ray's hit its weight
                                 is the coverage the pixel's alpha loses (shade.cl, ShadingPoint.holdout) */

/* A texture reference: -1 for none, else (texture index << 1) | TEXREF_ALPHA when the Alpha output is used. A
 * float input fed by a Color output reads its luminance, as Blender converts colour to float. */
#define TEXREF_ALPHA 1
#define TEXREF_NONE (-1)

/* One closure: a Principled-style surface (kernels/bsdf.cl) with optional textures, and its mixing weight. */
typedef struct {
    float4 base;      /* rgb: base colour (diffuse reflectance; a metal's F0; glass tint), w: metallic in [0, 1] */
    float4 specular;  /* x: roughness in [0, 1] (GGX alpha = roughness^2), y: IOR, z: Specular IOR Level (Blender
                         4.x: 0.5 means F0 from the IOR, 0: no dielectric reflection), w: transmission weight */
    float4 tint;      /* rgb: colour of the dielectric reflection (Specular Tint; Glass BSDF colour), w: kind
                         (CLOSURE_*) as int bits */
    float4 coat;      /* x: coat weight, y: coat roughness, z: coat IOR, w: normal map strength */
    float4 weight;    /* x: constant mixing weight (> 0), y: weight texture reference (int bits), z: 1 when the
                         weight is x * (1 - texture) instead of x * texture, w: 1 for Multiscatter GGX (the
                         microfacet lobes carry the energy compensation of kernels/bsdf.cl), 0 for GGX */
    int4 textures;    /* texture references of x: base colour, y: roughness, z: metallic, w: tangent-space normal map */
    int4 inputs;      /* the closure inputs the material's shader program computes: 16 bytes (byte k of the int4
                         read as uchar16 is input k, SVM_INPUT_* 0-15; inputs_hi has 16-31), each an SVM
                         register, SVM_UNBOUND (255): none */
    float4 coat_tint; /* rgb: Coat Tint, the coat's colour for light crossing it at normal incidence (white: none),
                         w: unused */
    float4 diffuse;   /* x: Diffuse Roughness, the Oren-Nayar sigma of the diffuse base in [0, 1] (0: Lambertian),
                         yzw: unused */
    float4 thin_film; /* x: Thin Film Thickness (nm; at most THIN_FILM_CUTOFF: none), y: Thin Film IOR, zw: unused */
    float4 aniso;     /* x: anisotropy (Principled Anisotropic in [0, 1]; Glossy BSDF Anisotropy in [-1, 1]; 0: none),
                         y: its rotation about the normal in turns, z: the tangent's source (TANGENT_* as a float),
                         w: unused */
    int4 inputs_hi;   /* closure inputs 16-31 of the shader program (SVM_INPUT_*), as `inputs` holds 0-15 */
    float4 sheen;     /* the sheen lobe (kernels/sheen.cl): x: Sheen Weight (0: none), y: Sheen Roughness */
    float4 sheen_tint;/* rgb: Sheen Tint, the sheen's colour */
    float4 subsurface;        /* subsurface scattering (kernels/subsurface.cl): x Subsurface Weight (0: none),
                                 y Subsurface Scale, z Subsurface IOR, w Subsurface Anisotropy */
    float4 subsurface_radius; /* rgb Subsurface Radius (times Scale: the mean free path per channel), w the method
                                 (SUBSURFACE_* as a float) */
} Closure;

/* Closure.subsurface_radius.w: Cycles' random-walk methods (Christensen-Burley is exported as Random Walk, with
 * a warning). */
#define SUBSURFACE_RANDOM_WALK 0      /* refracting entry through the surface's roughness and IOR */
#define SUBSURFACE_RANDOM_WALK_SKIN 1 /* half diffuse, half refracting entry at roughness 1 and Subsurface IOR */
#define SUBSURFACE_MAX_STEPS 256      /* the walk's scattering events before it gives up (Cycles' BSSRDF_MAX_BOUNCES) */

/* Where an anisotropic closure's tangent comes from (Closure.aniso.z): Cycles' Tangent node, radial about an axis
 * of the object's Generated coordinates (an unlinked Tangent input: about Z), or the UV map's tangent. */
#define TANGENT_RADIAL_Z 0
#define TANGENT_RADIAL_X 1
#define TANGENT_RADIAL_Y 2
#define TANGENT_UV_MAP 3

#define CLOSURE_KIND_OF(c) as_int((c).tint.w)     /* CLOSURE_*: the packed kind of a Closure */

/* --- Shader programs (kernels/svm.cl; host encoder core/svm.py, which reads these defines from this file) ---
 *
 * A material whose node graph computes closure inputs (Math, Color Ramp, Texture Coordinate, ...) has a program:
 * a run of float4 records in one program buffer for the whole scene, starting at Material.closures.w. Each
 * instruction is a header record read as int4
 *     x: opcode (bits 0-7) | variant (bits 8-31: the node's operation, blend mode, output, ...)
 *     y: registers a, b, c, d (one byte each, a in the low byte): a is the destination
 *     z: registers e, f, g, h (bytes, e low): further inputs
 *     w: flags (SVM_FLAG_*) or a count of the records that follow
 * followed by as many data records as the opcode says (constants, tables). Registers are float4 (a float in .x,
 * a vector or colour in .xyz); an instruction reads all its inputs before it writes its destination, so the
 * destination may be one of its inputs. SVM_END ends a program. After it ran, Closure.inputs and
 * Material.emission.w name the registers that hold the closure inputs and the emission. */
#define SVM_REGISTERS 32
/* Whether the program's shade kernel runs shader programs at all: the host defines it 0 for a scene without any
 * (core/kernel_launch.program_defines), so that the compiler drops the interpreter, its 32 registers and every
 * node and texture function from that build (as Cycles compiles only the features a scene uses). */
/* Motion blur (core/motion.py): 1 builds the code that gives rays a time and moves the camera and instances with
 * it; a program for a scene where nothing moves is built with 0 and holds none of it, so its images are those of
 * a build before motion blur existed (scripts/determinism.py). */
#ifndef CLRT_FEATURE_MOTION
#define CLRT_FEATURE_MOTION 1
#endif

#ifndef CLRT_FEATURE_SVM
#define CLRT_FEATURE_SVM 1
#endif
/* Whether the build handles participating media (kernels/volume.cl): 0 for a scene with no World Volume and no
 * material Volume (core/kernel_launch.program_defines), so that a surface-only scene's kernels keep their code
 * and arithmetic exactly (scripts/determinism.py). */
#ifndef CLRT_FEATURE_VOLUME
#define CLRT_FEATURE_VOLUME 1
#endif
/* Whether the build has subsurface scattering (kernels/subsurface.cl): 0 for a scene where no closure has a
 * Subsurface Weight (core/kernel_launch.program_defines), so that every other scene's kernels keep their code and
 * arithmetic exactly (scripts/determinism.py). */
#ifndef CLRT_FEATURE_SUBSURFACE
#define CLRT_FEATURE_SUBSURFACE 1
#endif
/* Round primitives (core/round_primitives.py: point clouds, curves): 1 builds their intersection and shading
 * normal; a scene of triangles only is built with 0 and keeps its kernels' code and arithmetic exactly. */
#ifndef CLRT_FEATURE_ROUND
#define CLRT_FEATURE_ROUND 1
#endif
/* Whether the build has the sheen lobe (kernels/sheen.cl): 0 for a scene where no closure has a sheen
 * (core/kernel_launch.program_defines), so that the other scenes' kernels keep their code and arithmetic exactly. */
/* Whether the build has the Thin Film's table and code (kernels/fresnel.cl): 0 where no closure has a film
 * (core/kernel_launch.program_defines), which keeps its 12 KiB of __constant table out of the build. */
#ifndef CLRT_FEATURE_THIN_FILM
#define CLRT_FEATURE_THIN_FILM 1
#endif
/* Whether the build has the rough glass lobe's energy-compensation tables (kernels/ggx_tables.cl, 34 KiB of
 * __constant memory): 0 only where a device's __constant memory cannot hold them beside the other tables the scene
 * needs (core/constant_tables.py; rough glass then loses the energy of its multiple scattering, as GGX). */
#ifndef CLRT_FEATURE_GLASS_TABLES
#define CLRT_FEATURE_GLASS_TABLES 1
#endif
#ifndef CLRT_FEATURE_SHEEN
#define CLRT_FEATURE_SHEEN 1
#endif
/* Whether the build gives the coat its own normal (Principled Coat Normal, a shader program's input): 0 where no
 * program computes one (core/kernel_launch.program_defines), so that the other scenes' kernels are unchanged. */
#ifndef CLRT_FEATURE_COAT_NORMAL
#define CLRT_FEATURE_COAT_NORMAL 1
#endif
#define SVM_UNBOUND 255

/* Closure inputs a program may compute (byte k of Closure.inputs). */
#define SVM_INPUT_WEIGHT 0          /* x: multiplies the closure's mixing weight */
#define SVM_INPUT_BASE_COLOR 1      /* xyz */
#define SVM_INPUT_METALLIC 2
#define SVM_INPUT_ROUGHNESS 3
#define SVM_INPUT_IOR 4
#define SVM_INPUT_SPECULAR_LEVEL 5
#define SVM_INPUT_SPECULAR_TINT 6   /* xyz */
#define SVM_INPUT_TRANSMISSION 7
#define SVM_INPUT_COAT_WEIGHT 8
#define SVM_INPUT_COAT_ROUGHNESS 9
#define SVM_INPUT_COAT_IOR 10
#define SVM_INPUT_NORMAL 11         /* xyz: world-space shading normal (Bump, a linked Normal input) */
#define SVM_INPUT_COAT_TINT 12      /* xyz */
#define SVM_INPUT_DIFFUSE_ROUGHNESS 13
#define SVM_INPUT_THIN_FILM_THICKNESS 14
#define SVM_INPUT_THIN_FILM_IOR 15
/* Inputs 16-31 ride in Closure.inputs_hi. */
#define SVM_INPUT_SHEEN_WEIGHT 16
#define SVM_INPUT_SHEEN_ROUGHNESS 17
#define SVM_INPUT_SHEEN_TINT 18     /* xyz */
#define SVM_INPUT_COAT_NORMAL 19    /* xyz: world-space coat normal */
#define SVM_INPUT_SUBSURFACE_WEIGHT 20
#define SVM_INPUT_SUBSURFACE_RADIUS 21 /* xyz */
#define SVM_INPUT_SUBSURFACE_SCALE 22
#define SVM_INPUT_SUBSURFACE_IOR 23
#define SVM_INPUT_SUBSURFACE_ANISOTROPY 24
#define SVM_INPUT_ANISOTROPIC 25
#define SVM_INPUT_ANISOTROPIC_ROTATION 26
#define SVM_INPUT_COUNT 32

#define SVM_FLAG_CLAMP 1            /* clamp the result to [0, 1] (Math, Mix result, Map Range's own clamp) */
#define SVM_FLAG_CLAMP_FACTOR 2     /* Mix: clamp the factor to [0, 1] */
#define SVM_FLAG_VALUE 4            /* Vector Math: write the Value output (float) instead of the Vector */

/* Opcodes. Record counts after the header in brackets. */
#define SVM_END 0
#define SVM_CONST 1            /* a = [1] record */
#define SVM_CONVERT 2          /* a = convert b; variant SVM_CONVERT_* */
#define SVM_GEOMETRY 3         /* a = shading-point quantity; variant SVM_GEOM_* */
#define SVM_MATH 4             /* a = op(b, c, d); variant SVM_MATH_*; SVM_FLAG_CLAMP */
#define SVM_VECTOR_MATH 5      /* a = op(b, c, d) (d: Scale in .x for SCALE, a vector otherwise); SVM_FLAG_VALUE */
#define SVM_MIX 6              /* a = mix(b: factor, c: A, d: B); variant SVM_MIX_FLOAT/VECTOR/VECTOR_NONUNIFORM,
                                  or SVM_MIX_COLOR + blend mode (SVM_BLEND_*) */
#define SVM_MAP_RANGE 7        /* a = map(b value, c from_min, d from_max, e to_min, f to_max, g steps); variant
                                  SVM_MAP_RANGE_*; SVM_FLAG_CLAMP */
#define SVM_CLAMP 8            /* a = clamp(b, c min, d max); variant 0 MINMAX, 1 RANGE */
#define SVM_RAMP 9             /* a = table(b.x) [w records: RGBA table over [0, 1]]; variant 1: interpolate */
#define SVM_CURVES 10          /* a = mix(c, curves(c), b fac) [w records: 1 range (x: min_x, y: 1/(max_x-min_x)),
                                  then the rgb table]; extrapolated as Cycles */
#define SVM_SEPARATE 11        /* a.x = component (variant >> 2) of b in space (variant & 3: SVM_COLOR_*) */
#define SVM_COMBINE 12         /* a = (b.x, c.x, d.x) from space variant (SVM_COLOR_*) to RGB */
#define SVM_INVERT 13          /* a = mix(c, 1 - c, b fac) */
#define SVM_GAMMA 14           /* a = c ^ b.x */
#define SVM_BRIGHT_CONTRAST 15 /* a = (b colour, c bright, d contrast) */
#define SVM_HSV 16             /* a = (b hue, c saturation, d value, e fac, f colour) */
#define SVM_FRESNEL 17         /* a = fresnel(b IOR, c normal; c SVM_UNBOUND: the shading normal) */
#define SVM_LAYER_WEIGHT 18    /* a = (b blend, c normal); variant 0 Fresnel, 1 Facing */
#define SVM_MAPPING 19         /* a = map(b vector, c location, d rotation, e scale); variant SVM_MAPPING_* */
#define SVM_IMAGE 20           /* a = image texture w (TEXREF) at b.xy; .w the alpha (a float read picks one) */
#define SVM_BUMP 21            /* a = normal(b strength, c distance, d height, e height at P + dx, f at P + dy,
                                  g normal); variant 1: invert. The program evaluates the height three times. */
#define SVM_NORMAL_MAP 23      /* a = tangent-space Normal Map (b colour, c strength) */
#define SVM_BUMP_OFFSET 22     /* variant 0/1/2: evaluate what follows at P, P + dPdx, P + dPdy (Bump), the offsets
                                  times b.x (Filter Width; kept for the SVM_BUMP that follows) */
#define SVM_BLACKBODY 24       /* a = colour of a black body at b.x kelvin (kernels/svm_spectral.cl) */
#define SVM_WAVELENGTH 25      /* a = colour of light of wavelength b.x nm (kernels/svm_spectral.cl) */
#define SVM_ATTRIBUTE 26       /* a = named attribute channel (variant >> SVM_ATTRIBUTE_CHANNEL_SHIFT) of the hit's
                                  triangle at its barycentrics, or with SVM_ATTRIBUTE_INSTANCE of the hit's instance
                                  (kernels/svm.cl svm_attribute); variant & 3: the output SVM_ATTRIBUTE_OUT_*,
                                  SVM_ATTRIBUTE_MISSING_ALPHA_ZERO: a triangle without the attribute reads alpha 0
                                  (Color Attribute) instead of 1 (Attribute) */

/* Texture opcodes: SVM_TEXTURE_FIRST .. SVM_TEXTURE_LAST are kept for the procedural textures (kernels/
 * svm_textures.cl, entry point svm_texture there). Their encoding: opcode = which texture, variant =
 * its settings (dimensions, type, ...; 24 bits), a = the destination (one instruction per used output: the
 * variant says which), b = the Vector input (a register; the compiler gives Generated coordinates when unlinked),
 * c..h = the node's next inputs in socket order (registers), w = how many records follow: record 0 as int4 holds
 * 16 further input registers (bytes, low first; SVM_UNBOUND where unused), the rest are constants. */
#define SVM_TEXTURE_FIRST 64
#define SVM_TEXTURE_LAST 127

/* The texture opcodes (kernels/svm_textures.cl svm_texture; host encoder core/svm_textures.py). Float outputs are
 * written to every component. Registers after b (the Vector), in the order they are passed: c..h, then record 0's
 * bytes x0, x1, ...; constants after record 0. Variant bits per texture:
 *   WHITE_NOISE  c W.                                     variant: dims (0-2), 8: Color (else Value)
 *   NOISE        c W, d Scale, e Detail, f Roughness, g Lacunarity, h Offset, x0 Gain, x1 Distortion.
 *                                                         variant: dims (0-2), type NOISE_* (3-5), 6: normalize,
 *                                                         8: Color (else Fac)
 *   VORONOI      c W, d Scale, e Detail, f Roughness, g Lacunarity, h Smoothness, x0 Exponent, x1 Randomness.
 *                                                         variant: dims (0-2), feature VORONOI_* (3-5), metric
 *                                                         (6-7), 8: normalize, output SVM_VORONOI_OUT_* (9-11)
 *   WAVE         c Scale, d Distortion, e Detail, f Detail Scale, g Detail Roughness, h Phase Offset.
 *                                                         variant: type WAVE_BANDS/RINGS (0), direction (1-2),
 *                                                         profile (3-4)
 *   GRADIENT     -                                        variant: type GRADIENT_* (0-2)
 *   CHECKER      c Color1, d Color2, e Scale.             variant: 8: Color (else Fac)
 *   BRICK        c Color1, d Color2, e Mortar, f Scale, g Mortar Size, h Mortar Smooth, x0 Bias, x1 Brick Width,
 *                x2 Row Height; constants record 1: x offset amount, y squash amount.
 *                                                         variant: offset frequency (0-6), squash frequency (9-15),
 *                                                         8: Color (else Fac)
 *   MAGIC        c Scale, d Distortion.                   variant: depth (0-3), 8: Color (else Fac) */
#define SVM_TEX_WHITE_NOISE 64
#define SVM_TEX_NOISE 65
#define SVM_TEX_VORONOI 66
#define SVM_TEX_WAVE 67
#define SVM_TEX_GRADIENT 68
#define SVM_TEX_CHECKER 69
#define SVM_TEX_BRICK 70
#define SVM_TEX_MAGIC 71
#define SVM_TEX_COLOR_BIT 8
#define SVM_VORONOI_OUT_DISTANCE 0
#define SVM_VORONOI_OUT_COLOR 1
#define SVM_VORONOI_OUT_POSITION 2
#define SVM_VORONOI_OUT_W 3
#define SVM_VORONOI_OUT_RADIUS 4

#define SVM_CONVERT_LUMINANCE 0     /* colour -> float (Blender: luminance) */
#define SVM_CONVERT_AVERAGE 1       /* vector -> float: (x + y + z) / 3 */
#define SVM_CONVERT_SPLAT 2         /* float -> vector / colour: (x, x, x) */
#define SVM_CONVERT_ALPHA 3         /* an image's alpha (.w) -> float */

#define SVM_GEOM_POSITION 0
#define SVM_GEOM_NORMAL 1           /* shading normal, facing the incoming ray */
#define SVM_GEOM_TRUE_NORMAL 2
#define SVM_GEOM_INCOMING 3         /* towards where the ray came from */
#define SVM_GEOM_BACKFACING 4
#define SVM_GEOM_UV 5
#define SVM_GEOM_GENERATED 6        /* object space, the mesh's bounding box mapped to [0, 1] */
#define SVM_GEOM_OBJECT 7           /* object-space position */
#define SVM_GEOM_OBJECT_NORMAL 8    /* Texture Coordinate > Normal: object-space normal */
#define SVM_GEOM_CAMERA 9
#define SVM_GEOM_WINDOW 10
#define SVM_GEOM_REFLECTION 11
#define SVM_GEOM_OBJECT_LOCATION 12
#define SVM_GEOM_OBJECT_RANDOM 13
#define SVM_GEOM_IS_CAMERA_RAY 14
#define SVM_GEOM_IS_DIFFUSE_RAY 15
#define SVM_GEOM_RAY_LENGTH 16
#define SVM_GEOM_RAY_DEPTH 17
#define SVM_GEOM_DIFFUSE_DEPTH 18
#define SVM_GEOM_GLOSSY_DEPTH 19
#define SVM_GEOM_TRANSMISSION_DEPTH 20
#define SVM_GEOM_OBJECT_COLOR 21
#define SVM_GEOM_IS_GLOSSY_RAY 22
#define SVM_GEOM_IS_TRANSMISSION_RAY 23
#define SVM_GEOM_IS_REFLECTION_RAY 24
#define SVM_GEOM_IS_SINGULAR_RAY 25
#define SVM_GEOM_COLOR_ATTRIBUTE 26 /* the mesh's colour attribute at the hit (rgb, alpha in .w); 0 without one */
#define SVM_GEOM_POINT_POSITION 27  /* Point Info > Position: a point's centre (world); 0 off point clouds */
#define SVM_GEOM_POINT_RADIUS 28    /* Point Info > Radius; 0 off point clouds */
#define SVM_GEOM_HAIR_INTERCEPT 29  /* Hair Info > Intercept: 0 at a curve's root to 1 at its tip; 0 off curves */
#define SVM_GEOM_HAIR_IS_STRAND 30  /* Hair Info > Is Strand: 1 on curves, else 0 */

/* SVM_ATTRIBUTE. The channels (SceneArrays.corner_attributes) are float4 per triangle corner: xyz the value (a
 * float f as (f, f, f), a 2D value as (x, y, 0)), w the alpha (1 for every type but colours). Two signed zeros mark
 * what a value cannot say (a stored alpha of -0.0 is written as +0.0): -0.0 in a triangle's first corner's w, its
 * mesh lacks the attribute (its values are zero); -0.0 in its second corner's w, the value is 2D (Fac is x, Alpha
 * 1, as Cycles reads a float2). */
#define SVM_ATTRIBUTE_OUT_VECTOR 0  /* Color / Vector: (xyz, 0) */
#define SVM_ATTRIBUTE_OUT_FAC 1     /* Fac: the average of xyz (x of a 2D value) */
#define SVM_ATTRIBUTE_OUT_ALPHA 2   /* Alpha: w */
#define SVM_ATTRIBUTE_MISSING_ALPHA_ZERO 4
#define SVM_ATTRIBUTE_INSTANCE 8    /* an Object or Instancer attribute: SceneArrays.instance_attributes, one float4
                                       per instance and channel (Blender's RGBA of the property; zero where none) */
#define SVM_ATTRIBUTE_CHANNEL_SHIFT 4

#define SVM_COLOR_RGB 0
#define SVM_COLOR_HSV 1
#define SVM_COLOR_HSL 2

#define SVM_MAPPING_POINT 0
#define SVM_MAPPING_TEXTURE 1
#define SVM_MAPPING_VECTOR 2
#define SVM_MAPPING_NORMAL 3

#define SVM_MAP_RANGE_LINEAR 0
#define SVM_MAP_RANGE_STEPPED 1
#define SVM_MAP_RANGE_SMOOTHSTEP 2
#define SVM_MAP_RANGE_SMOOTHERSTEP 3

#define SVM_MIX_FLOAT 0
#define SVM_MIX_VECTOR 1
#define SVM_MIX_VECTOR_NONUNIFORM 2
#define SVM_MIX_COLOR 16            /* + SVM_BLEND_* */

#define SVM_BLEND_MIX 0
#define SVM_BLEND_ADD 1
#define SVM_BLEND_MULTIPLY 2
#define SVM_BLEND_SUBTRACT 3
#define SVM_BLEND_SCREEN 4
#define SVM_BLEND_DIVIDE 5
#define SVM_BLEND_DIFFERENCE 6
#define SVM_BLEND_EXCLUSION 7
#define SVM_BLEND_DARKEN 8
#define SVM_BLEND_LIGHTEN 9
#define SVM_BLEND_OVERLAY 10
#define SVM_BLEND_DODGE 11
#define SVM_BLEND_BURN 12
#define SVM_BLEND_HUE 13
#define SVM_BLEND_SATURATION 14
#define SVM_BLEND_VALUE 15
#define SVM_BLEND_COLOR 16
#define SVM_BLEND_SOFT_LIGHT 17
#define SVM_BLEND_LINEAR_LIGHT 18

#define SVM_MATH_ADD 0
#define SVM_MATH_SUBTRACT 1
#define SVM_MATH_MULTIPLY 2
#define SVM_MATH_DIVIDE 3
#define SVM_MATH_MULTIPLY_ADD 4
#define SVM_MATH_POWER 5
#define SVM_MATH_LOGARITHM 6
#define SVM_MATH_SQRT 7
#define SVM_MATH_INVERSE_SQRT 8
#define SVM_MATH_ABSOLUTE 9
#define SVM_MATH_EXPONENT 10
#define SVM_MATH_MINIMUM 11
#define SVM_MATH_MAXIMUM 12
#define SVM_MATH_LESS_THAN 13
#define SVM_MATH_GREATER_THAN 14
#define SVM_MATH_SIGN 15
#define SVM_MATH_COMPARE 16
#define SVM_MATH_SMOOTH_MIN 17
#define SVM_MATH_SMOOTH_MAX 18
#define SVM_MATH_ROUND 19
#define SVM_MATH_FLOOR 20
#define SVM_MATH_CEIL 21
#define SVM_MATH_TRUNC 22
#define SVM_MATH_FRACT 23
#define SVM_MATH_MODULO 24
#define SVM_MATH_FLOORED_MODULO 25
#define SVM_MATH_WRAP 26
#define SVM_MATH_SNAP 27
#define SVM_MATH_PINGPONG 28
#define SVM_MATH_SINE 29
#define SVM_MATH_COSINE 30
#define SVM_MATH_TANGENT 31
#define SVM_MATH_ARCSINE 32
#define SVM_MATH_ARCCOSINE 33
#define SVM_MATH_ARCTANGENT 34
#define SVM_MATH_ARCTAN2 35
#define SVM_MATH_SINH 36
#define SVM_MATH_COSH 37
#define SVM_MATH_TANH 38
#define SVM_MATH_RADIANS 39
#define SVM_MATH_DEGREES 40

#define SVM_VECTOR_MATH_ADD 0
#define SVM_VECTOR_MATH_SUBTRACT 1
#define SVM_VECTOR_MATH_MULTIPLY 2
#define SVM_VECTOR_MATH_DIVIDE 3
#define SVM_VECTOR_MATH_MULTIPLY_ADD 4
#define SVM_VECTOR_MATH_CROSS_PRODUCT 5
#define SVM_VECTOR_MATH_PROJECT 6
#define SVM_VECTOR_MATH_REFLECT 7
#define SVM_VECTOR_MATH_REFRACT 8
#define SVM_VECTOR_MATH_FACEFORWARD 9
#define SVM_VECTOR_MATH_DOT_PRODUCT 10
#define SVM_VECTOR_MATH_DISTANCE 11
#define SVM_VECTOR_MATH_LENGTH 12
#define SVM_VECTOR_MATH_SCALE 13
#define SVM_VECTOR_MATH_NORMALIZE 14
#define SVM_VECTOR_MATH_ABSOLUTE 15
#define SVM_VECTOR_MATH_POWER 16
#define SVM_VECTOR_MATH_SIGN 17
#define SVM_VECTOR_MATH_MINIMUM 18
#define SVM_VECTOR_MATH_MAXIMUM 19
#define SVM_VECTOR_MATH_FLOOR 20
#define SVM_VECTOR_MATH_CEIL 21
#define SVM_VECTOR_MATH_FRACTION 22
#define SVM_VECTOR_MATH_MODULO 23
#define SVM_VECTOR_MATH_WRAP 24
#define SVM_VECTOR_MATH_SNAP 25
#define SVM_VECTOR_MATH_SINE 26
#define SVM_VECTOR_MATH_COSINE 27
#define SVM_VECTOR_MATH_TANGENT 28

/* What a program needs of an instance besides its matrices (one per Instance record, same order): Generated
 * coordinates (the mesh's bounding box as Blender's auto texture space), Object Info. */
typedef struct {
    float4 texspace_center;   /* xyz: object-space centre of the mesh's box, w: Object Info > Random in [0, 1) */
    float4 texspace_inv_size; /* xyz: 1 / half-extent (a flat axis: 1, as Blender), w: the object's pass index
                                 (Object Index pass) */
    float4 color;             /* rgb: Object Info > Color, w: alpha */
} ObjectShading;

/* Texture interpolation (flags bits 0-1) and extension (bits 2-3), as the Image Texture node names them. */
#define TEXTURE_LINEAR 0
#define TEXTURE_CLOSEST 1
#define TEXTURE_REPEAT 0
#define TEXTURE_EXTEND 1
#define TEXTURE_CLIP 2
#define TEXTURE_MIRROR 3
#define TEXTURE_INTERPOLATION(flags) ((flags) & 3)
#define TEXTURE_EXTENSION(flags) (((flags) >> 2) & 3)

/* One image in the shared texel buffer (float4 scene-linear RGBA, rows bottom to top as Blender stores them). */
typedef struct {
    int4 layout;  /* x: first texel, y: width, z: height, w: flags (TEXTURE_*) */
} TextureInfo;

/* Light.position.w holds the type (light_kinds.h LIGHT_*) and flags (LIGHT_VISIBLE_TO_CAMERA) as int bits. */
#define LIGHT_TYPE_MASK 0xFF
#define LIGHT_VISIBLE_TO_CAMERA 0x100 /* camera rays see the light (Blender's Ray Visibility > Camera) */
#define LIGHT_SOFT_FALLOFF 0x200 /* point/spot with a radius: a disk facing the shading point (Blender's Soft
                                    Falloff, on by default, as Cycles renders it), else a sphere */
#define LIGHT_TYPE(light) (as_int((light)->position.w) & LIGHT_TYPE_MASK)
/* the light's Light Group (-1: none; bits from LIGHT_LIGHTGROUP_SHIFT on) */
#define LIGHT_LIGHTGROUP(light) ((as_int((light)->position.w) >> LIGHT_LIGHTGROUP_SHIFT & LIGHTGROUP_BITS) - 1)

/* The kinds' numbers (LIGHT_POINT, ...) are in light_kinds.h, generated from core/lights/<kind>.py. */

#define AREA_RECTANGLE 0
#define AREA_ELLIPSE 1

typedef struct {
    float4 position;   /* xyz, w: type (LIGHT_*) | flags (LIGHT_VISIBLE_TO_CAMERA) as int bits */
    float4 direction;  /* xyz: the way the light shines (unit), w: point/spot radius, sun half-angle (radians) */
    float4 color;      /* rgb: point/spot intensity (W/sr), sun irradiance (W/m^2), area radiance;
                          w: spot cos(half cone angle) */
    float4 axis_u;     /* area: half-extent along u (world); sun: a radius of its disk at unit distance;
                          w: spot smoothstep width in cos units, sun disk radius tan(half-angle) */
    float4 axis_v;     /* area: half-extent along v (world); sun: the disk's radius perpendicular to axis_u;
                          w: area shape (AREA_*) as int bits */
} Light;

/* The packed fields of Light, by name. */
/* LIGHT_* type (LIGHT_TYPE_MASK), LIGHT_VISIBLE_TO_CAMERA, LIGHT_SOFT_FALLOFF */
#define LIGHT_FLAGS(l) as_int((l).position.w)
#define LIGHT_AREA_SHAPE(l) as_int((l).axis_v.w)     /* AREA_RECTANGLE or AREA_ELLIPSE */

#define CAMERA_PERSPECTIVE 0
#define CAMERA_ORTHOGRAPHIC 1
/* Blender's Panoramic cameras, one kind per projection (Cycles' kernel/camera/projection.h): no image plane, a
 * direction per film position (kernels/camera.cl panorama_direction). */
#define CAMERA_EQUIRECTANGULAR 2
#define CAMERA_FISHEYE_EQUIDISTANT 3
#define CAMERA_FISHEYE_EQUISOLID 4
#define CAMERA_MIRRORBALL 5
#define CAMERA_IS_PANORAMA(kind) ((kind) >= CAMERA_EQUIRECTANGULAR)

/* The camera, already reduced to an image plane. A film position (x, y) in [-1, 1]^2 maps to the plane point
 * forward + shift + x * right + y * up (camera at distance 1 for perspective); an orthographic camera moves the
 * origin by shift + x * right + y * up instead and looks along forward. A panoramic camera keeps right, up and
 * forward as unit axes, shift.xy is the image centre's Cycles raster position (u, v) = (0.5, 0.5) + lens shift,
 * and `panorama` holds its projection's numbers (one float4 added for these kinds: they need up to four). */
typedef struct {
    float4 position;  /* xyz: camera origin, w: type (CAMERA_*) as int bits */
    float4 right;     /* xyz: world vector spanning half the image width, w: aperture radius (0: pinhole) */
    float4 up;        /* xyz: world vector spanning half the image height, w: focus distance (view axis) */
    float4 forward;   /* xyz: unit view direction, w: clip start (distance along the view axis; along the ray for a
                         panoramic camera, as Cycles clips those) */
    float4 shift;     /* xyz: world offset of the image centre (lens shift), w: clip end */
    float4 panorama;  /* equirectangular: longitude phi = x u + y and polar angle theta = z v + w of the raster
                         position (u, v); equidistant fisheye: x half the field of view; equisolid fisheye: x twice
                         the lens, y the circle's radius, zw the sensor's width and height (mm, as fitted to the
                         image); mirror ball and the plane cameras: unused */
    float4 motion_info;   /* x: 1 where the camera moves over the shutter, y: 1 where rays carry a time (camera or
                             object motion blur; core/motion.py), z: 1 where the shutter curve is not flat (its
                             inverse CDF follows the pixel filter's table), w: unused */
    float4 motion[8];     /* the camera-to-world matrix (scale removed) at the shutter's start and end, decomposed
                             (kernels/motion.cl) */
    float4 from_frame[3]; /* rows of the inverse of the frame's camera-to-world matrix (scale removed), from which
                             the rest of this record was made: a ray moves by motion(t) * from_frame */
} Camera;

#define PATH_ALIVE 1
#define PATH_PRIMARY_HIT 2
#define PATH_AFTER_DIFFUSE 4 /* the last bounce was diffuse (Cycles' PATH_RAY_VISIBILITY_DIFFUSE): Caustics cut here */
#define PATH_THROUGH_GLASS 8 /* Film > Transparent Glass: every bounce so far refracted through a lobe at most as rough
                                as the threshold (Cycles' PATH_RAY_TRANSPARENT_BACKGROUND after LABEL_TRANSMIT_TRANSPARENT):
                                the world it escapes to is transparent */

/* Light Paths > Caustics: the kinds of caustic a render leaves out (RenderParams.caustics_off), and the lobes a
 * Surface drops for them (Surface.cut, kernels/bsdf.cl). */
#define CAUSTICS_REFLECTIVE 1 /* glossy reflection after a diffuse bounce: coat, metal, specular layer, glass's */
#define CAUSTICS_REFRACTIVE 2 /* refraction after a diffuse bounce: glass's and the Refraction BSDF's */

/* What a bounce sampled: Light Paths' per-kind limits count these. */
#define LOBE_DIFFUSE 0
#define LOBE_GLOSSY 1
#define LOBE_TRANSMISSION 2
#define LAST_BOUNCE_SINGULAR 4 /* PathState.last_bounce: the bounce sampled a smooth (singular in Cycles) lobe */

typedef struct {
    float4 throughput;  /* rgb: path weight so far, w: solid-angle pdf of the last bounce (0: camera ray) */
    float4 radiance;    /* rgb: radiance gathered by this path in this sample, w: the coverage held out at the
                           camera ray's hit (Holdout; the film's alpha loses it), 0 elsewhere */
    int pixel;
    int bounce;         /* bounces so far, of every kind */
    int flags;          /* PATH_* */
    float world_pdf;    /* solid-angle pdf of light sampling choosing the last bounce's direction towards the world
                           (its pick probability included), for the MIS weight when the ray escapes */
    int4 lobe_bounces;  /* x: diffuse, y: glossy, z: transmission bounces so far (LOBE_*), w: unused */
    float4 light_normal; /* the receiver (shading normal xyz, w: 1 if the surface transmits) that light selection
                            used at the vertex that sent the ray: a bounce that finds a light weighs it with it */
    float min_ray_pdf;  /* the smallest solid-angle pdf of this path's bounces so far, FLT_MAX for a camera ray
                           (Cycles' min_ray_pdf): Filter Glossy blurs by it */
    int last_bounce;    /* the lobe (LOBE_*) of the bounce that made the ray, | LAST_BOUNCE_SINGULAR when it was a
                           smooth lobe's; -1 for a camera ray (Light Path's Is Glossy / Singular / ... Ray) */
    int medium;         /* the medium the ray travels in (volumes buffer: 0 the world's, m + 1 material m's) */
    int volume_bounces; /* volume scatter events so far (Light Paths > Volume) */
} PathState;

typedef struct {
    float4 contribution;  /* rgb: radiance to add to the path if the shadow ray is unoccluded; w (a slot's first
                             entry): how many shadow rays the slot holds this bounce (1, or 2 with split light
                             groups: the second at slot + slot_count) */
} ShadowSample;

/* Render-wide constants, one struct so kernel signatures stay short. */
typedef struct {
    float4 world;         /* rgb: constant world radiance, or the environment texture's multiplier (strength);
                             w: probability of the world within the distant group */
    float4 world_x;       /* rows of the rotation from world directions to the environment map's frame */
    float4 world_y;
    float4 world_z;
    int4 world_map;       /* x: environment texture index (-1: constant world), y, z: width and height of its
                             importance-sampling distribution (kernels/environment.cl), w: unused */
    int4 max_lobe_bounces; /* x: diffuse, y: glossy, z: transmission bounce limits (Light Paths), w: unused */
    int4 world_program;   /* x: first record of the world's shader program (-1: none; world and world_map then
                             give its radiance), y: the register holding its radiance (rgb), zw: unused */
    float4 distant_cone;  /* a cone holding every distant emitter's directions (xyz: unit axis towards them, w:
                             cosine of its half-angle), so that light selection can weigh the distant group by the receiver's
                             cosine as it weighs the tree's nodes; xyz 0: no bound (a world, or no distant
                             emitters) */
    int emitter_count;      /* entries of the emitter distribution (analytic lights, emissive triangles, world) */
    int max_bounces;      /* Light Paths' Total */
    int rr_start_bounce;  /* Russian roulette from this bounce on */
    int transparent_film; /* 1: camera rays that miss leave alpha 0 and add no world */
    int image_width;      /* the full frame the camera spans */
    int image_height;
    int pixel_offset;     /* region pixel of slot 0: regions larger than the slot arrays render in chunks */
    int slot_count;
    int region_x;         /* the rendered window of the frame (render border); the film is this size */
    int region_y;
    int region_width;
    int region_height;
    float filter_width;   /* pixels */
    float clamp_direct;   /* 0: off; else light reaching the first hit is scaled down to this max component */
    float clamp_indirect; /* 0: off; the same for light after one or more bounces */
    int analytic_light_count; /* lights[] entries; they are also the first entries of the emitter distribution */
    float filter_glossy;  /* Light Paths > Filter Glossy as Cycles' kernel constant, 1 / value; 0: off */
    int caustics_off;     /* CAUSTICS_*: the kinds of caustic turned off (Light Paths > Caustics) */
    float distant_importance; /* irradiance estimate of the suns and the world together (light selection) */
    int light_tree_nodes;     /* 0: no local emitters */
    int corner_color_triangles; /* triangles with corner colours (Color Attribute), the first ones; 0: none */
    int attribute_triangles;    /* triangles of each named attribute channel (SVM_ATTRIBUTE); 0: no channels */
    int instance_attribute_channels; /* float4 per instance in instance_attributes (SVM_ATTRIBUTE_INSTANCE) */
    int split_light_groups;     /* 1: next-event estimation takes one light sample from each group, the light tree's
                                   local emitters and the distant ones (suns, world), at every vertex (the scene
                                   has both; kernels/lights.cl LIGHT_GROUP_*); 0: one sample from either */
    int sample_slots; /* slots per sample in this wave (core/sample_waves.py): slot i renders pixel
                         pixel_offset + i % sample_slots, sample wave_samples[i / sample_slots]; slot_count
                         (the arrays' length) where a wave holds one sample */
    int wave_slots;   /* slots this wave uses (sample_slots times its samples); the others stay idle */
    float mist_start;     /* World > Mist Pass: the distance where mist begins */
    float mist_inv_depth; /* 1 / its depth (0 for depth 0) */
    float mist_falloff;   /* the exponent of its falloff: 2 quadratic, 1 linear, 0.5 inverse quadratic */
    int first_hit_passes; /* the first-hit buffers the render holds, a bit each (core/passes.py first_hit_bit):
                             shade writes and accumulate_samples adds only these (kernel_interface.h) */
    int light_passes;     /* the light passes' buffers the render holds, a bit each (core/passes.py light_bit); 0:
                             shade keeps no light passes (kernel_interface.h LIGHT_PASSES) */
    float adaptive_threshold; /* adaptive sampling (core/adaptive.py): the Noise Threshold x 5; 0: off (every
                                 pixel takes every sample, no half-sample buffer) */
    int count_samples;    /* 1: accumulate_samples counts each pixel's samples (film_sample_count is held) */
    /* Cryptomatte (core/passes.py cryptomatte_slots): the (id, weight) pairs of each kind's per-pixel table, 0
     * where the render holds none (kernels/film.cl cryptomatte_add) */
    int cryptomatte_object_slots, cryptomatte_material_slots, cryptomatte_asset_slots;
    int max_volume_bounces; /* Light Paths > Volume, counted like the other per-kind limits */
    float ao_distance;    /* World > Ambient Occlusion > Distance: the reach of the AO pass's rays */
    int aov_mask;         /* the Shader AOV slots the render holds, bit k slot k (0: shade evaluates no AOV) */
    float transparent_glass; /* Film > Transparent Glass (with a transparent film): the largest GGX alpha a refraction
                                may have to keep the world behind transparent (Cycles' Roughness Threshold squared:
                                the roughness at most the threshold); -1: off */
    int lightgroups;      /* Light Group passes the render holds (0: shade splits no light by group) */
    int world_lightgroup; /* the world's Light Group slot (-1: none; core/lightgroups.py) */
    int pad_lightgroups_0, pad_lightgroups_1; /* the struct's size stays a multiple of its float4 alignment, as the
                                                 host's dtype */
} RenderParams;

/* Stochastic transparency's seed moves by this much per sample number (core/integrator.py ALPHA_SEED_SAMPLE_STRIDE:
 * 4096 chunks of 64 bounces, two launches each, per sample). */
#define ALPHA_SEED_SAMPLE_STRIDE 524288u

/* Procedural texture node modes (kernels/svm_textures.cl), in the order of CLRT's own numbering; the exporter
 * maps Blender's enum names onto them (core/gpu_types.py mirrors these values). */
#define NOISE_FBM 0
#define NOISE_MULTIFRACTAL 1
#define NOISE_HYBRID_MULTIFRACTAL 2
#define NOISE_RIDGED_MULTIFRACTAL 3
#define NOISE_HETERO_TERRAIN 4
#define VORONOI_F1 0
#define VORONOI_F2 1
#define VORONOI_SMOOTH_F1 2
#define VORONOI_DISTANCE_TO_EDGE 3
#define VORONOI_N_SPHERE_RADIUS 4
#define VORONOI_EUCLIDEAN 0
#define VORONOI_MANHATTAN 1
#define VORONOI_CHEBYCHEV 2
#define VORONOI_MINKOWSKI 3
#define WAVE_BANDS 0
#define WAVE_RINGS 1
#define WAVE_DIRECTION_X 0
#define WAVE_DIRECTION_Y 1
#define WAVE_DIRECTION_Z 2
#define WAVE_DIRECTION_DIAGONAL 3  /* bands */
#define WAVE_DIRECTION_SPHERICAL 3 /* rings */
#define WAVE_SINE 0
#define WAVE_SAW 1
#define WAVE_TRIANGLE 2
#define GRADIENT_LINEAR 0
#define GRADIENT_QUADRATIC 1
#define GRADIENT_EASING 2
#define GRADIENT_DIAGONAL 3
#define GRADIENT_SPHERICAL 4
#define GRADIENT_QUADRATIC_SPHERE 5
#define GRADIENT_RADIAL 6

#endif
