"""Image textures: the sampler (kernels/texture.cl) against a float64 numpy reference written from Cycles'
conventions, textured albedo under a known light, and tangent-space normal maps against analytically tilted
planes."""

import numpy as np
import pytest

from addon.core import Camera, SceneArrays, gpu_types as gt, light_table, look_at, render, sun_light
from addon.core.materials import Closure, TextureRef
from addon.core.textures import Texture, finite_texels, pack_textures, triangle_tangents
from tests.core.probes import probe_program


# --- float64 reference -----------------------------------------------------------------------------------------
def ref_index(i, n, extension):
    """Texel index after extension (-1: outside a Clip image), for integer arrays."""
    if extension == "REPEAT":
        return np.mod(i, n)
    if extension == "EXTEND":
        return np.clip(i, 0, n - 1)
    if extension == "MIRROR":
        m = np.mod(i, 2 * n)  # the image, then its reflection: index -1 is texel 0 again
        return np.where(m < n, m, 2 * n - 1 - m)
    return np.where((i >= 0) & (i < n), i, -1)


def ref_texel(px, ix, iy, extension):
    h, w = px.shape[:2]
    xi, yi = ref_index(ix, w, extension), ref_index(iy, h, extension)
    inside = (xi >= 0) & (yi >= 0)
    out = px[np.where(inside, yi, 0), np.where(inside, xi, 0)]
    return np.where(inside[..., None], out, 0.0)


def ref_srgb_to_linear(c):
    return np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0.04045) + 0.055) / 1.055) ** 2.4)


def reference_sample(tex, uv):
    """(N, 4) float64 RGBA of a Texture at (N, 2) UVs: texel j covers [j, j + 1) texel units, Closest reads the
    one containing the point, Linear blends the four centres around it."""
    px = np.asarray(tex.pixels, np.float64)
    h, w = px.shape[:2]
    x, y = uv[:, 0] * w, uv[:, 1] * h
    if tex.interpolation == "Closest":
        out = ref_texel(px, np.floor(x).astype(np.int64), np.floor(y).astype(np.int64), tex.extension)
    else:
        x, y = x - 0.5, y - 0.5
        x0, y0 = np.floor(x), np.floor(y)
        tx, ty = (x - x0)[:, None], (y - y0)[:, None]
        ix, iy = x0.astype(np.int64), y0.astype(np.int64)
        t = lambda dx, dy: ref_texel(px, ix + dx, iy + dy, tex.extension)
        out = (1 - ty) * ((1 - tx) * t(0, 0) + tx * t(1, 0)) + ty * ((1 - tx) * t(0, 1) + tx * t(1, 1))
    if tex.srgb:
        out = np.concatenate([ref_srgb_to_linear(out[:, :3]), out[:, 3:]], axis=1)
    return out


# --- the probe kernel ------------------------------------------------------------------------------------------
_programs = {}


def probe(device, textures, index, uv, ref=None):
    """(rgba (N, 4) of texture_sample, read (N, 4): xyz texture_color(ref), w texture_float(ref))."""
    prog = _programs.get(id(device))
    if prog is None:
        prog = _programs[id(device)] = probe_program(device)
    kernel = device.kernels(prog)["texture_probe"]
    info, texels = pack_textures([t.validated() for t in textures])
    uv = np.ascontiguousarray(uv, np.float32)
    n = len(uv)
    bufs = [device.upload(info), device.upload(texels)]
    uv_buf = device.upload(uv)
    outs = [device.empty(n * 16) for _ in range(2)]
    local = 64
    encoded = (index << 1) if ref is None else ref.encoded()
    kernel(device.queue, ((n + local - 1) // local * local,), (local,), *bufs, np.int32(index), np.int32(encoded),
           uv_buf, *outs, np.int32(n))
    res = [np.empty((n, 4), np.float32) for _ in range(2)]
    for host, buf in zip(res, outs):
        device.cl.enqueue_copy(device.queue, host, buf)
    return res


def random_uvs(rng, tex, n):
    """UVs over [-1.5, 2.5]^2 (inside, and one to two periods outside, the image), without the ones within 1e-3
    texel of a texel edge (Closest) or centre (Linear): there float32 and float64 may land on different sides
    and pick another texel, which is rounding, not a difference of convention."""
    h, w = tex.pixels.shape[:2]
    uv = rng.uniform(-1.5, 2.5, size=(4 * n, 2))
    shift = 0.0 if tex.interpolation == "Closest" else 0.5
    frac = np.abs(((uv * [w, h] - shift) + 0.5) % 1.0 - 0.5)
    return uv[(frac > 1e-3).all(axis=1)][:n]


@pytest.mark.parametrize("interpolation", ["Closest", "Linear"])
@pytest.mark.parametrize("extension", ["REPEAT", "EXTEND", "CLIP", "MIRROR"])
def test_sampler_matches_float64_reference(device, interpolation, extension):
    """A 5 x 3 texture (odd and not square, so a swapped axis or an off-by-one shows) with random RGBA values,
    and a second texture before it in the buffer (so the texel offset is used): float32 sampling differs from the
    float64 reference by rounding only, < 1e-5 for values in [0, 1]."""
    rng = np.random.default_rng(7)
    other = Texture(rng.uniform(size=(2, 2, 4)).astype(np.float32))
    tex = Texture(rng.uniform(size=(3, 5, 4)).astype(np.float32), interpolation, extension)
    uv = random_uvs(rng, tex, 4000)
    # Exactly on the corners and at texel centres too, where the conventions differ most visibly.
    uv = np.concatenate([uv, [[0.1, 1 / 6], [0.9, 5 / 6], [0.5, 0.5]]])
    rgba, _ = probe(device, [other, tex], 1, uv)
    expect = reference_sample(tex, uv.astype(np.float32).astype(np.float64))
    np.testing.assert_allclose(rgba, expect, atol=1e-5)
    if extension == "CLIP":  # outside the image plus half a texel, Clip is transparent black
        far = (uv < -0.5 / 3).any(axis=1) | (uv > 1 + 0.5 / 3).any(axis=1)
        assert far.sum() > 100 and np.all(rgba[far] == 0)


def test_srgb_textures_are_linearised_after_interpolation(device):
    """An sRGB-encoded texture decodes after the Linear blend (as Cycles keeps sRGB images): half-way between
    black and white is srgb_to_linear(0.5) = 0.214, not 0.5; alpha is not decoded."""
    px = np.zeros((1, 2, 4), np.float32)
    px[0, 1] = 1.0
    px[..., 3] = [0.25, 0.75]
    tex = Texture(px, "Linear", "EXTEND", srgb=True)
    rng = np.random.default_rng(3)
    uv = np.concatenate([random_uvs(rng, tex, 500), [[0.5, 0.5]]])
    rgba, _ = probe(device, [tex], 0, uv)
    np.testing.assert_allclose(rgba, reference_sample(tex, uv.astype(np.float32).astype(np.float64)), atol=1e-5)
    np.testing.assert_allclose(rgba[-1], [0.21404114] * 3 + [0.5], atol=1e-5)


def test_references_read_colour_alpha_and_luminance(device):
    """A Color output read as a float is its Rec.709 luminance; the Alpha output is the alpha channel, as a float
    and as a grey colour."""
    rng = np.random.default_rng(5)
    tex = Texture(rng.uniform(size=(4, 4, 4)).astype(np.float32), "Closest")
    uv = random_uvs(rng, tex, 300)
    expect = reference_sample(tex, uv.astype(np.float32).astype(np.float64))
    rgba, colour = probe(device, [tex], 0, uv, TextureRef(0))
    np.testing.assert_allclose(colour[:, :3], expect[:, :3], atol=1e-6)
    np.testing.assert_allclose(colour[:, 3], expect[:, :3] @ gt.LUMINANCE, atol=1e-6)
    _, alpha = probe(device, [tex], 0, uv, TextureRef(0, alpha=True))
    np.testing.assert_allclose(alpha, np.repeat(expect[:, 3:], 4, axis=1), atol=1e-6)


# --- renders ---------------------------------------------------------------------------------------------------
RES = 32
HALF = 1.0  # the orthographic camera sees [-HALF, HALF]^2 of the plane z = 0


def plane(closure, textures, lights, uv_corners=((0, 0), (1, 0), (1, 1), (0, 1)), camera_z=5.0):
    """The square [-HALF, HALF]^2 at z = 0 (normal +z) with the given UVs at its corners (-,-), (+,-), (+,+),
    (-,+), seen straight down (camera_z > 0; from below: its back face) by an orthographic camera that it fills
    exactly."""
    c = np.array([[-HALF, -HALF, 0], [HALF, -HALF, 0], [HALF, HALF, 0], [-HALF, HALF, 0]], np.float32)
    uvc = np.asarray(uv_corners, np.float32)
    tris, uvs = c[[[0, 1, 2], [0, 2, 3]]], uvc[[[0, 1, 2], [0, 2, 3]]]
    cam = Camera(kind="ORTHO", matrix_world=look_at((0, 0, camera_z), (0, 0, 0), up=(0, 1, 0)),
                 ortho_scale=2 * HALF, clip_start=0.1, clip_end=100)
    return SceneArrays(triangles=tris, uvs=uvs, material_albedo=[[0.5] * 3], material_emission=[[0, 0, 0]],
                       closures=[[closure]], textures=textures, lights=light_table(lights), camera=cam)


def pixel_uvs():
    """UV of each pixel centre for the default corner UVs, row 0 at the top (v = 1)."""
    c = (np.arange(RES) + 0.5) / RES
    u, v = np.meshgrid(c, 1.0 - c)
    return np.stack([u, v], axis=-1).reshape(-1, 2)


def render_once(scene):
    # Delta light, max bounces 0, a near-zero pixel filter: each pixel is the plane point under its centre,
    # deterministic but for float32 rounding.
    return render(scene, RES, RES, 2, max_bounces=0, filter_width=1e-4)[..., :3]


@pytest.mark.parametrize("interpolation", ["Closest", "Linear"])
def test_textured_plane_is_albedo_from_texture_times_irradiance(device, interpolation):
    """A 4 x 4 sRGB checker-ish texture (random colours) as the Base Color of a Lambertian plane under a sun of
    irradiance E at 30 degrees from the normal: each pixel is texture(uv) / pi * E cos 30 exactly (the texture
    from the float64 reference at the pixel centre's UV). Tolerance 1e-4 relative plus 1e-6: float32 rounding
    (measured max deviation ~3e-6)."""
    rng = np.random.default_rng(11)
    tex = Texture(rng.uniform(0.05, 1.0, size=(4, 4, 4)).astype(np.float32), interpolation, "REPEAT", srgb=True)
    direction = np.array([np.sin(np.radians(30)), 0.0, -np.cos(np.radians(30))])
    irradiance = np.array([3.0, 2.0, 1.0])
    scene = plane(Closure(base_color_texture=TextureRef(0)), [tex], [sun_light(direction, irradiance)])
    img = render_once(scene)
    albedo = reference_sample(tex, pixel_uvs())[:, :3].reshape(RES, RES, 3)
    expect = albedo / np.pi * irradiance * np.cos(np.radians(30))
    np.testing.assert_allclose(img, expect, rtol=1e-4, atol=1e-6)


def test_nonfinite_texels_read_as_cycles_zeroes_them():
    """Cycles zeroes all four channels of a float texel with any NaN or infinite channel; each texel checked here
    one by one against that rule, the input left as it was."""
    rng = np.random.default_rng(5)
    px = rng.uniform(size=(6, 7, 4)).astype(np.float32)
    spoiled = {(0, 0, 0): np.nan, (2, 3, 1): np.inf, (5, 6, 3): -np.inf, (4, 1, 2): np.nan, (4, 1, 0): np.inf}
    for (y, x, c), value in spoiled.items():
        px[y, x, c] = value
    before = px.copy()
    out, count = finite_texels(px)
    assert count == 4
    for y in range(6):
        for x in range(7):
            bad = any((y, x) == k[:2] for k in spoiled)
            np.testing.assert_array_equal(out[y, x], 0.0 if bad else before[y, x])
    np.testing.assert_array_equal(px, before)  # the caller's pixels untouched (NaN == NaN per this assertion)


@pytest.mark.parametrize("interpolation", ["Closest", "Linear"])
def test_a_texture_with_nonfinite_texels_renders_with_them_zeroed(device, interpolation):
    """The textured plane of the test above, with a NaN, an infinite and a -inf texel: the frame renders (it
    failed with 'texture has NaN or infinite pixels') with one warning naming the texture, and every pixel is the
    analytic value of the texture with those texels (0, 0, 0, 0): Linear blends them in as black. Same
    tolerance as above."""
    rng = np.random.default_rng(11)
    px = rng.uniform(0.05, 1.0, size=(4, 4, 4)).astype(np.float32)
    clean = Texture(px.copy(), interpolation, "REPEAT", srgb=True)
    px[1, 2, 0], px[3, 0, 3], px[0, 3, 1] = np.nan, np.inf, -np.inf
    tex = Texture(px, interpolation, "REPEAT", name="spoiled.exr", srgb=True)
    zeroed = Texture(finite_texels(px)[0], interpolation, "REPEAT", srgb=True)
    direction = np.array([np.sin(np.radians(30)), 0.0, -np.cos(np.radians(30))])
    irradiance = np.array([3.0, 2.0, 1.0])
    scene = plane(Closure(base_color_texture=TextureRef(0)), [tex], [sun_light(direction, irradiance)])
    with pytest.warns(RuntimeWarning, match=r"'spoiled.exr': 3 texel\(s\) with NaN or infinite") as caught:
        img = render_once(scene)
    assert len([w for w in caught if "spoiled.exr" in str(w.message)]) == 1
    albedo = reference_sample(zeroed, pixel_uvs())[:, :3].reshape(RES, RES, 3)
    # the zeroed texels show: many pixels differ from the texture before it was spoiled
    assert (albedo != reference_sample(clean, pixel_uvs())[:, :3].reshape(RES, RES, 3)).any(axis=-1).sum() > 20
    expect = albedo / np.pi * irradiance * np.cos(np.radians(30))
    np.testing.assert_allclose(img, expect, rtol=1e-4, atol=1e-6)


def tangent_colour(n):
    """Normal-map colour (Non-Color, linear) of a tangent-space unit normal."""
    return (np.asarray(n, np.float64) + 1.0) / 2.0


def constant_map(n):
    px = np.empty((2, 2, 4), np.float32)
    px[..., :3] = tangent_colour(n)
    px[..., 3] = 1.0
    return Texture(px, "Closest", "REPEAT")


@pytest.mark.parametrize("case", ["u along +x", "u along -x", "v mirrored", "strength 0.5", "back face"])
def test_normal_map_shades_like_a_tilted_plane(device, case):
    """A flat plane with a constant tangent-space normal map (the normal tilted 25 degrees towards +u, and 15
    towards +v) lit by a sun must shade like a plane whose normal is that tilt in the surface's (dp/du, dp/dv, n)
    frame: E / pi * albedo * cos(angle between the tilted normal and the light). With the UVs' u running along
    -x the tilt must follow dp/du to -x; with v mirrored (running along -y) the bitangent must follow dp/dv to -y
    (the handedness sign). Strength 0.5 blends normalize(n + 0.5 (mapped - n)) as Blender's Normal Map node.
    Seen from below (the back face, lit from below) the normal is the front side's mapped normal negated, as
    Cycles does. Deterministic: float32 rounding only (1e-4 relative)."""
    a, b = np.radians(25), np.radians(15)
    local = np.array([np.sin(a) * np.cos(b), np.sin(b), np.cos(a) * np.cos(b)])
    local /= np.linalg.norm(local)
    plain = ((0, 0), (1, 0), (1, 1), (0, 1))
    corners = {"u along +x": plain, "u along -x": ((1, 0), (0, 0), (0, 1), (1, 1)),
               "v mirrored": ((0, 1), (1, 1), (1, 0), (0, 0)), "strength 0.5": plain, "back face": plain}
    dpdu = {"u along -x": [-1, 0, 0]}.get(case, [1, 0, 0])
    dpdv = {"v mirrored": [0, -1, 0]}.get(case, [0, 1, 0])
    strength = 0.5 if case == "strength 0.5" else 1.0
    # The light comes from a direction where a wrong frame (no map, u or v the wrong way round) gives a clearly
    # different cosine.
    back = case == "back face"
    to_light = np.array([0.4, 0.6, -0.7 if back else 0.7])
    to_light /= np.linalg.norm(to_light)

    def shaded(dpdu, dpdv, strength):
        n = np.array([0, 0, 1.0])
        mapped = local[0] * np.array(dpdu, float) + local[1] * np.array(dpdv, float) + local[2] * n
        if back:  # the front side's frame, then negated, as the shading normal that faces the ray
            n, mapped = -n, -mapped
        normal = n + strength * (mapped - n)
        return 0.6 / np.pi * 2.0 * max(float(normal @ to_light / np.linalg.norm(normal)), 0.0)

    expect = shaded(dpdu, dpdv, strength)
    assert abs(expect - shaded(dpdu, dpdv, 0.0)) > 0.05 * expect  # no map
    if case in ("u along -x", "v mirrored"):
        assert abs(expect - shaded([1, 0, 0], [0, 1, 0], 1.0)) > 0.05 * expect  # the frame of unmirrored UVs
    if back:  # the frame built on the flipped normal (tangent kept, bitangent flipped with it) is wrong
        wrong = 0.6 / np.pi * 2.0 * max(float(np.array([local[0], -local[1], -local[2]]) @ to_light), 0.0)
        assert abs(expect - wrong) > 0.05 * expect
    closure = Closure(base_color=(0.6, 0.6, 0.6), normal_texture=TextureRef(0), normal_strength=strength)
    scene = plane(closure, [constant_map(local)], [sun_light(-to_light, (2.0, 2.0, 2.0))], corners[case],
                  camera_z=-5.0 if back else 5.0)
    img = render_once(scene)
    np.testing.assert_allclose(img, expect, rtol=1e-4)


def test_normal_map_pointing_below_the_surface_stays_finite_and_bounded(device):
    """A map whose normal points 120 degrees away from the surface normal (below the surface) must still give a
    usable shading frame: finite pixels, no light from behind (the sun is above, shading at most albedo E / pi)
    and not all black (the normal is lifted back just above the surface, towards the map's direction, which
    here leans towards the sun)."""
    t = np.radians(120)
    closure = Closure(base_color=(0.6, 0.6, 0.6), normal_texture=TextureRef(0))
    to_light = np.array([0.8, 0.0, 0.6])
    scene = plane(closure, [constant_map([np.sin(t), 0.0, np.cos(t)])], [sun_light(-to_light, (2.0, 2.0, 2.0))])
    img = render_once(scene)
    assert np.isfinite(img).all()
    assert img.min() > 0 and img.max() <= 0.6 / np.pi * 2.0 * (1 + 1e-5)


def test_triangle_tangents_are_dp_du():
    """dp/du of a triangle with a sheared, scaled UV map, against solving the 2x2 system directly; zero for
    degenerate UVs."""
    tri = np.array([[[0, 0, 0], [2, 0, 0], [0, 3, 1]], [[0, 0, 0], [1, 0, 0], [0, 1, 0]]], np.float32)
    uv = np.array([[[0.1, 0.2], [0.5, 0.3], [0.2, 0.9]], [[0, 0], [0, 0], [0, 0]]], np.float32)
    t = triangle_tangents(tri, uv)
    e = np.stack([tri[0, 1] - tri[0, 0], tri[0, 2] - tri[0, 0]]).astype(np.float64)
    d = np.stack([uv[0, 1] - uv[0, 0], uv[0, 2] - uv[0, 0]]).astype(np.float64)
    dp_duv = np.linalg.solve(d, e)  # rows: dp/du, dp/dv
    np.testing.assert_allclose(t[0], dp_duv[0] / np.linalg.norm(dp_duv[0]), atol=1e-6)
    assert np.all(t[1] == 0)
