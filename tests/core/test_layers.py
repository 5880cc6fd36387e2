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
