"""Imported once by the forkserver (Linux) before it forks the batch workers: every module a line needs and the
shipped rules load once, and every worker starts with them (a spawned worker would spend ~0.8 s CPU on them, and
each forked one still ~0.05 s on what its first line would otherwise load)."""

import espeakng_loader  # noqa: F401
import soundfile  # noqa: F401

from .. import default_rules, perform, read_timings, script_for, write_outputs, write_timings  # noqa: F401
from ..gestures import vowel_test
from .jobs import run_job  # noqa: F401

default_rules()
vowel_test()  # the gestures' own copy of the phone set (an lru_cache)
