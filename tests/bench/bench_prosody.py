"""The voice of each emotion, measured on the audio: F0 median and range (YIN), duration and RMS of each emotion
against <neutral> on the same sentences, as the README's Markdown table. Run:
PYTHONPATH=<folder with expressive_speech> .venv311/bin/python tests/bench/bench_prosody.py"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "core"))  # the test helpers' pitch tracker

from expressive_speech.core import speak  # noqa: E402
from expressive_speech.core.prosody import load_prosody  # noqa: E402
from pitch_track import change, measure  # noqa: E402

SENTENCES = ("I never thought the weather would change so quickly today.",
             "She told me the train leaves at seven, so we should hurry.",
             "Nobody expected the old house to be sold so soon.")
EMOTIONS = ("angry", "happy", "sad", "fearful", "disgusted", "surprised")
COLUMNS = (("f0_median", "F0 median"), ("f0_range", "F0 range (p10–p90)"), ("duration", "duration"), ("rms", "RMS"))


def measured(emotion: str, sentence: str):
    _, utterance = speak(f"<{emotion}>{sentence}")
    return measure(utterance.samples, utterance.sample_rate)


def main() -> int:
    rules = load_prosody()
    base = {s: measured("neutral", s) for s in SENTENCES}
    print("| emotion | table: pitch / range / rate / volume (rise) | "
          + " | ".join(title for _, title in COLUMNS) + " |")
    print("|---|---|" + "---:|" * len(COLUMNS))
    for emotion in EMOTIONS:
        moved = [change(base[s], measured(emotion, s)) for s in SENTENCES]
        voice = rules.emotions[emotion]
        p = voice.prosody
        table = f"{p.pitch:+.0f} / {p.range:+.0f} / {p.rate:+.0f} / {p.volume:+.0f} %"
        if voice.rise:
            table += f" (rise {voice.rise:+.0f})"
        cells = [f"{100 * statistics.mean(m[key] for m in moved):+.0f} %" for key, _ in COLUMNS]
        print(f"| {emotion} | {table} | " + " | ".join(cells) + " |")
    b = statistics.mean(m.f0_median for m in base.values())
    print(f"\n<neutral>: F0 median {b:.0f} Hz, mean of {len(SENTENCES)} sentences (en-us, 175 wpm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
