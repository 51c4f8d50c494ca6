/* CLRT's compiled binned-SAH BVH builder: a plain C shared library (no Python C-API), loaded by
 * addon/core/native_bvh.py through ctypes, so one build serves every Python version and the calls release the GIL
 * (Python threads build the root's two subtrees, and independent meshes, on separate cores).
 *
 * It builds the same tree as addon/core/bvh.py's numpy builder describes (same node records, leaf references,
 * leaf rules and cost model), but depth first with an explicit stack, binning all three axes of every node:
 *   - a node of at most SMALL_LEAF triangles is a leaf; otherwise the cheapest binned split (SAH, BIN_COUNT bins
 *     per axis over the centroid box) is taken when it beats a leaf or the node exceeds MAX_LEAF_SIZE;
 *   - a node that binning cannot split (all centroids in one bin) and that is too large for a leaf is halved at
 *     its middle position.
 * Primitives are 32-byte records (box and original index) partitioned in place, so the final array order is the
 * BVH's triangle order and a leaf's range is its records' position. The partition that splits a node also bins
 * its two children (over their boxes within the node's centroid box, as their exact centroid boxes are known only
 * when it ends), so each level costs one pass over the prims, not two.
 *
 * Node layout (kernels/types.h BVHNode, 64 bytes): left box min + left ref, left box max + pad, the same for the
 * right child. A reference is a node index, or LEAF_FLAG | first << LEAF_COUNT_BITS | (count - 1).
 */

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#define CLRT_EXPORT __declspec(dllexport)
#else
#define CLRT_EXPORT __attribute__((visibility("default")))
#endif

#define LEAF_FLAG 0x80000000u
#define LEAF_COUNT_BITS 3
#define MAX_LEAF_SIZE 8
#define SMALL_LEAF 2
#define BIN_COUNT 16
#define TRAVERSAL_COST 1.0
#define INTERSECTION_COST 1.0
#define PROGRESS_STEP (1 << 16) /* triangles placed in leaves between two progress calls */

#define CLRT_OK 0
#define CLRT_CANCELLED 1
#define CLRT_NO_MEMORY 2

/* Bumped whenever a signature below changes; the loader refuses a library of another version. */
CLRT_EXPORT int clrt_bvh_abi_version(void) { return 3; }

typedef struct {
    float lo[3];
    uint32_t id;
    float hi[3];
    float pad;
} Prim;

typedef struct {
    float lo[3];
    uint32_t ref;
    float hi[3];
    float pad;
} Child;

typedef struct {
    Child child[2];
} Node;

/* The record sizes, checked by the loader against its numpy mirrors (core/native_bvh.PRIM, gpu_types.BVH_NODE). */
CLRT_EXPORT void clrt_bvh_record_sizes(int64_t *sizes) {
    sizes[0] = (int64_t)sizeof(Prim);
    sizes[1] = (int64_t)sizeof(Node);
}

/* Called every PROGRESS_STEP triangles with (context, depth of the current node, triangles not yet in a leaf);
 * a nonzero return cancels the build. */
typedef int (*progress_fn)(void *context, int32_t depth, int64_t remaining);

typedef struct {
    float lo[3], hi[3];
} Box;

static void box_empty(Box *b) {
    for (int k = 0; k < 3; ++k) {
        b->lo[k] = INFINITY;
        b->hi[k] = -INFINITY;
    }
}

static void box_grow(Box *b, const float *lo, const float *hi) {
    for (int k = 0; k < 3; ++k) {
        b->lo[k] = lo[k] < b->lo[k] ? lo[k] : b->lo[k];
        b->hi[k] = hi[k] > b->hi[k] ? hi[k] : b->hi[k];
    }
}

/* Half the surface area; an empty box (lo > hi) gives 0, as the numpy builder's _half_area. */
static double half_area(const Box *b) {
    double d[3];
    for (int k = 0; k < 3; ++k) {
        double e = (double)b->hi[k] - (double)b->lo[k];
        d[k] = e > 0 ? e : 0;
    }
    return d[0] * d[1] + d[1] * d[2] + d[2] * d[0];
}

/* The split of one node: the axis and bin (left side: bins <= bin), and both children's boxes. */
typedef struct {
    int axis, bin, bins;
    float origin, scale; /* bin of a doubled centroid c: (c - origin) * scale, clamped to [0, bins) */
    double cost;         /* sum over both sides of half area x count; INFINITY when no binned split exists */
    int64_t left_count;  /* prims in bins <= bin */
    Box left, right;
} Split;

static inline int bin_of(float c, float origin, float scale, int bins) {
    float f = (c - origin) * scale; /* NaN (0 x inf on a denormal extent) and negatives go to bin 0 */
    if (!(f > 0.0f))
        return 0;
    return f >= (float)(bins - 1) ? bins - 1 : (int)f;
}

/* Bins for a node of `count` prims: BIN_COUNT, fewer for small nodes (deep in the tree, where nodes hold a few
 * triangles, clearing and sweeping 16 bins per axis would cost more than binning the prims). */
static int bins_for(int64_t count) {
    return count >= BIN_COUNT ? BIN_COUNT : (count < 4 ? 4 : (int)count);
}

#if (defined(__SSE2__) || defined(_M_X64)) && !defined(CLRT_SCALAR) /* CLRT_SCALAR: test the portable path */
#include <emmintrin.h>
/* Four-lane boxes (the fourth lane ignored: a prim's lo[3] holds its id's bits): growing a box is one vector min
 * and one max. The bin index is computed as bin_of does it, lane by lane, so partition() agrees with it. */
typedef __m128 v4;
#define V4_LOAD(p) _mm_loadu_ps(p)
#define V4_MIN(a, b) _mm_min_ps(a, b)
#define V4_MAX(a, b) _mm_max_ps(a, b)
#define V4_ADD(a, b) _mm_add_ps(a, b)
#define V4_SUB(a, b) _mm_sub_ps(a, b)
#define V4_MUL(a, b) _mm_mul_ps(a, b)
#define V4_SET1(x) _mm_set1_ps(x)
#define V4_SET(x, y, z) _mm_setr_ps(x, y, z, 0.0f)
static inline void v4_store(float *out, v4 a) { _mm_storeu_ps(out, a); }
static inline void v4_bins(v4 c, v4 origin, v4 scale, float top, int *b) {
    /* max(f, 0) returns 0 for NaN f, as bin_of; truncation of a value in [0, top] equals (int) */
    v4 f = _mm_min_ps(_mm_max_ps(_mm_mul_ps(_mm_sub_ps(c, origin), scale), _mm_setzero_ps()), _mm_set1_ps(top));
    int lanes[4];
    _mm_storeu_si128((__m128i *)lanes, _mm_cvttps_epi32(f));
    b[0] = lanes[0];
    b[1] = lanes[1];
    b[2] = lanes[2];
}
#else
typedef struct {
    float x[4];
} v4;
static inline v4 v4_load(const float *p) {
    v4 r;
    memcpy(r.x, p, sizeof r.x);
    return r;
}
/* min/max pick the second operand unless the first is strictly smaller/larger: as SSE's minps/maxps, so both
 * paths build bit-identical trees (signed zeros included). */
static inline v4 v4_min(v4 a, v4 b) {
    for (int k = 0; k < 4; ++k)
        a.x[k] = a.x[k] < b.x[k] ? a.x[k] : b.x[k];
    return a;
}
static inline v4 v4_max(v4 a, v4 b) {
    for (int k = 0; k < 4; ++k)
        a.x[k] = a.x[k] > b.x[k] ? a.x[k] : b.x[k];
    return a;
}
static inline v4 v4_add(v4 a, v4 b) {
    for (int k = 0; k < 4; ++k)
        a.x[k] += b.x[k];
    return a;
}
static inline v4 v4_sub(v4 a, v4 b) {
    for (int k = 0; k < 4; ++k)
        a.x[k] -= b.x[k];
    return a;
}
static inline v4 v4_mul(v4 a, v4 b) {
    for (int k = 0; k < 4; ++k)
        a.x[k] *= b.x[k];
    return a;
}
static inline v4 v4_set(float x, float y, float z) {
    v4 r = {{x, y, z, 0.0f}};
    return r;
}
static inline v4 v4_set1(float x) {
    v4 r = {{x, x, x, x}};
    return r;
}
static inline void v4_store(float *out, v4 a) { memcpy(out, a.x, sizeof a.x); }
#define V4_LOAD(p) v4_load(p)
#define V4_MIN(a, b) v4_min(a, b)
#define V4_MAX(a, b) v4_max(a, b)
#define V4_ADD(a, b) v4_add(a, b)
#define V4_SUB(a, b) v4_sub(a, b)
#define V4_MUL(a, b) v4_mul(a, b)
#define V4_SET1(x) v4_set1(x)
#define V4_SET(x, y, z) v4_set(x, y, z)
static inline void v4_bins(v4 c, v4 origin, v4 scale, float top, int *b) {
    for (int k = 0; k < 3; ++k)
        b[k] = bin_of(c.x[k], origin.x[k], scale.x[k], (int)top + 1);
}
#endif

/* Half area of a four-lane box, in float (only compared within one node's sweep). */
static inline float v4_half_area(v4 lo, v4 hi) {
    float d[4];
    v4_store(d, V4_SUB(hi, lo));
    return d[0] * d[1] + d[1] * d[2] + d[2] * d[0];
}

static void box_from_v4(Box *b, v4 lo, v4 hi) {
    float l[4], h[4];
    v4_store(l, lo);
    v4_store(h, hi);
    memcpy(b->lo, l, 3 * sizeof(float));
    memcpy(b->hi, h, 3 * sizeof(float));
}

/* One node's bins along all three axes, filled before the node is processed: by a pass over its prims for a
 * build's root, else while its parent partitions them (one pass over the prims per level, not two). */
typedef struct {
    v4 lo[3][BIN_COUNT], hi[3][BIN_COUNT];
    int32_t n[3][BIN_COUNT]; /* counts < 2^28 (MAX_TRIANGLES) */
    v4 origin, scale;        /* bin of a doubled centroid c along axis k: (c - origin) * scale, clamped */
    float top;               /* bins - 1 */
    int bins, live[3];
} Bins;

/* Bins over the doubled-centroid range `range` (a dead axis, of zero extent, gets scale 0: all in bin 0). */
static void bins_init(Bins *b, const Box *range, int64_t count) {
    const int nb = bins_for(count);
    float origin[3], scale[3];
    const v4 empty_lo = V4_SET1(INFINITY), empty_hi = V4_SET1(-INFINITY);
    for (int a = 0; a < 3; ++a) {
        float extent = range->hi[a] - range->lo[a];
        b->live[a] = extent > 0;
        origin[a] = range->lo[a];
        scale[a] = b->live[a] ? (float)nb / extent : 0.0f;
        for (int j = 0; j < nb; ++j) {
            b->lo[a][j] = empty_lo;
            b->hi[a][j] = empty_hi;
            b->n[a][j] = 0;
        }
    }
    b->origin = V4_SET(origin[0], origin[1], origin[2]);
    b->scale = V4_SET(scale[0], scale[1], scale[2]);
    b->top = (float)(nb - 1);
    b->bins = nb;
}

static inline void bins_add(Bins *b, v4 lo, v4 hi) {
    int k[3];
    v4_bins(V4_ADD(lo, hi), b->origin, b->scale, b->top, k);
    for (int a = 0; a < 3; ++a) {
        b->lo[a][k[a]] = V4_MIN(b->lo[a][k[a]], lo);
        b->hi[a][k[a]] = V4_MAX(b->hi[a][k[a]], hi);
        b->n[a][k[a]] += 1;
    }
}

static void bins_fill(Bins *b, const Prim *prims, int64_t count) {
    for (int64_t i = 0; i < count; ++i)
        bins_add(b, V4_LOAD(prims[i].lo), V4_LOAD(prims[i].hi));
}

static float lane(v4 v, int k) {
    float x[4];
    v4_store(x, v);
    return x[k];
}

/* The cheapest split over the filled bins (the SAH sweep from both ends of every live axis). */
static void bins_best(const Bins *b, Split *best) {
    const int nb = b->bins;
    const v4 empty_lo = V4_SET1(INFINITY), empty_hi = V4_SET1(-INFINITY);
    best->cost = INFINITY;
    best->axis = -1;
    best->bins = nb;
    best->left_count = 0;
    for (int a = 0; a < 3; ++a) {
        if (!b->live[a])
            continue;
        /* right_*[j]: union of bins j+1 .. end, swept from the far end. */
        v4 right_lo[BIN_COUNT], right_hi[BIN_COUNT];
        float right_area[BIN_COUNT];
        int32_t right_n[BIN_COUNT];
        v4 acc_lo = empty_lo, acc_hi = empty_hi;
        int32_t acc_n = 0;
        for (int j = nb - 1; j >= 1; --j) {
            acc_lo = V4_MIN(acc_lo, b->lo[a][j]);
            acc_hi = V4_MAX(acc_hi, b->hi[a][j]);
            acc_n += b->n[a][j];
            right_lo[j - 1] = acc_lo;
            right_hi[j - 1] = acc_hi;
            right_n[j - 1] = acc_n;
            right_area[j - 1] = v4_half_area(acc_lo, acc_hi);
        }
        acc_lo = empty_lo;
        acc_hi = empty_hi;
        acc_n = 0;
        for (int j = 0; j < nb - 1; ++j) {
            acc_lo = V4_MIN(acc_lo, b->lo[a][j]);
            acc_hi = V4_MAX(acc_hi, b->hi[a][j]);
            acc_n += b->n[a][j];
            if (acc_n == 0 || right_n[j] == 0)
                continue;
            double cost =
                (double)v4_half_area(acc_lo, acc_hi) * (double)acc_n + (double)right_area[j] * (double)right_n[j];
            if (cost < best->cost) {
                best->cost = cost;
                best->axis = a;
                best->bin = j;
                best->left_count = acc_n;
                box_from_v4(&best->left, acc_lo, acc_hi);
                box_from_v4(&best->right, right_lo[j], right_hi[j]);
            }
        }
    }
    if (best->axis >= 0) {
        best->origin = lane(b->origin, best->axis);
        best->scale = lane(b->scale, best->axis);
    }
}

/* The doubled-centroid range a child's bins span: its box (doubled: every centroid of its prims lies in it)
 * within the centroid box of its parent's prims. Wider than the child's exact centroid box (not known until the
 * partition that fills the bins ends), so it bins a little coarser. */
static void child_range(Box *range, const Box *box, const Box *parent_centroids) {
    for (int k = 0; k < 3; ++k) {
        float lo = 2.0f * box->lo[k], hi = 2.0f * box->hi[k];
        range->lo[k] = lo > parent_centroids->lo[k] ? lo : parent_centroids->lo[k];
        range->hi[k] = hi < parent_centroids->hi[k] ? hi : parent_centroids->hi[k];
        if (range->hi[k] < range->lo[k])
            range->hi[k] = range->lo[k];
    }
}

/* Move the left side's prims to the front (Hoare's scheme: each prim is classified once, each misplaced pair
 * swapped once); returns their count, fills both sides' exact centroid boxes and, where given, both children's
 * bins. A prim goes left when its bin (bin_of, the same float operations as the binning) is at most s->bin, i.e.
 * when !((c - origin) * scale >= bin + 1): NaN goes left as bin_of sends it to bin 0. */
static int64_t partition(Prim *prims, int64_t count, const Split *s, Box *left_c, Box *right_c, Bins *left_bins,
                         Bins *right_bins) {
    const int a = s->axis;
    const float origin = s->origin, scale = s->scale, limit = (float)(s->bin + 1);
    v4 llo = V4_SET1(INFINITY), lhi = V4_SET1(-INFINITY), rlo = llo, rhi = lhi;
#define IS_LEFT(k) (!(((prims[k].lo[a] + prims[k].hi[a]) - origin) * scale >= limit))
#define TAKE(clo, chi, bins, k)                                  \
    do {                                                         \
        v4 lo_ = V4_LOAD(prims[k].lo), hi_ = V4_LOAD(prims[k].hi); \
        v4 c_ = V4_ADD(lo_, hi_);                                \
        clo = V4_MIN(clo, c_);                                   \
        chi = V4_MAX(chi, c_);                                   \
        if (bins)                                                \
            bins_add(bins, lo_, hi_);                            \
    } while (0)
    int64_t i = 0, j = count - 1;
    for (;;) {
        while (i <= j && IS_LEFT(i)) {
            TAKE(llo, lhi, left_bins, i);
            ++i;
        }
        while (i < j && !IS_LEFT(j)) {
            TAKE(rlo, rhi, right_bins, j);
            --j;
        }
        if (i >= j) {
            if (i == j) /* the first scan stopped at this right-side prim */
                TAKE(rlo, rhi, right_bins, i);
            break;
        }
        Prim t = prims[i];
        prims[i] = prims[j];
        prims[j] = t;
        TAKE(llo, lhi, left_bins, i);
        TAKE(rlo, rhi, right_bins, j);
        ++i;
        --j;
    }
#undef IS_LEFT
#undef TAKE
    box_from_v4(left_c, llo, lhi);
    box_from_v4(right_c, rlo, rhi);
    return i;
}

/* Boxes and centroid box of a run of prims (the halves of a middle split, and a build's root). */
static void measure(const Prim *prims, int64_t count, Box *box, Box *centroids) {
    box_empty(box);
    box_empty(centroids);
    for (int64_t i = 0; i < count; ++i) {
        float c[3];
        for (int k = 0; k < 3; ++k)
            c[k] = prims[i].lo[k] + prims[i].hi[k];
        box_grow(box, prims[i].lo, prims[i].hi);
        box_grow(centroids, c, c);
    }
}

/* The decision for one node whose bins are filled: 0 leaf, else the left side's count (prims reordered, boxes
 * filled, and the children's bins where they are given and the child will not be a small leaf). */
static int64_t split_node(Prim *prims, int64_t count, const Box *box, const Box *centroids, const Bins *bins,
                          int force, Box *lbox, Box *rbox, Box *lc, Box *rc, Bins *left_bins, Bins *right_bins) {
    if (count <= SMALL_LEAF && !force)
        return 0;
    if (count < 2)
        return 0;
    Split s;
    bins_best(bins, &s);
    int too_big = count > MAX_LEAF_SIZE;
    if (s.axis >= 0) {
        double area = half_area(box);
        if (area < 1e-30)
            area = 1e-30;
        double split_cost = TRAVERSAL_COST + INTERSECTION_COST * s.cost / area;
        double leaf_cost = INTERSECTION_COST * (double)count;
        if (!(split_cost < leaf_cost || too_big || force))
            return 0;
        Bins *lb = NULL, *rb = NULL;
        if (left_bins && s.left_count > SMALL_LEAF) {
            Box range;
            child_range(&range, &s.left, centroids);
            bins_init(left_bins, &range, s.left_count);
            lb = left_bins;
        }
        if (right_bins && count - s.left_count > SMALL_LEAF) {
            Box range;
            child_range(&range, &s.right, centroids);
            bins_init(right_bins, &range, count - s.left_count);
            rb = right_bins;
        }
        int64_t left = partition(prims, count, &s, lc, rc, lb, rb);
        *lbox = s.left;
        *rbox = s.right;
        return left;
    }
    if (!too_big && !force)
        return 0;
    int64_t left = count / 2; /* no binned split: halve by position, measure and bin both halves */
    measure(prims, left, lbox, lc);
    measure(prims + left, count - left, rbox, rc);
    if (left_bins) {
        bins_init(left_bins, lc, left);
        bins_fill(left_bins, prims, left);
    }
    if (right_bins) {
        bins_init(right_bins, rc, count - left);
        bins_fill(right_bins, prims + left, count - left);
    }
    return left;
}

/* Boxes of N triangles (N x 3 x 3 float32) as prims with their index (first_id + position: threads fill parts of
 * one array); their box into bounds[6]. Returns the number of triangles with a non-finite coordinate (the caller
 * names them and builds nothing). */
CLRT_EXPORT int64_t clrt_triangle_prims(const float *tris, int64_t n, Prim *prims, float *bounds, int64_t first_id) {
    int64_t bad = 0;
    Box scene;
    box_empty(&scene);
    for (int64_t i = 0; i < n; ++i) {
        const float *t = tris + 9 * i;
        Prim *p = &prims[i];
        int finite = 1;
        for (int k = 0; k < 3; ++k) {
            float a = t[k], b = t[3 + k], c = t[6 + k];
            finite &= isfinite(a) && isfinite(b) && isfinite(c);
            float lo = a < b ? a : b, hi = a > b ? a : b;
            p->lo[k] = lo < c ? lo : c;
            p->hi[k] = hi > c ? hi : c;
        }
        p->id = (uint32_t)(first_id + i);
        p->pad = 0;
        bad += !finite;
        box_grow(&scene, p->lo, p->hi);
    }
    memcpy(bounds, scene.lo, 3 * sizeof(float));
    memcpy(bounds + 3, scene.hi, 3 * sizeof(float));
    return bad;
}

/* Split the root of a build of n >= 2 prims as the numpy builder does (always split: binned, else halved).
 * Returns the left side's count; child_boxes gets left lo, left hi, right lo, right hi (12 floats). */
CLRT_EXPORT int64_t clrt_split_root(Prim *prims, int64_t n, float *child_boxes) {
    Box box, centroids, lbox, rbox, lc, rc;
    Bins *bins = (Bins *)malloc(sizeof(Bins));
    if (!bins)
        return -1;
    measure(prims, n, &box, &centroids);
    bins_init(bins, &centroids, n);
    bins_fill(bins, prims, n);
    int64_t left = split_node(prims, n, &box, &centroids, bins, 1, &lbox, &rbox, &lc, &rc, NULL, NULL);
    free(bins);
    memcpy(child_boxes, lbox.lo, 3 * sizeof(float));
    memcpy(child_boxes + 3, lbox.hi, 3 * sizeof(float));
    memcpy(child_boxes + 6, rbox.lo, 3 * sizeof(float));
    memcpy(child_boxes + 9, rbox.hi, 3 * sizeof(float));
    return left;
}

typedef struct {
    int64_t start, count;
    Box box, centroids; /* centroids: the exact centroid box of the node's prims */
    int64_t parent;     /* node whose child slot this task fills; -1 for the root */
    int side;
    int32_t depth; /* inner nodes above this one */
} Task;

/* Build a tree over n >= 1 prims (reordered in place into leaf order) into nodes[0 ..], room for n - 1 records
 * (a binary tree whose leaves hold >= 1 prim has fewer inner nodes than prims). The references it writes are
 * those of a bigger tree that holds these nodes from node_base on and these prims from first_base on (the root's
 * subtrees of clrt_split_root share one node array). Outputs: stats[0] node count, stats[1] root reference,
 * stats[2] depth (inner-node levels on the longest path), stats[3] leaf count; cost[0]: the SAH sum (half areas x
 * costs), not divided by the root's area. Returns CLRT_OK, CLRT_CANCELLED (progress returned nonzero) or
 * CLRT_NO_MEMORY. */
CLRT_EXPORT int clrt_build(Prim *prims, int64_t n, Node *nodes, int64_t node_base, int64_t first_base,
                           int64_t *stats, double *cost, progress_fn progress, void *context) {
    /* Task k of the stack owns bins[k]: a popped task's bins are read (swept) before its children's bins, at its
     * own position and the next, are filled, so no bins are ever copied. */
    int64_t capacity = 64, top = 0;
    Task *stack = (Task *)malloc((size_t)capacity * sizeof(Task));
    Bins *bins = (Bins *)malloc((size_t)(capacity + 1) * sizeof(Bins));
    if (!stack || !bins) {
        free(stack);
        free(bins);
        return CLRT_NO_MEMORY;
    }
    int64_t node_count = 0, leaves = 0, placed = 0, next_report = 0;
    int32_t depth = 0, reported_depth = -1;
    uint32_t root_ref = 0;
    double sum = 0;
    int status = CLRT_OK;

    Task root;
    root.start = 0;
    root.count = n;
    measure(prims, n, &root.box, &root.centroids);
    root.parent = -1;
    root.side = 0;
    root.depth = 0;
    if (n > SMALL_LEAF) {
        bins_init(&bins[0], &root.centroids, n);
        bins_fill(&bins[0], prims, n);
    }
    stack[top++] = root;
    while (top) {
        Task t = stack[--top];
        const int64_t here = top; /* this task's bins; its children's go to here (right) and here + 1 (left) */
        /* Reported every PROGRESS_STEP triangles and at every new depth, so the callback sees each level. */
        if (progress && (placed >= next_report || t.depth > reported_depth)) {
            if (progress(context, t.depth, n - placed)) {
                status = CLRT_CANCELLED;
                break;
            }
            next_report = placed + PROGRESS_STEP;
            if (t.depth > reported_depth)
                reported_depth = t.depth;
        }
        if (here + 2 > capacity) {
            capacity *= 2;
            Task *grown = (Task *)realloc(stack, (size_t)capacity * sizeof(Task));
            if (grown)
                stack = grown;
            Bins *grown_bins = (Bins *)realloc(bins, (size_t)(capacity + 1) * sizeof(Bins));
            if (grown_bins)
                bins = grown_bins;
            if (!grown || !grown_bins) {
                status = CLRT_NO_MEMORY;
                break;
            }
        }
        /* The children's bins are filled over the parent's, which the split has read by then; the right child's
         * bins must not be the ones being read: split_node sweeps before it initialises either child's. */
        Box lbox, rbox, lc, rc;
        int64_t left = split_node(prims + t.start, t.count, &t.box, &t.centroids, &bins[here], 0, &lbox, &rbox, &lc,
                                  &rc, &bins[here + 1], &bins[here]);
        uint32_t ref;
        if (left == 0) {
            ref = LEAF_FLAG | ((uint32_t)(first_base + t.start) << LEAF_COUNT_BITS) | (uint32_t)(t.count - 1);
            sum += INTERSECTION_COST * half_area(&t.box) * (double)t.count;
            leaves += 1;
            placed += t.count;
            if (t.depth > depth)
                depth = t.depth;
        } else {
            int64_t id = node_count++;
            ref = (uint32_t)(node_base + id);
            sum += TRAVERSAL_COST * half_area(&t.box);
            Node *nd = &nodes[id];
            memset(nd, 0, sizeof(Node));
            memcpy(nd->child[0].lo, lbox.lo, sizeof lbox.lo);
            memcpy(nd->child[0].hi, lbox.hi, sizeof lbox.hi);
            memcpy(nd->child[1].lo, rbox.lo, sizeof rbox.lo);
            memcpy(nd->child[1].hi, rbox.hi, sizeof rbox.hi);
            Task r = {t.start + left, t.count - left, rbox, rc, id, 1, t.depth + 1};
            Task l = {t.start, left, lbox, lc, id, 0, t.depth + 1};
            stack[top++] = r; /* bins[here] */
            stack[top++] = l; /* bins[here + 1]; built next, so its nodes follow its parent's */
        }
        if (t.parent < 0)
            root_ref = ref;
        else
            nodes[t.parent].child[t.side].ref = ref;
    }
    free(stack);
    free(bins);
    if (status != CLRT_OK)
        return status;
    stats[0] = node_count;
    stats[1] = (int64_t)root_ref;
    stats[2] = depth;
    stats[3] = leaves;
    cost[0] = sum;
    return CLRT_OK;
}

/* Move count nodes from nodes[from] down to nodes[to] (to <= from), their inner references with them: closes the
 * gap between the root's left subtree and its right one. */
CLRT_EXPORT void clrt_move_nodes(Node *nodes, int64_t from, int64_t count, int64_t to) {
    memmove(nodes + to, nodes + from, (size_t)count * sizeof(Node));
    uint32_t shift = (uint32_t)(from - to);
    for (int64_t i = to; i < to + count; ++i)
        for (int k = 0; k < 2; ++k)
            if (!(nodes[i].child[k].ref & LEAF_FLAG))
                nodes[i].child[k].ref -= shift;
}

/* The triangle order of built prims (their original indices). */
CLRT_EXPORT void clrt_prim_order(const Prim *prims, int64_t n, int32_t *order) {
    for (int64_t i = 0; i < n; ++i)
        order[i] = (int32_t)prims[i].id;
}

/* PackedTriangle rows (kernels/types.h) of triangles tris[order[i]]: vertex 0 and its index, both edges, and the
 * unit plane normal and offset computed in double from the float32 vertices (zero normal when degenerate). */
CLRT_EXPORT void clrt_pack_triangles(const float *tris, const int32_t *order, int64_t n, float *packed) {
    for (int64_t i = 0; i < n; ++i) {
        const float *t = tris + 9 * (int64_t)order[i];
        float *out = packed + 16 * i;
        double a[3], b[3], nrm[3];
        for (int k = 0; k < 3; ++k) {
            out[k] = t[k];
            out[4 + k] = t[3 + k] - t[k];
            out[8 + k] = t[6 + k] - t[k];
            a[k] = (double)t[3 + k] - (double)t[k];
            b[k] = (double)t[6 + k] - (double)t[k];
        }
        memcpy(&out[3], &order[i], sizeof(int32_t));
        out[7] = out[11] = 0.0f;
        nrm[0] = a[1] * b[2] - a[2] * b[1];
        nrm[1] = a[2] * b[0] - a[0] * b[2];
        nrm[2] = a[0] * b[1] - a[1] * b[0];
        double len = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
        double d = 0;
        for (int k = 0; k < 3; ++k) {
            nrm[k] = len > 0 ? nrm[k] / len : 0.0; /* divided, not multiplied by 1 / len: as the numpy packer */
            out[12 + k] = (float)nrm[k];
            d += nrm[k] * (double)t[k];
        }
        out[15] = (float)d;
    }
}
