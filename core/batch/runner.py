"""Run a validated manifest: stream its lines into a pool (in-process, local worker processes or Dask), write each
result as it comes back, in manifest order, with a bounded number of lines in flight."""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from .config import BatchConfig, environment_digest
from .jobs import Job, Result, make_job, run_job, store
from .manifest import Line, read_lines
from .outputs import is_current, remove_temp_files
from .report import Report


class InlinePool:
    """``--jobs 1``: each line runs in this process when submitted."""

    workers = 1
    local = True  # the lines' folders are written where they run

    def submit(self, job: Job) -> Future:
        future: Future = Future()
        future.set_result(run_job(job))
        return future

    def retry(self, job: Job, exc: BaseException) -> Future | None:
        return None

    def close(self, cancel: bool = False) -> None:
        pass


def _warm() -> None:
    """Worker start: load the rule files once, before the first line."""
    from .. import default_rules

    default_rules()


def _ready() -> None:
    """The task that starts a worker ahead of the first line."""


class ProcessPool:
    """``--jobs N``: N worker processes; a pool broken by a dying worker is replaced and its lines re-run once."""

    local = True  # each worker writes its lines' folders itself: only the report rows come back

    def __init__(self, workers: int):
        import multiprocessing

        self.workers = workers
        for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one BLAS thread a worker:
            os.environ.setdefault(name, "1")  # N workers × N BLAS threads would fight over the same cores
        if sys.platform.startswith("linux"):  # workers forked from one clean, single-threaded preloaded process
            self._context = multiprocessing.get_context("forkserver")
            self._context.set_forkserver_preload([__name__.rpartition(".")[0] + ".preload"])
        else:  # macOS, Windows: fresh interpreters (run_job and _warm are top-level, so spawn-safe)
            self._context = multiprocessing.get_context("spawn")
        self._pool = self._start()
        self._retried: set[str] = set()

    def start_workers(self) -> None:
        """Start the workers in the background: the forkserver's preload (the pipeline's imports, the rules)
        and the forks overlap the client's own start (validating the manifest) instead of following it."""
        import threading

        def start() -> None:
            try:
                for future in [self._pool.submit(_ready) for _ in range(self.workers)]:
                    future.result()
            except Exception:  # noqa: BLE001 - a pool that cannot start fails the first line, with its message
                pass

        threading.Thread(target=start, name="expressive-speech-workers", daemon=True).start()

    def _start(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(self.workers, mp_context=self._context, initializer=_warm)

    def call(self, fn, *args):
        """``fn(*args)`` in a worker (which has the pipeline loaded): its result."""
        return self._pool.submit(fn, *args).result()

    def submit(self, job: Job) -> Future:
        try:
            return self._pool.submit(run_job, job)
        except BrokenProcessPool:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._start()
            return self._pool.submit(run_job, job)

    def retry(self, job: Job, exc: BaseException) -> Future | None:
        if not isinstance(exc, BrokenProcessPool) or job.id in self._retried:
            return None
        self._retried.add(job.id)
        return self.submit(job)

    def close(self, cancel: bool = False) -> None:
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


def _progress(total: int, enabled: bool):
    if enabled:  # imported only for a bar: tqdm's import costs the client ~0.2 s CPU (importlib.metadata)
        try:
            from tqdm import tqdm
        except ImportError:  # the extension does not bundle tqdm: no bar, the final table still prints
            enabled = False
    if not enabled:
        class Quiet:
            def update(self, n: int = 1) -> None: ...
            def set_postfix_str(self, s: str) -> None: ...
            def close(self) -> None: ...
        return Quiet()
    return tqdm(total=total, unit="line", file=sys.stderr, dynamic_ncols=True, smoothing=0.05, mininterval=0.5)


def _entry(line: Line, status: str, result: Result | None = None) -> dict:
    entry = {"id": line.id, "line": line.lineno, "status": status, "kind": line.kind}
    if line.character is not None:
        entry["character"] = line.character
    if line.start is not None:
        entry["start"] = line.start
    if result is not None:
        entry.update(duration=result.duration, seconds=result.seconds, warnings=list(result.warnings),
                     error=result.error, files=list(result.written))
    return entry


def _peak_rss_mb() -> float | None:
    try:
        import resource
    except ImportError:  # Windows
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return round(peak / (1024 * 1024 if sys.platform == "darwin" else 1024), 1)


def run_batch(manifest: Path, out: Path, config: BatchConfig, pool, total: int, *, resume: bool = False,
              progress: bool = True, window: int | None = None) -> tuple[Report, dict]:
    """Run every line of ``manifest`` on ``pool``; returns the closed report and its summary."""
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    remove_temp_files(out)  # a killed run's unfinished report
    environment = environment_digest(config)
    report = Report(out, manifest, total)
    bar = _progress(total, progress)
    pending: deque[tuple[Line, Job | None, Future | None]] = deque()
    window = window or max(2, 4 * getattr(pool, "workers", 1))
    written: set[str] = set()
    duplicates = 0
    local = getattr(pool, "local", False)  # else the files come back here to be written

    def finish() -> None:
        nonlocal duplicates
        line, job, future = pending.popleft()
        if future is None:  # unchanged since the stamped run: reported in its place in the manifest
            report.add(_entry(line, "skipped"))
            bar.update(1)
            return
        stored = job is not None and job.folder is not None  # its worker wrote (or cleared) the folder
        while True:
            try:
                result = future.result()
                break
            except Exception as exc:  # noqa: BLE001 - a lost worker or a broken pool fails this line only
                again = pool.retry(job, exc) if job is not None else None
                if again is None:
                    message = " ".join(f"{type(exc).__name__}: {exc}".split())
                    result = Result(line.id, "failed", error=f"the worker running this line was lost ({message})")
                    stored = False
                    break
                future = again
        if line.id in written:  # never happens with unique ids and one future a line; guarded all the same
            duplicates += 1
            return
        written.add(line.id)
        if not stored:  # the files came back (Dask), or the line failed here: this process writes or clears
            result = store(result, out / line.id, job.hash if job is not None else "")
        report.add(_entry(line, result.status, result))
        bar.update(1)
        if report.counts["failed"]:
            bar.set_postfix_str(f"{report.counts['failed']} failed")

    interrupted = False
    try:
        for line in read_lines(manifest, check_files=False):  # validated; a file gone since fails its line
            try:
                job = make_job(line, config, environment, out / line.id if local else None)
            except OSError as exc:  # a file removed since validation: this line fails, in its place
                lost: Future = Future()
                lost.set_result(Result(line.id, "failed", error=f"cannot read {exc.filename}: {exc.strerror or exc}"))
                pending.append((line, None, lost))
                continue
            skip = resume and is_current(out / line.id, job.hash)
            pending.append((line, job, None if skip else pool.submit(job)))
            while len(pending) >= window:
                finish()
        while pending:
            finish()
    except KeyboardInterrupt:
        interrupted = True
        pool.close(cancel=True)
    except BaseException:  # the manifest changed under the run, …: no half report
        pool.close(cancel=True)
        report.abandon()
        raise
    finally:
        bar.close()
    if not interrupted:
        pool.close()
    summary = report.close(seconds=round(time.perf_counter() - t0, 3), jobs=getattr(pool, "workers", 1),
                           interrupted=interrupted, duplicates_ignored=duplicates, client_peak_rss_mb=_peak_rss_mb())
    return report, summary


def default_jobs() -> int:
    """The machine's cores (the ones this process may use where the OS says)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1
