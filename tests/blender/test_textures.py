"""Image textures against Cycles: a plane with a checker Image Texture (an sRGB PNG file read with OpenImageIO,
or Non-Color pixels of a generated image) in Base Color, Metallic or Roughness, Closest and Linear, Repeat /
Extend / Clip / Mirror, and a tangent-space normal map; and what the texture export reads from Blender images.

CLRT's side: everything (geometry, UVs, camera, lights, the material's closures and their texture references)
comes from export_scene; a render whose export made no texture reference fails, so what is tested is the
material and texture export and the kernels, not a copy of the images.
"""

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SAMPLES = 64


def exported_texture_refs(arrays):
    """Every texture reference in the exported closures."""
    return [ref for entries in (arrays.closures or []) for c in entries
            for ref in (c.weight_texture, c.base_color_texture, c.roughness_texture, c.metallic_texture,
                        c.normal_texture) if ref is not None]


def render_clrt(bpy, scene, samples, seed):
    from addon.core import RenderSettings, Renderer
    from addon.export import export_scene

    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    # The material export itself must hand out the plane's texture: nothing here builds a closure for it.
    assert arrays.textures and exported_texture_refs(arrays), (
        f"the material export made no texture for the plane: {stats.warnings}")
    r = scene.render
    settings = RenderSettings(width=r.resolution_x, height=r.resolution_y, samples=samples, seed=seed,
                              max_bounces=4, filter_width=scene.clrt.filter_width)
    return {"Combined": Renderer(arrays).render(settings).read_combined()}


def compare_with_cycles(bpy, scene, label, samples=SAMPLES, tight=None):
    """compare.compare's bounds; with `tight`, also every 8x8 block within that fraction of Cycles' (no noise
    term). The sun-lit
    Lambertian planes are nearly noise-free (a delta light, a near-zero pixel filter): there the engines agree
    better than the noise term allows for, and a half-texel shift or a colour-space slip must not hide in it."""
    clrt = [render_clrt(bpy, scene, samples, seed) for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed) for seed in (1, 2)]
    report = compare.compare(*clrt, *cycles, label)
    if tight is not None:
        assert report["worst_block_rel_diff"] < tight, report
    return report


COLOURS = ((0.9, 0.6, 0.1), (0.05, 0.2, 0.7))  # stored values (sRGB-encoded for an sRGB image)


def known_checker(size=16, checks=4):
    """The test's known image: a checker of COLOURS times a ramp that rises along x and, less, along y, so that a
    flipped or transposed image cannot pass for the right one."""
    px = scenes.checker_pixels(size, checks, *COLOURS)
    ramp_x = 0.45 + 0.55 * (np.arange(size) + 0.5) / size
    ramp_y = 0.7 + 0.3 * (np.arange(size) + 0.5) / size
    px[..., :3] *= (ramp_y[:, None] * ramp_x[None, :])[..., None]
    return px


@pytest.mark.parametrize("interpolation, extension", [("Linear", "REPEAT"), ("Closest", "REPEAT"),
                                                      ("Linear", "CLIP"), ("Closest", "MIRROR")])
def test_srgb_checker_file_matches_cycles(bpy_clrt, tmp_path, interpolation, extension):
    """An 8-bit sRGB PNG of the known checker (16 x 16 texels, 4 x 4 squares) read from its file, over UVs
    -0.5 .. 1.5 (so the extension decides half of the plane), in the Base Color of a Lambertian Principled BSDF
    under a sun. A texel spans 1.5 pixels at 48 x 48, so Linear's blend between squares (in sRGB, as Cycles)
    covers a visible part of each block.

    Measured (PoCL, bpy 5.0.1, 64 spp, two seeds): means within 0.04%, worst 8x8 block 0.16% off (Closest;
    Linear 0.03%), worst block 0.05 of compare.py's bound; block noise 0.01-0.05%. The tight bound of 1% leaves
    room for 8-bit rounding and float paths; sampling in linear instead of sRGB space, Linear for Closest or the
    wrong extension each put blocks 13-900% off (tried)."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(48, 48)
    image = scenes.image_from_pixels("Checker", known_checker(), "sRGB", path=str(tmp_path / "checker.png"))
    mat = scenes.textured_material("Checker", image, interpolation=interpolation, extension=extension)
    scenes.textured_plane(scene, mat, uv_range=(-0.5, 1.5))
    compare_with_cycles(bpy, scene, f"sRGB checker file, {interpolation}, {extension}", tight=0.01)


def test_non_color_generated_image_matches_cycles(bpy_clrt):
    """The known checker as Blender's own pixels (a generated image, as packed and painted images are read) in
    the Non-Color space (used as stored, not linearised), Closest, Extend."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(48, 48)
    image = scenes.image_from_pixels("Checker", known_checker(), "Non-Color")
    mat = scenes.textured_material("Checker", image, interpolation="Closest", extension="EXTEND")
    scenes.textured_plane(scene, mat, uv_range=(-0.5, 1.5))
    compare_with_cycles(bpy, scene, "Non-Color generated checker, Closest, Extend", tight=0.01)


@pytest.mark.parametrize("into", ["Metallic", "Roughness"])
def test_metallic_and_roughness_textures_match_cycles(bpy_clrt, into):
    """A Non-Color checker of 0.15 / 0.85 in Metallic (roughness 0.4) or in Roughness (metal), base colour
    (0.9, 0.7, 0.5), Specular IOR Level 0.5, under a sun 12 degrees off the view axis (so its GGX highlight is
    in view) and a grey world. The texture's Color output into a float input reads its luminance. Measured at
    256 spp: means 0.11% (Metallic) and 0.12% (Roughness) apart, worst block 0.28 and 0.31 of compare.py's
    bound (block noise 1.0% and 0.6%)."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(48, 48)
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.3, 0.3, 0.3, 1)
    scene.cycles.blur_glossy = 0.0
    image = scenes.image_from_pixels("Values", scenes.checker_pixels(8, 4, (0.15,) * 3, (0.85,) * 3), "Non-Color")
    metallic = 1.0 if into == "Roughness" else 0.0
    mat = scenes.textured_material("Values", image, into=into, interpolation="Closest", base=(0.9, 0.7, 0.5),
                                   metallic=metallic, roughness=0.4, level=0.5)
    scenes.textured_plane(scene, mat, sun_rotation=(12.0, 0.0, 30.0), sun_strength=2.0)
    compare_with_cycles(bpy, scene, f"checker into {into}", samples=256)


def normal_map_pixels(size=16, tilt_degrees=25.0):
    """Non-Color tangent-space normal map: four vertical bands tilting the normal towards +u, -u, +v and -v by
    tilt_degrees, in turn."""
    t = np.radians(tilt_degrees)
    normals = np.array([[np.sin(t), 0, np.cos(t)], [-np.sin(t), 0, np.cos(t)], [0, np.sin(t), np.cos(t)],
                        [0, -np.sin(t), np.cos(t)]])
    band = (np.arange(size) * 4) // size
    px = np.ones((size, size, 4), np.float32)
    px[..., :3] = ((normals[band] + 1) / 2)[None, :, :]
    return px


@pytest.mark.parametrize("strength", [1.0, 0.5])
def test_normal_map_matches_cycles(bpy_clrt, strength):
    """A Lambertian plane with a tangent-space Normal Map (bands tilted 25 degrees towards +u, -u, +v, -v) at
    Strength 1 and 0.5, under a sun from one side: each band's brightness follows its normal's cosine. On a flat
    plane Blender's MikkTSpace tangent is dp/du, which CLRT's per-triangle tangent is exactly. Measured: means
    0.47% (strength 1) and 0.10% (0.5) apart, worst block 0.49% and 0.14%; Cycles reads the packed 8-bit PNG,
    CLRT Blender's float pixels, which explains a few tenths of a percent. Tight bound 1.5%."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(48, 48)
    image = scenes.image_from_pixels("Normals", normal_map_pixels(), "Non-Color")
    mat = scenes.textured_material("Normals", image, interpolation="Closest", normal_strength=strength)
    scenes.textured_plane(scene, mat, sun_rotation=(40.0, 0.0, 60.0))
    compare_with_cycles(bpy, scene, f"normal map, strength {strength}", tight=0.015)


def test_blender_generated_image_matches_cycles(bpy_clrt):
    """A generated Color Grid image (Blender makes the pixels; nothing is packed or saved), Linear, in the Base
    Color: both engines take Blender's generated pixels. Measured: means 0.002% apart, worst block 0.09%."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(48, 48)
    image = bpy.data.images.new("Grid", 64, 64)
    image.generated_type = "COLOR_GRID"
    mat = scenes.textured_material("Grid", image)
    scenes.textured_plane(scene, mat)
    compare_with_cycles(bpy, scene, "generated Color Grid, Linear", tight=0.01)


def test_nonfinite_float_texels_render_black_as_in_cycles(bpy_clrt):
    """A float image (Blender's pixels, Non-Color, Closest) of the known checker with a NaN, +inf and -inf texel
    and a NaN alpha in the Base Color: CLRT rendered no frame ('texture ... has NaN or infinite pixels'); now the
    export zeroes those texels (all four channels) as Cycles' image loading does, with one warning naming the
    image, and the frame matches Cycles' within the same tight bound as the clean checkers (a texel spans 3
    pixels: each bad one is a visible black patch, so keeping or clamping it would put its block 5-14% off).

    Cycles 5.0's loop over the texels steps 4 texels at a time and checks only those whose index is a multiple
    of 4 (measured: a 4 x 4 image whose every R is NaN renders 1/4 black, the rest with R = 0 and G, B kept, a
    NaN or -inf channel reading 0 in its BSDF, +inf spoiling the sample); CLRT zeroes every bad texel, as that
    code means to. So the bad texels here sit where Cycles checks them, x a multiple of 4 in a 16-wide image."""
    bpy = bpy_clrt
    from addon.export import export_scene
    scene = scenes.empty_scene(48, 48)
    px = known_checker()
    spoiled = {(3, 4, 0): np.nan, (9, 12, 1): np.inf, (12, 8, 2): -np.inf, (6, 0, 3): np.nan}
    for (y, x, c), value in spoiled.items():
        px[y, x, c] = value
    image = bpy.data.images.new("Spoiled", 16, 16, alpha=True, float_buffer=True)
    # The colour space first: changing it regenerates a generated image's pixels (and in a linear space
    # Blender's update turns +inf into FLT_MAX). Packed, as EXR: Cycles reads the file, CLRT Blender's pixels.
    image.colorspace_settings.name = "Non-Color"
    image.pixels.foreach_set(np.ascontiguousarray(px, np.float32).ravel())
    image.update()
    image.pack()
    stored = np.empty(16 * 16 * 4, np.float32)
    image.pixels.foreach_get(stored)
    assert (~np.isfinite(stored)).sum() == 4, "Blender kept the non-finite texels"
    mat = scenes.textured_material("Spoiled", image, interpolation="Closest", extension="EXTEND")
    scenes.textured_plane(scene, mat)
    _, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    assert [w for w in stats.warnings if "'Spoiled'" in w and "NaN or infinite" in w and "4 texel" in w] == \
        [w for w in stats.warnings if "NaN" in w], stats.warnings
    assert len([w for w in stats.warnings if "NaN" in w]) == 1
    compare_with_cycles(bpy, scene, "float checker with NaN and infinite texels", tight=0.01)


# --- what the export reads ---------------------------------------------------------------------------------------
def image_texture_tree(image, alpha_linked=False, interpolation="Linear", vector_from=None):
    """A material whose Image Texture node's Color feeds a Principled Base Color (and Alpha its Alpha when
    alpha_linked); vector_from: a node type whose first output is linked into the Vector input."""
    import bpy
    mat = bpy.data.materials.new("Tree")
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes.get("Principled BSDF") or nodes.new("ShaderNodeBsdfPrincipled")
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = interpolation
    links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    if alpha_linked:
        links.new(tex.outputs["Alpha"], bsdf.inputs["Alpha"])
    if vector_from is not None:
        links.new(nodes.new(vector_from).outputs[0], tex.inputs["Vector"])
    return tex


def byte_pixels(h, w, seed):
    """(h, w, 4) RGBA of exact 8-bit values k / 255 (alpha > 0), row 0 at the bottom."""
    rng = np.random.default_rng(seed)
    px = rng.integers(0, 256, size=(h, w, 4)).astype(np.float32) / 255
    px[..., 3] = rng.integers(40, 256, size=(h, w)) / 255
    return px


def test_file_and_blender_pixels_read_alike_with_cycles_alpha(bpy_clrt, tmp_path):
    """An 8-bit sRGB RGBA PNG (7 x 5, straight alpha): read from its file (OpenImageIO) and, once packed, from
    Blender's pixels, both give the PNG's values with row 0 at the bottom, kept sRGB-encoded for the kernel.
    The Color output is premultiplied by alpha (in the stored values, as Cycles' loader associates them) unless
    the Alpha output is linked too; Channel Packed leaves the colour alone; alpha mode None makes alpha 1."""
    from addon.export import textures
    bpy = bpy_clrt
    scenes.empty_scene(8, 8)
    px = byte_pixels(5, 7, 1)
    image = scenes.image_from_pixels("Alpha", px, "sRGB", path=str(tmp_path / "alpha.png"))
    assert textures.image_pixels(image).source == "file"
    premultiplied = px.copy()
    premultiplied[..., :3] *= px[..., 3:]
    for source in ("file", "blender"):
        if source == "blender":
            image.pack()
        assert textures.image_pixels(image).source == source
        for alpha_linked, expect in ((False, premultiplied), (True, px)):
            warnings = []
            table = textures.TextureTable(warnings.append)
            tex = image_texture_tree(image, alpha_linked)
            ref = table.reference(tex, tex.outputs["Color"])
            got = table.textures[ref.index]
            assert got.srgb and not warnings, warnings
            np.testing.assert_allclose(got.pixels, expect, atol=1e-6, err_msg=f"{source}, alpha {alpha_linked}")
    table = textures.TextureTable(print)
    image.alpha_mode = "CHANNEL_PACKED"
    np.testing.assert_allclose(table.textures[table.add(image)].pixels, px, atol=1e-6)
    image.alpha_mode = "NONE"
    table = textures.TextureTable(print)
    got = table.textures[table.add(image)].pixels
    np.testing.assert_allclose(got[..., :3], px[..., :3], atol=1e-6)
    assert np.all(got[..., 3] == 1)


def write_image(path, pixels_top_down, fmt):
    import OpenImageIO as oiio
    h, w, c = pixels_top_down.shape
    out = oiio.ImageOutput.create(path)
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    out.open(path, spec)
    out.write_image(np.ascontiguousarray(pixels_top_down))
    out.close()


def test_16_bit_float_and_other_colour_spaces(bpy_clrt, tmp_path):
    """A 16-bit sRGB PNG keeps its exact values (k / 65535) sRGB-encoded; a float EXR in Linear Rec.709 keeps its
    values, above 1 included; a Non-Color image is used as stored; a Display P3 image (sRGB curve, P3
    primaries) is converted to scene-linear Rec.709: the sRGB curve then the P3 -> Rec.709 matrix of the two
    spaces' primaries (D65), computed here from their chromaticities."""
    from addon.export import textures
    bpy = bpy_clrt
    scenes.empty_scene(8, 8)
    rng = np.random.default_rng(2)
    words = rng.integers(0, 65536, size=(4, 6, 3)).astype(np.uint16)
    write_image(str(tmp_path / "deep.png"), words, "uint16")
    deep = bpy.data.images.load(str(tmp_path / "deep.png"))
    table = textures.TextureTable(print)
    got = table.textures[table.add(deep)]
    assert got.srgb
    np.testing.assert_allclose(got.pixels[..., :3], words[::-1] / 65535.0, atol=1e-6)

    hdr = rng.uniform(0, 8, size=(3, 5, 3)).astype(np.float32)
    write_image(str(tmp_path / "hdr.exr"), hdr, "float")
    exr = bpy.data.images.load(str(tmp_path / "hdr.exr"))
    exr.colorspace_settings.name = "Linear Rec.709"
    got = table.textures[table.add(exr)]
    assert not got.srgb
    np.testing.assert_allclose(got.pixels[..., :3], hdr[::-1], rtol=1e-6)

    values = byte_pixels(3, 4, 3)
    values[..., 3] = 1.0
    data = scenes.image_from_pixels("Data", values, "Non-Color", path=str(tmp_path / "data.png"))
    got = table.textures[table.add(data)]
    assert not got.srgb
    np.testing.assert_allclose(got.pixels, values, atol=1e-6)

    p3 = scenes.image_from_pixels("P3", values, "Display P3", path=str(tmp_path / "p3.png"))
    got = table.textures[table.add(p3)]
    assert not got.srgb
    linear = np.where(values[..., :3] <= 0.04045, values[..., :3] / 12.92,
                      ((values[..., :3] + 0.055) / 1.055) ** 2.4)
    expect = linear @ primaries_matrix(P3_XY).T
    expect = expect @ np.linalg.inv(primaries_matrix(REC709_XY)).T
    # OCIO's config rounds its matrices to a few digits and may apply its transfer as a LUT: 2e-3.
    np.testing.assert_allclose(got.pixels[..., :3], expect, atol=2e-3)


REC709_XY = ((0.64, 0.33), (0.30, 0.60), (0.15, 0.06))
P3_XY = ((0.680, 0.320), (0.265, 0.690), (0.150, 0.060))
D65_XY = (0.3127, 0.3290)


def primaries_matrix(primaries, white=D65_XY):
    """RGB -> XYZ of a colour space from its primaries' and white point's xy chromaticities."""
    xyz = np.array([[x / y, 1.0, (1 - x - y) / y] for x, y in primaries]).T
    wx, wy = white
    scale = np.linalg.solve(xyz, [wx / wy, 1.0, (1 - wx - wy) / wy])
    return xyz * scale


@pytest.mark.parametrize("source", ["file", "blender pixels"])
def test_an_image_the_host_memory_cannot_hold_is_refused_before_it_is_read(bpy_clrt, tmp_path, monkeypatch,
                                                                          source):
    """A 16k x 16k PNG (940 KB on disk) took 12.6 GiB while exported, with no check. Now the texel count (from
    the file's header, or Blender's image) times TEXEL_HOST_BYTES is checked against the host's available memory
    before a texel is read: an image 1 byte too large is refused with one warning naming it and the sizes
    (whatever its uses: two samplings here) and renders as if unlinked; one that just fits is read. The
    available memory is set by the test (the machine's own would need a 16k image)."""
    from addon.export import textures
    scenes.empty_scene(8, 8)
    path = str(tmp_path / "wide.png") if source == "file" else None
    image = scenes.image_from_pixels("Wide", byte_pixels(48, 80, 5), path=path)
    texels = 48 * 80
    assert textures.texel_count(image) == texels
    need = texels * textures.TEXEL_HOST_BYTES
    monkeypatch.setattr(textures, "host_available_bytes", lambda: need - 1)
    warnings = []
    table = textures.TextureTable(warnings.append)
    assert table.add(image) is None and table.add(image, "Closest") is None and table.textures == []
    assert len(warnings) == 1, warnings
    assert "'Wide'" in warnings[0] and "renders as if unlinked" in warnings[0] and "GiB" in warnings[0]
    monkeypatch.setattr(textures, "host_available_bytes", lambda: need)
    table = textures.TextureTable(warnings.append)
    index = table.add(image)
    assert index is not None and table.textures[index].pixels.shape == (48, 80, 4) and len(warnings) == 1


def test_unsupported_inputs_warn_and_missing_files_give_none(bpy_clrt, tmp_path):
    """Cubic interpolation falls back to Linear, a Mapping node in Vector is ignored (the UV map is used), a
    UV Map node in Vector is just the UV map; each says so (or not) once. An image whose file is gone has no
    pixels: no texture, and a warning."""
    from addon.export import textures
    bpy = bpy_clrt
    scenes.empty_scene(8, 8)
    image = scenes.image_from_pixels("Small", byte_pixels(2, 2, 4))
    warnings = []
    table = textures.TextureTable(warnings.append)
    cubic = image_texture_tree(image, interpolation="Cubic", vector_from="ShaderNodeMapping")
    assert table.textures[table.reference(cubic, cubic.outputs["Color"]).index].interpolation == "Linear"
    assert any("Cubic interpolation is not supported" in w for w in warnings), warnings
    assert any("Vector input is linked" in w for w in warnings), warnings
    warnings.clear()
    uv = image_texture_tree(image, vector_from="ShaderNodeUVMap")
    assert table.reference(uv, uv.outputs["Alpha"]).alpha and not warnings, warnings
    write_image(str(tmp_path / "gone.png"), np.zeros((2, 2, 3), np.uint8), "uint8")
    gone = bpy.data.images.load(str(tmp_path / "gone.png"))
    (tmp_path / "gone.png").unlink()
    gone.reload()
    tree = image_texture_tree(gone)
    assert table.reference(tree, tree.outputs["Color"]) is None
    assert any("has no pixels" in w for w in warnings), warnings
