"""Batch speed, in one run: 200 synthesised lines and a set of recordings on 1 vs N worker processes (speed-up, next
to the machine's own N-process speed-up in the same minutes), and a generated 10 000-line silent manifest (lines per
second, the client's peak memory).

Run: python tests/bench/bench_batch.py [--lines 200] [--recordings 40] [--big 10000] [--jobs N] [--pairs 5]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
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


def _spin(n: int) -> float:
    """A pure-Python CPU-bound load; its own wall seconds."""
    t = time.perf_counter()
    x = 0
    for i in range(n):
        x += i
    return time.perf_counter() - t


class Ceiling:
    """The machine's own N-process speed-up, measured next to each batch run: one spinner, then N at once, each
    about as long as a ``--jobs 1`` run (a short spinner only samples a moment of a shared machine's load)."""

    def __init__(self, jobs: int):
        import multiprocessing

        self.jobs = jobs
        self.pool = multiprocessing.get_context("spawn").Pool(jobs)
        self.pool.map(_spin, [1000] * jobs, chunksize=1)  # started
        # iterations a second when the machine lets one process run: the fastest seen so far (a first guess, then
        # each single spinner's), so a spinner's length follows its --jobs 1 run's, not the last spinner's luck
        self.rate = max(2_000_000 / self.pool.apply(_spin, (2_000_000,)) for _ in range(3))
        self.n = 0

    def size(self, seconds: float) -> None:
        self.n = int(self.rate * seconds)

    def one(self) -> float:
        t = time.perf_counter()
        self.pool.apply(_spin, (self.n,))
        seconds = time.perf_counter() - t
        self.rate = max(self.rate, self.n / seconds)
        return seconds

    def many(self) -> float:
        t = time.perf_counter()
        self.pool.map(_spin, [self.n] * self.jobs, chunksize=1)
        return time.perf_counter() - t

    def close(self) -> None:
        self.pool.terminate()


def speedup(name: str, manifest: Path, tmp: Path, jobs: int, pairs: int, ceiling: Ceiling) -> None:
    """``pairs`` interleaved pairs of whole CLI runs (``--jobs 1``, one spinner, ``--jobs N``, N spinners): the
    batch's speed-up, the machine's own in the same minutes, and their ratio (the batch's efficiency)."""
    _, s1 = batch(manifest, tmp / f"{name}-warm", "--jobs", str(jobs))  # writes the bytecode: not counted
    rows = []
    for n in range(pairs):
        t1, s1 = batch(manifest, tmp / f"{name}-1-{n}", "--jobs", "1")
        ceiling.size(t1)
        one = ceiling.one()
        tn, sn = batch(manifest, tmp / f"{name}-{jobs}-{n}", "--jobs", str(jobs))
        many = ceiling.many()
        ratio, machine = t1 / tn, jobs * one / many
        rows.append((ratio, machine, ratio / machine, t1, tn))
        print(f"  {name} pair {n + 1}: --jobs 1 {t1:.2f} s, --jobs {jobs} {tn:.2f} s → {ratio:.2f}x; machine: "
              f"1 spinner {one:.2f} s, {jobs} spinners {many:.2f} s → {machine:.2f}x; efficiency {ratio / machine:.2f} (load average {os.getloadavg()[0]:.1f})",
              flush=True)
    speed, machine, efficiency, _, _ = (statistics.median(column) for column in zip(*rows))
    best = max(rows)
    median_n = statistics.median(r[4] for r in rows)
    print(f"{name}: {s1['lines']} lines, {s1['speech_seconds']:.0f} s of speech, {pairs} pairs: speed-up median "
          f"{speed:.2f}x (best pair {best[0]:.2f}x: {best[3]:.2f} / {best[4]:.2f} s), --jobs {jobs} median "
          f"{median_n:.2f} s ({sn['lines'] / median_n:.1f} lines/s); the machine's own {jobs}-process speed-up "
          f"median {machine:.2f}x; efficiency median {efficiency:.2f}", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lines", type=int, default=200)
    p.add_argument("--recordings", type=int, default=40)
    p.add_argument("--big", type=int, default=10_000)
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    p.add_argument("--pairs", type=int, default=5, help="interleaved --jobs 1 / --jobs N pairs of each speed-up case")
    args = p.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}", flush=True)
    ceiling = Ceiling(args.jobs)
    try:
        run(args, ceiling)
    finally:
        ceiling.close()


def run(args: argparse.Namespace, ceiling: Ceiling) -> None:
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp_name:
        tmp = Path(tmp_name)
        if args.lines:
            texts = lines(args.lines)
            m = write_manifest(tmp / "synth.jsonl", [{"id": f"s{i:04d}", "text": t} for i, t in enumerate(texts)])
            speedup("synthesised", m, tmp, args.jobs, args.pairs, ceiling)
        if args.recordings:
            # the recordings: eSpeak renditions in another voice, then aligned back as if recorded
            texts = lines(args.recordings, seed=5)
            src = write_manifest(tmp / "src.jsonl", [{"id": f"r{i:04d}", "text": t, "voice": "en-gb+m3"}
                                                     for i, t in enumerate(texts)])
            batch(src, tmp / "takes", "--jobs", str(args.jobs), "--rate", "150")
            rows = [{"id": f"r{i:04d}", "text": t, "audio": f"takes/r{i:04d}/speech.wav"} for i, t in enumerate(texts)]
            speedup("recordings", write_manifest(tmp / "rec.jsonl", rows), tmp, args.jobs, args.pairs, ceiling)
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
