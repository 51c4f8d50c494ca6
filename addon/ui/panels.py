"""CLRT's Render Properties panels, its view-layer passes panel, and CLRT added to the stock panels it supports."""

import bpy

from ..core import passes

ENGINE = "CLRT"

# Stock panels whose settings CLRT honours. Dimensions, output and camera lens panels show for every engine;
# these are the ones that list their engines. Names that a Blender version lacks are skipped.
STOCK_PANELS = (
    "DATA_PT_light", "DATA_PT_EEVEE_light", "DATA_PT_spot", "DATA_PT_area",
    "DATA_PT_camera_dof", "DATA_PT_camera_dof_aperture",
    "EEVEE_MATERIAL_PT_context_material", "EEVEE_MATERIAL_PT_surface",
    "EEVEE_WORLD_PT_surface", "EEVEE_WORLD_PT_mist",  # World > Mist Pass: start, depth, falloff (Mist pass)
    "OBJECT_PT_visibility", "RENDER_PT_post_processing", "RENDER_PT_simplify",
)
_added = []  # panels we added CLRT to, so unregister removes it only where we added it


class CLRTPanel:
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "render"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES

    def property_layout(self):
        """The panel's layout in Blender's property-split style (labels left, no animation decorators)."""
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        return layout


class CLRT_PT_sampling(CLRTPanel, bpy.types.Panel):
    bl_label = "Sampling"

    def draw(self, context):
        s = context.scene.clrt
        layout = self.property_layout()
        # Noise Threshold as Cycles draws it: the toggle and the threshold on one row, Min Samples below it
        for label, prefix in (("Noise Threshold", ""), ("Viewport Noise Threshold", "preview_")):
            heading = layout.column(align=True, heading=label)
            row = heading.row(align=True)
            row.prop(s, f"use_{prefix}adaptive_sampling", text="")
            sub = row.row()
            sub.active = getattr(s, f"use_{prefix}adaptive_sampling")
            sub.prop(s, f"{prefix}adaptive_threshold", text="")
            if getattr(s, f"use_{prefix}adaptive_sampling"):
                heading.prop(s, f"{prefix}adaptive_min_samples", text="Min Samples")
        adaptive = s.use_adaptive_sampling or s.use_preview_adaptive_sampling
        col = layout.column(heading="Max Samples" if adaptive else "Samples", align=True)
        col.prop(s, "samples")
        col.prop(s, "viewport_samples")
        layout.prop(s, "time_limit")
        row = layout.row(align=True)
        row.prop(s, "seed")
        row.prop(s, "use_animated_seed", text="", icon='TIME')


class CLRT_PT_sampling_denoise(CLRTPanel, bpy.types.Panel):
    """Render Properties > Sampling > Denoise, laid out as Cycles' (CYCLES_RENDER_PT_sampling_render_denoise)."""
    bl_label = "Denoise"
    bl_parent_id = "CLRT_PT_sampling"
    bl_options = {'DEFAULT_CLOSED'}

    def draw_header(self, context):
        self.layout.prop(context.scene.clrt, "use_denoising", text="")

    def draw(self, context):
        s = context.scene.clrt
        col = self.property_layout().column()
        col.active = s.use_denoising
        col.prop(s, "denoiser", text="Denoiser")
        col.prop(s, "denoising_input_passes", text="Passes")
        col.prop(s, "denoising_prefilter", text="Prefilter")
        col.prop(s, "denoising_quality", text="Quality")


class CLRT_PT_sampling_viewport(CLRTPanel, bpy.types.Panel):
    """Render Properties > Sampling > Viewport: the viewport's denoising, as Cycles' viewport Denoise panel
    (CYCLES_RENDER_PT_sampling_viewport_denoise)."""
    bl_label = "Viewport"
    bl_parent_id = "CLRT_PT_sampling"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        s = context.scene.clrt
        col = self.property_layout().column()
        col.prop(s, "use_preview_denoising", text="Denoise")
        sub = col.column()
        sub.active = s.use_preview_denoising
        sub.prop(s, "preview_denoiser", text="Denoiser")
        sub.prop(s, "preview_denoising_input_passes", text="Passes")
        sub.prop(s, "preview_denoising_prefilter", text="Prefilter")
        sub.prop(s, "preview_denoising_quality", text="Quality")
        sub.prop(s, "preview_denoising_start_sample", text="Start Sample")


class CLRT_PT_light_paths(CLRTPanel, bpy.types.Panel):
    bl_label = "Light Paths"

    def draw(self, context):
        s = context.scene.clrt
        layout = self.property_layout()
        col = layout.column(heading="Max Bounces", align=True)
        col.prop(s, "max_bounces")
        col.prop(s, "diffuse_bounces")
        col.prop(s, "glossy_bounces")
        col.prop(s, "transmission_bounces")
        col.prop(s, "volume_bounces")
        col = layout.column(heading="Clamping", align=True)
        col.prop(s, "sample_clamp_direct")
        col.prop(s, "sample_clamp_indirect")


class CLRT_PT_light_paths_caustics(CLRTPanel, bpy.types.Panel):
    bl_label = "Caustics"
    bl_parent_id = "CLRT_PT_light_paths"

    def draw(self, context):
        s = context.scene.clrt
        layout = self.property_layout()
        layout.column().prop(s, "blur_glossy")
        col = layout.column(heading="Caustics", align=True)
        col.prop(s, "caustics_reflective", text="Reflective")
        col.prop(s, "caustics_refractive", text="Refractive")


class CLRT_PT_film(CLRTPanel, bpy.types.Panel):
    bl_label = "Film"

    def draw(self, context):
        layout = self.property_layout()
        layout.prop(context.scene.clrt, "filter_width")
        layout.prop(context.scene.render, "film_transparent", text="Transparent")
        col = layout.column()
        col.active = context.scene.render.film_transparent
        col.prop(context.scene.clrt, "film_transparent_glass")
        sub = col.column()
        sub.active = context.scene.render.film_transparent and context.scene.clrt.film_transparent_glass
        sub.prop(context.scene.clrt, "film_transparent_roughness")


class CLRT_PT_motion_blur(CLRTPanel, bpy.types.Panel):
    """Cycles' Motion Blur panel, on Blender's own settings (scene.render: use_motion_blur, motion_blur_position,
    motion_blur_shutter, which Cycles and EEVEE share since Blender 4.2): camera and object transform motion
    (core/motion.py), the shutter curve in its subpanel."""
    bl_label = "Motion Blur"
    bl_options = {'DEFAULT_CLOSED'}

    def draw_header(self, context):
        self.layout.prop(context.scene.render, "use_motion_blur", text="")

    def draw(self, context):
        layout = self.property_layout()
        layout.active = context.scene.render.use_motion_blur
        layout.prop(context.scene.render, "motion_blur_position", text="Position")
        layout.prop(context.scene.render, "motion_blur_shutter")


class CLRT_PT_motion_blur_curve(CLRTPanel, bpy.types.Panel):
    """Cycles' Shutter Curve subpanel: the rays' times follow the curve (core/motion.py shutter_table)."""
    bl_label = "Shutter Curve"
    bl_parent_id = "CLRT_PT_motion_blur"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        rd = context.scene.render
        layout = self.layout
        layout.active = rd.use_motion_blur
        layout.template_curve_mapping(rd, "motion_blur_shutter_curve")


class CLRT_PT_performance(CLRTPanel, bpy.types.Panel):
    bl_label = "Performance"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        s = context.scene.clrt
        layout = self.property_layout()
        layout.prop(s, "use_tiling")
        row = layout.row()
        row.prop(s, "tile_size")
        col = layout.column(heading="Viewport", align=True)
        col.prop(context.scene.render, "preview_pixel_size", text="Pixel Size")
        col.prop(s, "viewport_start_resolution")


class CLRT_PT_device(CLRTPanel, bpy.types.Panel):
    bl_label = "Device"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        from .. import settings
        spec = settings.device_spec(context)
        self.layout.label(text=f"OpenCL devices: {spec or 'automatic (every GPU, else the CPU)'}")
        self.layout.label(text="Tick them in the add-on's preferences")


class CLRT_PT_passes(CLRTPanel, bpy.types.Panel):
    bl_label = "Passes"
    bl_context = "view_layer"

    def draw(self, context):
        layout = self.property_layout()
        view_layer = context.view_layer
        col = layout.column(heading="Include", align=True)
        col.prop(view_layer, "use_pass_combined")
        for p in passes.PASSES:  # the pass registry (core/passes.py): each toggle, Blender's or CLRT's own
            if p.toggle is not None:
                col.prop(*passes.toggle_owner(view_layer, p.toggle))
        col.prop(view_layer.clrt, "use_denoising")  # the Noisy Image pass comes with denoising, as in Cycles
        # Shader AOVs: Blender's own list and operators (the AOV Output node writes them by name)
        layout.label(text="Shader AOV")
        row = layout.row()
        row.template_list("UI_UL_list", "clrt_aovs", view_layer, "aovs", view_layer, "active_aov_index", rows=2)
        buttons = row.column(align=True)
        buttons.operator("scene.view_layer_add_aov", icon='ADD', text="")
        buttons.operator("scene.view_layer_remove_aov", icon='REMOVE', text="")
        if view_layer.active_aov is not None:
            layout.prop(view_layer.active_aov, "type")
        # Light Groups: Blender's own list and operators (objects, lights and the world name theirs); each one a
        # "Combined_<name>" pass
        layout.label(text="Light Groups")
        row = layout.row()
        row.template_list("UI_UL_list", "clrt_lightgroups", view_layer, "lightgroups", view_layer,
                          "active_lightgroup_index", rows=2)
        buttons = row.column(align=True)
        buttons.operator("scene.view_layer_add_lightgroup", icon='ADD', text="")
        buttons.operator("scene.view_layer_remove_lightgroup", icon='REMOVE', text="")


class CLRT_PT_object_lightgroup(CLRTPanel, bpy.types.Panel):
    """The object's (or light's) Light Group, from the view layer's list, where Cycles shows it."""
    bl_label = "Light Group"
    bl_context = "object"
    bl_options = {'DEFAULT_CLOSED'}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES and getattr(context, "object", None) is not None

    def draw(self, context):
        self.property_layout().prop_search(context.object, "lightgroup", context.view_layer, "lightgroups",
                                           text="Light Group", results_are_suggestions=True)


class CLRT_PT_world_lightgroup(CLRTPanel, bpy.types.Panel):
    """The world's Light Group, from the view layer's list, where Cycles shows it."""
    bl_label = "Light Group"
    bl_context = "world"
    bl_options = {'DEFAULT_CLOSED'}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES and context.scene.world is not None

    def draw(self, context):
        self.property_layout().prop_search(context.scene.world, "lightgroup", context.view_layer, "lightgroups",
                                           text="Light Group", results_are_suggestions=True)


class CLRT_PT_material_settings(CLRTPanel, bpy.types.Panel):
    """The material's Pass Index (the Material Index pass), where Cycles shows it."""
    bl_label = "Settings"
    bl_context = "material"
    bl_options = {'DEFAULT_CLOSED'}

    @staticmethod
    def material(context):
        mat = getattr(context, "material", None)  # the material tab's; else the active object's
        obj = getattr(context, "active_object", None)
        return mat if mat is not None else getattr(obj, "active_material", None)

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES and cls.material(context) is not None

    def draw(self, context):
        mat = CLRT_PT_material_settings.material(context)
        if mat is not None:
            self.property_layout().prop(mat, "pass_index")


CLASSES = (CLRT_PT_sampling, CLRT_PT_sampling_denoise, CLRT_PT_sampling_viewport, CLRT_PT_light_paths,
           CLRT_PT_light_paths_caustics, CLRT_PT_film, CLRT_PT_motion_blur, CLRT_PT_motion_blur_curve,
           CLRT_PT_performance,
           CLRT_PT_device, CLRT_PT_passes, CLRT_PT_object_lightgroup, CLRT_PT_world_lightgroup,
           CLRT_PT_material_settings)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    for name in STOCK_PANELS:
        panel = getattr(bpy.types, name, None)
        compat = getattr(panel, "COMPAT_ENGINES", None)
        if isinstance(compat, set) and ENGINE not in compat:
            compat.add(ENGINE)
            _added.append(panel)


def unregister():
    while _added:
        _added.pop().COMPAT_ENGINES.discard(ENGINE)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
