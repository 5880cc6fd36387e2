"""How many local worker processes, and their multiprocessing context (Linux: a forkserver, started at once so its
preload of the pipeline overlaps the client's own imports and its reading of the manifest)."""

from __future__ import annotations

import os
import sys


def default_jobs() -> int:
    """The machine's cores (the ones this process may use where the OS says)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def worker_context():
    """The workers' multiprocessing context; on Linux its forkserver is running (preloading) when this returns."""
    import multiprocessing

    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one BLAS thread a worker:
        os.environ.setdefault(name, "1")  # N workers × N BLAS threads would fight over the same cores
    if not sys.platform.startswith("linux"):  # macOS, Windows: fresh interpreters (the worker code is spawn-safe)
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")  # workers forked from one clean, preloaded process
    context.set_forkserver_preload([__name__.rpartition(".")[0] + ".preload"])
    from multiprocessing import forkserver

    forkserver.ensure_running()
    return context
