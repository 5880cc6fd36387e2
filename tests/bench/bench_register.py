"""register() of the add-on: a fresh `import expressive_speech; register()` per run, in a child process with bpy
already imported. Run with PyPI bpy: .venv311/bin/python tests/bench/bench_register.py (also .venv313)."""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

RUNS = 15
HEAVY = ("numpy", "soundfile", "phonemizer", "espeakng_loader", "pyttsx3")

CHILD = f"""
import json, sys, time
import bpy
before = set(sys.modules)
t0, c0 = time.perf_counter(), time.process_time()
import expressive_speech
expressive_speech.register()
took, cpu = time.perf_counter() - t0, time.process_time() - c0
ours = sorted(m for m in set(sys.modules) - before
              if m.split(".")[0] in {HEAVY!r} or m.startswith("expressive_speech.core."))
print(json.dumps({{"seconds": took, "cpu": cpu, "numpy_by_bpy": "numpy" in before,
                  "heavy": sorted({{m if m.startswith("expressive_speech") else m.split(".")[0] for m in ours}})}}))
expressive_speech.unregister()
"""


def _package_parent() -> str:
    """A folder holding only a link `expressive_speech -> repo root` (as tests/conftest.py makes)."""
    if os.environ.get("EXPRESSIVE_SPEECH_TEST_PARENT"):
        return os.environ["EXPRESSIVE_SPEECH_TEST_PARENT"]
    parent = tempfile.mkdtemp(prefix="es-bench-")
    os.symlink(Path(__file__).resolve().parents[2], os.path.join(parent, "expressive_speech"))
    return parent


def main() -> None:
    # bytecode cached (as in an installed add-on after its first start), in a folder of its own
    env = dict(os.environ, PYTHONPATH=_package_parent(), PYTHONPYCACHEPREFIX=tempfile.mkdtemp(prefix="es-pyc-"))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    runs = []
    for i in range(RUNS + 1):  # the first run writes the bytecode: not counted
        done = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=300,
                              check=True)
        if i:
            runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    times = sorted(r["seconds"] * 1000 for r in runs)
    cpu = sorted(r["cpu"] * 1000 for r in runs)
    import bpy

    # CPU time too: on a shared machine the wall clock also counts the time other processes held the cores
    print(f"Blender {bpy.app.version_string}: import + register() median {statistics.median(times):.1f} ms wall "
          f"(min {times[0]:.1f}), {statistics.median(cpu):.1f} ms CPU (min {cpu[0]:.1f}), {RUNS} runs; "
          "target < 30 ms")
    print(f"numpy already loaded by bpy: {runs[0]['numpy_by_bpy']}; "
          f"heavy modules register() loaded: {runs[0]['heavy'] or 'none'}")


if __name__ == "__main__":
    main()
