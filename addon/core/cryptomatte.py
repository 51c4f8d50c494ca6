"""Cryptomatte: the IDs of names (object, material, asset) as Cycles and Blender's Cryptomatte node compute them,
the per-pixel (id, coverage) tables the film keeps (kernels/film.cl cryptomatte_add) and their read-back, and the
manifest metadata Blender's compositor reads. No bpy here.

An ID is MurmurHash3_32 (seed 0) of the name's UTF-8 bytes, stored as the float32 with those bits, except that an
exponent of all zeros or all ones (zero, subnormals, inf, NaN) is clamped to 1 or 254 (the Cryptomatte 1.0
specification; Cycles util_hash_to_float), so an ID is a finite normal float and 0.0 means "no ID"."""

import json
import struct

import numpy as np

# Blender's names of the three kinds: the view layer toggle's suffix, the passes' prefix ("CryptoObject00")
KINDS = (("object", "CryptoObject"), ("material", "CryptoMaterial"), ("asset", "CryptoAsset"))
MAX_LEVELS = 16  # view_layer.pass_cryptomatte_depth's maximum: 8 passes of two (id, coverage) pairs
MAX_PASSES = MAX_LEVELS // 2


def murmurhash3_32(data, seed=0):
    """MurmurHash3_x86_32 of `data` (bytes, or a str taken as UTF-8)."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    mask = 0xFFFFFFFF
    c1, c2 = 0xCC9E2D51, 0x1B873593
    h = seed & mask
    n = len(data) // 4

    def rotl(x, r):
        return ((x << r) | (x >> (32 - r))) & mask

    for (k,) in struct.iter_unpack("<I", data[:4 * n]):
        k = rotl((k * c1) & mask, 15) * c2 & mask
        h = (rotl(h ^ k, 13) * 5 + 0xE6546B64) & mask
    tail = data[4 * n:]
    k = 0
    for i, byte in enumerate(tail):
        k |= byte << (8 * i)
    if tail:
        k = rotl((k * c1) & mask, 15) * c2 & mask
        h ^= k
    h ^= len(data)
    h ^= h >> 16
    h = (h * 0x85EBCA6B) & mask
    h ^= h >> 13
    h = (h * 0xC2B2AE35) & mask
    h ^= h >> 16
    return h


def hash_to_float_bits(h):
    """The uint32 bits of the float an ID hash is stored as: its exponent clamped to [1, 254]."""
    exponent = (h >> 23) & 0xFF
    exponent = min(max(exponent, 1), 254)
    return (h & 0x807FFFFF) | (exponent << 23)


def hash_to_float(h):
    return float(np.uint32(hash_to_float_bits(h)).view(np.float32))


def name_id(name):
    """The float32 ID of a name (Cycles: util_hash_to_float(util_murmur_hash3(name))); 0.0 for None: no ID."""
    if name is None:
        return np.float32(0.0)
    return np.uint32(hash_to_float_bits(murmurhash3_32(name))).view(np.float32)


def name_ids(names):
    """(N,) float32 IDs of names (None: 0, no ID)."""
    return np.array([name_id(n) for n in names], np.float32).reshape(len(names))


def manifest(names):
    """The manifest JSON of names, as Cycles writes it: {"name": "<hash as 8 hex digits>"}, sorted by name."""
    return json.dumps({n: f"{murmurhash3_32(n):08x}" for n in sorted(set(n for n in names if n is not None))},
                      separators=(",", ":"))


def layer_key(view_layer_name, prefix):
    """The metadata key prefix of a cryptomatte layer: "cryptomatte/<first 7 hex digits of the hash of
    "<view layer>.<prefix>">/" (Blender's BKE_cryptomatte_meta_data_key)."""
    return f"cryptomatte/{murmurhash3_32(f'{view_layer_name}.{prefix}'):08x}"[:len('cryptomatte/') + 7] + "/"


def metadata(view_layer_name, prefix, names):
    """{render result metadata key: value} of one cryptomatte layer (name, hash, conversion, manifest)."""
    key = layer_key(view_layer_name, prefix)
    return {key + "name": f"{view_layer_name}.{prefix}", key + "hash": "MurmurHash3_32",
            key + "conversion": "uint32_to_float32", key + "manifest": manifest(names)}


def table(sums_list):
    """The (H, W, 2 * len(sums_list), 2) (id, weight) table of a kind's film buffers (each (H, W, 4): id, weight,
    id, weight)."""
    parts = [np.asarray(s, np.float64).reshape(s.shape[0], s.shape[1], 2, 2) for s in sums_list]
    return np.concatenate(parts, axis=2)


def ranked(tab, slots):
    """A table's `slots` entries of the largest weight per pixel, by weight descending (ties: first slot
    first), merging entries of one id; slots past the ids a pixel has are (0, 0)."""
    h, w, n, _ = tab.shape
    ids = tab[..., 0].reshape(h * w, n)
    weights = np.where(ids != 0, tab[..., 1].reshape(h * w, n), 0.0)
    # merge duplicates (tables added from several films): sort by id, sum runs of one id into their first
    order = np.argsort(ids, axis=1, kind="stable")
    sid = np.take_along_axis(ids, order, 1)
    sw = np.take_along_axis(weights, order, 1)
    for k in range(n - 1, 0, -1):  # fold each run's weight onto its first entry
        same = sid[:, k] == sid[:, k - 1]
        sw[:, k - 1] += np.where(same, sw[:, k], 0.0)
        sw[:, k] = np.where(same, 0.0, sw[:, k])
    sid = np.where(sw > 0, sid, 0.0)
    rank = np.argsort(-sw, axis=1, kind="stable")[:, :slots]
    out = np.zeros((h * w, slots, 2))
    out[:, :rank.shape[1], 0] = np.take_along_axis(sid, rank, 1)
    out[:, :rank.shape[1], 1] = np.take_along_axis(sw, rank, 1)
    return out.reshape(h, w, slots, 2)


def merge(sums_a, sums_b):
    """Two films' buffers of one kind (lists of (H, W, 4)) merged: each pixel's ids' weights added, the most
    covering kept (as many as each film holds), ranked; a list of (H, W, 4) float64."""
    slots = 2 * len(sums_a)
    merged = ranked(np.concatenate([table(sums_a), table(sums_b)], axis=2), slots)
    h, w = merged.shape[:2]
    return [merged[:, :, 2 * k:2 * k + 2].reshape(h, w, 4) for k in range(len(sums_a))]


def coverage(sums, samples):
    """A Crypto pass's pixels from its film buffer (id, weight, id, weight): the weights over the pixel's
    samples (`samples`: a count, or (H, W) counts), ids as they are (float32, bit for bit)."""
    out = np.array(sums, np.float32, copy=True)
    counts = np.maximum(np.asarray(samples, np.float64), 1)
    if counts.ndim:
        counts = counts.reshape(out.shape[0], out.shape[1])
    for c in (1, 3):
        out[..., c] = (np.asarray(sums[..., c], np.float64) / counts).astype(np.float32)
    return out
