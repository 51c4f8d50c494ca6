"""A float64 numpy reference for the procedural texture nodes of kernels/svm_textures.cl, written separately from
the OpenCL code from the same definitions (Blender 4.x/5.0's Cycles: intern/cycles/kernel/svm/noise.h,
fractal_noise.h, noisetex.h, voronoi.h, wave.h, gradient.h, checker.h, brick.h, magic.h, white_noise.h and
util/hash.h). tests/blender/test_svm_textures.py holds this reference to Cycles renders.

Everything is float64 except where the definition itself works on float32 values: the hashes read the float32 bit
patterns of their inputs, and the coordinates each octave is evaluated at are float32 products (Cycles computes
`fscale * p` in float32; at lacunarity^detail that rounding is larger than any later one, so the reference makes
the same product instead of a more exact one). Each function takes arrays (one row per point) and returns arrays.

The Perlin blend here is written as a sum of corner weights (the product form of multilinear interpolation), the
Voronoi searches as explicit neighbour lists: different arithmetic from the kernel's, the same mathematics.
"""

import itertools

import numpy as np

from addon.core import gpu_types as G

F32 = np.float32
U32 = np.uint32


# ---- util/hash.h: Jenkins lookup3 on 1-4 words ----

def _rot(x, k):
    return (x << U32(k)) | (x >> U32(32 - k))


def _final(a, b, c):
    c = (c ^ b) - _rot(b, 14)
    a = (a ^ c) - _rot(c, 11)
    b = (b ^ a) - _rot(a, 25)
    c = (c ^ b) - _rot(b, 16)
    a = (a ^ c) - _rot(c, 4)
    b = (b ^ a) - _rot(a, 14)
    c = (c ^ b) - _rot(b, 24)
    return a, b, c


def _mix(a, b, c):
    a = (a - c) ^ _rot(c, 4)
    c = c + b
    b = (b - a) ^ _rot(a, 6)
    a = a + c
    c = (c - b) ^ _rot(b, 8)
    b = b + a
    a = (a - c) ^ _rot(c, 16)
    c = c + b
    b = (b - a) ^ _rot(a, 19)
    a = a + c
    c = (c - b) ^ _rot(b, 4)
    b = b + a
    return a, b, c


def hash_words(*words):
    """lookup3's hash of 1-4 uint32 arrays (hash_uint, hash_uint2, hash_uint3, hash_uint4)."""
    with np.errstate(over="ignore"):
        n = len(words)
        words = [np.asarray(w).astype(np.int64).astype(U32) if np.asarray(w).dtype.kind == "i"
                 else np.asarray(w, U32) for w in words]
        shape = np.broadcast(*words).shape
        a = np.full(shape, (0xDEADBEEF + (n << 2) + 13) & 0xFFFFFFFF, U32)
        b, c = a.copy(), a.copy()
        a = a + words[0]
        if n >= 2:
            b = b + words[1]
        if n >= 3:
            c = c + words[2]
        if n == 4:
            a, b, c = _mix(a, b, c)
            a = a + words[3]
        a, b, c = _final(a, b, c)
        return c


def float_bits(x):
    return np.asarray(x, F32).view(U32)


def hash_floats(*xs):
    """hash_float{,2,3,4}_to_float: the hash of the float32 bit patterns, mapped to [0, 1] by / (2^32 - 1) (as
    float32 arithmetic does: the uint rounds to float32 first)."""
    h = hash_words(*[float_bits(x) for x in xs])
    return h.astype(F32).astype(np.float64) * np.float64(F32(1.0) / F32(4294967295.0))


def hash_floats32(*xs):
    """hash_floats as the float32 product Cycles computes: where the value becomes a coordinate (noise seeds)."""
    h = hash_words(*[float_bits(x) for x in xs])
    return h.astype(F32) * (F32(1.0) / F32(4294967295.0))


def hash_to_color(p, dims):
    """hash_float{,2,3,4}_to_float3 of the first dims columns of p (N x 4)."""
    x, y, z, w = (p[:, i] for i in range(4))
    one, two = np.ones_like(x), np.full_like(x, 2.0)
    if dims == 1:
        return np.stack([hash_floats(x), hash_floats(x, one), hash_floats(x, two)], 1)
    if dims == 2:
        return np.stack([hash_floats(x, y), hash_floats(x, y, one), hash_floats(x, y, two)], 1)
    if dims == 3:
        return np.stack([hash_floats(x, y, z), hash_floats(x, y, z, one), hash_floats(x, y, z, two)], 1)
    return np.stack([hash_floats(x, y, z, w), hash_floats(z, x, w, y), hash_floats(w, z, y, x)], 1)


def _pcg(v, dims):
    """PCG 2D/3D/4D (JCGT 2020) on int32 columns as Cycles' hash_pcg{2,3,4}d_i: wrap-around products, an arithmetic
    shift by 16, the sign bit cleared. v: list of dims int arrays."""
    with np.errstate(over="ignore"):
        v = [np.asarray(c).astype(np.int64).astype(np.int32).view(U32) * U32(1664525) + U32(1013904223) for c in v]

        def rounds(v):
            if dims == 2:
                v[0] = v[0] + v[1] * U32(1664525)
                v[1] = v[1] + v[0] * U32(1664525)
            elif dims == 3:
                v[0] = v[0] + v[1] * v[2]
                v[1] = v[1] + v[2] * v[0]
                v[2] = v[2] + v[0] * v[1]
            else:
                v[0] = v[0] + v[1] * v[3]
                v[1] = v[1] + v[2] * v[0]
                v[2] = v[2] + v[0] * v[1]
                v[3] = v[3] + v[1] * v[2]
            return v

        v = rounds(v)
        v = [c ^ (c.view(np.int32) >> 16).view(U32) for c in v]
        v = rounds(v)
        return [c & U32(0x7FFFFFFF) for c in v]


def _pcg_unit(words):
    """hash_int*_to_float*: float32(word) * (1 / float32(0x7FFFFFFF)) = float32(word) / 2^31."""
    return [w.astype(F32).astype(np.float64) / 2147483648.0 for w in words]


def voronoi_cell_point(cell, dims):
    """A Voronoi cell's feature point in the unit cell (N x 4): 1D the float hash of the corner; 2D-4D (Blender
    4.5+) PCG of the integer corner."""
    out = np.zeros((len(cell), 4))
    if dims == 1:
        out[:, 0] = hash_floats(cell[:, 0])
        return out
    c = np.floor(cell).astype(np.int64)
    out[:, :dims] = np.stack(_pcg_unit(_pcg([c[:, i] for i in range(dims)], dims)), 1)
    return out


def voronoi_cell_color(cell, dims):
    """A Voronoi cell's colour: 1D hash_float_to_float3; 2D PCG 3D of (x, y, 0); 3D PCG 3D; 4D PCG 4D's xyz."""
    if dims == 1:
        return hash_to_color(cell, 1)
    c = np.floor(cell).astype(np.int64)
    cols = [c[:, i] for i in range(dims)]
    if dims == 2:
        cols.append(np.zeros(len(cell), np.int64))
    return np.stack(_pcg_unit(_pcg(cols, max(dims, 3))), 1)[:, :3]


# ---- noise.h: Perlin noise ----

def _gradient(h, d, dims):
    """The corner gradient chosen by hash h, dotted with the offset d (N x 4) from the corner."""
    h = h.astype(np.int64)
    x, y, z, w = (d[:, i] for i in range(4))

    def sign(v, bit):
        return np.where(h & bit, -v, v)

    if dims == 1:
        g = 1.0 + (h & 7)
        return sign(g, 8) * x
    if dims == 2:
        h = h & 7
        u = np.where(h < 4, x, y)
        v = 2.0 * np.where(h < 4, y, x)
        return sign(u, 1) + sign(v, 2)
    if dims == 3:
        h = h & 15
        u = np.where(h < 8, x, y)
        v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
        return sign(u, 1) + sign(v, 2)
    h = h & 31
    u = np.where(h < 24, x, y)
    v = np.where(h < 16, y, z)
    s = np.where(h < 8, z, w)
    return sign(u, 1) + sign(v, 2) + sign(s, 4)


def _fade(t):
    return t ** 3 * (t * (t * 6 - 15) + 10)


NOISE_SCALE = {1: 0.25, 2: 0.6616, 3: 0.9820, 4: 0.8344}  # OSL's measured factors (noise_scale1-4)


def perlin(p, dims):
    """Unscaled Perlin noise at p (N x 4, float64 of float32 values): sum over the 2^dims lattice corners of the
    corner's gradient term times the product of the per-axis fade weights."""
    p = np.asarray(p, np.float64)
    cell = np.floor(p)
    f = p - cell
    fade = _fade(f)
    total = np.zeros(len(p))
    for corner in itertools.product((0, 1), repeat=dims):
        o = np.zeros(4)
        o[:dims] = corner
        c = (cell + o).astype(np.int64)
        h = hash_words(*[c[:, i] for i in range(dims)])
        weight = np.ones(len(p))
        for axis in range(dims):
            weight *= fade[:, axis] if corner[axis] else 1.0 - fade[:, axis]
        total += weight * _gradient(h, f - o, dims)
    return total


def snoise(p, dims):
    """snoise_{1,2,3,4}d: fmod by 100000 (sign kept), Perlin, OSL's scale."""
    p = np.fmod(np.asarray(p, np.float64), 100000.0)
    return NOISE_SCALE[dims] * perlin(p, dims)


# ---- fractal_noise.h ----

def _octave_points(p, lacunarity, count):
    """The float32 points octave i is evaluated at, i = 0..count-1: p * lacunarity^i accumulated in float32 the way
    Cycles multiplies (fscale *= lacunarity, then fscale * p; or p *= lacunarity)."""
    p32 = np.asarray(p, F32)
    lac = np.asarray(lacunarity, F32)[:, None]
    scale = np.ones((len(p32), 1), F32)
    out = []
    for _ in range(count):
        out.append((scale * p32).astype(np.float64))
        scale = (scale * lac).astype(F32)
    return out


def _repeated_points(p, lacunarity, count):
    """Octave points for the fractals that do p *= lacunarity (multifractal, hetero terrain, hybrid, ridged)."""
    q = np.asarray(p, F32)
    lac = np.asarray(lacunarity, F32)[:, None]
    out = []
    for _ in range(count):
        out.append(q.astype(np.float64))
        q = (q * lac).astype(F32)
    return out


def fbm(p, dims, detail, roughness, lacunarity, normalize):
    detail = np.asarray(detail, np.float64)
    octaves = np.trunc(detail).astype(int)
    rmd = detail - np.floor(detail)
    pts = _octave_points(p, lacunarity, int(octaves.max()) + 2)
    amp = np.ones(len(detail))
    total = np.zeros(len(detail))
    maxamp = np.zeros(len(detail))
    for i, q in enumerate(pts[:-1]):
        on = i <= octaves
        t = snoise(q, dims)
        total += np.where(on, t * amp, 0.0)
        maxamp += np.where(on, amp, 0.0)
        amp = np.where(on, amp * roughness, amp)
    extra = snoise(np.stack([pts[k][r] for r, k in enumerate(octaves + 1)]), dims)
    total2 = total + extra * amp
    if normalize:
        a = 0.5 * total / maxamp + 0.5
        b = 0.5 * total2 / (maxamp + amp) + 0.5
    else:
        a, b = total, total2
    return np.where(rmd != 0, a + rmd * (b - a), a)


def _per_row(pts, k):
    """Row r of octave k[r]."""
    return np.stack([pts[kk][r] for r, kk in enumerate(k)])


def multifractal(p, dims, detail, roughness, lacunarity):
    octaves = np.trunc(detail).astype(int)
    rmd = detail - np.floor(detail)
    pts = _repeated_points(p, lacunarity, int(octaves.max()) + 2)
    value = np.ones(len(detail))
    pwr = np.ones(len(detail))
    for i, q in enumerate(pts[:-1]):
        on = i <= octaves
        value = np.where(on, value * (pwr * snoise(q, dims) + 1.0), value)
        pwr = np.where(on, pwr * roughness, pwr)
    last = snoise(_per_row(pts, octaves + 1), dims)
    return np.where(rmd != 0, value * (rmd * pwr * last + 1.0), value)


def hetero_terrain(p, dims, detail, roughness, lacunarity, offset):
    octaves = np.trunc(detail).astype(int)
    rmd = detail - np.floor(detail)
    pts = _repeated_points(p, lacunarity, int(octaves.max()) + 2)
    value = offset + snoise(pts[0], dims)
    pwr = np.asarray(roughness, np.float64).copy()
    for i in range(1, len(pts) - 1):
        on = i <= octaves
        inc = (snoise(pts[i], dims) + offset) * pwr * value
        value = np.where(on, value + inc, value)
        pwr = np.where(on, pwr * roughness, pwr)
    inc = (snoise(_per_row(pts, octaves + 1), dims) + offset) * pwr * value
    return np.where(rmd != 0, value + rmd * inc, value)


def hybrid_multifractal(p, dims, detail, roughness, lacunarity, offset, gain):
    octaves = np.trunc(detail).astype(int)
    rmd = detail - np.floor(detail)
    n = len(detail)
    pts = _repeated_points(p, lacunarity, int(octaves.max()) + 2)
    value, pwr, weight = np.zeros(n), np.ones(n), np.ones(n)
    stopped = np.zeros(n, bool)  # the loop ends at the first octave whose weight is <= 0.001
    nxt = np.full(n, -1)  # index of the point after the loop
    for i, q in enumerate(pts[:-1]):
        running = ~stopped & (i <= octaves) & (weight > 0.001)
        stopped |= ~running
        nxt = np.where(running, i + 1, nxt)
        w = np.minimum(weight, 1.0)
        signal = (snoise(q, dims) + offset) * pwr
        value = np.where(running, value + w * signal, value)
        weight = np.where(running, w * gain * signal, weight)
        pwr = np.where(running, pwr * roughness, pwr)
    nxt = np.where(nxt < 0, 0, nxt)
    w = np.minimum(weight, 1.0)
    signal = (snoise(_per_row(pts, nxt), dims) + offset) * pwr
    return np.where((rmd != 0) & (weight > 0.001), value + rmd * w * signal, value)


def ridged_multifractal(p, dims, detail, roughness, lacunarity, offset, gain):
    octaves = np.trunc(detail).astype(int)
    pts = _repeated_points(p, lacunarity, int(octaves.max()) + 1)
    signal = (offset - np.abs(snoise(pts[0], dims))) ** 2
    value = signal.copy()
    pwr = np.asarray(roughness, np.float64).copy()
    for i in range(1, len(pts)):
        on = i <= octaves
        weight = np.clip(signal * gain, 0.0, 1.0)
        s = (offset - np.abs(snoise(pts[i], dims))) ** 2 * weight
        value = np.where(on, value + s * pwr, value)
        signal = np.where(on, s, signal)
        pwr = np.where(on, pwr * roughness, pwr)
    return value


def fractal(p, dims, kind, detail, roughness, lacunarity, offset, gain, normalize):
    if kind == G.NOISE_FBM:
        return fbm(p, dims, detail, roughness, lacunarity, normalize)
    if kind == G.NOISE_MULTIFRACTAL:
        return multifractal(p, dims, detail, roughness, lacunarity)
    if kind == G.NOISE_HYBRID_MULTIFRACTAL:
        return hybrid_multifractal(p, dims, detail, roughness, lacunarity, offset, gain)
    if kind == G.NOISE_RIDGED_MULTIFRACTAL:
        return ridged_multifractal(p, dims, detail, roughness, lacunarity, offset, gain)
    return hetero_terrain(p, dims, detail, roughness, lacunarity, offset)


def node_point(dims, vector, w):
    """(N x 4) the node's point: 1D (w), 2D (x, y), 3D (x, y, z), 4D (x, y, z, w), unused columns 0."""
    vector = np.asarray(vector, np.float64)
    p = np.zeros((len(vector), 4))
    if dims == 1:
        p[:, 0] = w
    else:
        p[:, :min(dims, 3)] = vector[:, :min(dims, 3)]
        if dims == 4:
            p[:, 3] = w
    return p


def _seed_offset(seed, dims):
    """noisetex.h random_float{,2,3,4}_offset: 100 + 100 * hash per component, in float32 as Cycles computes it
    (the offset is added to the coordinate, so its rounding is part of the point the noise is evaluated at)."""
    o = np.zeros(4, F32)
    s = np.array([seed], F32)
    for i in range(dims):
        h = hash_floats32(s) if dims == 1 else hash_floats32(s, np.array([float(i)], F32))
        o[i] = (F32(100.0) + h * F32(100.0))[0]
    return o


def noise_texture(dims, kind, normalize, vector, w, scale, detail, roughness, lacunarity, offset, gain, distortion):
    """(Fac, Color) of the Noise Texture node (noisetex.h)."""
    detail = np.clip(detail, 0.0, 15.0)
    roughness = np.maximum(roughness, 0.0)
    scale32 = np.asarray(scale, F32)[:, None]
    p = node_point(dims, (np.asarray(vector, F32) * scale32).astype(np.float64),
                   (np.asarray(w, F32) * scale32[:, 0]).astype(np.float64))
    distortion = np.asarray(distortion, np.float64)
    d = np.zeros_like(p)
    for i in range(dims):
        o = (p.astype(F32) + _seed_offset(float(i), dims)).astype(np.float64)  # float32 sums, as in Cycles
        d[:, i] = snoise(o, dims) * distortion
    p = np.where(distortion[:, None] != 0, (p + d).astype(F32).astype(np.float64), p)
    shape = (detail, roughness, lacunarity, offset, gain, normalize)
    fac = fractal(p, dims, kind, *shape)
    seed = 1 if dims == 1 else dims  # the first seeds after the distortion's
    p32 = p.astype(F32)
    g = fractal(p32 + _seed_offset(float(seed), dims), dims, kind, *shape)
    b = fractal(p32 + _seed_offset(float(seed + 1), dims), dims, kind, *shape)
    return fac, np.stack([fac, g, b], 1)


def white_noise(dims, vector, w):
    """(Value, Color) of White Noise (white_noise.h): hashes of the float32 bits of the node's point."""
    p = node_point(dims, np.asarray(vector, F32), np.asarray(w, F32))
    cols = [p[:, i] for i in range(dims)]
    return hash_floats(*cols), hash_to_color(p, dims)


# ---- voronoi.h ----

def _metric(d, dims, metric, exponent):
    d = np.abs(d[:, :dims])
    if dims == 1:
        return d[:, 0]
    if metric == G.VORONOI_MANHATTAN:
        return d.sum(1)
    if metric == G.VORONOI_CHEBYCHEV:
        return d.max(1)
    if metric == G.VORONOI_MINKOWSKI:
        e = np.asarray(exponent, np.float64)[:, None]
        return (d ** e).sum(1) ** (1.0 / e[:, 0])
    return np.sqrt((d * d).sum(1))


def _neighbours(dims, r):
    """Cell offsets of the (2r+1)^dims block in voronoi.h's loop order (x fastest)."""
    out = []
    for rev in itertools.product(range(-r, r + 1), repeat=dims):
        o = np.zeros(4)
        o[:dims] = rev[::-1]
        out.append(o)
    return out


def _voronoi_octave(coord, dims, feature, metric, exponent, randomness, smoothness):
    """(distance, color, position (N x 4 with 1D in w), margin) of one octave of F1, F2 or Smooth F1; margin is how
    much closer the chosen point is than the next candidate (0 near a cell boundary: colour and position jump)."""
    cell = np.floor(coord)
    local = coord - cell
    n = len(coord)
    rnd = np.asarray(randomness, np.float64)[:, None]
    sm = np.asarray(smoothness, np.float64)
    if feature == G.VORONOI_SMOOTH_F1 and np.all(sm == 0):
        feature = G.VORONOI_F1  # Cycles evaluates F1 for smoothness 0
    if feature == G.VORONOI_SMOOTH_F1:
        assert np.all(sm > 0), "rows of smoothness 0 and > 0 mixed: call separately"
        sd, sc, sp = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 4))
        for k, o in enumerate(_neighbours(dims, 2)):
            point = o + voronoi_cell_point(cell + o, dims) * rnd
            d = _metric(point - local, dims, metric, exponent)
            h = np.clip(0.5 + 0.5 * (sd - d) / sm, 0.0, 1.0)
            h = h * h * (3 - 2 * h) if k else np.ones(n)  # the first cell whole (Blender 4.5+)
            corr = sm * h * (1 - h)
            sd = sd + h * (d - sd) - corr
            corr = corr / (1 + 3 * sm)
            sc = sc + h[:, None] * (voronoi_cell_color(cell + o, dims) - sc) - corr[:, None]
            sp = sp + h[:, None] * (point - sp) - corr[:, None]
        return sd, sc, _as_position(cell + sp, dims), np.full(n, np.inf)
    cand = []
    for o in _neighbours(dims, 1):
        point = o + voronoi_cell_point(cell + o, dims) * rnd
        cand.append((_metric(point - local, dims, metric, exponent), o, point))
    dist = np.stack([c[0] for c in cand], 1)
    order = np.argsort(dist, axis=1, kind="stable")
    k = 1 if feature == G.VORONOI_F2 else 0
    pick = order[:, k]
    rows = np.arange(n)
    offs = np.stack([c[1] for c in cand])[pick]
    pts = np.stack([c[2] for c in cand], 1)[rows, pick]
    sorted_d = np.take_along_axis(dist, order, 1)
    margin = np.minimum(sorted_d[:, k + 1] - sorted_d[:, k], sorted_d[:, k] - sorted_d[:, k - 1] if k else np.inf)
    return sorted_d[:, k], voronoi_cell_color(cell + offs, dims), _as_position(pts + cell, dims), margin


def _as_position(p, dims):
    out = np.zeros_like(p)
    if dims == 1:
        out[:, 3] = p[:, 0]
    else:
        out[:, :dims] = p[:, :dims]
    return out


def _edge_distance(coord, dims, randomness):
    cell = np.floor(coord)
    local = coord - cell
    rnd = np.asarray(randomness, np.float64)
    if dims == 1:
        x = cell[:, 0]
        mid = hash_floats(x) * rnd
        left = -1 + hash_floats((x - 1).astype(F32)) * rnd
        right = 1 + hash_floats((x + 1).astype(F32)) * rnd
        return np.minimum(np.abs((mid + left) / 2 - local[:, 0]), np.abs((mid + right) / 2 - local[:, 0]))
    vecs = [o + voronoi_cell_point(cell + o, dims) * rnd[:, None] - local for o in _neighbours(dims, 1)]
    d2 = np.stack([(v * v).sum(1) for v in vecs], 1)
    closest = np.stack(vecs, 1)[np.arange(len(coord)), np.argmin(d2, 1)]
    best = np.full(len(coord), 8.0)
    for v in vecs:
        perp = v - closest
        l2 = (perp * perp).sum(1)
        ok = l2 > 0.0001
        dist = ((closest + v) / 2 * perp).sum(1) / np.sqrt(np.where(ok, l2, 1.0))
        best = np.where(ok, np.minimum(best, dist), best)
    return best


def _nsphere_radius(coord, dims, randomness):
    cell = np.floor(coord)
    local = coord - cell
    rnd = np.asarray(randomness, np.float64)[:, None]
    n = len(coord)
    rows = np.arange(n)
    offs = _neighbours(dims, 1)
    pts = np.stack([o + voronoi_cell_point(cell + o, dims) * rnd for o in offs], 1)
    k = np.argmin(np.linalg.norm(pts - local[:, None], axis=2), 1)
    closest, base = pts[rows, k], np.stack(offs)[k]
    best, neighbour = np.full(n, 8.0), np.zeros((n, 4))
    for o in offs:
        if not o.any():
            continue
        oo = o + base
        point = oo + voronoi_cell_point(cell + oo, dims) * rnd
        d = np.linalg.norm(closest - point, axis=1)
        better = d < best
        best = np.where(better, d, best)
        neighbour = np.where(better[:, None], point, neighbour)
    return np.linalg.norm(neighbour - closest, axis=1) / 2


def voronoi(*args):
    """voronoi_outputs, with lacunarity 0's divisions by a zero octave scale allowed (Cycles makes the same inf/nan
    in Position there)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return voronoi_outputs(*args)


def voronoi_outputs(dims, feature, metric, normalize, vector, w, scale, detail, roughness, lacunarity, smoothness,
                    exponent, randomness):
    """Dict of the Voronoi node's outputs (voronoi.h): distance, color (N x 3), position (N x 3), w, radius, and
    margin (the smallest F1/F2 distance gap over the octaves: colour and position are discontinuous where it is 0)."""
    n = len(vector)
    detail = np.clip(detail, 0.0, 15.0)
    roughness = np.clip(roughness, 0.0, 1.0)
    randomness = np.clip(randomness, 0.0, 1.0)
    smoothness = np.clip(np.asarray(smoothness) / 2.0, 0.0, 0.5)
    scale = np.asarray(scale, np.float64)
    scale32 = scale.astype(F32)[:, None]
    coord32 = node_point(dims, (np.asarray(vector, F32) * scale32), (np.asarray(w, F32) * scale32[:, 0]))
    out = dict(distance=np.zeros(n), color=np.zeros((n, 3)), position=np.zeros((n, 3)), w=np.zeros(n),
               radius=np.zeros(n), margin=np.full(n, np.inf))
    if feature == G.VORONOI_N_SPHERE_RADIUS:
        out["radius"] = _nsphere_radius(coord32, dims, randomness)
        return out
    lacunarity = np.asarray(lacunarity, np.float64)
    single = (detail == 0) | (roughness == 0)  # lacunarity 0 is not "one octave" (Blender 4.5+)
    last = int(np.ceil(detail).max())
    rmd = detail - np.floor(detail)
    scales = [np.ones(n, F32)]
    for _ in range(last + 1):
        scales.append((scales[-1] * lacunarity.astype(F32)).astype(F32))
    amplitude = np.ones(n)
    if feature == G.VORONOI_DISTANCE_TO_EDGE:
        span = 0.5 + 0.5 * randomness
        max_amp, dist = span.copy(), np.full(n, 8.0)
        for i in range(last + 1):
            s = scales[i].astype(np.float64)
            od = _edge_distance((coord32.astype(F32) * scales[i][:, None]).astype(np.float64), dims, randomness)
            full = (i <= detail) & ~single
            frac = (i > detail) & (i <= np.ceil(detail)) & (rmd != 0) & ~single
            first = single & (i == 0)
            blended_amp = max_amp + amplitude * (span / s - max_amp)
            blended = dist + amplitude * (np.minimum(dist, od / s) - dist)
            new_amp = np.where(full, blended_amp, np.where(frac, max_amp + rmd * (blended_amp - max_amp), max_amp))
            new_dist = np.where(full, blended, np.where(frac, dist + rmd * (np.minimum(dist, blended) - dist), dist))
            new_dist = np.where(first, od, new_dist)
            max_amp, dist = new_amp, new_dist
            amplitude = np.where(full, amplitude * roughness, amplitude)
        out["distance"] = dist / max_amp if normalize else dist
        return out
    max_amp, dist = np.zeros(n), np.zeros(n)
    col, pos = np.zeros((n, 3)), np.zeros((n, 4))
    for i in range(last + 1):
        s = scales[i].astype(np.float64)
        od, oc, op, om = _voronoi_octave((coord32.astype(F32) * scales[i][:, None]).astype(np.float64), dims,
                                         feature, metric, exponent, randomness, smoothness)
        full = (i <= detail) & ~single
        frac = (i > detail) & (i <= np.ceil(detail)) & (rmd != 0) & ~single
        first = single & (i == 0)
        used = full | frac | first
        out["margin"] = np.where(used, np.minimum(out["margin"], om), out["margin"])
        a = amplitude[:, None]
        pos_full = pos + a * (op / s[:, None] - pos)
        r = rmd[:, None]
        max_amp = np.where(full, max_amp + amplitude,
                           np.where(frac, max_amp + rmd * amplitude, np.where(first, 1.0, max_amp)))
        dist = np.where(full, dist + od * amplitude,
                        np.where(frac, dist + rmd * od * amplitude, np.where(first, od, dist)))
        col = np.where(full[:, None], col + oc * a,
                       np.where(frac[:, None], col + r * oc * a, np.where(first[:, None], oc, col)))
        pos = np.where(full[:, None], pos_full,
                       np.where(frac[:, None], pos + r * (pos_full - pos), np.where(first[:, None], op, pos)))
        amplitude = np.where(full, amplitude * roughness, amplitude)
    if normalize:
        span = 0.5 + 0.5 * randomness
        corner = np.zeros((n, 4))
        corner[:, :dims] = span[:, None]
        max_d = _metric(corner, dims, metric, exponent) * (2.0 if feature == G.VORONOI_F2 else 1.0)
        dist = dist / (max_amp * max_d)
        col = col / max_amp[:, None]
    pos = np.where(scale[:, None] != 0, pos / np.where(scale == 0, 1, scale)[:, None], 0.0)
    out.update(distance=dist, color=col, position=pos[:, :3], w=pos[:, 3])
    return out


# ---- wave.h, gradient.h, checker.h, brick.h, magic.h ----

def wave(kind, direction, profile, vector, scale, distortion, detail, detail_scale, detail_roughness, phase):
    p = (np.asarray(vector, F32) * np.asarray(scale, F32)[:, None]).astype(np.float64)
    p = (p + 1e-6) * 0.999999
    if kind == G.WAVE_BANDS:
        n = (p.sum(1) * 10.0 if direction == G.WAVE_DIRECTION_DIAGONAL else p[:, direction] * 20.0)
    else:
        rp = p.copy()
        if direction != G.WAVE_DIRECTION_SPHERICAL:
            rp[:, direction] = 0.0
        n = np.linalg.norm(rp, axis=1) * 20.0
    n = n + phase
    distortion = np.asarray(distortion, np.float64)
    q = np.zeros((len(p), 4))
    q[:, :3] = (p.astype(F32) * np.asarray(detail_scale, F32)[:, None])
    noise = fbm(q, 3, np.asarray(detail, np.float64), detail_roughness, np.full(len(p), 2.0), True)
    n = np.where(distortion != 0, n + distortion * (noise * 2 - 1), n)
    if profile == G.WAVE_SINE:
        return 0.5 + 0.5 * np.sin(n - np.pi / 2)
    n = n / (2 * np.pi)
    if profile == G.WAVE_SAW:
        return n - np.floor(n)
    return np.abs(n - np.floor(n + 0.5)) * 2


def gradient(kind, vector):
    x, y, z = (np.asarray(vector, np.float64)[:, i] for i in range(3))
    if kind == G.GRADIENT_LINEAR:
        f = x
    elif kind == G.GRADIENT_QUADRATIC:
        f = np.maximum(x, 0) ** 2
    elif kind == G.GRADIENT_EASING:
        r = np.clip(x, 0, 1)
        f = 3 * r ** 2 - 2 * r ** 3
    elif kind == G.GRADIENT_DIAGONAL:
        f = (x + y) / 2
    elif kind == G.GRADIENT_RADIAL:
        f = np.arctan2(y, x) / (2 * np.pi) + 0.5
    else:
        r = np.maximum(0.999999 - np.sqrt(x * x + y * y + z * z), 0)
        f = r * r if kind == G.GRADIENT_QUADRATIC_SPHERE else r
    return np.clip(f, 0, 1)


def checker(vector, scale):
    """Fac of Checker (checker.h): 1 where the parities of x and y agree exactly when z's is odd... as Cycles
    writes it, (x%2 == y%2) == z%2 on |floor|."""
    p = (np.asarray(vector, F32) * np.asarray(scale, F32)[:, None]).astype(np.float64)
    p = (p + 1e-6) * 0.999999
    i = np.abs(np.floor(p).astype(np.int64)) % 2
    return ((i[:, 0] == i[:, 1]).astype(int) == i[:, 2]).astype(np.float64), p


def brick_hash(n):
    with np.errstate(over="ignore"):
        n = (np.asarray(n).astype(np.int64).astype(U32) + U32(1013)) & U32(0x7FFFFFFF)
        n = (n >> U32(13)) ^ n
        nn = (n * (n * n * U32(60493) + U32(19990303)) + U32(1376312589)) & U32(0x7FFFFFFF)
    return 0.5 * (nn.astype(np.float64) / 1073741824.0)


def brick(vector, scale, mortar_size, mortar_smooth, bias, brick_width, row_height, offset_amount,
          offset_frequency, squash_amount, squash_frequency):
    """(Fac, tint, distance to the brick's nearest edge) of Brick (brick.h)."""
    p = (np.asarray(vector, F32) * np.asarray(scale, F32)[:, None]).astype(np.float64)
    row = np.floor(p[:, 1] / row_height).astype(np.int64)
    width = np.asarray(brick_width, np.float64).copy()
    offset = np.zeros(len(p))
    if offset_frequency and squash_frequency:
        width = np.where(np.fmod(row, squash_frequency) != 0, width, width * squash_amount)
        offset = np.where(np.fmod(row, offset_frequency) != 0, 0.0, width * offset_amount)
    bricknum = np.floor((p[:, 0] + offset) / width).astype(np.int64)
    x = p[:, 0] + offset - width * bricknum
    y = p[:, 1] - row_height * row
    key = ((row << 16) + (bricknum & 0xFFFF)) & 0xFFFFFFFF
    tint = np.clip(brick_hash(key) + bias, 0, 1)
    edge = np.minimum(np.minimum(x, y), np.minimum(width - x, row_height - y))
    t = np.clip((1 - edge / mortar_size) / np.where(mortar_smooth == 0, 1, mortar_smooth), 0, 1)
    smooth = t * t * (3 - 2 * t)
    f = np.where(edge >= mortar_size, 0.0, np.where(mortar_smooth == 0, 1.0, smooth))
    return f, tint, edge


def brick_color(f, tint, color1, color2, mortar):
    c1 = np.where((f != 1)[:, None], (1 - tint)[:, None] * color1 + tint[:, None] * color2, color1)
    return c1 * (1 - f)[:, None] + mortar * f[:, None]


def magic(depth, vector, scale, distortion):
    """(Fac, Color) of Magic (magic.h)."""
    v = np.asarray(vector, np.float64)
    two_pi = float(F32(2 * np.pi))  # Cycles' M_2PI_F, a float32 constant
    px, py, pz = (np.fmod(v[:, i], two_pi) for i in range(3))
    s = np.asarray(scale, np.float64)
    d = np.asarray(distortion, np.float64)
    x = np.sin((px + py + pz) * 5 * s)
    y = np.cos((-px + py - pz) * 5 * s)
    z = -np.cos((-px - py + pz) * 5 * s)
    if depth > 0:
        x, y, z = x * d, y * d, z * d
        y = -np.cos(x - y + z) * d
        steps = [("x", lambda x, y, z: np.cos(x - y - z)), ("z", lambda x, y, z: np.sin(-x - y - z)),
                 ("x", lambda x, y, z: -np.cos(-x + y - z)), ("y", lambda x, y, z: -np.sin(-x + y + z)),
                 ("y", lambda x, y, z: -np.cos(-x + y + z)), ("x", lambda x, y, z: np.cos(x + y + z)),
                 ("z", lambda x, y, z: np.sin(x + y - z)), ("x", lambda x, y, z: -np.cos(-x - y + z)),
                 ("y", lambda x, y, z: -np.sin(x - y + z))]
        for level, (name, fn) in enumerate(steps, start=2):
            if depth < level:
                break
            val = fn(x, y, z) * d
            if name == "x":
                x = val
            elif name == "y":
                y = val
            else:
                z = val
    nz = d != 0
    div = np.where(nz, 2 * d, 1.0)
    x, y, z = x / div, y / div, z / div
    color = np.stack([0.5 - x, 0.5 - y, 0.5 - z], 1)
    return color.mean(1), color
