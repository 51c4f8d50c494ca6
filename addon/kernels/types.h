/* CLRT shared device types.
 *
 * Every struct that crosses the host/device boundary is declared here, once, and mirrored once on the host in
 * addon/core/gpu_types.py (tests/core/test_layout.py checks that both agree). Only float4/int4-sized members,
 * so the layout is the same on every OpenCL 1.2 driver.
 */
#ifndef CLRT_TYPES_H
#define CLRT_TYPES_H

/* A BVH child reference: a node index, or (with LEAF_FLAG set) a triangle range in the BVH's triangle order. */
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
    int prim;  /* original triangle index, -1 on a miss */
} Hit;

/* Per-triangle shading data, in original triangle order. */
typedef struct {
    float4 n0;  /* xyz: shading normal at vertex 0, w: material index (int bits) */
    float4 n1;  /* w: triangle area */
    float4 n2;  /* w: probability that light sampling picks this triangle (0 unless it emits) */
    float4 ng;  /* xyz: unit geometric normal (zero for degenerate triangles) */
} TriangleShading;

/* Next-event estimation picks one entry of the light distribution: an analytic light, an emissive triangle or
 * the world, with probability proportional to an estimate of its power (core/light_sampling.py). */
#define EMITTER_LIGHT 0
#define EMITTER_TRIANGLE 1
#define EMITTER_WORLD 2

typedef struct {
    float4 v0;  /* xyz: vertex 0, w: kind (EMITTER_*) as int bits */
    float4 e1;  /* triangles: v1 - v0, w: index (light table index or original triangle index) as int bits */
    float4 e2;  /* triangles: v2 - v0, w: the probability of picking this entry */
} Emitter;

/* A Principled-style surface (kernels/bsdf.cl): a Lambertian base under a dielectric GGX specular layer, mixed
 * with a GGX conductor by metallic. Plain data: editing a value never rebuilds a kernel. */
typedef struct {
    float4 albedo;    /* rgb: base colour (diffuse reflectance; a metal's F0), w: metallic in [0, 1] */
    float4 emission;  /* rgb: emitted radiance (two-sided), w: roughness in [0, 1] (GGX alpha = roughness^2) */
    float4 specular;  /* x: IOR, y: specular IOR level (Blender 4.x; 0.5: F0 from the IOR, 0: no specular layer),
                         zw: unused */
} Material;

#define LIGHT_POINT 0
#define LIGHT_SUN 1
#define LIGHT_SPOT 2
#define LIGHT_AREA 3

#define AREA_RECTANGLE 0
#define AREA_ELLIPSE 1

typedef struct {
    float4 position;   /* xyz, w: type (LIGHT_*) as int bits */
    float4 direction;  /* xyz: the way the light shines (unit), w: point/spot radius, sun half-angle (radians) */
    float4 color;      /* rgb: point/spot intensity (W/sr), sun irradiance (W/m^2), area radiance;
                          w: spot cos(half cone angle) */
    float4 axis_u;     /* area: half-extent along u (world); w: spot smoothstep width in cos units */
    float4 axis_v;     /* area: half-extent along v (world); w: area shape (AREA_*) as int bits */
} Light;

#define CAMERA_PERSPECTIVE 0
#define CAMERA_ORTHOGRAPHIC 1

/* The camera, already reduced to an image plane. A film position (x, y) in [-1, 1]^2 maps to the plane point
 * forward + shift + x * right + y * up (camera at distance 1 for perspective); an orthographic camera moves the
 * origin by shift + x * right + y * up instead and looks along forward. */
typedef struct {
    float4 position;  /* xyz: camera origin, w: type (CAMERA_*) as int bits */
    float4 right;     /* xyz: world vector spanning half the image width, w: aperture radius (0: pinhole) */
    float4 up;        /* xyz: world vector spanning half the image height, w: focus distance (view axis) */
    float4 forward;   /* xyz: unit view direction, w: clip start (distance along the view axis) */
    float4 shift;     /* xyz: world offset of the image centre (lens shift), w: clip end */
} Camera;

#define PATH_ALIVE 1
#define PATH_PRIMARY_HIT 2

typedef struct {
    float4 throughput;  /* rgb: path weight so far, w: solid-angle pdf of the last bounce (0: camera ray) */
    float4 radiance;    /* rgb: radiance gathered by this path in this sample */
    int pixel;
    int bounce;
    int flags;  /* PATH_* */
    float world_pdf;  /* solid-angle pdf of light sampling choosing the last bounce's direction towards the world
                         (its pick probability included), for the MIS weight when the ray escapes */
} PathState;

typedef struct {
    float4 contribution;  /* rgb: radiance to add to the path if the shadow ray is unoccluded */
} ShadowSample;

/* Render-wide constants, one struct so kernel signatures stay short. */
typedef struct {
    float4 world;  /* rgb: constant world radiance, w: probability that light sampling picks the world */
    int light_count;      /* entries of the emitter distribution (analytic lights, emissive triangles, world) */
    int max_bounces;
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
    float clamp;          /* 0: off; else each sample's radiance is scaled down to this max component */
    int pad0;
    int pad1;
} RenderParams;

#endif
