"""Scenes the in-process tests build with bpy, and rendering them to numpy arrays (via multilayer EXR)."""

import math
import os
import tempfile

import bpy
import numpy as np

PASS_CHANNELS = {"Combined": "RGBA", "Depth": "Z", "Normal": "XYZ", "Position": "XYZ", "UV": "UVA", "Object Index": "X",
                 "Material Index": "X", "Mist": "Z", "Denoising Albedo": "RGB"}


def empty_scene(width=64, height=64):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    ims = r.image_settings
    if hasattr(ims, "media_type"):  # Blender 5.0 moved multilayer EXR under a media type
        ims.media_type = 'MULTI_LAYER_IMAGE'
    ims.file_format = 'OPEN_EXR_MULTILAYER'
    ims.color_depth = '32'
    ims.exr_codec = 'ZIP'
    scene.view_settings.view_transform = 'Standard'
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world
    vl = scene.view_layers[0]
    vl.use_pass_z = True
    vl.use_pass_normal = True
    c = scene.cycles
    c.device = 'CPU'
    c.use_denoising = False
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.use_adaptive_sampling = False
    c.pixel_filter_type = 'BLACKMAN_HARRIS'
    c.filter_width = 1.5
    fixed_samples(scene)
    return scene


def fixed_samples(scene):
    """Every pixel takes every sample in both engines (their Noise Threshold defaults to on): the comparisons
    hold fixed sample counts; tests/blender/test_adaptive.py turns it back on."""
    scene.cycles.use_adaptive_sampling = scene.cycles.use_preview_adaptive_sampling = False
    if hasattr(scene, "clrt"):
        scene.clrt.use_adaptive_sampling = scene.clrt.use_preview_adaptive_sampling = False


def blank_material(name):
    """(material, its nodes, its links, its Material Output): a new node material with nothing but the output."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    out = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    for n in list(nodes):
        if n.name != out.name:
            nodes.remove(n)
    return mat, nodes, links, out


def material(name, color=(0.8, 0.8, 0.8), emission=None, kind="DIFFUSE"):
    """A material as a user would make it: Diffuse BSDF, Principled BSDF (specular off, so it is Lambertian in
    Cycles too), or Emission."""
    mat, nodes, links, out = blank_material(name)
    if kind == "EMISSION":
        node = nodes.new("ShaderNodeEmission")
        node.inputs["Color"].default_value = (*color, 1)
        node.inputs["Strength"].default_value = emission
    elif kind == "PRINCIPLED":
        node = nodes.new("ShaderNodeBsdfPrincipled")
        node.inputs["Base Color"].default_value = (*color, 1)
        node.inputs["Roughness"].default_value = 1.0
        node.inputs["Specular IOR Level"].default_value = 0.0
        if emission is not None:
            node.inputs["Emission Color"].default_value = (*color, 1)
            node.inputs["Emission Strength"].default_value = emission
    else:
        node = nodes.new("ShaderNodeBsdfDiffuse")
        node.inputs["Color"].default_value = (*color, 1)
    links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def mesh_object(name, verts, faces, mat=None, location=(0, 0, 0), smooth=False):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    if smooth:
        mesh.shade_smooth()
    if mat is not None:
        mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    bpy.context.scene.collection.objects.link(obj)
    return obj


def add_camera(location, target, lens=35.0, kind='PERSP', ortho_scale=6.0):
    cam = bpy.data.cameras.new("Camera")
    cam.type = kind
    cam.lens = lens
    cam.ortho_scale = ortho_scale
    obj = bpy.data.objects.new("Camera", cam)
    obj.location = location
    bpy.context.scene.collection.objects.link(obj)
    direction = np.subtract(target, location)
    from mathutils import Vector
    obj.rotation_euler = Vector(direction).to_track_quat('-Z', 'Y').to_euler()
    bpy.context.scene.camera = obj
    return obj


def add_light(kind, location, rotation=(0, 0, 0), **props):
    light = bpy.data.lights.new(kind.title(), kind)
    for key, value in props.items():
        setattr(light, key, value)
    if hasattr(light, "use_soft_falloff"):
        light.use_soft_falloff = False  # sphere lights; test_soft_falloff_lights_match_cycles: the disks
    obj = bpy.data.objects.new(kind.title(), light)
    obj.location = location
    obj.rotation_euler = rotation
    obj.visible_camera = False  # most comparisons keep the lights out of view (test_lights_seen_by_the_camera)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def quad(size, z=0.0):
    h = size / 2
    return [(-h, -h, z), (h, -h, z), (h, h, z), (-h, h, z)], [(0, 1, 2, 3)]


# --- test scenes -------------------------------------------------------------------------------------------------
def box_with_area_light(width=64, height=64):
    """A closed 2x2x2 box (white, red and green walls) lit by a square area light under the ceiling."""
    scene = empty_scene(width, height)
    white = material("White", (0.73, 0.73, 0.73))
    red = material("Red", (0.63, 0.065, 0.05))
    green = material("Green", (0.14, 0.45, 0.091), kind="PRINCIPLED")
    v = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0), (-1, -1, 2), (1, -1, 2), (1, 1, 2), (-1, 1, 2)]
    faces = [(0, 1, 2, 3), (4, 7, 6, 5), (3, 2, 6, 7), (0, 3, 7, 4), (1, 5, 6, 2), (0, 4, 5, 1)]
    box = mesh_object("Box", v, faces)
    for m in (white, red, green):
        box.data.materials.append(m)
    box.data.polygons.foreach_set("material_index", [0, 0, 0, 1, 2, 0])
    add_light('AREA', (0, 0, 1.98), energy=40.0, size=0.6)
    add_camera((0, -0.95, 1.0), (0, 1, 1.0), lens=16.0)
    return scene


def smooth_object_on_plane(width=64, height=64):
    """A subdivided, smooth-shaded cube (a rounded blob) on a plane, under a sun and a point light."""
    scene = empty_scene(width, height)
    v, f = quad(8.0)
    mesh_object("Plane", v, f, material("Floor", (0.7, 0.7, 0.7)))
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0, 0, 0.6))
    blob = bpy.context.object
    blob.modifiers.new("Subdivision", 'SUBSURF').levels = 2
    blob.data.shade_smooth()
    blob.data.materials.append(material("Blob", (0.8, 0.3, 0.2)))
    add_light('SUN', (0, 0, 5), rotation=(math.radians(35), 0, math.radians(30)), energy=2.0,
              angle=math.radians(5))
    add_light('POINT', (1.5, -1.5, 2.0), energy=300.0, shadow_soft_size=0.1)
    add_camera((2.2, -2.8, 2.0), (0, 0, 0.4), lens=40.0)
    return scene


def data_pass_scene(width=40, height=40, mist=(4.0, 3.0, 'LINEAR')):
    """The data passes' scene (UV, Object Index, Material Index, Mist): a 4 x 4 plane with a UV map linear in x and
    y (u 0.1..0.6, v -0.3..1.7), object pass index 3, material 7, and above it a 1 x 1 square without a UV map,
    pass index 5, material 2; a perspective camera looking down, a sun; World > Mist Pass (start, depth,
    falloff)."""
    scene = empty_scene(width, height)
    plane = mesh_object("Plane", [(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)], [(0, 1, 2, 3)],
                        material("Floor", (0.7, 0.7, 0.7)))
    layer = plane.data.uv_layers.new(name="UVMap")
    for k, loop in enumerate(plane.data.loops):
        co = plane.data.vertices[loop.vertex_index].co
        layer.data[k].uv = ((co.x + 2) / 4 * 0.5 + 0.1, (co.y + 2) / 4 * 2.0 - 0.3)
    plane.pass_index, plane.active_material.pass_index = 3, 7
    square = mesh_object("Square", [(-.5, -.5, 0), (.5, -.5, 0), (.5, .5, 0), (-.5, .5, 0)], [(0, 1, 2, 3)],
                         material("Top", (0.3, 0.5, 0.8)), location=(0.3, 0.2, 0.8))
    square.pass_index, square.active_material.pass_index = 5, 2
    add_camera((0.2, -1.0, 6.0), (0, 0, 0), lens=40.0)
    add_light('SUN', (0, 0, 5), energy=2.0)
    layer = scene.view_layers[0]
    layer.use_pass_uv = layer.use_pass_object_index = layer.use_pass_material_index = layer.use_pass_mist = True
    ms = scene.world.mist_settings
    ms.start, ms.depth, ms.falloff = mist
    return scene


def instances(width=64, height=64):
    """One mesh used by several linked duplicates and by a collection instance; an object hidden from the
    camera and one hidden from renders."""
    scene = empty_scene(width, height)
    v, f = quad(10.0)
    mesh_object("Floor", v, f, material("Floor", (0.6, 0.6, 0.6)))
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2, radius=0.4, location=(0, 0, 0.4))
    ball = bpy.context.object
    ball.data.materials.append(material("Ball", (0.2, 0.4, 0.8)))
    coll = bpy.data.collections.new("Balls")
    scene.collection.children.link(coll)
    for i, x in enumerate((-1.2, 1.2)):
        dup = ball.copy()  # linked duplicate: shares ball.data
        dup.location = (x, 0.0, 0.4)
        coll.objects.link(dup)
    empty = bpy.data.objects.new("BallsInstance", None)
    empty.instance_type = 'COLLECTION'
    empty.instance_collection = coll
    empty.location = (0, 1.5, 0)
    scene.collection.objects.link(empty)
    hidden = ball.copy()
    hidden.location = (0, -1.2, 0.4)
    # Hidden from every ray: skipped by both engines (an object hidden only from the camera still casts shadows
    # and shows in bounces, in CLRT as in Cycles).
    for ray in ('camera', 'diffuse', 'glossy', 'transmission', 'volume_scatter', 'shadow'):
        setattr(hidden, f'visible_{ray}', False)
    scene.collection.objects.link(hidden)
    unrendered = ball.copy()
    unrendered.location = (0, -1.0, 1.5)
    unrendered.hide_render = True
    scene.collection.objects.link(unrendered)
    add_light('SUN', (0, 0, 5), rotation=(math.radians(20), math.radians(10), 0), energy=3.0)
    add_camera((0, -5, 3.5), (0, 0.5, 0.3), lens=35.0)
    return scene


# --- rendering -------------------------------------------------------------------------------------------------
def configure(scene, engine, samples, seed=0, bounces=4):
    scene.render.engine = engine
    if engine == 'CYCLES':
        c = scene.cycles
        c.samples = samples
        c.seed = seed
        c.max_bounces = c.diffuse_bounces = bounces
        c.glossy_bounces = c.transmission_bounces = c.transparent_max_bounces = bounces
    else:
        s = scene.clrt
        s.samples = samples
        s.seed = seed
        s.max_bounces = s.diffuse_bounces = s.glossy_bounces = s.transmission_bounces = bounces
        s.sample_clamp_direct = s.sample_clamp_indirect = 0.0
        s.use_denoising = False  # comparisons are of the raw renders (the default; Cycles' side is set above)
    fixed_samples(scene)  # test_adaptive.py turns Noise Threshold on after configure()


def render(scene, engine, samples, seed=0, bounces=4, path=None):
    """{pass name: (H, W, C) float32, row 0 at the top} of one still render."""
    configure(scene, engine, samples, seed, bounces)
    return render_configured(scene, path)


def render_configured(scene, path=None):
    """render() without configure(): for tests that change settings after configure()."""
    if path is None:
        tmp = tempfile.mkdtemp(prefix="clrt_test_")
        path = os.path.join(tmp, f"{scene.render.engine.lower()}.exr")
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return read_exr(path)


def read_exr(path, keep_layer=False):
    """Passes of a Blender multilayer EXR, keyed by pass name ("Depth"), or with keep_layer by "Layer.Pass"
    ("ViewLayer.Combined", "Composite.Combined") for files that hold more than one layer."""
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise OSError(f"cannot read {path}: {oiio.geterror()}")
    passes = {}
    try:
        index = 0
        while inp.seek_subimage(index, 0):
            spec = inp.spec()
            pixels = inp.read_image(index, 0, 0, spec.nchannels, oiio.FLOAT)
            by_pass = {}
            for c, full in enumerate(spec.channelnames):
                parts = full.split(".")  # "ViewLayer.Depth.Z"; a single-layer EXR has bare "R", "G", ...
                if keep_layer:
                    key = full.rsplit(".", 1)[0]
                else:
                    key = ".".join(parts[1:-1]) if len(parts) > 2 else "Combined"
                by_pass.setdefault(key, []).append(c)
            for name, chans in by_pass.items():
                passes[name] = np.asarray(pixels[..., chans], np.float32)
            index += 1
    finally:
        inp.close()
    return passes


# --- textured scenes (tests/blender/test_textures.py) ------------------------------------------------------------
def checker_pixels(size, checks, colour_a, colour_b):
    """(size, size, 4) float32 RGBA of a checker with `checks` squares per side, row 0 at the bottom (Blender's
    order); the bottom-left square has colour_a. Colours are RGB or RGBA values as they are to be stored."""
    a = np.broadcast_to(np.asarray(colour_a, np.float32), (4,)) if len(colour_a) == 4 else \
        np.asarray([*colour_a, 1.0], np.float32)
    b = np.broadcast_to(np.asarray(colour_b, np.float32), (4,)) if len(colour_b) == 4 else \
        np.asarray([*colour_b, 1.0], np.float32)
    cell = (np.arange(size) * checks) // size
    odd = (cell[:, None] + cell[None, :]) % 2 == 1
    return np.where(odd[..., None], b, a).astype(np.float32)


def image_from_pixels(name, pixels, colorspace="sRGB", path=None):
    """A Blender image of (H, W, 4) pixels (row 0 at the bottom). With `path`, an 8-bit PNG is written there
    (OpenImageIO) and loaded from the file, as a user's texture would be; without, the pixels are set on a new
    image that is then packed into the .blend (Cycles reads the packed data, CLRT Blender's pixels)."""
    h, w = pixels.shape[:2]
    if path is not None:
        import OpenImageIO as oiio
        out = oiio.ImageOutput.create(path)
        spec = oiio.ImageSpec(w, h, 4, oiio.UINT8)
        spec.attribute("oiio:UnassociatedAlpha", 1)  # store the values as given (PNG alpha is straight)
        out.open(path, spec)
        out.write_image(np.ascontiguousarray(np.clip(np.round(pixels[::-1] * 255), 0, 255).astype(np.uint8)))
        out.close()
        image = bpy.data.images.load(path)
        image.name = name
    else:
        image = bpy.data.images.new(name, w, h, alpha=True)
        image.pixels.foreach_set(np.ascontiguousarray(pixels, np.float32).ravel())
        image.update()
        image.pack()
    image.colorspace_settings.name = colorspace
    return image


def textured_material(name, image, into="Base Color", interpolation="Linear", extension="REPEAT",
                      base=(0.8, 0.8, 0.8), metallic=0.0, roughness=0.5, level=0.0, normal_strength=None):
    """A Principled BSDF (GGX, Specular IOR Level `level`: 0 makes it Lambertian in both engines) with an Image
    Texture node's Color in input `into`, or, with normal_strength, into a tangent-space Normal Map node feeding
    the Normal input."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    node = nodes.get("Principled BSDF") or nodes.new("ShaderNodeBsdfPrincipled")
    out = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    links.new(node.outputs[0], out.inputs["Surface"])
    node.distribution = "GGX"
    node.inputs["Base Color"].default_value = (*base, 1)
    node.inputs["Metallic"].default_value = metallic
    node.inputs["Roughness"].default_value = roughness
    node.inputs["Specular IOR Level"].default_value = level
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = interpolation
    tex.extension = extension
    if normal_strength is not None:
        nmap = nodes.new("ShaderNodeNormalMap")
        nmap.space = "TANGENT"
        nmap.inputs["Strength"].default_value = normal_strength
        links.new(tex.outputs["Color"], nmap.inputs["Color"])
        links.new(nmap.outputs["Normal"], node.inputs["Normal"])
    else:
        links.new(tex.outputs["Color"], node.inputs[into])
    return mat


def textured_plane(scene, material, uv_range=(0.0, 1.0), sun_rotation=(35.0, 0.0, 20.0), sun_strength=3.0):
    """Into `scene` (from empty_scene, made before the material: it resets Blender's data): a 2 x 2 plane at
    z = 0 whose UVs run over uv_range in both u (along +x) and v (along +y), seen straight down by an
    orthographic camera that it fills, under a sun (`sun_rotation` Euler degrees, angle 0.5 deg)."""
    v, f = quad(2.0)
    obj = mesh_object("Plane", v, f, material)
    layer = obj.data.uv_layers.new(name="UVMap")
    lo, hi = uv_range
    for loop in obj.data.loops:
        x, y, _ = obj.data.vertices[loop.vertex_index].co
        layer.data[loop.index].uv = (lo + (hi - lo) * (x + 1) / 2, lo + (hi - lo) * (y + 1) / 2)
    add_light('SUN', (0, 0, 5), rotation=tuple(math.radians(a) for a in sun_rotation), energy=sun_strength,
              angle=math.radians(0.5))
    add_camera((0, 0, 5), (0, 0, 0), kind='ORTHO', ortho_scale=2.0)
    # Nearly no pixel filter in either engine, so that texel edges are compared, not the filters: CLRT's
    # Blackman-Harris of width w spans [-w/2, w/2], Cycles' spans [-w, w] (its table doubles the width); at the
    # default 1.5 that alone made 8x8 blocks across checker edges differ by up to 5%.
    scene.cycles.filter_width = 0.01
    scene.clrt.filter_width = 0.01
    return scene


# --- environment worlds ------------------------------------------------------------------------------------------
def environment_image(path, pixels, name="Environment"):
    """Write (H, W, 3) float linear RGB (row 0 at the bottom, as Blender stores images) to an EXR at path with
    OpenImageIO and load it as a Blender image."""
    import OpenImageIO as oiio
    px = np.ascontiguousarray(np.asarray(pixels, np.float32)[::-1, :, :3])  # files store the top row first
    h, w = px.shape[:2]
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(w, h, 3, oiio.FLOAT))
    out.write_image(px)
    out.close()
    image = bpy.data.images.load(str(path))
    image.name = name
    return image


def environment_world(scene, image, strength=1.0, rotation=None, projection='EQUIRECTANGULAR'):
    """The scene's world becomes Background(Color <- Environment Texture(image), Strength); with a rotation (XYZ
    Euler radians), Texture Coordinate (Generated) -> Mapping (Point, that rotation) -> the texture's Vector."""
    nodes, links = scene.world.node_tree.nodes, scene.world.node_tree.links
    background = nodes["Background"]
    background.inputs["Strength"].default_value = strength
    background.inputs["Color"].default_value = (0.0, 1.0, 0.0, 1.0)  # must not show: the texture replaces it
    tex = nodes.new("ShaderNodeTexEnvironment")
    tex.image = image
    tex.projection = projection
    links.new(tex.outputs["Color"], background.inputs["Color"])
    if rotation is not None:
        coords = nodes.new("ShaderNodeTexCoord")
        mapping = nodes.new("ShaderNodeMapping")
        mapping.vector_type = 'POINT'
        mapping.inputs["Rotation"].default_value = rotation
        links.new(coords.outputs["Generated"], mapping.inputs["Vector"])
        links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    return tex
