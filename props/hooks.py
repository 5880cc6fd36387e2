"""The one seam from the Blender data to the operators: callables the operators install at register().

Update callbacks and search lists call these; without the operators registered (props alone) they do nothing.
"""

from __future__ import annotations

from collections.abc import Callable

_installed: dict[str, Callable] = {}
NAMES = ("reanimate", "edited_lines", "resolve_rig", "system_voices", "system_voice_search", "audio_strip_search")


def install(**callables: Callable) -> None:
    """Set the operators' side of the seam (operators.register())."""
    unknown = set(callables) - set(NAMES)
    if unknown:
        raise TypeError(f"unknown hooks: {sorted(unknown)}")
    _installed.update(callables)


def uninstall() -> None:
    _installed.clear()


def reanimate(context, source: str) -> None:
    """Re-animate the spoken lines from their stored timings (a rule, rig or control edit)."""
    fn = _installed.get("reanimate")
    if fn is not None:
        fn(context, source)


def edited_lines(scene) -> list[tuple[str, str]]:
    """(face, action) of the spoken lines the animator edited by hand (live re-animation leaves them alone)."""
    fn = _installed.get("edited_lines")
    return fn(scene) if fn is not None else []


def resolve_rig(obj) -> str:
    """The rig preset Speak uses for the 'Auto' choice on ``obj``."""
    fn = _installed.get("resolve_rig")
    if fn is not None:
        return fn(obj)
    from .. import core

    return core.DEFAULT_RIG


def system_voices() -> tuple[bool, str, list[tuple[str, str]]]:
    """(available, message, [(voice id, label)]) of the operating system's voices."""
    fn = _installed.get("system_voices")
    return fn() if fn is not None else (False, "the add-on's operators are not registered", [])


def system_voice_search(edit_text: str) -> list[tuple[str, str]]:
    """The system voices matching ``edit_text``, for the voice field's search list."""
    fn = _installed.get("system_voice_search")
    return fn(edit_text) if fn is not None else []


def audio_strip_search(scene, edit_text: str) -> list[tuple[str, str]]:
    """(name, file) of the scene's sound strips matching ``edit_text``."""
    fn = _installed.get("audio_strip_search")
    return fn(scene, edit_text) if fn is not None else []
