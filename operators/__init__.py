"""The Blender write side: operators over the core, and the headless `speak` command."""

import bpy

from ..props import hooks
from . import chat, cli, demo_head, live, manage, morphs, rig, rules, sources, speak, speaking

classes = (*speak.classes, *manage.classes, *demo_head.classes, *morphs.classes, *rules.classes, *rig.classes,
           *chat.classes, *live.classes)
_cli_handles = []


def register() -> None:
    hooks.install(reanimate=live.reapply, edited_lines=live.edited_lines, resolve_rig=speaking.resolve_rig, system_voices=sources.system_voices,
                  system_voice_search=sources.system_voice_search, audio_strip_search=sources.audio_strip_search)
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_mesh_add.append(demo_head.menu_func)
    bpy.types.TOPBAR_MT_file_import.append(morphs.import_menu_func)
    if hasattr(bpy.utils, "register_cli_command"):
        _cli_handles.append(bpy.utils.register_cli_command("speak", cli.command))


def unregister() -> None:
    while _cli_handles:
        bpy.utils.unregister_cli_command(_cli_handles.pop())
    bpy.types.TOPBAR_MT_file_import.remove(morphs.import_menu_func)
    bpy.types.VIEW3D_MT_mesh_add.remove(demo_head.menu_func)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
    hooks.uninstall()
