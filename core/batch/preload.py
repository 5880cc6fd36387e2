"""Imported before the batch workers start (Linux: by the client, which forks them, or by a forkserver; elsewhere by
each worker): every module a line needs and the shipped rules load once, before the first line."""

import espeakng_loader  # noqa: F401
import soundfile  # noqa: F401

from .. import default_rules, perform, read_timings, script_for, write_outputs, write_timings  # noqa: F401
from ..gestures import vowel_test
from .jobs import run_job  # noqa: F401

default_rules()
vowel_test()  # the gestures' own copy of the phone set (an lru_cache)
