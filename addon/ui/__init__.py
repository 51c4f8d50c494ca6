"""CLRT's panels, the stock panels it supports, and the add-on preferences."""

from . import panels, preferences


def register():
    preferences.register()
    panels.register()


def unregister():
    panels.unregister()
    preferences.unregister()
