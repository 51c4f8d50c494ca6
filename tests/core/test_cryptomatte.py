"""Cryptomatte (core/cryptomatte.py, the crypto_* film buffers of core/passes.py, kernels/film.cl
cryptomatte_add): the name hashes against published vectors, and the passes of a two-object analytic scene: ids
exact, ranked coverage that sums to 1 in every pixel, and at an edge the share of the pixel filter's weight on
each side."""

import numpy as np
import pytest

from addon.core import Camera, RenderSettings, SceneArrays, light_table, look_at, point_light
from addon.core import cryptomatte as C
from addon.core import passes as P
from addon.core.procedural import quad
from addon.core.scene import instance_table
from tests.core.test_passes import render_scene_passes
from tests.core.test_physics import ALBEDO


# MurmurHash3_x86_32, seed 0: the reference implementation's published values (SMHasher), and the Cryptomatte
# specification's example ("bunny" -> 13851a76, 3.36000126251e-27); Blender's own test of its metadata keys
# (BKE cryptomatte tests: "ViewLayer.CryptoMaterial" -> cryptomatte/c7dbf5e/)
@pytest.mark.parametrize("text, expected", [("", 0x00000000), ("hello", 0x248BFA47),
                                            ("Hello, world!", 0xC0363E43),
                                            ("The quick brown fox jumps over the lazy dog", 0x2E4FF723),
                                            ("bunny", 0x13851A76)])
def test_murmurhash3_matches_the_published_vectors(text, expected):
    assert C.murmurhash3_32(text) == expected


def test_the_id_is_the_hash_as_a_float_with_its_exponent_clamped():
    assert np.float32(C.name_id("bunny")) == np.float32(3.36000126251e-27)
    assert C.layer_key("ViewLayer", "CryptoMaterial") == "cryptomatte/c7dbf5e/"
    # exponent all zeros / all ones: clamped to 1 / 254, so every id is a finite normal float (0 means none)
    for h in (0x00000000, 0x80000001, 0x7F800000, 0xFFFFFFFF, 0x00400000):
        f = np.uint32(C.hash_to_float_bits(h)).view(np.float32)
        assert np.isfinite(f) and abs(f) >= np.finfo(np.float32).tiny, hex(h)
        assert C.hash_to_float_bits(h) & 0x807FFFFF == h & 0x807FFFFF  # sign and mantissa kept
    assert C.hash_to_float_bits(0x3F800000) == 0x3F800000  # a normal exponent untouched


def test_merging_two_films_tables_adds_weights_by_id_and_reranks():
    a = np.array([[[5.0, 3.0, 7.0, 1.0]]])  # id 5 weight 3, id 7 weight 1
    b = np.array([[[7.0, 4.0, 9.0, 2.0]]])
    (merged,) = C.merge([a], [b])
    np.testing.assert_array_equal(merged, [[[7.0, 5.0, 5.0, 3.0]]])  # 9 (weight 2) no longer fits two pairs


def two_objects(camera, edge):
    """Everything the camera sees is one of two objects: "Back" (z = 0) covering the frame, and "Front" (z = 0.5,
    nearer the camera) covering x < edge. Front's asset is its top parent "Rig"; materials "Front Mat", "Back
    Mat"."""
    front = quad((-3.0, -3.0, 0.5), (3.0 + edge, 0, 0), (0, 6.0, 0))
    back = quad((-3.0, -3.0, 0.0), (6.0, 0, 0), (0, 6.0, 0))
    return SceneArrays(triangles=np.concatenate([front, back]), material_ids=np.array([0, 0, 1, 1], np.int32),
                       material_albedo=[[ALBEDO] * 3] * 2, material_emission=[[0, 0, 0]] * 2,
                       meshes=np.array([[0, 2], [2, 2]]), instances=instance_table([0, 1], np.stack([np.eye(4)] * 2)),
                       object_names=["Front", "Back"], asset_names=["Rig", "Back"],
                       material_names=["Front Mat", "Back Mat"],
                       lights=light_table([point_light((0, 0, 3), (1, 1, 1))]), camera=camera)


def blackman_harris_cdf(d, width):
    """float64 share of a Blackman-Harris filter of Blender's Filter Width `width` (footprint 2 x width) left of
    offset d pixels: the closed-form integral of its cosine series."""
    extent = 2.0 * width
    n = np.clip(d / extent + 0.5, 0.0, 1.0)
    a = (0.35875, 0.48829, 0.14128, 0.01168)
    integral = a[0] * n - a[1] * np.sin(2 * np.pi * n) / (2 * np.pi) + a[2] * np.sin(4 * np.pi * n) / (4 * np.pi) \
        - a[3] * np.sin(6 * np.pi * n) / (6 * np.pi)
    return integral / a[0]


RES, SAMPLES, WIDTH = 8, 1024, 1.5


@pytest.fixture(scope="module")
def two_object_passes(device):
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, 5), (0, 0, 0), up=(0, 1, 0)), ortho_scale=2.0,
                 clip_start=0.1, clip_end=100)
    pixel = 2.0 / RES
    edge = -1.0 + 3.5 * pixel + 0.3 * pixel  # in column 3, 0.3 px right of its centre
    names = [f"{prefix}{k:02d}" for _, prefix in C.KINDS for k in range(2)]
    out = render_scene_passes(device, two_objects(cam, edge), names, RES, samples=SAMPLES, filter_width=WIDTH)
    centres = (np.arange(RES) + 0.5 - 3.8)  # each column's centre, pixels right of the edge
    return out, centres


def test_ids_are_exact_and_coverage_is_ranked_and_sums_to_one(two_object_passes):
    out, centres = two_object_passes
    for kind, prefix, (front, back) in (("object", "CryptoObject", ("Front", "Back")),
                                        ("material", "CryptoMaterial", ("Front Mat", "Back Mat")),
                                        ("asset", "CryptoAsset", ("Rig", "Back"))):
        table = np.concatenate([out[f"{prefix}00"], out[f"{prefix}01"]], axis=-1).reshape(RES, RES, 4, 2)
        ids, cov = table[..., 0], table[..., 1]
        allowed = {np.float32(0.0), C.name_id(front), C.name_id(back)}
        assert set(np.unique(ids)) <= allowed, kind
        assert (ids[..., 0] != 0).all()  # every pixel hit something
        np.testing.assert_allclose(cov.sum(axis=-1), 1.0, rtol=0, atol=1e-6)  # every sample counted once
        assert (np.diff(cov, axis=-1) <= 0).all(), kind  # ranked, largest first
        np.testing.assert_array_equal(cov[ids == 0], 0.0)
        assert (ids[..., 2:] == 0).all()  # two objects: the second pass holds nothing
        far_left, far_right = centres < -2.0, centres > 2.0
        np.testing.assert_array_equal(ids[:, far_left, 0], C.name_id(front))
        np.testing.assert_array_equal(cov[:, far_left, 0], 1.0)
        np.testing.assert_array_equal(ids[:, far_right, 0], C.name_id(back))
        np.testing.assert_array_equal(cov[:, far_right, 0], 1.0)


def test_coverage_at_the_edge_is_the_pixel_filter_s_split(two_object_passes):
    """Each pixel's Front coverage is the share of the filter left of the edge (filter importance-sampled:
    every sample weighs 1); within 0.01 at 1024 samples (measured worst error 0.0017: the sampler stratifies; a
    binomial share's sigma would be up to 0.016)."""
    out, centres = two_object_passes
    table = np.concatenate([out["CryptoObject00"], out["CryptoObject01"]], axis=-1).reshape(RES, RES, 4, 2)
    front = np.where(table[..., 0] == C.name_id("Front"), table[..., 1], 0.0).sum(axis=-1)
    expected = blackman_harris_cdf(-centres, WIDTH)
    assert ((expected > 0.01) & (expected < 0.99)).sum() == 2  # two columns straddle the edge
    np.testing.assert_allclose(front, np.broadcast_to(expected, (RES, RES)), rtol=0, atol=0.01)
    print("edge coverage", front.mean(axis=0), "expected", expected, "worst", np.abs(front - expected).max())
