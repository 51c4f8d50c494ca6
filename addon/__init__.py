"""CLRT: an OpenCL path tracer for Blender.

register()/unregister() only. Nothing here imports bpy at module level, so `addon.core` (which never imports bpy)
can be used and tested without Blender. The package works both as a Blender extension (`bl_ext.<repo>.clrt`)
and as a plain package (`addon`), because everything inside uses relative imports.
"""

_MODULES = ("properties", "engine", "viewport", "ui")


def _modules():
    import importlib
    return [importlib.import_module(f"{__package__}.{name}") for name in _MODULES]


def register():
    for module in _modules():
        module.register()


def unregister():
    for module in reversed(_modules()):
        module.unregister()
