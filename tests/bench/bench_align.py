"""Alignment speed and memory: a 3-second English line warm (PocketSphinx path, start-up excluded), a 10-minute
recording (× real time) and peak RSS of a 1-hour one, in a subprocess.

    python tests/bench/bench_align.py [--minutes 10] [--memory-minutes 60] [--line-only]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
_link = Path(tempfile.mkdtemp(prefix="es-bench-align-"))
os.symlink(ROOT, _link / "expressive_speech", target_is_directory=True)
sys.path.insert(0, str(_link))
sys.path.insert(0, str(ROOT / "tests" / "eval"))

from eval_align import TEXTS  # noqa: E402

from expressive_speech.core import RuleBook, Settings, parse, speak  # noqa: E402
from expressive_speech.core.speech import espeak  # noqa: E402

# VmHWM, not ru_maxrss: on Linux ru_maxrss carries the parent's peak over fork + exec
CHILD = r"""
import sys, time


def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1])

sys.path.insert(0, sys.argv[1])
from expressive_speech.core import RuleBook, parse
from expressive_speech.core.align import align_transcript
from expressive_speech.core.audio import read_audio
rules = RuleBook.load()
text = open(sys.argv[3], encoding="utf-8").read()
before = hwm()
t = time.perf_counter()
samples, sr = read_audio(sys.argv[2])
utt = align_transcript(samples, sr, parse(text), rules.phoneset)
dt = time.perf_counter() - t
peak = hwm()
print(f"{utt.duration:.1f} {dt:.2f} {before / 1024:.0f} {peak / 1024:.0f} {len(utt.words)}")
"""


def long_text(minutes: float, wpm: int) -> str:
    rng = np.random.default_rng(7)
    words, out = 0, []
    while words < minutes * wpm:
        s = TEXTS[int(rng.integers(len(TEXTS)))]
        out.append(s)
        words += len(s.split())
    return " ".join(out)


def make_recording(folder: Path, minutes: float, voice: str = "en-us+f3", rate: int = 160) -> tuple[Path, Path]:
    """Render a long line with another voice in pieces (pink-ish noise added) into a 16-bit WAV."""
    import soundfile

    text = long_text(minutes, int(rate * 1.15))  # eSpeak speaks a little faster than the nominal rate
    wav, txt = folder / f"take-{minutes:g}min.wav", folder / f"take-{minutes:g}min.txt"
    txt.write_text(text, encoding="utf-8")
    rng = np.random.default_rng(3)
    with soundfile.SoundFile(str(wav), "w", 22050, 1, "PCM_16") as f:
        sentences = text.split(". ")
        for k in range(0, len(sentences), 20):
            raw = espeak.synthesize(". ".join(sentences[k:k + 20]), voice, rate, 60)
            x = raw.samples + rng.standard_normal(raw.samples.size).astype(np.float32) * 0.01
            f.write(np.clip(x * 0.8, -1, 1))
    return wav, txt


def bench_line(rules: RuleBook) -> None:
    """A ~3 s English line through align_recording, warm: best of 5 after one run; start-up pieces apart."""
    from expressive_speech.core.speech.recording import align_recording

    from expressive_speech.core.align import resample, sphinx

    if not sphinx.available():
        print("pocketsphinx is not installed: no English first pass to time")
        return
    text = "Please call Stella, and ask her to bring these things."
    _, take = speak(text, Settings(voice="en-us+f3", rate=170), rules)
    script = parse(text)
    t0 = time.perf_counter()
    sphinx.lookup("please")
    t1 = time.perf_counter()
    sphinx._decoder()
    t2 = time.perf_counter()
    align_recording(script, rules.phoneset, take.samples, take.sample_rate, language="en-us")
    t3 = time.perf_counter()
    best = cpu = float("inf")
    for _ in range(5):
        a, c = time.perf_counter(), time.process_time()
        align_recording(script, rules.phoneset, take.samples, take.sample_rate, language="en-us")
        best = min(best, time.perf_counter() - a)
        cpu = min(cpu, time.process_time() - c)
    fp = fp_cpu = float("inf")
    for _ in range(3):
        a, c = time.perf_counter(), time.process_time()
        sphinx.first_pass(take.samples, take.sample_rate, script, rules.phoneset)
        fp = min(fp, time.perf_counter() - a)
        fp_cpu = min(fp_cpu, time.process_time() - c)
    # CPU time beside the wall time: on a shared machine the wall time varies ~1.5× with the other load
    print(f"{take.duration:.1f} s English line: start-up CMUdict {t1 - t0:.3f} s, PocketSphinx model {t2 - t1:.3f} s, "
          f"first alignment {t3 - t2:.3f} s; warm {best:.3f} s (of which PocketSphinx {fp:.3f} s) "
          f"→ {take.duration / best:.0f} × real time; CPU warm {cpu:.3f} s (PocketSphinx {fp_cpu:.3f} s)")
    # the same line as a 48 kHz recording (studio takes usually are): its resampling to 16 kHz included
    x48 = resample(take.samples, take.sample_rate, 48000)
    align_recording(script, rules.phoneset, x48, 48000, language="en-us")
    best = cpu = float("inf")
    for _ in range(5):
        a, c = time.perf_counter(), time.process_time()
        align_recording(script, rules.phoneset, x48, 48000, language="en-us")
        best = min(best, time.perf_counter() - a)
        cpu = min(cpu, time.process_time() - c)
    print(f"  the same line at 48 kHz: warm {best:.3f} s, CPU {cpu:.3f} s")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--memory-minutes", type=float, default=60.0)
    p.add_argument("--line-only", action="store_true", help="only the warm 3-second English line")
    args = p.parse_args(argv)
    bench_line(RuleBook.load())
    if args.line_only:
        return 0
    folder = Path(tempfile.mkdtemp(prefix="es-bench-audio-"))
    try:
        from expressive_speech.core.align import align_transcript, features, reference
        from expressive_speech.core.audio import read_audio

        rules = RuleBook.load()
        wav, txt = make_recording(folder, args.minutes)
        script = parse(txt.read_text(encoding="utf-8"))
        t0 = time.perf_counter()
        samples, sr = read_audio(wav)
        t1 = time.perf_counter()
        feats = features(samples, sr)
        t2 = time.perf_counter()
        reference(script, rules.phoneset)
        t3 = time.perf_counter()
        utt = align_transcript(samples, sr, script, rules.phoneset)
        t4 = time.perf_counter()
        dur = samples.size / sr
        print(f"{args.minutes:g}-minute recording ({dur:.0f} s, {len(utt.words)} words), 2 cores:")
        print(f"  read {t1 - t0:.2f} s, MFCC {t2 - t1:.2f} s, eSpeak reference + its MFCC {t3 - t2:.2f} s")
        print(f"  whole alignment {t4 - t3:.2f} s  → {dur / (t4 - t3):.0f} × real time "
              f"({dur / (t4 - t3 + t1 - t0):.0f} × with reading the file); {feats.frames} frames")
        del samples, feats, utt
        if args.memory_minutes > 0:
            wav, txt = make_recording(folder, args.memory_minutes)
            r = subprocess.run([sys.executable, "-c", CHILD, str(_link), str(wav), str(txt)], capture_output=True,
                               text=True, timeout=3600)
            if r.returncode != 0:
                print(r.stderr)
                return 1
            dur, dt, before, peak, words = r.stdout.split()
            print(f"{args.memory_minutes:g}-minute recording ({float(dur):.0f} s, {words} words): aligned in "
                  f"{float(dt):.1f} s ({float(dur) / float(dt):.0f} × real time), peak RSS {peak} MB "
                  f"(of which {before} MB before reading the audio)")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        shutil.rmtree(_link, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
