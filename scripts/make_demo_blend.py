"""Build CLRT's demo scene and save it as a .blend. Runs inside Blender (or bpy as a module):

    blender -b --factory-startup --python scripts/make_demo_blend.py -- demo/demo.blend [--animated] [--size W H]
    python scripts/make_demo_blend.py demo/demo.blend        # with bpy installed (a .blend saved by bpy 5.x
                                                             # does not open in Blender 4.x: use 4.2/4.3 for demo/)

A closed room (white, red and green walls) with a smooth sphere, a cube, an area light and an emissive panel;
the render engine is set to CLRT when the add-on is registered. --animated moves the cube and the camera over
frames 1-3, for the command-line animation test.
"""

import math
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


def build(width=320, height=240, animated=False):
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


def main(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    animated = "--animated" in args
    size = (320, 240)
    if "--size" in args:
        i = args.index("--size")
        size = (int(args[i + 1]), int(args[i + 2]))
        del args[i:i + 3]
    paths = [a for a in args if not a.startswith("--")]
    if not paths:
        raise SystemExit("usage: make_demo_blend.py -- OUT.blend [--animated] [--size W H]")
    build(*size, animated=animated)
    bpy.ops.wm.save_as_mainfile(filepath=paths[0], compress=True)
    print(f"saved {paths[0]}")


if __name__ == "__main__":
    main(sys.argv)
