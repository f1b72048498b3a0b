# SPDX-License-Identifier: Apache-2.0
"""A small Cycles scene for specden's Blender tests and fixtures: a room with
coloured walls, a glass sphere and a diffuse cube under one area light. Built in
code (no .blend file), so every test makes the same scene on a factory startup."""
import bpy


def _material(name, color, glass=False):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nodes = m.node_tree.nodes
    bsdf = nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    if glass:
        bsdf.inputs["Transmission"].default_value = 1.0
        bsdf.inputs["Roughness"].default_value = 0.0
        bsdf.inputs["IOR"].default_value = 1.5
    return m


def _plane(name, location, rotation, size, material):
    bpy.ops.mesh.primitive_plane_add(size=size, location=location, rotation=rotation)
    o = bpy.context.active_object
    o.name = name
    o.data.materials.append(material)
    return o


def build(width=96, height=64, spp=8, seed=0):
    """Replaces the current scene's content; returns the scene."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = spp
    scene.cycles.use_denoising = False  # Debian's Blender has no denoiser: that is the point
    scene.cycles.seed = seed
    scene.render.resolution_x = width
    scene.render.resolution_y = height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.use_compositing = False
    scene.render.use_sequencer = False

    white = _material("white", (0.8, 0.8, 0.8))
    red = _material("red", (0.8, 0.1, 0.08))
    green = _material("green", (0.1, 0.7, 0.15))
    blue = _material("blue", (0.15, 0.2, 0.8))
    glass = _material("glass", (1.0, 1.0, 1.0), glass=True)
    _plane("floor", (0, 0, 0), (0, 0, 0), 4, white)
    _plane("ceiling", (0, 0, 2), (3.14159, 0, 0), 4, white)
    _plane("back", (0, 2, 1), (1.5708, 0, 0), 4, blue)
    _plane("left", (-2, 0, 1), (0, 1.5708, 0), 4, red)
    _plane("right", (2, 0, 1), (0, -1.5708, 0), 4, green)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.45, location=(-0.45, 0.3, 0.45), segments=48, ring_count=24)
    sphere = bpy.context.active_object
    sphere.data.materials.append(glass)
    bpy.ops.object.shade_smooth()
    bpy.ops.mesh.primitive_cube_add(size=0.6, location=(0.6, 0.6, 0.3), rotation=(0, 0, 0.5))
    bpy.context.active_object.data.materials.append(white)

    bpy.ops.object.light_add(type="AREA", location=(0, 0.3, 1.95))
    light = bpy.context.active_object
    light.data.energy = 120
    light.data.size = 0.6
    bpy.ops.object.camera_add(location=(0, -3.6, 1.0), rotation=(1.5708, 0, 0))
    scene.camera = bpy.context.active_object
    scene.camera.data.lens = 30
    return scene


def enable_denoising_passes(view_layer):
    """Cycles' Denoising Albedo, Normal and Depth passes (the "Denoising Data" toggle)."""
    view_layer.cycles.denoising_store_passes = True


def render_multilayer(scene, path):
    """Renders the scene into one multilayer EXR (half float, ZIP), Blender's default."""
    s = scene.render.image_settings
    s.file_format = "OPEN_EXR_MULTILAYER"
    s.color_depth = "16"
    s.exr_codec = "ZIP"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
