# Renders the Cornell box references with Blender 3.4.1 Cycles (CPU), linear and unbiased
# (settings from TOOLCHAIN.md). Run from the project root (Blender never runs in CI):
#   blender -b --factory-startup -P bench/cycles/render_cornell.py -- OUT.exr WIDTH HEIGHT SPP [glossy]
# Scene: scenes/cornell_box/cornell_box.obj in its own coordinates (mm, y up), the standard
# camera (278, 273, -800) looking +z, vertical FOV 39.3077 deg. The light emits from its front
# face only (as in the project); every other surface is Lambertian with the MTL's Kd.
#
# `glossy`: scenes/cornell_glossy (metal floor, alpha 0.25; mirror tall block), box pixel
# filter, at most 4 glossy bounces (the tracer's default trace.max_depth). The metals use the
# project's light-path split (docs/tracer.md): rays arriving from a diffuse surface see them as
# Lambertian with albedo = base colour (as the lightmap bake does); camera and glossy rays see
# GGX (Glossy BSDF, roughness = Pr, so alpha = Pr^2) with colour = base colour 0.98.
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from unbiased import render_unbiased  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
out, width, height, spp = argv[0], int(argv[1]), int(argv[2]), int(argv[3])
glossy = len(argv) > 4 and argv[4] == "glossy"
obj_path = "scenes/cornell_glossy/cornell_glossy.obj" if glossy else "scenes/cornell_box/cornell_box.obj"

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.obj(filepath=obj_path, axis_forward="Y", axis_up="Z",
                         use_split_objects=True, use_split_groups=False)

kd = {"white": (0.725, 0.71, 0.68), "red": (0.63, 0.065, 0.05), "green": (0.14, 0.45, 0.091)}
for obj in bpy.context.scene.objects:
    if obj.type != "MESH":
        continue
    for slot in obj.material_slots:
        name = slot.material.name.split(".")[0]
        mat = bpy.data.materials.new(name + "_ref")
        mat.use_nodes = True
        nodes, links = mat.node_tree.nodes, mat.node_tree.links
        nodes.clear()
        output = nodes.new("ShaderNodeOutputMaterial")
        if name == "light":
            emission = nodes.new("ShaderNodeEmission")
            emission.inputs["Color"].default_value = (17.0, 12.0, 4.0, 1.0)
            emission.inputs["Strength"].default_value = 1.0
            geometry = nodes.new("ShaderNodeNewGeometry")
            black = nodes.new("ShaderNodeBsdfDiffuse")
            black.inputs["Color"].default_value = (0, 0, 0, 1)
            mix = nodes.new("ShaderNodeMixShader")  # back face: black, no emission
            links.new(geometry.outputs["Backfacing"], mix.inputs["Fac"])
            links.new(emission.outputs["Emission"], mix.inputs[1])
            links.new(black.outputs["BSDF"], mix.inputs[2])
            links.new(mix.outputs["Shader"], output.inputs["Surface"])
            mat.cycles.sample_as_light = False  # 3.4.1 NEE reads ~1% low at grazing angles
        elif name in ("metal", "mirror"):
            gloss = nodes.new("ShaderNodeBsdfGlossy")
            gloss.distribution = "GGX" if name == "metal" else "SHARP"
            gloss.inputs["Color"].default_value = (0.98, 0.98, 0.98, 1.0)
            gloss.inputs["Roughness"].default_value = 0.5 if name == "metal" else 0.0
            lambert = nodes.new("ShaderNodeBsdfDiffuse")
            lambert.inputs["Color"].default_value = (0.98, 0.98, 0.98, 1.0)
            lambert.inputs["Roughness"].default_value = 0.0
            path = nodes.new("ShaderNodeLightPath")
            mix = nodes.new("ShaderNodeMixShader")  # Fac 1 (diffuse ray) -> Lambertian
            links.new(path.outputs["Is Diffuse Ray"], mix.inputs["Fac"])
            links.new(gloss.outputs["BSDF"], mix.inputs[1])
            links.new(lambert.outputs["BSDF"], mix.inputs[2])
            links.new(mix.outputs["Shader"], output.inputs["Surface"])
        else:
            diffuse = nodes.new("ShaderNodeBsdfDiffuse")
            diffuse.inputs["Color"].default_value = (*kd[name], 1.0)
            diffuse.inputs["Roughness"].default_value = 0.0
            links.new(diffuse.outputs["BSDF"], output.inputs["Surface"])
        slot.material = mat

cam_data = bpy.data.cameras.new("camera")
cam_data.sensor_fit = "VERTICAL"
cam_data.angle_y = math.radians(39.3077)
cam_data.clip_start = 1.0
cam_data.clip_end = 10000.0
cam = bpy.data.objects.new("camera", cam_data)
cam.location = (278.0, 273.0, -800.0)
cam.rotation_mode = "XYZ"
cam.rotation_euler = (0.0, math.pi, 0.0)  # local -Z -> +z, local +Y -> +y
bpy.context.scene.collection.objects.link(cam)

scene = bpy.context.scene
scene.camera = cam
if glossy:
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 1.0  # the tracer's box filter
else:
    scene.cycles.filter_width = 0.01  # (the committed cornell_reference.exr was rendered so)
scene.world = bpy.data.worlds.new("black")
scene.world.color = (0, 0, 0)
render_unbiased(scene, out, width, height, spp, glossy_bounces=4 if glossy else 64)
