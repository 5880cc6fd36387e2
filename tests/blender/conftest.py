"""Blender lane: shared fixtures; without bpy every module here is skipped (tests/conftest.py makes the
repo importable as `expressive_speech`).

(The skip is done by the collector because `pytest.importorskip` raised in an initial conftest is an error.)
"""

import importlib.util

import pytest

if importlib.util.find_spec("bpy") is None:

    class _BlenderLaneSkipped(pytest.Module):
        def collect(self):
            pytest.skip("bpy is not importable: Blender lane skipped", allow_module_level=True)

    def pytest_pycollect_makemodule(module_path, parent):
        return _BlenderLaneSkipped.from_parent(parent, path=module_path)
else:
    import bpy

    def pytest_sessionfinish(session, exitstatus):
        """Let bpy be freed at exit. PyPI bpy 4.5 hangs in its static destructors (the audio device's
        delayed-close thread still waits on the condition variable being destroyed) unless the bpy module is
        freed during interpreter teardown, which stops that thread. typing's caches outlive the teardown and,
        through hypothesis' strategy classes (SearchStrategy[Rule] and the like), reach the data-safety state
        machine's rules, their module's globals and so bpy: empty them once the tests are done."""
        import typing

        for clear in getattr(typing, "_cleanups", ()):
            clear()

    @pytest.fixture
    def addon():
        """A factory-empty scene with the add-on registered (unregistered after: PyPI bpy 4.5 hangs at exit
        while operators are registered)."""
        import expressive_speech

        bpy.ops.wm.read_factory_settings(use_empty=True)
        expressive_speech.register()
        try:
            yield bpy.context.scene
        finally:
            expressive_speech.unregister()
            bpy.ops.wm.read_factory_settings(use_empty=True)

    @pytest.fixture
    def head(addon):
        """The demo head, active."""
        assert bpy.ops.speech.add_demo_head() == {"FINISHED"}
        return bpy.context.active_object
