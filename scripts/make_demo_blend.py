"""Build CLRT's demo scenes and save them as a .blend. Runs inside Blender (or bpy as a module):

    blender -b --factory-startup --python scripts/make_demo_blend.py -- OUT.blend [--size W H] [--samples N]
    blender -b --factory-startup --python scripts/make_demo_blend.py -- OUT.blend --room [--animated] [--size W H]
    python scripts/make_demo_blend.py OUT.blend              # with bpy installed (a .blend saved by bpy 5.x
                                                             # does not open in Blender 4.x: use 4.2/4.3 for demo/)

The default is the showcase (demo/demo.blend; `bash scripts/make_demo_blend.sh` rebuilds it with Blender 4.3 and
the add-on installed, so its CLRT settings are saved): a product shot on a wooden kitchen counter in front of
tiles, with a glass tumbler, a glass ball, a chrome ball, a brushed-steel canister, a glazed mug and an orange
plastic cube, lit by a softbox, a rim light and a studio HDRI that this script writes and packs into the .blend;
1280x720, depth of field, adaptive sampling and CLRT's denoiser.

--room builds the small Cornell-like room the command-line tests render (tests/cli): white, red and green
walls, a smooth sphere, a cube, an area light and an emissive panel; --animated moves the cube and the camera
over frames 1-3, for the command-line animation test.

The render engine is set to CLRT (with its settings) when the add-on is registered.
"""

import math
import os
import sys

import bpy


def material(name, color, emission=0.0):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = 1.0
    if "Specular IOR Level" in bsdf.inputs:
        bsdf.inputs["Specular IOR Level"].default_value = 0.0
    if emission:
        bsdf.inputs["Emission Color"].default_value = (1.0, 0.9, 0.7, 1.0)
        bsdf.inputs["Emission Strength"].default_value = emission
    mat.diffuse_color = (*color, 1.0)
    return mat


def build_room(width=320, height=240, animated=False):
    # An empty scene that keeps the loaded add-ons (factory settings would unload the CLRT extension).
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True, use_splash=False)
    scene = bpy.context.scene
    white, red, green = (material("White", (0.73, 0.73, 0.73)), material("Red", (0.63, 0.065, 0.05)),
                         material("Green", (0.14, 0.45, 0.091)))
    v = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0), (-1, -1, 2), (1, -1, 2), (1, 1, 2), (-1, 1, 2)]
    faces = [(0, 1, 2, 3), (4, 7, 6, 5), (3, 2, 6, 7), (0, 3, 7, 4), (1, 5, 6, 2)]  # open towards the camera
    mesh = bpy.data.meshes.new("Room")
    mesh.from_pydata(v, [], faces)
    for m in (white, red, green):
        mesh.materials.append(m)
    mesh.polygons.foreach_set("material_index", [0, 0, 0, 1, 2])
    room = bpy.data.objects.new("Room", mesh)
    scene.collection.objects.link(room)

    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.4, location=(-0.4, 0.3, 0.4), segments=32, ring_count=16)
    sphere = bpy.context.object
    sphere.data.materials.append(white)
    bpy.ops.object.shade_smooth()
    bpy.ops.mesh.primitive_cube_add(size=0.6, location=(0.45, -0.1, 0.3), rotation=(0, 0, math.radians(25)))
    cube = bpy.context.object
    cube.data.materials.append(white)
    bpy.ops.mesh.primitive_plane_add(size=0.3, location=(0.0, 0.99, 1.5), rotation=(math.radians(90), 0, 0))
    panel = bpy.context.object
    panel.data.materials.append(material("Panel", (0.0, 0.0, 0.0), emission=4.0))

    light = bpy.data.lights.new("Area", 'AREA')
    light.energy, light.size = 40.0, 0.5
    lamp = bpy.data.objects.new("Area", light)
    lamp.location = (0, 0, 1.98)
    lamp.visible_camera = False
    scene.collection.objects.link(lamp)

    cam = bpy.data.cameras.new("Camera")
    cam.lens = 30.0
    cam_obj = bpy.data.objects.new("Camera", cam)
    cam_obj.location = (0, -3.4, 1.0)
    cam_obj.rotation_euler = (math.radians(90), 0, 0)
    scene.collection.objects.link(cam_obj)
    scene.camera = cam_obj

    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.05, 0.06, 0.08, 1)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
    scene.world = world

    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    r.image_settings.file_format = 'PNG'
    scene.view_settings.view_transform = 'Standard'
    scene.frame_start, scene.frame_end = 1, 3 if animated else 1
    if animated:
        for frame, (x, cam_x) in enumerate(((0.45, 0.0), (0.0, 0.3), (-0.45, 0.6)), start=1):
            cube.location.x = x
            cube.keyframe_insert("location", frame=frame)
            cam_obj.location.x = cam_x
            cam_obj.keyframe_insert("location", frame=frame)
    if hasattr(scene, "clrt"):
        scene.render.engine = 'CLRT'
        scene.clrt.samples = 32
        scene.clrt.max_bounces = 4
    return scene


# ---------------------------------------------------------------------------------------------------------------
# The showcase (issue #26): a product shot on a kitchen counter. Everything is made here: meshes by revolving
# profiles, procedural wood and tiles, and a studio HDRI written as a Radiance .hdr and packed into the .blend.

SHOWCASE_SIZE = (1280, 720)
SHOWCASE_SAMPLES = 20  # README "The demo": the render time at 1280x720 on a 2-core CPU, measured
LIFT = 0.0003  # objects stand this far above the counter: a face coplanar with the counter top leaves which of
# the two a ray hits to rounding (measured: the glass base 40% brighter in CLRT than in Cycles when touching)


def revolve(name, runs, segments=64):
    """A mesh made by turning profile polylines [(r, z), ...] about Z (a solid's outline counter-clockwise). Each run is its own strip of faces, so a
    sharp corner between runs keeps two normals; a point at r = 0 is one vertex on the axis."""
    verts, faces = [], []
    for run in runs:
        rings = []
        for r, z in run:
            if r == 0.0:
                rings.append([len(verts)])
                verts.append((0.0, 0.0, z))
            else:
                rings.append(list(range(len(verts), len(verts) + segments)))
                verts.extend((r * math.cos(2 * math.pi * k / segments), r * math.sin(2 * math.pi * k / segments), z)
                             for k in range(segments))
        for a, b in zip(rings, rings[1:]):
            for k in range(segments):
                k1 = (k + 1) % segments
                if len(a) == 1:  # wound so that the normal points to the right of the profile's direction:
                    faces.append((a[0], b[k1], b[k]))  # outwards for a profile running counter-clockwise in (r, z)
                elif len(b) == 1:
                    faces.append((a[k], a[k1], b[0]))
                else:
                    faces.append((a[k], a[k1], b[k1], b[k]))
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
    return mesh


def place(scene, name, mesh, mat, location=(0, 0, 0), rotation=(0, 0, 0)):
    obj = bpy.data.objects.new(name, mesh)
    obj.location, obj.rotation_euler = location, rotation
    mesh.materials.clear()  # a copied mesh comes with its original's slots
    mesh.materials.append(mat)
    scene.collection.objects.link(obj)
    return obj


def principled(name, color, roughness=0.5, metallic=0.0, **inputs):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Metallic"].default_value = metallic
    for key, value in inputs.items():
        bsdf.inputs[key.replace("_", " ")].default_value = value
    mat.diffuse_color = (*color, 1.0)
    return mat


def wood_material():
    """Oak-like planks: stretched noise for the grain, wave rings for the figure, a Brick texture of long
    bricks for the planks' joints, into Base Color and Roughness (no Bump: it triples the
    program's work per shading point, about 20% of a sample here, for grain the depth of field blurs)."""
    mat = principled("Wood", (0.4, 0.22, 0.1), roughness=0.35)
    nt = mat.node_tree
    nodes, links = nt.nodes, nt.links
    bsdf = nodes.get("Principled BSDF")
    coord = nodes.new("ShaderNodeTexCoord")
    grain_map = nodes.new("ShaderNodeMapping")
    grain_map.inputs["Scale"].default_value = (3.0, 60.0, 3.0)
    links.new(coord.outputs["Object"], grain_map.inputs["Vector"])
    grain = nodes.new("ShaderNodeTexNoise")
    grain.inputs["Scale"].default_value = 2.0
    grain.inputs["Detail"].default_value = 3.0
    grain.inputs["Roughness"].default_value = 0.6
    grain.inputs["Distortion"].default_value = 0.4
    links.new(grain_map.outputs["Vector"], grain.inputs["Vector"])
    rings = nodes.new("ShaderNodeTexWave")
    rings.wave_type = 'BANDS'
    rings.bands_direction = 'Y'
    rings.inputs["Scale"].default_value = 3.0
    rings.inputs["Distortion"].default_value = 2.5
    rings.inputs["Detail"].default_value = 1.0
    rings.inputs["Detail Scale"].default_value = 1.5
    links.new(coord.outputs["Object"], rings.inputs["Vector"])
    figure = nodes.new("ShaderNodeMix")
    figure.data_type = 'FLOAT'
    figure.inputs["Factor"].default_value = 0.45
    links.new(grain.outputs["Fac"], figure.inputs["A"])
    links.new(rings.outputs["Fac"], figure.inputs["B"])
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].position, ramp.color_ramp.elements[0].color = 0.3, (0.075, 0.03, 0.01, 1)
    ramp.color_ramp.elements[1].position, ramp.color_ramp.elements[1].color = 0.75, (0.36, 0.18, 0.075, 1)
    links.new(figure.outputs["Result"], ramp.inputs["Fac"])
    planks = nodes.new("ShaderNodeTexBrick")
    planks.inputs["Scale"].default_value = 1.0
    planks.inputs["Brick Width"].default_value = 1.6
    planks.inputs["Row Height"].default_value = 0.16
    planks.inputs["Mortar Size"].default_value = 0.002
    planks.inputs["Mortar Smooth"].default_value = 0.3
    planks.offset = 0.37
    planks.inputs["Color1"].default_value = (1, 1, 1, 1)
    planks.inputs["Color2"].default_value = (0.8, 0.8, 0.8, 1)
    planks.inputs["Mortar"].default_value = (0.15, 0.15, 0.15, 1)
    links.new(coord.outputs["Object"], planks.inputs["Vector"])
    tint = nodes.new("ShaderNodeMix")
    tint.data_type = 'RGBA'
    tint.blend_type = 'MULTIPLY'
    tint.inputs["Factor"].default_value = 1.0
    links.new(ramp.outputs["Color"], tint.inputs["A"])
    links.new(planks.outputs["Color"], tint.inputs["B"])
    links.new(tint.outputs["Result"], bsdf.inputs["Base Color"])
    rough = nodes.new("ShaderNodeMapRange")
    rough.inputs["To Min"].default_value, rough.inputs["To Max"].default_value = 0.45, 0.25
    links.new(figure.outputs["Result"], rough.inputs["Value"])
    links.new(rough.outputs["Result"], bsdf.inputs["Roughness"])
    return mat


def tile_material():
    """Glazed slate-blue subway tiles with light, rough grout (Brick texture)."""
    mat = principled("Tiles", (0.12, 0.2, 0.24), roughness=0.12)
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes.get("Principled BSDF")
    coord = nodes.new("ShaderNodeTexCoord")
    mapping = nodes.new("ShaderNodeMapping")  # the wall stands in the XZ plane: bricks run along X, rows up Z
    mapping.inputs["Rotation"].default_value = (math.radians(90), 0, 0)
    links.new(coord.outputs["Object"], mapping.inputs["Vector"])
    tiles = nodes.new("ShaderNodeTexBrick")
    tiles.offset = 0.5
    tiles.inputs["Scale"].default_value = 1.0
    tiles.inputs["Brick Width"].default_value = 0.15
    tiles.inputs["Row Height"].default_value = 0.075
    tiles.inputs["Mortar Size"].default_value = 0.003
    tiles.inputs["Mortar Smooth"].default_value = 0.5
    tiles.inputs["Color1"].default_value = (0.11, 0.19, 0.23, 1)
    tiles.inputs["Color2"].default_value = (0.09, 0.16, 0.2, 1)
    tiles.inputs["Mortar"].default_value = (0.5, 0.48, 0.44, 1)
    tiles.inputs["Bias"].default_value = 0.0
    links.new(mapping.outputs["Vector"], tiles.inputs["Vector"])
    links.new(tiles.outputs["Color"], bsdf.inputs["Base Color"])
    rough = nodes.new("ShaderNodeMapRange")
    rough.inputs["To Min"].default_value, rough.inputs["To Max"].default_value = 0.1, 0.8
    links.new(tiles.outputs["Fac"], rough.inputs["Value"])
    links.new(rough.outputs["Result"], bsdf.inputs["Roughness"])
    return mat


def studio_hdri(width=512, height=256):
    """Linear RGB (height, width, 3), row 0 at the zenith: a warm room below the horizon, a soft grey-blue sky
    above it, two bright window strips to the camera's left and a little behind it, and a dimmer, cooler one
    behind the objects on the right. Directions as
    Blender's equirectangular mapping: u = atan2(y, -x) / 2pi + 0.5, v = elevation / pi + 0.5."""
    import numpy as np
    v = (np.arange(height)[::-1] + 0.5) / height
    u = (np.arange(width) + 0.5) / width
    elev = (v[:, None] - 0.5) * np.pi * np.ones((1, width))
    az = (u[None, :] - 0.5) * 2 * np.pi * np.ones((height, 1))  # azimuth: 0 at -X, pi/2 at +Y
    up = np.clip(np.sin(elev), 0, 1)[..., None]
    sky = np.array([0.3, 0.34, 0.42]) * (0.35 + 0.65 * up)
    ground = np.array([0.22, 0.16, 0.11]) * np.clip(1 + np.sin(elev), 0, 1)[..., None] ** 2
    img = np.where(elev[..., None] > 0, sky, ground)

    def soft_box(az0, az1, el0, el1, radiance, edge=0.03):
        def ramp(x, lo, hi):
            return np.clip((x - lo) / edge, 0, 1) * np.clip((hi - x) / edge, 0, 1)
        d_az = np.angle(np.exp(1j * (az - (az0 + az1) / 2)))  # wrapped azimuth from the box's centre
        half = (az1 - az0) / 2
        return ramp(d_az, -half, half)[..., None] * ramp(elev, el0, el1)[..., None] * np.asarray(radiance)

    # the camera looks along +Y; its left (-X) is azimuth 0, behind it (-Y) is -pi/2
    img = img + soft_box(-0.75, -0.45, 0.15, 0.95, (3.0, 2.8, 2.5))
    img = img + soft_box(-0.35, -0.05, 0.15, 0.95, (3.0, 2.8, 2.5))
    img = img + soft_box(2.3, 2.7, 0.3, 0.8, (3.0, 3.2, 3.6))
    return img.astype(np.float32)


def write_hdr(path, rgb):
    """A flat (not run-length encoded) Radiance RGBE file, which Blender and every HDR reader accept."""
    import numpy as np
    peak = rgb.max(axis=-1)
    exp = np.where(peak > 1e-32, np.floor(np.log2(np.maximum(peak, 1e-32))) + 1, -128)
    scale = np.where(peak > 1e-32, 256.0 / np.exp2(exp), 0.0)
    rgbe = np.concatenate([np.clip(rgb * scale[..., None], 0, 255), (exp + 128)[..., None]], axis=-1)
    h, w = rgb.shape[:2]
    with open(path, "wb") as f:
        f.write(f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n".encode())
        f.write(rgbe.astype(np.uint8).tobytes())


def studio_world(scene):
    import tempfile
    path = os.path.join(tempfile.mkdtemp(), "clrt_studio.hdr")
    write_hdr(path, studio_hdri())
    image = bpy.data.images.load(path)
    image.name = "Studio HDRI"
    image.pack()  # the .blend carries it: nothing to download or ship beside it
    os.remove(path)
    world = bpy.data.worlds.new("Studio")
    world.use_nodes = True
    nt = world.node_tree
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = image
    nt.links.new(env.outputs["Color"], nt.nodes["Background"].inputs["Color"])
    nt.nodes["Background"].inputs["Strength"].default_value = 1.0
    scene.world = world


def build_showcase(width=SHOWCASE_SIZE[0], height=SHOWCASE_SIZE[1], samples=SHOWCASE_SAMPLES):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True, use_splash=False)
    scene = bpy.context.scene

    counter = bpy.data.meshes.new("Counter")  # a 3 cm thick slab, its front edge in view
    counter.from_pydata([(x, y, z) for x in (-0.8, 0.8) for y in (-0.45, 0.4) for z in (-0.03, 0.0)], [],
                        [(0, 2, 6, 4), (1, 5, 7, 3), (0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6)])
    place(scene, "Counter", counter, wood_material())
    wall = bpy.data.meshes.new("Backsplash")
    wall.from_pydata([(-1.2, 0.4, 0.0), (1.2, 0.4, 0.0), (1.2, 0.4, 1.0), (-1.2, 0.4, 1.0)], [], [(0, 1, 2, 3)])
    place(scene, "Backsplash", wall, tile_material())

    glass = principled("Glass", (1.0, 1.0, 1.0), roughness=0.0, IOR=1.5, Transmission_Weight=1.0)
    tumbler = revolve("Tumbler", [[(0.0, 0.0), (0.036, 0.0)], [(0.036, 0.0), (0.038, 0.002)],
                                  [(0.038, 0.002), (0.041, 0.105)],
                                  [(0.041, 0.105), (0.039, 0.106), (0.037, 0.105)],
                                  [(0.037, 0.105), (0.034, 0.014)],
                                  [(0.034, 0.014), (0.0, 0.012)]])
    place(scene, "Tumbler", tumbler, glass, location=(-0.085, 0.05, LIFT))
    marble = revolve("Marble", [[(0.0, -1.0)] + [(math.sin(math.pi * k / 24), -math.cos(math.pi * k / 24))
                                                 for k in range(1, 24)] + [(0.0, 1.0)]], segments=48)
    ball = place(scene, "Glass Ball", marble, glass, location=(-0.02, -0.1, 0.022 + LIFT))
    ball.scale = (0.022,) * 3

    chrome = principled("Chrome", (0.95, 0.93, 0.88), roughness=0.04, metallic=1.0)
    sphere = place(scene, "Chrome Ball", marble.copy(), chrome, location=(0.02, -0.02, 0.034 + LIFT))
    sphere.scale = (0.034,) * 3

    brushed = principled("Brushed Steel", (0.75, 0.75, 0.76), roughness=0.3, metallic=1.0, Anisotropic=0.85)
    canister = revolve("Canister", [[(0.0, 0.0), (0.032, 0.0)], [(0.032, 0.0), (0.032, 0.15)],
                                    [(0.032, 0.15), (0.03, 0.152)], [(0.03, 0.152), (0.0, 0.152)]])
    place(scene, "Canister", canister, brushed, location=(0.0, 0.17, LIFT))

    glaze = principled("Glazed Ceramic", (0.02, 0.19, 0.24), roughness=0.5, Coat_Weight=1.0, Coat_Roughness=0.03)
    mug = revolve("Mug", [[(0.0, 0.0), (0.036, 0.0)], [(0.036, 0.0), (0.04, 0.006)], [(0.04, 0.006), (0.042, 0.09)],
                          [(0.042, 0.09), (0.039, 0.092), (0.037, 0.09)], [(0.037, 0.09), (0.035, 0.012)],
                          [(0.035, 0.012), (0.0, 0.01)]])
    place(scene, "Mug", mug, glaze, location=(0.105, 0.09, LIFT), rotation=(0, 0, math.radians(200)))
    bpy.ops.mesh.primitive_torus_add(major_radius=0.022, minor_radius=0.0055, major_segments=32, minor_segments=12,
                                     location=(0.105 + 0.048 * math.cos(math.radians(200)),
                                               0.09 + 0.048 * math.sin(math.radians(200)), 0.048 + LIFT),
                                     rotation=(math.radians(90), 0, math.radians(200 + 90)))
    handle = bpy.context.object
    handle.name = "Mug Handle"
    handle.data.materials.append(glaze)
    handle.data.polygons.foreach_set("use_smooth", [True] * len(handle.data.polygons))

    plastic = principled("Orange Plastic", (0.8, 0.18, 0.03), roughness=0.28)
    bpy.ops.mesh.primitive_cube_add(size=0.045, location=(0.095, -0.075, 0.0225 + LIFT),
                                    rotation=(0, 0, math.radians(30)))
    cube = bpy.context.object
    cube.name = "Plastic Cube"
    cube.data.materials.append(plastic)
    bevel = cube.modifiers.new("Bevel", 'BEVEL')
    bevel.width, bevel.segments = 0.005, 4
    cube.data.polygons.foreach_set("use_smooth", [True] * len(cube.data.polygons))

    key = bpy.data.lights.new("Softbox", 'AREA')
    key.shape, key.size, key.size_y, key.energy = 'RECTANGLE', 0.5, 0.3, 12.0
    key.color = (1.0, 0.96, 0.9)
    key_obj = bpy.data.objects.new("Softbox", key)
    key_obj.location = (0.45, -0.35, 0.5)
    scene.collection.objects.link(key_obj)
    aim(key_obj, (0.0, 0.05, 0.04))
    rim = bpy.data.lights.new("Rim", 'AREA')
    rim.size, rim.energy, rim.color = 0.2, 6.0, (0.85, 0.9, 1.0)
    rim_obj = bpy.data.objects.new("Rim", rim)
    rim_obj.location = (-0.3, 0.32, 0.35)
    scene.collection.objects.link(rim_obj)
    aim(rim_obj, (0.0, 0.05, 0.04))
    for lamp in (key_obj, rim_obj):
        lamp.visible_camera = False

    cam = bpy.data.cameras.new("Camera")
    cam.lens, cam.sensor_width = 55.0, 36.0
    cam.dof.use_dof, cam.dof.aperture_fstop = True, 2.8
    cam_obj = bpy.data.objects.new("Camera", cam)
    cam_obj.location = (-0.05, -0.62, 0.2)
    scene.collection.objects.link(cam_obj)
    aim(cam_obj, (0.01, 0.04, 0.05))
    cam.dof.focus_distance = (cam_obj.location - sphere.location).length
    scene.camera = cam_obj
    studio_world(scene)

    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    r.image_settings.file_format = 'PNG'
    scene.view_settings.view_transform = 'AgX'
    scene.view_settings.look = 'AgX - Medium High Contrast'
    scene.frame_start = scene.frame_end = 1
    if hasattr(scene, "clrt"):
        scene.render.engine = 'CLRT'
        c = scene.clrt
        # adaptive sampling checks after 16 samples (Cycles' step): pixels then below the threshold stop there
        c.samples, c.use_adaptive_sampling, c.adaptive_threshold, c.adaptive_min_samples = samples, True, 0.05, 4
        c.max_bounces, c.diffuse_bounces, c.glossy_bounces, c.transmission_bounces = 6, 2, 3, 6
        c.use_denoising, c.denoising_input_passes, c.denoising_prefilter = True, 'RGB_ALBEDO_NORMAL', 'FAST'
    return scene


def aim(obj, target):
    from mathutils import Vector
    obj.rotation_euler = (Vector(target) - obj.location).to_track_quat('-Z', 'Y').to_euler()


def main(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    room, animated = "--room" in args, "--animated" in args
    size = (320, 240) if room else SHOWCASE_SIZE
    if "--size" in args:
        i = args.index("--size")
        size = (int(args[i + 1]), int(args[i + 2]))
        del args[i:i + 3]
    samples = SHOWCASE_SAMPLES
    if "--samples" in args:
        i = args.index("--samples")
        samples = int(args[i + 1])
        del args[i:i + 2]
    paths = [a for a in args if not a.startswith("--")]
    if not paths or (animated and not room):
        raise SystemExit("usage: make_demo_blend.py -- OUT.blend [--size W H] [--samples N]\n"
                         "       make_demo_blend.py -- OUT.blend --room [--animated] [--size W H]")
    if room:
        build_room(*size, animated=animated)
    else:
        build_showcase(*size, samples=samples)
    if os.path.exists(paths[0]):
        os.remove(paths[0])  # so Blender leaves no OUT.blend1 backup beside it
    bpy.ops.wm.save_as_mainfile(filepath=paths[0], compress=True)
    print(f"saved {paths[0]}")


if __name__ == "__main__":
    main(sys.argv)
