"""Random sequences of speak, re-speak, duplicate, A/B, live edit, hand edit, bake, Clear, save/reload, rename on
faces carrying the user's own work: after every step the work is unchanged and each face plays its own lines."""

import os

import pytest

bpy = pytest.importorskip("bpy")
pytest.importorskip("hypothesis")

from hypothesis import HealthCheck, settings  # noqa: E402

import stateful_safety  # noqa: E402  (tests/blender is on sys.path: no __init__.py)

STEPS = int(os.environ.get("ES_SAFETY_STEPS", "20"))
EXAMPLES = int(os.environ.get("ES_SAFETY_EXAMPLES", "10"))  # ≥ 200 steps per lane


def test_nothing_of_the_users_is_ever_lost(addon):
    machine = stateful_safety.DataSafety
    machine.TestCase.settings = settings(max_examples=EXAMPLES, stateful_step_count=STEPS, deadline=None,
                                         derandomize=True, database=None,
                                         suppress_health_check=list(HealthCheck))
    machine.TestCase().runTest()
