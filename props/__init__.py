"""The Blender data layer: scene settings, rule and rig tables, chat and add-on preferences.

Imports bpy and the core's public surface only; reaches the operators through `hooks`, never by import.
"""

from . import chat, preferences, rig_table, rule_tables, scene_settings

# registered in this order, unregistered in reverse
_modules = (scene_settings, chat, rule_tables, rig_table, preferences)


def register() -> None:
    for module in _modules:
        module.register()


def unregister() -> None:
    for module in reversed(_modules):
        module.unregister()
