"""Imported once by the forkserver (Linux) before it forks the batch workers: the pipeline's modules and the shipped
rules load once and every worker starts with them (a spawned worker would spend ~0.8 s CPU on them)."""

from .. import default_rules, perform  # noqa: F401
from .jobs import run_job  # noqa: F401

default_rules()
