"""Expressive Speech: emotion-tagged text → voice, lip-sync and expressions on a face's shape keys.

bpy is imported only in register(), so `import expressive_speech.core` works in plain Python.
"""

_packages = ("props", "operators", "panels")


def register() -> None:
    import gc
    import importlib

    # Importing our modules allocates enough to set off a full collection of Blender's whole heap (40–110 ms
    # of the 4.5 start-up, none of it ours to free): the collector waits until registration is done.
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        for name in _packages:
            importlib.import_module(f"{__package__}.{name}").register()
    finally:
        if was_enabled:
            gc.enable()


def unregister() -> None:
    import importlib

    for name in reversed(_packages):
        importlib.import_module(f"{__package__}.{name}").unregister()
