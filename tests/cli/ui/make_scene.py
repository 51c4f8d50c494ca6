"""Builds the viewport UI test's scene (run by `blender -b --factory-startup --python make_scene.py -- out.blend`).

Blender's default cube, light and camera over a white floor, the cube red, a dim grey world: every part of the
camera frame shows something, the cube's colour and position and the camera's view are easy to tell apart. Both
engines get the same small sample counts (viewport and final alike) and light paths, denoising off."""

import sys

import bpy

out = sys.argv[sys.argv.index("--") + 1]
scene = bpy.context.scene
render = scene.render
render.resolution_x, render.resolution_y, render.resolution_percentage = 320, 240, 100
render.dither_intensity = 0.0  # no dither noise in the screenshots or the renders
render.image_settings.file_format = "PNG"

cube = bpy.data.objects["Cube"]
red = bpy.data.materials.new("Red")
red.use_nodes = True
red.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.8, 0.05, 0.03, 1.0)
cube.data.materials.clear()
cube.data.materials.append(red)
bpy.ops.mesh.primitive_plane_add(size=20.0, location=(0.0, 0.0, -1.0))
floor = bpy.context.active_object
floor.name = "Floor"
white = bpy.data.materials.new("White")
white.use_nodes = True
white.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.7, 0.7, 0.7, 1.0)
floor.data.materials.append(white)
light = bpy.data.objects["Light"]
light.data.energy = 1500.0
scene.world.use_nodes = True
scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.05, 0.05, 0.05, 1.0)

samples = int(sys.argv[sys.argv.index("--") + 2]) if len(sys.argv) > sys.argv.index("--") + 2 else 8
c = scene.cycles
c.samples = c.preview_samples = samples
c.use_denoising = c.use_preview_denoising = False  # Debian's Blender has no OpenImageDenoise
c.use_adaptive_sampling = c.use_preview_adaptive_sampling = False
c.device = "CPU"
c.max_bounces, c.diffuse_bounces, c.glossy_bounces = 2, 2, 2
c.sample_clamp_indirect = 0.0
c.seed = 0
s = scene.clrt
s.samples = s.viewport_samples = samples
s.max_bounces, s.diffuse_bounces, s.glossy_bounces = 2, 2, 2
s.sample_clamp_indirect = 0.0
bpy.ops.wm.save_as_mainfile(filepath=out)
