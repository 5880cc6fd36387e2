"""Expressive Speech: emotion-tagged text → voice, lip-sync and expressions on a face's shape keys.

bpy is imported only in register(), so `import expressive_speech.core` works in plain Python.
"""

_packages = ("props", "operators", "panels")


def register() -> None:
    import importlib

    for name in _packages:
        importlib.import_module(f"{__package__}.{name}").register()


def unregister() -> None:
    import importlib

    for name in reversed(_packages):
        importlib.import_module(f"{__package__}.{name}").unregister()
