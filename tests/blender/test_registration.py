"""Real-bpy tests of register()/unregister(): everything added is removed, twice over, and register stays light."""

import os
import subprocess
import sys
import textwrap

import pytest

bpy = pytest.importorskip("bpy")

import expressive_speech  # noqa: E402
from expressive_speech import operators, panels  # noqa: E402
from expressive_speech.props import preferences, scene_settings  # noqa: E402
from expressive_speech.operators import demo_head  # noqa: E402

OPERATORS = ("speak", "clear", "bake", "add_demo_head")
PANELS = ("SPEECH_PT_speak", "SPEECH_PT_voice", "SPEECH_PT_animation", "SPEECH_PT_last_line")
CLASSES = (*scene_settings.classes, *preferences.classes, *operators.classes, *panels.classes)


def _menu_has_demo_head() -> bool:
    draw_funcs = getattr(bpy.types.VIEW3D_MT_mesh_add.draw, "_draw_funcs", [])
    return demo_head.menu_func in draw_funcs


def _object_menu_has_speech() -> bool:
    from expressive_speech.panels import menus

    return menus.menu_func in getattr(bpy.types.VIEW3D_MT_object.draw, "_draw_funcs", [])


def _assert_registered():
    assert hasattr(bpy.types.Scene, "expressive_speech")
    assert bpy.context.scene.expressive_speech.voice == "en-us"
    for name in OPERATORS:
        getattr(bpy.ops.speech, name).poll()  # raises when the operator does not exist
    for name in PANELS:
        panel = getattr(bpy.types, name)
        assert (panel.bl_space_type, panel.bl_region_type, panel.bl_category) == ("VIEW_3D", "UI", "Speech")
    assert all(cls.is_registered for cls in CLASSES)
    assert _menu_has_demo_head() and _object_menu_has_speech()


def _assert_unregistered():
    assert not hasattr(bpy.types.Scene, "expressive_speech")
    for name in OPERATORS:
        with pytest.raises((AttributeError, RuntimeError)):
            getattr(bpy.ops.speech, name).poll()
        assert name not in dir(bpy.ops.speech)
    for name in PANELS:
        assert not hasattr(bpy.types, name), name
    assert not any(cls.is_registered for cls in CLASSES)
    assert not _menu_has_demo_head() and not _object_menu_has_speech()


def test_register_unregister_twice():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    _assert_unregistered()
    try:
        for _ in range(2):
            expressive_speech.register()
            _assert_registered()
            assert bpy.ops.speech.add_demo_head() == {"FINISHED"}
            assert bpy.ops.speech.speak(text="Hi") == {"FINISHED"}
            expressive_speech.unregister()
            _assert_unregistered()
            bpy.ops.wm.read_factory_settings(use_empty=True)
    finally:
        if hasattr(bpy.types.Scene, "expressive_speech"):
            expressive_speech.unregister()


def test_operators_are_undoable_and_searchable():
    from expressive_speech.operators import manage, speak

    for cls in (speak.SPEECH_OT_speak, manage.SPEECH_OT_clear, manage.SPEECH_OT_bake,
                demo_head.SPEECH_OT_add_demo_head):
        assert cls.bl_idname.startswith("speech.")
        assert {"REGISTER", "UNDO"} <= cls.bl_options
        assert cls.__doc__ and cls.bl_label


def test_register_imports_no_speech_engine_no_heavy_core_module_and_no_operator_machinery():
    """In a fresh process, so that nothing earlier (other tests) has imported eSpeak, phonemizer or the pipeline.
    (How long register() takes is measured in tests/bench/bench_register.py.)"""
    script = textwrap.dedent("""
        import sys
        import bpy
        import expressive_speech
        expressive_speech.register()
        heavy = sorted(m for m in sys.modules if m.split(".")[0] in ("phonemizer", "espeakng_loader", "soundfile")
                       or (m.startswith("expressive_speech.core.")
                           and m not in ("expressive_speech.core.errors", "expressive_speech.core.animation_settings")))
        # the operators' machinery loads on first use: registering needs only the operator classes
        heavy += sorted(m for m in sys.modules if m.startswith("expressive_speech.operators.")
                        and m.split(".")[2] in ("speaking", "sources", "cli", "batch", "headless", "lines",
                                                "character", "blender_api", "head_mesh", "conversation"))
        print("HEAVY", heavy)
        assert hasattr(bpy.types.Scene, "expressive_speech")
        expressive_speech.unregister()
    """)
    package_parent = os.environ["EXPRESSIVE_SPEECH_TEST_PARENT"]  # tests/conftest.py
    env = dict(os.environ, PYTHONPATH=package_parent)
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    heavy = [line.split(" ", 1)[1] for line in done.stdout.splitlines() if line.startswith("HEAVY")]
    assert heavy == ["[]"]


def test_values_spelled_out_for_a_light_register_match_the_core():
    """operators/ spells out a core value so that register() imports no core module that loads numpy."""
    from expressive_speech import core
    from expressive_speech.operators import morphs

    assert morphs.UPPER_GROUP == core.half_shapes.UPPER_GROUP


def test_props_reach_the_operators_only_through_hooks():
    """Registered, the seam is installed; unregistered, it is empty again (props alone do nothing)."""
    from expressive_speech.operators import live
    from expressive_speech.props import hooks

    bpy.ops.wm.read_factory_settings(use_empty=True)
    expressive_speech.register()
    try:
        assert hooks._installed["reanimate"] is live.reapply
    finally:
        expressive_speech.unregister()
    assert hooks._installed == {}
    assert hooks.system_voice_search("x") == [] and hooks.audio_strip_search(bpy.context.scene, "") == []
