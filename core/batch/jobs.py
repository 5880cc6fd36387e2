"""One manifest line → its output files: a pure function of the job, run in any process or machine.

A `Job` carries everything the line needs (text, settings, the audio/timing/rule/rig files' bytes), so a worker
needs no shared filesystem. A job with a ``folder`` (local workers: the client's own filesystem) has its worker write
the files there itself, atomically, stamp last, and send back only the report's facts; without one (Dask) the
`Result` carries the files' bytes back for the client to write.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path

from .config import BatchConfig, environment_digest, input_hash, line_settings
from .manifest import Line


@dataclass(frozen=True)
class Job:
    """Everything one line needs, picklable and self-contained."""

    id: str
    lineno: int
    text: str | None
    settings: dict
    hash: str
    audio: tuple[str, bytes] | None = None      # (file name, bytes)
    timings: tuple[str, bytes] | None = None
    rig: tuple[str, bytes] | None = None        # a rig .toml from the manifest's folder
    rules: tuple[tuple[str, bytes], ...] = ()   # override rule files
    exports: tuple[str, ...] = ()
    folder: str | None = None                   # write the outputs here (DIR/<id>); None: carry them back


@dataclass(frozen=True)
class Result:
    """What came of one line: ``status`` ok/failed, its files (name, bytes) and one-line error."""

    id: str
    status: str
    files: tuple[tuple[str, bytes], ...] = ()  # carried back (a job without a folder)
    duration: float = 0.0     # seconds of speech
    seconds: float = 0.0      # wall time of the work
    warnings: tuple[str, ...] = ()
    error: str | None = None
    written: tuple[str, ...] = ()  # the names written into the line's folder


def make_job(line: Line, config: BatchConfig, environment: str | None = None, folder: Path | None = None) -> Job:
    """The job of one validated line: reads its files once (for the hash and for the worker); with ``folder`` its
    worker writes the outputs there."""
    settings = line_settings(line, config)
    audio = line.audio.read_bytes() if line.audio else None
    timings = line.timings.read_bytes() if line.timings else None
    rig = None
    if str(settings.get("rig", "")).endswith(".toml"):
        path = Path(settings["rig"])
        rig = (path.name, path.read_bytes())
    env = environment if environment is not None else environment_digest(config)
    return Job(line.id, line.lineno, line.text, settings, input_hash(line, settings, audio, timings, env),
               (line.audio.name, audio) if line.audio else None,
               (line.timings.name, timings) if line.timings else None, rig, config.rule_files(), config.exports,
               str(folder.absolute()) if folder is not None else None)


# the bundled eSpeak engine is one per process and not re-entrant: a threaded worker (Dask) runs one line at a time
_lock = threading.Lock()
_rulebooks: dict[tuple, object] = {}
_scratch: Path | None = None
_gate = None  # a local worker's shared verdict byte (0 not yet, 1 write, 2 drop): it writes once the client said so


def set_gate(gate) -> None:
    """In a worker: hold each line's files until the client's verdict on the manifest, so lines can run while a
    worker still checks its voices and rigs (None: write at once)."""
    global _gate
    _gate = gate


def _may_write() -> bool:
    """Wait for the client's verdict (True: write); a client gone meanwhile is a no."""
    if _gate is None:
        return True
    import multiprocessing

    verdict = _gate.create_memoryview()
    waited = 0
    while verdict[0] == 0:  # a few ms at the start of a run: the verdict is one worker's short check
        time.sleep(0.002)
        waited += 1
        if waited % 250 == 0:
            parent = multiprocessing.parent_process()
            if parent is not None and not parent.is_alive():
                return False
    return verdict[0] == 1


def _scratch_folder() -> Path:
    """This process's scratch folder, emptied after every job (one folder a process: a folder a job costs ms)."""
    global _scratch
    if _scratch is None:
        from multiprocessing.util import Finalize  # at exit, also in a forked worker (which skips atexit)

        _sweep_dead(Path(tempfile.gettempdir()))
        _scratch = Path(tempfile.mkdtemp(prefix=f"es-batch-{os.getpid()}-"))
        Finalize(None, shutil.rmtree, (_scratch,), {"ignore_errors": True}, exitpriority=0)
        for sub in ("rules", "rig", "audio", "timings", "out"):
            (_scratch / sub).mkdir()
    return _scratch


def _sweep_dead(tmp: Path) -> None:
    """Remove the scratch folders of batch workers that are gone: one killed by a signal (a crash, the OOM killer,
    a Dask nanny's restart) skips its exit handlers. POSIX only: there ``kill(pid, 0)`` asks without signalling."""
    if os.name != "posix":
        return
    for folder in tmp.glob("es-batch-*-*"):
        pid = folder.name.split("-")[2]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(folder, ignore_errors=True)
        except OSError:   # alive, another user's
            pass


def _empty(folder: Path) -> None:
    for sub in ("rig", "audio", "timings", "out"):
        for p in (folder / sub).iterdir():
            p.unlink()


def _rulebook(files: tuple[tuple[str, bytes], ...], folder: Path):
    from .. import RuleBook, default_rules

    if not files:
        return default_rules()
    key = tuple(files)
    if key not in _rulebooks:
        for p in folder.iterdir():
            p.unlink()
        for name, data in files:
            (folder / name).write_bytes(data)
        _rulebooks.clear()  # one rule set a run: keep one
        _rulebooks[key] = RuleBook.load(folder)
    return _rulebooks[key]


def run_job(job: Job) -> Result:
    """Run the pipeline on one job; every failure becomes a failed `Result` with a one-line error."""
    t0 = time.perf_counter()
    with _lock:
        folder = _scratch_folder()
        names: dict[str, str] = {}  # temp path → the name the user knows, for messages
        try:
            result = _run(job, folder, names)
        except Exception as exc:  # noqa: BLE001 - one bad line never stops the others
            from .. import SpeechError

            message = str(exc) if isinstance(exc, SpeechError) else f"internal error: {type(exc).__name__}: {exc}"
            result = Result(job.id, "failed", error=_clean(message, names, folder))
        finally:
            _empty(folder)
    if job.folder is not None:
        if _may_write():
            result = store(result, Path(job.folder), job.hash)
        else:
            result = replace(result, status="failed", files=(), error="not written: the manifest was not accepted")
    return replace(result, seconds=round(time.perf_counter() - t0, 4))


def run_jobs(jobs: list[Job]) -> list[Result]:
    """Several lines in one task, in order."""
    return [run_job(job) for job in jobs]


def store(result: Result, folder: Path, input_hash: str) -> Result:
    """Write an ok line's files into its folder, stamped with ``input_hash`` (a failed line's folder is cleared);
    returns the result without the bytes. A worker does it for a local job, the client for one that came back."""
    from .outputs import clear, write_line

    try:
        if result.status == "ok":
            write_line(folder, input_hash, result.files)
            return replace(result, files=(), written=tuple(name for name, _ in result.files))
        clear(folder)
        return result
    except OSError as exc:  # a full disk or a folder in the way fails this line, not the run
        return replace(result, status="failed", files=(), written=(),
                       error=f"cannot write {folder}: {exc.strerror or exc}")


def _clean(text: str, names: dict[str, str], folder: Path) -> str:
    for path, name in names.items():
        text = text.replace(path, name)
    text = text.replace(str(folder) + os.sep, "")
    return " ".join(text.split())  # one line


def _materialise(folder: Path, sub: str, item: tuple[str, bytes] | None, names: dict[str, str]) -> str | None:
    if item is None:
        return None
    path = folder / sub / item[0]
    path.write_bytes(item[1])
    names[str(path)] = item[0]
    return str(path)


def _run(job: Job, folder: Path, names: dict[str, str]) -> Result:
    from .. import RuleBook, Settings, perform, read_timings, script_for, write_outputs, write_timings

    rules: RuleBook = _rulebook(job.rules, folder / "rules")
    values = dict(job.settings)
    if job.rig is not None:
        values["rig"] = _materialise(folder, "rig", job.rig, names)
    audio = _materialise(folder, "audio", job.audio, names)
    timings = _materialise(folder, "timings", job.timings, names)
    settings = Settings.make(audio=audio, timings=timings, **values)
    text = job.text
    if text is None:  # a timing file alone: its words are the text
        text = script_for(read_timings(timings, rules.phoneset, settings.timings_fps), None).source
    performance = perform(text, settings, rules)
    warnings = tuple(_clean(w, names, folder) for w in performance.warnings)
    performance = replace(performance, warnings=warnings)
    out = folder / "out"
    wav, js = write_outputs(performance, out)
    for name in job.exports:
        write_timings(performance, out / name, phoneset=rules.phoneset)
    files = tuple((p.name, p.read_bytes()) for p in sorted(out.iterdir()))
    return Result(job.id, "ok", files, round(performance.utterance.duration, 4), warnings=warnings)
