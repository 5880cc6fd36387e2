"""How many local worker processes, and their multiprocessing context (Linux: forks of the client, which loads the
pipeline once for all of them)."""

from __future__ import annotations

import os
import sys


def default_jobs() -> int:
    """The machine's cores (the ones this process may use where the OS says)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _single_threaded() -> bool:
    try:
        return len(os.listdir("/proc/self/task")) == 1
    except OSError:
        return False


def worker_context():
    """The workers' multiprocessing context. On Linux the client imports the pipeline and the rules (`preload`)
    and its workers are forks of it: their start costs what ``--jobs 1``'s does (no second interpreter, no
    resource tracker), once for all of them. A client with threads (a pool replacing a broken one, BLAS threads)
    must not fork: its workers come from a forkserver that preloads the same. Elsewhere: fresh interpreters."""
    import multiprocessing

    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one BLAS thread a worker:
        os.environ.setdefault(name, "1")  # N workers × N BLAS threads would fight over the same cores
    if not sys.platform.startswith("linux"):  # macOS, Windows: fresh interpreters (the worker code is spawn-safe)
        return multiprocessing.get_context("spawn")
    from . import preload  # noqa: F401

    if _single_threaded():
        return multiprocessing.get_context("fork")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([__name__.rpartition(".")[0] + ".preload"])
    return context
