"""Render settings stored on the scene and the view layer, shown in Render and View Layer Properties."""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from .core.passes import own_toggles


def update_render_passes(self, context):
    """A denoise setting changed: the view layer's passes (Noisy Image) are registered anew, as Cycles does."""
    view_layer = getattr(context, "view_layer", None)
    if view_layer is not None:
        view_layer.update_render_passes()


# Render Properties > Sampling > Denoise: Cycles' names, items (with their numbers) and defaults, except
# use_denoising, off by default (core/denoise.py; README "Denoising" says why).
DENOISERS = (('OPENIMAGEDENOISE', "OpenImageDenoise", "Use Intel OpenImageDenoise AI denoiser, on the CPU", 4),)
INPUT_PASSES = (
    ('RGB', "None", "Don't use utility passes for denoising", 1),
    ('RGB_ALBEDO', "Albedo", "Use albedo pass for denoising", 2),
    ('RGB_ALBEDO_NORMAL', "Albedo and Normal", "Use albedo and normal passes for denoising", 3),
)
PREFILTERS = (
    ('NONE', "None", "No prefiltering, use when guiding passes are noise-free", 1),
    ('FAST', "Fast", "Denoise color and guiding passes together. Improves quality when guiding passes are noisy "
     "using least amount of extra processing time", 2),
    ('ACCURATE', "Accurate", "Prefilter noisy guiding passes before denoising color. Improves quality when "
     "guiding passes are noisy using extra processing time", 3),
)
# Cycles' preview_denoiser: Automatic picks the best one available, which for CLRT is always OIDN on the CPU
PREVIEW_DENOISERS = (('AUTO', "Automatic", "Use the best available denoiser (OpenImageDenoise on the CPU)", 0),
                     ('OPENIMAGEDENOISE', "OpenImageDenoise", "Use Intel OpenImageDenoise AI denoiser, on the CPU",
                      4))
QUALITIES = (
    ('HIGH', "High", "High quality", 1),
    ('BALANCED', "Balanced", "Balanced between performance and quality", 2),
    ('FAST', "Fast", "High performance", 3),
)


class CLRTRenderSettings(bpy.types.PropertyGroup):
    samples: IntProperty(name="Render", description="Samples per pixel of a final render", default=64, min=1,
                         soft_max=4096)
    viewport_samples: IntProperty(name="Viewport", description="Samples the viewport accumulates in Rendered "
                                  "shading (as Cycles' Viewport Max Samples)", default=1024, min=1, soft_max=4096)
    # Sampling > Noise Threshold, with Cycles' names, meaning and defaults (core/adaptive.py)
    use_adaptive_sampling: BoolProperty(name="Use Adaptive Sampling", description="Automatically reduce the "
                                        "number of samples per pixel based on estimated noise level", default=True)
    adaptive_threshold: FloatProperty(name="Adaptive Sampling Threshold", description="Noise level step to stop "
                                      "sampling at, lower values reduce noise at the cost of render time. Zero for "
                                      "automatic setting based on number of AA samples", default=0.01, min=0.0,
                                      max=1.0, soft_min=0.001, precision=4)
    adaptive_min_samples: IntProperty(name="Adaptive Min Samples", description="Minimum AA samples for adaptive "
                                      "sampling, to discover noisy features before stopping sampling. Zero for "
                                      "automatic setting based on noise threshold", default=0, min=0, max=4096)
    use_preview_adaptive_sampling: BoolProperty(name="Use Adaptive Sampling", description="Automatically reduce "
                                                "the number of samples per pixel based on estimated noise level, "
                                                "for viewport renders", default=True)
    preview_adaptive_threshold: FloatProperty(name="Adaptive Sampling Threshold", description="Noise level step "
                                              "to stop sampling at, lower values reduce noise at the cost of render "
                                              "time. Zero for automatic setting based on number of AA samples, for "
                                              "viewport renders", default=0.1, min=0.0, max=1.0, soft_min=0.001,
                                              precision=4)
    preview_adaptive_min_samples: IntProperty(name="Adaptive Min Samples", description="Minimum AA samples for "
                                              "adaptive sampling, to discover noisy features before stopping "
                                              "sampling. Zero for automatic setting based on noise threshold, for "
                                              "viewport renders", default=0, min=0, max=4096)
    viewport_start_resolution: IntProperty(name="Start Pixels", description="The viewport's first image has at "
                                           "most this many pixels across (squared); the resolution then doubles "
                                           "up to the Pixel Size (as Cycles' Start Pixels)", default=64, min=8,
                                           max=16384, subtype='PIXEL')
    max_bounces: IntProperty(name="Total", description="Bounces of any kind after the first hit; 0 is direct "
                             "light only", default=12, min=0, max=1024, soft_max=32)
    diffuse_bounces: IntProperty(name="Diffuse", description="Diffuse bounces a path may take",
                                 default=4, min=0, max=1024, soft_max=32)
    glossy_bounces: IntProperty(name="Glossy", description="Glossy (specular reflection) bounces a path may take",
                                default=4, min=0, max=1024, soft_max=32)
    transmission_bounces: IntProperty(name="Transmission", description="Refractions a path may take (glass)",
                                      default=12, min=0, max=1024, soft_max=32)
    volume_bounces: IntProperty(name="Volume", description="Scatter events in volumes a path may take; 0 is "
                                "single scattering (as Cycles' default)", default=0, min=0, max=1024, soft_max=32)
    seed: IntProperty(name="Seed", description="Seed of the random numbers; the same seed gives the same image",
                      default=0, min=0)
    use_animated_seed: BoolProperty(name="Animated Seed", description="Add the frame number to the seed, so "
                                    "noise changes from frame to frame", default=False)
    sample_clamp_direct: FloatProperty(name="Direct Light", description="Largest value light reaching the first "
                                       "hit may add to a sample; 0 disables clamping", default=0.0, min=0.0,
                                       soft_max=100.0)
    sample_clamp_indirect: FloatProperty(name="Indirect Light", description="Largest value light found after a "
                                         "bounce may add to a sample (fireflies); 0 disables clamping",
                                         default=10.0, min=0.0, soft_max=100.0)
    # Light Paths > Caustics, with Cycles' names, meaning and defaults (kernels/bsdf.cl, kernels/shade.cl).
    blur_glossy: FloatProperty(name="Filter Glossy", description="Adaptively blur glossy shaders after blurry "
                               "bounces, to reduce noise at the cost of accuracy", default=1.0, min=0.0, max=10.0)
    caustics_reflective: BoolProperty(name="Reflective Caustics", description="Use reflective caustics, "
                                      "resulting in a brighter image (more noise but added realism)", default=True)
    caustics_refractive: BoolProperty(name="Refractive Caustics", description="Use refractive caustics, "
                                      "resulting in a brighter image (more noise but added realism)", default=True)
    filter_width: FloatProperty(name="Filter Width", description="Width of the Blackman-Harris pixel filter, in "
                                "pixels", default=1.5, min=0.0, max=10.0, subtype='PIXEL')
    # Film > Transparent > Transparent Glass, with Cycles' names and defaults (kernels/shade.cl PATH_THROUGH_GLASS)
    film_transparent_glass: BoolProperty(name="Transparent Glass", description="Render transmissive surfaces as "
                                         "transparent, for compositing glass over another background",
                                         default=False)
    film_transparent_roughness: FloatProperty(name="Roughness Threshold", description="For transparent "
                                              "transmission, keep surfaces with roughness above the threshold "
                                              "opaque", default=0.1, min=0.0, max=1.0)
    time_limit: FloatProperty(name="Time Limit", description="Stop after this many seconds (after the current "
                              "sample); 0 means no limit", default=0.0, min=0.0, subtype='TIME_ABSOLUTE',
                              unit='TIME_ABSOLUTE')
    use_tiling: BoolProperty(name="Use Tiling", description="Render images larger than the tile size one tile "
                             "at a time, so device memory stays bounded (as Cycles' Use Tiling)", default=True)
    tile_size: IntProperty(name="Tile Size", description="Width and height of a tile in pixels", default=2048,
                           min=8, max=16384, subtype='PIXEL')
    use_denoising: BoolProperty(name="Use Denoising", description="Denoise the rendered image (OpenImageDenoise "
                                "on the CPU; the noisy image stays as the Noisy Image pass)", default=False,
                                update=update_render_passes)
    denoiser: EnumProperty(name="Denoiser", description="Denoise the image with the selected denoiser. For "
                           "denoising the image after rendering", items=DENOISERS, default='OPENIMAGEDENOISE',
                           update=update_render_passes)
    denoising_input_passes: EnumProperty(name="Denoising Input Passes", description="Passes used by the denoiser "
                                         "to distinguish noise from shader and geometry detail",
                                         items=INPUT_PASSES, default='RGB_ALBEDO_NORMAL')
    denoising_prefilter: EnumProperty(name="Denoising Prefilter", description="Prefilter noisy guiding (albedo "
                                      "and normal) passes to improve denoising quality when using "
                                      "OpenImageDenoise", items=PREFILTERS, default='ACCURATE')
    denoising_quality: EnumProperty(name="Denoising Quality", description="Overall denoising quality when using "
                                    "OpenImageDenoise", items=QUALITIES, default='HIGH')
    # Sampling > Viewport > Denoise: Cycles' names and defaults (core/viewport.py ViewportSession._denoise)
    use_preview_denoising: BoolProperty(name="Use Viewport Denoising", description="Denoise the image in the 3D "
                                        "viewport", default=False)
    preview_denoiser: EnumProperty(name="Viewport Denoiser", description="Denoise the image after each preview "
                                   "update with the selected denoiser", items=PREVIEW_DENOISERS, default='AUTO')
    preview_denoising_input_passes: EnumProperty(name="Viewport Denoising Input Passes", description="Passes used "
                                                 "by the denoiser to distinguish noise from shader and geometry "
                                                 "detail", items=INPUT_PASSES, default='RGB_ALBEDO')
    preview_denoising_prefilter: EnumProperty(name="Viewport Denoising Prefilter", description="Prefilter noisy "
                                              "guiding (albedo and normal) passes to improve denoising quality when "
                                              "using OpenImageDenoise", items=PREFILTERS, default='FAST')
    preview_denoising_quality: EnumProperty(name="Viewport Denoising Quality", description="Overall denoising "
                                            "quality when using OpenImageDenoise", items=QUALITIES,
                                            default='BALANCED')
    preview_denoising_start_sample: IntProperty(name="Start Denoising", description="Sample to start denoising "
                                                "the preview at", default=1, min=0, max=(1 << 24))


class CLRTViewLayerSettings(bpy.types.PropertyGroup):
    # CLRT's own pass toggles (view_layer.clrt.use_pass_albedo, ...), one per pass of the registry that has one.
    __annotations__ = {name: BoolProperty(name=p.name, description=p.description, default=False)
                       for name, p in own_toggles().items()}
    # as Cycles' view_layer.cycles.use_denoising: a layer may opt out of the scene's denoising
    __annotations__["use_denoising"] = BoolProperty(name="Denoising", description="Denoise the rendered image",
                                                    default=True, update=update_render_passes)


CLASSES = (CLRTRenderSettings, CLRTViewLayerSettings)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.clrt = PointerProperty(type=CLRTRenderSettings)
    bpy.types.ViewLayer.clrt = PointerProperty(type=CLRTViewLayerSettings)


def unregister():
    del bpy.types.ViewLayer.clrt
    del bpy.types.Scene.clrt
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
