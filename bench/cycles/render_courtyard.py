# Renders the courtyard reference (scenes/courtyard, written by make_courtyard.py) with Blender
# 3.4.1 Cycles (CPU), linear and unbiased. Run from the project root (never in CI):
#   blender -b --factory-startup -P bench/cycles/render_courtyard.py -- OUT.exr WIDTH HEIGHT SPP
# The glTF is imported with Blender's own importer (geometry, the camera, the lights' places,
# Lighting Mode "Unitless": a point or spot light of intensity I cd gets 4*pi*I W, a sun of E lux
# E W/m^2), then every material and light is set from the file's values so that Cycles computes
# exactly the project's model (docs/materials.md), measured against closed forms with this
# Blender (point, spot and sun over a white floor):
# - materials: Lambertian (Diffuse BSDF) of base colour factor x texture (sRGB decoded before
#   bilinear interpolation, as the project does; repeat), alpha MASK as a hole (Transparent BSDF) where the texture's alpha is
#   under the cutoff; one-sided surfaces are closed boxes and the floor, which no ray sees from
#   below, so Blender's two-sided shading changes nothing; the leaf screen is doubleSided.
# - lights: radius 0 (the importer leaves Blender's 0.25 m), sun angle 0; Cycles 3.4's spot is a
#   point light times cos(angle to the axis) times a smoothstep, so the spot's blend is 0 and its
#   node tree multiplies the emission by t^2 / cos (t the extension's linear ramp between the
#   cone angles): the extension's falloff exactly.
# - sky: the spec's environment radiance as the world's colour (strength 1: radiance).
import json
import math
import os
import sys

import bpy
import mathutils

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from unbiased import render_unbiased  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
out, width, height, spp = argv[0], int(argv[1]), int(argv[2]), int(argv[3])
scene_dir = "scenes/courtyard"
with open(os.path.join(scene_dir, "scene.gltf")) as f:
    gltf = json.load(f)
with open(os.path.join(scene_dir, "spec.json")) as f:
    spec = json.load(f)

# Debian 12's Blender 3.4.1 importer still uses numpy's `np.bool`, removed in the numpy 1.24 it
# runs with (python3-numpy): give the alias back before importing.
import numpy  # noqa: E402

if not hasattr(numpy, "bool") or numpy.bool is not bool:
    numpy.bool = bool

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=os.path.join(scene_dir, "scene.gltf"), convert_lighting_mode="COMPAT")
scene = bpy.context.scene

# Textures: the project decodes 8-bit sRGB texels to linear and interpolates those; Cycles keeps
# 8-bit sRGB images as bytes and decodes after interpolating (darker across a checker edge).
# So each image becomes a float image of the decoded texels (alpha as stored).


def srgb_to_linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


images = {}
for i, image in enumerate(gltf["images"]):
    png = bpy.data.images.load(os.path.abspath(os.path.join(scene_dir, image["uri"])))
    png.colorspace_settings.name = "Raw"  # pixels as stored
    w, h = png.size
    texels = list(png.pixels)
    for k in range(0, len(texels), 4):
        for c in range(3):
            texels[k + c] = srgb_to_linear(texels[k + c])
    linear = bpy.data.images.new(image["uri"] + "_linear", w, h, alpha=True, float_buffer=True)
    linear.colorspace_settings.name = "Linear"
    linear.alpha_mode = "STRAIGHT"
    linear.pixels = texels
    images[i] = linear

by_name = {m["name"]: m for m in gltf["materials"]}
for obj in scene.objects:
    if obj.type != "MESH":
        continue
    for slot in obj.material_slots:
        src = by_name[slot.material.name.split(".")[0]]
        pbr = src["pbrMetallicRoughness"]
        mat = bpy.data.materials.new(src["name"] + "_ref")
        mat.use_nodes = True
        nodes, links = mat.node_tree.nodes, mat.node_tree.links
        nodes.clear()
        output = nodes.new("ShaderNodeOutputMaterial")
        diffuse = nodes.new("ShaderNodeBsdfDiffuse")
        diffuse.inputs["Roughness"].default_value = 0.0
        factor = pbr.get("baseColorFactor", [1, 1, 1, 1])
        shader = diffuse.outputs["BSDF"]
        if "baseColorTexture" in pbr:
            tex = nodes.new("ShaderNodeTexImage")
            tex.image = images[gltf["textures"][pbr["baseColorTexture"]["index"]]["source"]]
            tex.interpolation = "Linear"
            tex.extension = "REPEAT"
            mul = nodes.new("ShaderNodeMixRGB")
            mul.blend_type = "MULTIPLY"
            mul.inputs["Fac"].default_value = 1.0
            mul.inputs["Color2"].default_value = factor
            links.new(tex.outputs["Color"], mul.inputs["Color1"])
            links.new(mul.outputs["Color"], diffuse.inputs["Color"])
            if src.get("alphaMode") == "MASK":
                alpha = nodes.new("ShaderNodeMath")  # texture alpha x factor alpha
                alpha.operation = "MULTIPLY"
                alpha.inputs[1].default_value = factor[3]
                links.new(tex.outputs["Alpha"], alpha.inputs[0])
                keep = nodes.new("ShaderNodeMath")  # 1 where alpha >= cutoff
                keep.operation = "GREATER_THAN"
                keep.inputs[1].default_value = src.get("alphaCutoff", 0.5) - 1e-6
                links.new(alpha.outputs["Value"], keep.inputs[0])
                hole = nodes.new("ShaderNodeBsdfTransparent")
                mix = nodes.new("ShaderNodeMixShader")
                links.new(keep.outputs["Value"], mix.inputs["Fac"])
                links.new(hole.outputs["BSDF"], mix.inputs[1])
                links.new(shader, mix.inputs[2])
                shader = mix.outputs["Shader"]
        else:
            diffuse.inputs["Color"].default_value = factor
        links.new(shader, output.inputs["Surface"])
        slot.material = mat

lights = gltf["extensions"]["KHR_lights_punctual"]["lights"]
for obj in scene.objects:
    if obj.type != "LIGHT":
        continue
    src = next(l for l in lights if l["name"] == obj.data.name.split(".")[0])
    light = obj.data
    light.color = src.get("color", [1, 1, 1])
    if light.type == "SUN":
        light.energy = src["intensity"]
        light.angle = 0.0
        continue
    light.energy = 4 * math.pi * src["intensity"]
    light.shadow_soft_size = 0.0
    if light.type != "SPOT":
        continue
    cos_outer = math.cos(src["spot"]["outerConeAngle"])
    cos_inner = math.cos(src["spot"].get("innerConeAngle", 0.0))
    light.spot_size = 2 * src["spot"]["outerConeAngle"]
    light.spot_blend = 0.0
    light.use_nodes = True
    nt = light.node_tree
    emission = next(n for n in nt.nodes if n.type == "EMISSION")
    axis = obj.matrix_world.to_3x3() @ mathutils.Vector((0, 0, -1))
    geometry = nt.nodes.new("ShaderNodeNewGeometry")
    cos = nt.nodes.new("ShaderNodeVectorMath")
    cos.operation = "DOT_PRODUCT"
    cos.inputs[1].default_value = axis.normalized()
    links = nt.links
    links.new(geometry.outputs["Incoming"], cos.inputs[0])
    cd = nt.nodes.new("ShaderNodeMath")
    cd.operation = "ABSOLUTE"
    links.new(cos.outputs["Value"], cd.inputs[0])
    ramp = nt.nodes.new("ShaderNodeMapRange")  # t = clamp((cd - cos outer) / (cos inner - cos outer))
    ramp.clamp = True
    ramp.inputs["From Min"].default_value = cos_outer
    ramp.inputs["From Max"].default_value = cos_inner
    links.new(cd.outputs["Value"], ramp.inputs["Value"])
    t2 = nt.nodes.new("ShaderNodeMath")
    t2.operation = "POWER"
    t2.inputs[1].default_value = 2.0
    links.new(ramp.outputs["Result"], t2.inputs[0])
    undo_cos = nt.nodes.new("ShaderNodeMath")
    undo_cos.operation = "DIVIDE"
    links.new(t2.outputs["Value"], undo_cos.inputs[0])
    links.new(cd.outputs["Value"], undo_cos.inputs[1])
    links.new(undo_cos.outputs["Value"], emission.inputs["Strength"])

camera = next(o for o in scene.objects if o.type == "CAMERA")
camera.data.sensor_fit = "VERTICAL"
camera.data.angle_y = gltf["cameras"][0]["perspective"]["yfov"]
scene.camera = camera

world = bpy.data.worlds.new("sky")
world.use_nodes = True
background = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
background.inputs["Color"].default_value = (*spec["environment"]["radiance"], 1.0)
background.inputs["Strength"].default_value = 1.0
scene.world = world

scene.cycles.pixel_filter_type = "BOX"
scene.cycles.filter_width = 1.0  # the tracer's box filter
render_unbiased(scene, out, width, height, spp)
