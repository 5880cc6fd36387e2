"""The core is pure Python: importing it (and the package root) pulls in neither bpy, numpy nor the speech engines."""

import os
import subprocess
import sys
from pathlib import Path

import expressive_speech

PARENT = os.environ["EXPRESSIVE_SPEECH_TEST_PARENT"]  # tests/conftest.py: a folder holding only the package
HEAVY = ("bpy", "numpy", "phonemizer", "expressive_speech.core.speech.espeak", "expressive_speech.core.speech.silent")


def test_core_import_is_light_and_never_imports_bpy():
    code = ("import sys, expressive_speech, expressive_speech.core; "
            f"print([m for m in {HEAVY!r} if m in sys.modules])")
    env = {**os.environ, "PYTHONPATH": PARENT}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "[]"


def test_core_sources_never_mention_bpy():
    core = Path(expressive_speech.__file__).parent / "core"
    for path in core.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "import bpy" not in text and "from bpy" not in text, path


# --- the import graph, read from the source (imports inside functions count too) ---------------------------

import ast  # noqa: E402

import import_graph as ig  # noqa: E402

ROOT = Path(expressive_speech.__file__).parent
BLENDER_LAYER = ("operators", "props", "panels")
CORE_THIRD_PARTY = {"numpy", "soundfile", "phonemizer", "pyttsx3", "espeakng_loader", "pocketsphinx", "tqdm",
                    "dask", "distributed"}


def _layer(module: str) -> str:
    return module.split(".")[0] if module else ""


def _edges_from(layer: str) -> list[ig.Edge]:
    return [e for e in ig.edges(ROOT) if _layer(e.source) == layer]


def test_the_graph_sees_imports_inside_functions_and_finds_cycles(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "__init__.py").write_text("from .x import f\n")
    (tmp_path / "a" / "x.py").write_text("def f():\n    from ..b import g\n    return g\n")
    (tmp_path / "b.py").write_text("from expressive_speech.a import x\nfrom .a.x import f as _f\n")
    (tmp_path / "__init__.py").write_text("")
    found = {(e.source, e.target) for e in ig.edges(tmp_path)}
    assert {("a", "a.x"), ("a.x", "b"), ("b", "a.x")} <= found
    assert ig.cycles(tmp_path) == [["a.x", "b"]]


def test_no_import_cycles():
    assert ig.cycles(ROOT) == []


def test_core_imports_nothing_of_the_package_outside_itself():
    outside = [(e.source, e.target, e.line) for e in _edges_from("core") if _layer(e.target) != "core"]
    assert outside == []


def test_core_imports_only_its_declared_dependencies():
    stdlib = set(sys.stdlib_module_names)
    foreign = {name: sorted(users) for name, users in ig.third_party(ROOT, "core").items()
               if name not in stdlib and name not in CORE_THIRD_PARTY}
    assert foreign == {}


def test_panels_import_neither_core_nor_operators():
    wrong = [(e.source, e.target) for e in _edges_from("panels") if _layer(e.target) not in ("panels", "props")]
    assert wrong == []


def test_props_never_import_operators_or_panels():
    wrong = [(e.source, e.target) for e in _edges_from("props") if _layer(e.target) in ("operators", "panels")]
    assert wrong == []


def test_operators_never_import_panels():
    assert [(e.source, e.target) for e in _edges_from("operators") if _layer(e.target) == "panels"] == []


def _core_attributes(path: Path) -> set[str]:
    """Names read as ``core.<name>`` in a module that imports the core package as ``core``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.attr for n in ast.walk(tree)
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "core"}


def test_the_blender_layer_uses_only_the_public_core_surface():
    import expressive_speech.core as core

    mods = ig.modules(ROOT)
    internal, unexported = [], []
    for e in ig.edges(ROOT):
        if _layer(e.source) not in BLENDER_LAYER or _layer(e.target) != "core":
            continue
        if e.target != "core":
            internal.append(f"{e.source}:{e.line} imports {e.target}")
        unexported += [f"{e.source}:{e.line} core.{n}" for n in e.names if n not in core.__all__]
    for module, path in mods.items():
        if _layer(module) in BLENDER_LAYER:
            unexported += [f"{module} core.{n}" for n in _core_attributes(path) if n not in core.__all__]
    assert internal == []
    assert unexported == []


def test_every_public_core_name_resolves():
    code = ("import sys, expressive_speech.core as c; missing = [n for n in c.__all__ if getattr(c, n, None) is None]; "
            "print(missing)")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [PARENT, os.environ.get("PYTHONPATH")]))}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "[]"


def test_the_root_holds_only_the_entry_modules():
    extra = sorted(p.name for p in ROOT.glob("*.py") if p.name not in ("__init__.py", "__main__.py"))
    assert extra == []

