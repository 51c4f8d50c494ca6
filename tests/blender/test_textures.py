"""Image textures against Cycles: a plane with a checker Image Texture (an sRGB PNG file read with OpenImageIO,
or Non-Color pixels of a generated image) in Base Color, Metallic or Roughness, Closest and Linear, Repeat /
Extend / Clip / Mirror, and a tangent-space normal map; and what the texture export reads from Blender images.

CLRT's side: the scene's geometry, UVs, camera and lights come from export_scene. Where the material export does
not yet hand out texture references (it gets them from export.textures.TextureTable.reference), the test builds
the plane's closure itself from the material's Principled BSDF and Image Texture nodes through that same
TextureTable, so what is tested is the texture export and the kernels, not a copy of the images.
"""

import numpy as np
import pytest

from . import compare, scenes

pytestmark = pytest.mark.blender

SAMPLES = 64


def principled_closure(material, table):
    """The closure of a Principled BSDF material whose inputs may be fed by Image Texture nodes (directly, or
    through a tangent-space Normal Map node into Normal)."""
    from addon.core.materials import Closure
    node = material.node_tree.nodes["Principled BSDF"]

    def ref(socket):
        if not socket.is_linked:
            return None
        link = socket.links[0]
        return table.reference(link.from_node, link.from_socket)

    closure = Closure(base_color=tuple(node.inputs["Base Color"].default_value[:3]),
                      metallic=node.inputs["Metallic"].default_value,
                      roughness=node.inputs["Roughness"].default_value,
                      ior=node.inputs["IOR"].default_value,
                      specular_ior_level=node.inputs["Specular IOR Level"].default_value,
                      base_color_texture=ref(node.inputs["Base Color"]),
                      metallic_texture=ref(node.inputs["Metallic"]),
                      roughness_texture=ref(node.inputs["Roughness"]))
    normal = node.inputs["Normal"]
    if normal.is_linked:
        nmap = normal.links[0].from_node
        closure.normal_texture = ref(nmap.inputs["Color"])
        closure.normal_strength = nmap.inputs["Strength"].default_value
    return closure


def render_clrt(bpy, scene, samples, seed):
    from addon.core import RenderSettings, Renderer
    from addon.export import export_scene, textures

    arrays, stats = export_scene(bpy.context.evaluated_depsgraph_get())
    if not arrays.textures:  # the material export does not use textures yet: the plane's closure by hand
        warnings = []
        table = textures.TextureTable(warnings.append)
        closure = principled_closure(bpy.data.objects["Plane"].data.materials[0], table)
        arrays.closures = [[closure] for _ in range(arrays.material_count)]
        arrays.textures = table.textures
    r = scene.render
    settings = RenderSettings(width=r.resolution_x, height=r.resolution_y, samples=samples, seed=seed,
                              max_bounces=4, filter_width=scene.clrt.filter_width)
    return {"Combined": Renderer(arrays).render(settings).read_combined()}


def compare_with_cycles(bpy, scene, label, samples=SAMPLES):
    clrt = [render_clrt(bpy, scene, samples, seed) for seed in (1, 2)]
    cycles = [scenes.render(scene, "CYCLES", samples, seed) for seed in (1, 2)]
    return compare.compare(*clrt, *cycles, label)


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

    Measured (PoCL, bpy 5.0.1, 64 spp, two seeds): see the printed reports; block noise is ~0.2% (the sun is a
    delta light; only pixel-filter jitter over texel edges is noisy), so the bound is mostly compare.py's 3%."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(48, 48)
    image = scenes.image_from_pixels("Checker", known_checker(), "sRGB", path=str(tmp_path / "checker.png"))
    mat = scenes.textured_material("Checker", image, interpolation=interpolation, extension=extension)
    scenes.textured_plane(scene, mat, uv_range=(-0.5, 1.5))
    compare_with_cycles(bpy, scene, f"sRGB checker file, {interpolation}, {extension}")


def test_non_color_generated_image_matches_cycles(bpy_clrt):
    """The known checker as Blender's own pixels (a generated image, as packed and painted images are read) in
    the Non-Color space (used as stored, not linearised), Closest, Extend."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(48, 48)
    image = scenes.image_from_pixels("Checker", known_checker(), "Non-Color")
    mat = scenes.textured_material("Checker", image, interpolation="Closest", extension="EXTEND")
    scenes.textured_plane(scene, mat, uv_range=(-0.5, 1.5))
    compare_with_cycles(bpy, scene, "Non-Color generated checker, Closest, Extend")


@pytest.mark.parametrize("into", ["Metallic", "Roughness"])
def test_metallic_and_roughness_textures_match_cycles(bpy_clrt, into):
    """A Non-Color checker of 0.15 / 0.85 in Metallic (roughness 0.4) or in Roughness (metal), base colour
    (0.9, 0.7, 0.5), Specular IOR Level 0.5, under a sun 12 degrees off the view axis (so its GGX highlight is
    in view) and a grey world. The texture's Color output into a float input reads its luminance."""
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
    plane Blender's MikkTSpace tangent is dp/du, which CLRT's per-triangle tangent is exactly."""
    bpy = bpy_clrt
    scene = scenes.empty_scene(48, 48)
    image = scenes.image_from_pixels("Normals", normal_map_pixels(), "Non-Color")
    mat = scenes.textured_material("Normals", image, interpolation="Closest", normal_strength=strength)
    scenes.textured_plane(scene, mat, sun_rotation=(40.0, 0.0, 60.0))
    compare_with_cycles(bpy, scene, f"normal map, strength {strength}")
