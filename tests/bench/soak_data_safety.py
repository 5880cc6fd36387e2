"""Soak the data-safety state machine (tests/blender/stateful_safety.py) for longer than CI does.

    python tests/bench/soak_data_safety.py [--examples 200] [--steps 40] [--seed N]

Run with the Blender lane's Python (bpy importable); exits non-zero on the first failing sequence, which
hypothesis prints shrunk, step by step.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_link = Path(tempfile.mkdtemp(prefix="es-soak-"))
os.symlink(ROOT, _link / "expressive_speech", target_is_directory=True)
sys.path.insert(0, str(_link))
sys.path.insert(0, str(ROOT / "tests" / "blender"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=200)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--seed", type=int, default=None)
    args = parser.parse_args()

    import bpy
    from hypothesis import HealthCheck, seed, settings
    from hypothesis.stateful import run_state_machine_as_test

    import expressive_speech
    import stateful_safety

    bpy.ops.wm.read_factory_settings(use_empty=True)
    expressive_speech.register()
    started = time.perf_counter()
    try:
        machine = stateful_safety.DataSafety
        if args.seed is not None:
            machine = seed(args.seed)(machine)
        run_state_machine_as_test(machine, settings=settings(
            max_examples=args.examples, stateful_step_count=args.steps, deadline=None, database=None,
            suppress_health_check=list(HealthCheck)))
    finally:
        expressive_speech.unregister()
    print(f"soak: {args.examples} sequences of up to {args.steps} steps passed "
          f"in {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
