"""`python -m expressive_speech batch MANIFEST --out DIR`: every line of a dialogue script, validated first, then
run on all cores (or a Dask cluster); exit 0 all lines ok, 1 some line failed, 2 nothing ran (bad input)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import SpeechError
from .config import EXPORT_FORMATS, BatchConfig

EXIT_OK, EXIT_FAILED_LINES, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def build_parser() -> argparse.ArgumentParser:
    from .. import AnimationSettings

    d = AnimationSettings()
    p = argparse.ArgumentParser(
        prog="python -m expressive_speech batch",
        description="Speak every line of a manifest (CSV/TSV with a header, or JSON lines: id, text | audio+text | "
                    "timings, optional voice, rig, character, language, fps, start) into DIR/<id>/animation.json "
                    "(+ speech.wav). Exit 0: every line ok; 1: some line failed (see DIR/report.json); "
                    "2: nothing ran (bad manifest or option).")
    p.add_argument("manifest", type=Path, help="the manifest: .csv, .tsv or .jsonl")
    p.add_argument("--out", type=Path, required=True, help="output folder: DIR/<id>/ per line, DIR/report.json")
    p.add_argument("--jobs", "-j", type=int, help="worker processes (default: the machine's cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the lines on this Dask scheduler's workers")
    p.add_argument("--scheduler-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="how long to try reaching the scheduler (default 10)")
    p.add_argument("--resume", action="store_true", help="skip lines whose outputs exist and whose inputs are unchanged")
    p.add_argument("--dry-run", action="store_true", help="validate the manifest and stop")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--export", action="append", default=[], choices=sorted(EXPORT_FORMATS),
                   help="also write each line's timings as timings.TextGrid or timings.dat (repeatable)")
    g = p.add_argument_group("defaults for every line (a manifest column overrides voice, rig and fps)")
    g.add_argument("--voice", default="en-us", help="eSpeak NG voice or language code (default en-us)")
    g.add_argument("--rig", default="facegen", help="rig preset name or .toml path")
    g.add_argument("--fps", type=float, default=d.fps, help="frames per second (default 24)")
    g.add_argument("--rate", type=int, default=175, help="words per minute, 80–450 (default 175)")
    g.add_argument("--pitch", type=int, default=50, help="0–100, 50 = the voice's own")
    g.add_argument("--silent", action="store_true", help="no audio for text lines: phones timed by the duration model")
    g.add_argument("--timings-fps", type=float, default=24.0, help="frame rate of Moho .dat timing files (default 24)")
    g.add_argument("--rules", type=Path, help="folder with rule files overriding the shipped ones")
    g.add_argument("--strength", type=float, default=d.strength, help="articulation strength (default 1.0)")
    g.add_argument("--min-hold", type=float, default=d.min_hold * 1000, help="minimum viseme hold in ms (default 40)")
    g.add_argument("--anticipation", type=float, default=d.anticipation * 1000, help="mouth lead in ms (default 0)")
    g.add_argument("--emotion-ramp", type=float, default=d.emotion_ramp * 1000, help="emotion ramp in ms (default 250)")
    g.add_argument("--per-frame", action="store_true", help="one key per frame instead of sparse keys")
    g.add_argument("--blinks", action=argparse.BooleanOptionalAction, default=d.blinks,
                   help="blinks on the rig's blink keys (default on)")
    g.add_argument("--gestures", action=argparse.BooleanOptionalAction, default=d.gestures,
                   help="brows, eye darts and head nods from the speech (default on)")
    g.add_argument("--no-coarticulation", action="store_true", help="switch every coarticulation rule off")
    g.add_argument("--disable-rule", action="append", default=[], metavar="NAME", help="switch one rule off")
    return p


def config_from(args: argparse.Namespace) -> BatchConfig:
    settings = dict(backend="silent" if args.silent else "espeak", voice=args.voice, rate=args.rate, pitch=args.pitch,
                    rig=args.rig, coarticulation=not args.no_coarticulation, disabled_rules=tuple(args.disable_rule),
                    fps=args.fps, strength=args.strength, min_hold=args.min_hold / 1000.0,
                    anticipation=args.anticipation / 1000.0, emotion_ramp=args.emotion_ramp / 1000.0,
                    per_frame=args.per_frame, blinks=args.blinks, gestures=args.gestures,
                    timings_fps=args.timings_fps)
    if args.rules is not None and not args.rules.is_dir():
        raise SpeechError(f"--rules {args.rules}: not a folder")
    exports = tuple(dict.fromkeys(EXPORT_FORMATS[e] for e in args.export))
    return BatchConfig(settings, args.rules.resolve() if args.rules else None, exports)


def main(argv: list[str]) -> int:
    """The ``batch`` subcommand; returns the exit status."""
    args = build_parser().parse_args(argv)
    err = sys.stderr
    if args.jobs is not None and args.jobs < 1:
        print("expressive_speech batch: error: --jobs must be at least 1", file=err)
        return EXIT_BAD_INPUT
    early = None  # local workers start while the manifest is validated (a bad manifest stops them unused); one of
    # them checks the voices and rigs, while the first lines run
    try:
        from .runner import TEXT_CHUNK, InlinePool, ProcessPool, run_batch
        from .workers import default_jobs

        workers = 1 if args.dry_run or args.scheduler else args.jobs or default_jobs()
        if workers > 1:  # first: the workers' start is the longest wait of a short run
            early = ProcessPool(workers)
            early.start_workers()
        from .checks import start_validation

        config = config_from(args)
        validation = start_validation(args.manifest, config, early.submit_call if early is not None else None)
        counts = validation.counts
        if args.dry_run:
            kinds = ", ".join(f"{counts[k]} {k}" for k in ("synthesised", "recording", "timings") if counts[k])
            print(f"{args.manifest}: {counts['lines']} lines ({kinds}): the manifest is valid")
            return EXIT_OK
        if args.scheduler:
            from .dask_runner import DaskPool

            pool = DaskPool(args.scheduler, args.scheduler_timeout)
        elif early is not None and counts["lines"] > 1:  # the first lines run while a worker checks the voices
            pool, early = early, None
        else:
            validation.confirm()  # one line: checked by a worker, run here
            pool = InlinePool()
        if early is not None:
            early.close(cancel=True)
            early = None
        chunk = 1 if counts["recording"] or counts["timings"] else TEXT_CHUNK
        report, summary = run_batch(args.manifest, args.out, config, pool, counts["lines"], resume=args.resume,
                                    progress=not args.no_progress, chunk=chunk, validation=validation)
    except SpeechError as exc:
        if early is not None:
            early.close(cancel=True)
        lines = str(exc).splitlines() or [""]
        for line in lines:
            print(f"expressive_speech batch: error: {line}", file=err)
        return EXIT_BAD_INPUT
    report.print_table(summary)
    if summary["interrupted"]:
        return EXIT_INTERRUPTED
    return EXIT_FAILED_LINES if summary["failed"] else EXIT_OK
