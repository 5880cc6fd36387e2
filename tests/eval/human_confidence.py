"""Confidence on human speech: each utterance aligned to its own transcript and to three wrong ones built from the
set's transcripts (another sentence, a dropped clause, an added clause) — the 'may not match' rates (a refusal,
"does not match", counts as said) and the
precision of the words listed as low-confidence (share whose onset is > 50 ms off).

    python tests/eval/human_confidence.py [--group tune|check|all] [--only SUBSTR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: human.py makes the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from human import CHECK_SPEAKERS, DATA, match_words, read_tsv, utterances
else:
    from .human import CHECK_SPEAKERS, DATA, match_words, read_tsv, utterances

MISMATCH = "the transcript may not match the audio"
FAR = 0.050     # s: a listed word is "really off" beyond this


def variants(i: int, text: str, others: list[str]) -> dict[str, str]:
    """The utterance's own transcript and three wrong ones (deterministic per index)."""
    w = text.split()
    other = others[(i * 7) % len(others)]
    n = len(w)
    k = max(2, round(n / 3))
    if i % 2:
        drop = w[:n - k]                            # the end left out
    else:
        a = (n - k) // 2
        drop = w[:a] + w[a + k:]                    # the middle left out
    ow = others[(i * 13 + 5) % len(others)].split()
    add_k = max(3, min(6, len(ow) // 2))
    add = w + ow[:add_k] if i % 2 == 0 else w[:n // 2] + ow[-add_k:] + w[n // 2:]
    return {"correct": text, "another sentence": other, "dropped clause": " ".join(drop),
            "added clause": " ".join(add)}


def run(group: str = "all", only: str | None = None, progress: bool = False) -> dict[str, dict]:
    """Per group (tune, check): share of lines saying 'may not match' per variant, listed words and precision."""
    import soundfile

    from expressive_speech.core.errors import AudioError
    from expressive_speech.core.phonemes import load_phoneset
    from expressive_speech.core.script import parse
    from expressive_speech.core.speech.recording import align_recording

    phoneset = load_phoneset()
    us = utterances(group, only)
    texts = {u["name"]: u["txt"].read_text(encoding="utf-8").strip() for u in utterances("all")}
    out: dict[str, dict] = {}
    for i, u in enumerate(us):
        x, sr = soundfile.read(str(u["wav"]), dtype="float32")
        gold = read_tsv(u["words"])
        own = texts[u["name"]]
        others = sorted({t for t in texts.values() if t != own})
        side = out.setdefault("check" if u["speaker"] in CHECK_SPEAKERS else "tune",
                              {"lines": {}, "listed": 0, "listed_off": 0, "words": 0})
        for kind, text in variants(i, own, others).items():
            try:
                utt = align_recording(parse(text), phoneset, x, sr, language="en-us")
            except AudioError as exc:   # the fallback aligner refuses a transcript nothing of which fits
                if kind == "correct" or "does not match" not in str(exc):
                    raise
                side["lines"].setdefault(kind, []).append(True)
                continue
            says = any(w.startswith(MISMATCH) for w in utt.warnings)
            side["lines"].setdefault(kind, []).append(says)
            if kind == "correct":
                for g, j in match_words([r[2] for r in gold], [w.text for w in utt.words]):
                    side["words"] += 1
                    if utt.words[j].confidence is not None and utt.words[j].confidence < 0.25:
                        side["listed"] += 1
                        side["listed_off"] += abs(utt.words[j].start - gold[g][0]) > FAR
        if progress:
            print(u["name"], file=sys.stderr)
    for side in out.values():
        side["rates"] = {k: float(np.mean(v)) for k, v in side["lines"].items()}
        side["precision"] = side["listed_off"] / side["listed"] if side["listed"] else None
    return out


def format_report(report: dict[str, dict]) -> str:
    lines = []
    for name, r in report.items():
        rates = ", ".join(f"{k} {100 * v:.1f} %" for k, v in r["rates"].items())
        prec = "—" if r["precision"] is None else f"{100 * r['precision']:.0f} %"
        lines.append(f"{name}: 'may not match' on {rates}; low-confidence words listed on correct lines "
                     f"{r['listed']} of {r['words']}, precision (onset > 50 ms off) {prec}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--group", choices=("tune", "check", "all"), default="all")
    p.add_argument("--only")
    args = p.parse_args(argv)
    if not (DATA / "MANIFEST.tsv").exists():
        print(f"no human-speech data at {DATA}: nothing to score")
        return 0
    print(format_report(run(args.group, args.only, progress=True)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
