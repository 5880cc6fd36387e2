"""The Blender write side: operators over the core, and the headless `speak` command."""

import bpy

from ..props import hooks
from . import chat, demo_head, live, manage, morphs, rig, rules, speak

classes = (*speak.classes, *manage.classes, *demo_head.classes, *morphs.classes, *rules.classes, *rig.classes,
           *chat.classes, *live.classes)
_cli_handles = []


# The seam's callables and the `speak` command load their modules on first call: register() imports only the
# operator classes (the speaking machinery, sources and the headless command are not needed to register).
def _resolve_rig(obj) -> str:
    from . import speaking

    return speaking.resolve_rig(obj)


def _system_voices():
    from . import sources

    return sources.system_voices()


def _system_voice_search(edit_text: str):
    from . import sources

    return sources.system_voice_search(edit_text)


def _audio_strip_search(scene, edit_text: str):
    from . import sources

    return sources.audio_strip_search(scene, edit_text)


def _speak_command(argv: list[str]) -> int:
    from . import cli

    return cli.command(argv)


def register() -> None:
    hooks.install(reanimate=live.reapply, edited_lines=live.edited_lines, resolve_rig=_resolve_rig,
                  system_voices=_system_voices, system_voice_search=_system_voice_search,
                  audio_strip_search=_audio_strip_search)
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_mesh_add.append(demo_head.menu_func)
    bpy.types.TOPBAR_MT_file_import.append(morphs.import_menu_func)
    if hasattr(bpy.utils, "register_cli_command"):
        _cli_handles.append(bpy.utils.register_cli_command("speak", _speak_command))


def unregister() -> None:
    while _cli_handles:
        bpy.utils.unregister_cli_command(_cli_handles.pop())
    bpy.types.TOPBAR_MT_file_import.remove(morphs.import_menu_func)
    bpy.types.VIEW3D_MT_mesh_add.remove(demo_head.menu_func)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
    hooks.uninstall()
