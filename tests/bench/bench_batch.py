"""Batch speed, in one run: 200 synthesised lines and a set of recordings on 1 vs N worker processes (speed-up), and
a generated 10 000-line silent manifest (lines per second, the client's peak memory).

Run: python tests/bench/bench_batch.py [--lines 200] [--recordings 40] [--big 10000] [--jobs N] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_core import SENTENCES, TAGS  # noqa: E402


def lines(n: int, seed: int = 11) -> list[str]:
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        text = " ".join(rng.choice(SENTENCES) for _ in range(rng.choice((1, 1, 2))))
        out.append(rng.choice(TAGS) + text if rng.random() < 0.5 else text)
    return out


def write_manifest(path: Path, rows: list[dict]) -> Path:
    with open(path, "w", encoding="utf-8") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")
    return path


# bytecode cached, as an installed package has it (each run is a fresh interpreter, its forkserver another)
ENV = dict(os.environ, PYTHONPYCACHEPREFIX=tempfile.mkdtemp(prefix="bench-batch-pyc-"))
ENV.pop("PYTHONDONTWRITEBYTECODE", None)


def batch(manifest: Path, out: Path, *args: str) -> tuple[float, dict]:
    """Run the CLI; (wall seconds, report summary)."""
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "expressive_speech", "batch", str(manifest), "--out", str(out),
                        "--no-progress", *args], capture_output=True, text=True, env=ENV)
    seconds = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"batch failed ({r.returncode}): {r.stderr[-2000:]}")
    return seconds, json.loads((out / "report.json").read_text())["summary"]


def _spin(n: int = 3_000_000) -> None:
    x = 0
    for i in range(n):
        x += i


def machine_speedup(jobs: int) -> float:
    """What the machine gives right now: throughput of ``jobs`` pure-Python spinners over one (ideal: ``jobs``)."""
    import multiprocessing

    t = time.perf_counter()
    _spin()
    one = time.perf_counter() - t
    with multiprocessing.get_context("spawn").Pool(jobs) as pool:
        pool.map(_spin, [1000] * jobs)  # started
        t = time.perf_counter()
        pool.map(_spin, [3_000_000] * jobs)
        many = time.perf_counter() - t
    return jobs * one / many


def speedup(name: str, manifest: Path, tmp: Path, jobs: int, repeat: int) -> None:
    """Best of ``repeat`` interleaved runs each (a shared machine's load comes and goes), whole CLI runs."""
    t1 = tn = float("inf")
    batch(manifest, tmp / f"{name}-warm", "--jobs", str(jobs))  # writes the bytecode: not counted
    for n in range(repeat):
        t, s1 = batch(manifest, tmp / f"{name}-1-{n}", "--jobs", "1")
        t1 = min(t1, t)
        t, sn = batch(manifest, tmp / f"{name}-{jobs}-{n}", "--jobs", str(jobs))
        tn = min(tn, t)
    print(f"{name}: {s1['lines']} lines, {s1['speech_seconds']:.0f} s of speech, best of {repeat}: --jobs 1 "
          f"{t1:.1f} s, --jobs {jobs} {tn:.1f} s → speed-up {t1 / tn:.2f}x ({sn['lines'] / tn:.1f} lines/s; "
          f"load average now {os.getloadavg()[0]:.1f}; the machine's own {jobs}-process speed-up now "
          f"{machine_speedup(jobs):.2f}x)", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lines", type=int, default=200)
    p.add_argument("--recordings", type=int, default=40)
    p.add_argument("--big", type=int, default=10_000)
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    p.add_argument("--repeat", type=int, default=3, help="runs of each speed-up case (the best counts)")
    args = p.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp_name:
        tmp = Path(tmp_name)
        if args.lines:
            texts = lines(args.lines)
            m = write_manifest(tmp / "synth.jsonl", [{"id": f"s{i:04d}", "text": t} for i, t in enumerate(texts)])
            speedup("synthesised", m, tmp, args.jobs, args.repeat)
        if args.recordings:
            # the recordings: eSpeak renditions in another voice, then aligned back as if recorded
            texts = lines(args.recordings, seed=5)
            src = write_manifest(tmp / "src.jsonl", [{"id": f"r{i:04d}", "text": t, "voice": "en-gb+m3"}
                                                     for i, t in enumerate(texts)])
            batch(src, tmp / "takes", "--jobs", str(args.jobs), "--rate", "150")
            rows = [{"id": f"r{i:04d}", "text": t, "audio": f"takes/r{i:04d}/speech.wav"} for i, t in enumerate(texts)]
            speedup("recordings", write_manifest(tmp / "rec.jsonl", rows), tmp, args.jobs, args.repeat)
        if args.big:
            words = [s.split()[0] for s in SENTENCES]
            rows = ({"id": f"b{i:05d}", "text": f"{words[i % len(words)]} line {i % 97}", "character": "npc"}
                    for i in range(args.big))
            m = write_manifest(tmp / "big.jsonl", list(rows))
            t, s = batch(m, tmp / "big", "--jobs", str(args.jobs), "--silent")
            print(f"big: {s['lines']} silent lines in {t:.1f} s ({s['lines'] / t:.0f} lines/s), client peak RSS "
                  f"{s['client_peak_rss_mb']} MB, --jobs {args.jobs}", flush=True)
            t, s = batch(m, tmp / "big", "--jobs", str(args.jobs), "--silent", "--resume")
            print(f"big --resume: {s['skipped']} lines skipped in {t:.1f} s ({s['lines'] / t:.0f} lines/s), client "
                  f"peak RSS {s['client_peak_rss_mb']} MB", flush=True)


if __name__ == "__main__":
    main()
