# The Cycles settings every reference shares (settings from TOOLCHAIN.md): CPU, fixed sample
# count, no adaptive sampling, denoising, clamping or light threshold, 64 bounces of every kind,
# seed 1, the Standard view transform, linear 32-bit OpenEXR RGB output. The render scripts
# import it (Blender does not put a -P script's folder on sys.path; they add it).


def render_unbiased(scene, out, width, height, spp, glossy_bounces=64):
    """Renders `scene` as a reference to `out`; the caller sets the pixel filter first."""
    import bpy

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = spp
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.sample_clamp_direct = 0.0
    scene.cycles.sample_clamp_indirect = 0.0
    scene.cycles.blur_glossy = 0.0
    scene.cycles.light_sampling_threshold = 0.0
    for attr in ("max_bounces", "diffuse_bounces", "transmission_bounces", "volume_bounces",
                 "transparent_max_bounces"):
        setattr(scene.cycles, attr, 64)
    scene.cycles.glossy_bounces = glossy_bounces
    scene.cycles.seed = 1
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.render.resolution_x = width
    scene.render.resolution_y = height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.filepath = out
    bpy.ops.render.render(write_still=True)
