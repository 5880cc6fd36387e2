"""Run a validated manifest: stream its lines into a pool (in-process, local worker processes or Dask), write each
result as it comes back, in manifest order, with a bounded number of lines in flight."""

from __future__ import annotations

import sys
import time
from collections import deque
from concurrent.futures import Future
from pathlib import Path

from .. import SpeechError
from .checks import Validation
from .config import BatchConfig, environment_digest
from .jobs import Job, Result, make_job, run_job, run_jobs, set_gate, store
from .manifest import Line, read_lines
from .outputs import is_current, remove_temp_files
from .report import Report
from .workers import worker_context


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


def _warm(gate=None) -> None:
    """Worker start: the pipeline's modules and the rule files, before the first line; ``gate``: see
    `jobs.set_gate`."""
    from . import preload  # noqa: F401

    set_gate(gate)


def _ready() -> None:
    """The task that starts a worker ahead of the first line."""


class ProcessPool:
    """``--jobs N``: N worker processes; a pool broken by a dying worker is replaced and its lines re-run once."""

    local = True  # each worker writes its lines' folders itself: only the report rows come back

    def __init__(self, workers: int):
        self.workers = workers
        self._context = worker_context()
        from multiprocessing.heap import BufferWrapper  # (what RawValue is built on, without ctypes' ~3 MB)

        self._gate = BufferWrapper(1)  # the verdict the workers wait for (`jobs.set_gate`): one byte of shared
        # memory, no named lock a late worker could find already removed
        self._pool = self._start()
        self._retried: set[str] = set()

    def start_workers(self) -> None:
        """Start the workers now: their start (the pipeline's imports, the rules) overlaps the client's own
        (validating the manifest) instead of following it. Forked workers start here, before the client has any
        thread; spawned ones in the background (each start waits for its interpreter)."""
        if self._context.get_start_method() == "fork":
            for _ in range(self.workers):
                self._pool.submit(_ready)  # the first one forks them all
            return
        import threading

        def start() -> None:
            try:
                for future in [self._pool.submit(_ready) for _ in range(self.workers)]:
                    future.result()
            except Exception:  # noqa: BLE001 - a pool that cannot start fails the first line, with its message
                pass

        threading.Thread(target=start, name="expressive-speech-workers", daemon=True).start()

    def _start(self):
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(self.workers, mp_context=self._context, initializer=_warm, initargs=(self._gate,))

    def decide(self, ok: bool) -> None:
        """Let the workers write their lines' files (``ok``), or drop them: the manifest's verdict."""
        verdict = self._gate.create_memoryview()
        if verdict[0] == 0:
            verdict[0] = 1 if ok else 2

    def submit_call(self, fn, *args) -> Future:
        """``fn(*args)`` in a worker (which has the pipeline loaded): the future of its result."""
        return self._submit(fn, *args)

    def _submit(self, fn, *args) -> Future:
        from concurrent.futures.process import BrokenProcessPool

        try:
            return self._pool.submit(fn, *args)
        except BrokenProcessPool:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._context = worker_context()  # the client has threads now: a forkserver
            self._pool = self._start()
            return self._pool.submit(fn, *args)

    def submit(self, job: Job) -> Future:
        return self._submit(run_job, job)

    def submit_chunk(self, jobs: list[Job]) -> list[Future]:
        """Several lines as one task (one round trip instead of one a line); a future for each line."""
        futures: list[Future] = [Future() for _ in jobs]

        def done(chunk: Future) -> None:
            if chunk.cancelled():
                for f in futures:
                    f.cancel()
            elif chunk.exception() is not None:  # a lost worker: each line is retried on its own
                for f in futures:
                    f.set_exception(chunk.exception())
            else:
                for f, result in zip(futures, chunk.result()):
                    f.set_result(result)

        self._submit(run_jobs, jobs).add_done_callback(done)
        return futures

    def retry(self, job: Job, exc: BaseException) -> Future | None:
        from concurrent.futures.process import BrokenProcessPool

        if not isinstance(exc, BrokenProcessPool) or job.id in self._retried:
            return None
        self._retried.add(job.id)
        return self.submit(job)

    def close(self, cancel: bool = False) -> None:
        """Stop the workers (``cancel``: lines not started are dropped; those running end at the verdict, which
        this gives as no, or with their line). It waits for them: a pool left shutting down raced the interpreter's
        exit (CPython 3.11's exit hook of concurrent.futures woke a closed pipe: a 'Bad file descriptor'
        traceback after a bad manifest's one-line error, now and then)."""
        self.decide(False)  # no worker is left waiting for a verdict
        self._pool.shutdown(wait=True, cancel_futures=cancel)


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


TEXT_CHUNK = 8  # lines a task at most for a manifest of text lines (a recording's job carries its bytes: one a task)


def chunk_size(remaining: int, workers: int, most: int) -> int:
    """Lines per task: up to ``most`` while many lines remain (fewer round trips), down to one at the end (no worker
    waits on another's long last chunk)."""
    return max(1, min(most, remaining // (4 * workers)))


def _cost(entry: list) -> tuple[int, int]:
    """A line's expected work, to sort by: a recording's bytes (aligning it costs most), then the text's length."""
    job = entry[1]
    return (len(job.audio[1]) if job.audio else 0, len(job.text or ""))


def run_batch(manifest: Path, out: Path, config: BatchConfig, pool, total: int, *, resume: bool = False,
              progress: bool = True, window: int | None = None, chunk: int = 1,
              validation: Validation | None = None) -> tuple[Report, dict]:
    """Run every line of ``manifest`` on ``pool`` (up to ``chunk`` lines a task, where the pool has
    ``submit_chunk``); returns the closed report and its summary. With a ``validation`` still being checked, the
    first lines run meanwhile, but the pool's workers write nothing before it is confirmed (`ProcessPool.decide`;
    a bad manifest raises its error, with no output folder and no report)."""
    t0 = time.perf_counter()
    environment = environment_digest(config)
    report: Report | None = None
    bar = _progress(total, False)  # the bar, once confirmed
    workers = getattr(pool, "workers", 1)
    chunk = chunk if hasattr(pool, "submit_chunk") else 1
    pending: deque[list] = deque()  # [line, job, future] in manifest order; future None: skipped, unchanged
    queued: list[list] = []         # lines read but not yet sent: they go to a worker as one task
    window = window or max(2, 4 * workers * chunk)
    tail = 4 * workers if workers > 1 else 0  # the last lines wait until all are read, then go longest first,
    held: list[list] = []                     # so no worker ends the run alone on a long line
    read = 0
    written: set[str] = set()
    duplicates = 0
    local = getattr(pool, "local", False)  # else the files come back here to be written

    def confirm() -> None:
        nonlocal report, bar
        if validation is not None:
            validation.confirm()
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SpeechError(f"cannot create output folder {out}: {exc.strerror or exc}") from None
        remove_temp_files(out)  # a killed run's unfinished report
        report = Report(out, manifest, total)
        bar = _progress(total, progress)
        if hasattr(pool, "decide"):
            pool.decide(True)

    def send() -> None:
        if len(queued) > 1:
            futures = pool.submit_chunk([entry[1] for entry in queued])
        else:
            futures = [pool.submit(entry[1]) for entry in queued]
        for entry, future in zip(queued, futures):
            entry[2] = future
        queued.clear()

    def release() -> None:
        for entry in sorted(held, key=_cost, reverse=True):  # stable: equal costs keep the manifest's order
            entry[2] = pool.submit(entry[1])
        held.clear()

    def finish() -> None:
        nonlocal duplicates
        if report is None:
            confirm()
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
            read += 1
            if report is None and (validation is None or validation.done()):
                confirm()
            try:
                job = make_job(line, config, environment, out / line.id if local else None)
            except OSError as exc:  # a file removed since validation: this line fails, in its place
                lost: Future = Future()
                lost.set_result(Result(line.id, "failed", error=f"cannot read {exc.filename}: {exc.strerror or exc}"))
                pending.append([line, None, lost])
                continue
            if resume and is_current(out / line.id, job.hash):
                pending.append([line, job, None])
            else:
                pending.append([line, job, None])
                if total - tail < read <= total:
                    send()  # the lines before it, first
                    held.append(pending[-1])
                    continue
                queued.append(pending[-1])
                if len(queued) >= chunk_size(total - read + len(queued), workers, chunk):
                    send()
            while len(pending) >= window + len(held):
                if queued and pending[0] is queued[0]:  # the oldest line is not sent yet (a window of one chunk)
                    send()
                if held and pending[0] is held[0]:
                    release()
                finish()
        send()
        release()
        while pending:
            finish()
        if report is None:  # every line was skipped or lost before the verdict
            confirm()
    except KeyboardInterrupt:
        pool.close(cancel=True)
        if report is None:  # still validating: as an interrupt before the run
            raise
        interrupted = True
    except BaseException:  # the manifest changed under the run, a bad manifest, …: no half report
        pool.close(cancel=True)
        if report is not None:
            report.abandon()
        raise
    finally:
        bar.close()
    if not interrupted:
        pool.close()
    summary = report.close(seconds=round(time.perf_counter() - t0, 3), jobs=getattr(pool, "workers", 1),
                           interrupted=interrupted, duplicates_ignored=duplicates, client_peak_rss_mb=_peak_rss_mb())
    return report, summary


