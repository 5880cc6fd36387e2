"""Every phone's and word's times (to the float), words' confidence and warnings of the human set's lines, to compare
two versions of the aligner: a change meant to leave the output alone (a speed-up) must give the same file.

    python tests/eval/timings.py out.json [--group tune|check|all] [--rate 44100]
    python tests/eval/timings.py --compare old.json new.json

The numbers depend on the BLAS thread count (OPENBLAS_NUM_THREADS) and the numpy version: compare like with like.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: human.py makes the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from human import DATA, utterances
else:
    from .human import DATA, utterances


def timings(group: str = "all", rate: int | None = None) -> dict[str, dict]:
    """Per line: phones (id, start, end, word), words (text, start, end, confidence), warnings; times as repr()."""
    from expressive_speech.core import RuleBook, parse
    from expressive_speech.core.align import resample
    from expressive_speech.core.audio import read_audio
    from expressive_speech.core.speech.recording import align_recording, read_transcript

    phoneset = RuleBook.load().phoneset
    out = {}
    for u in utterances(group):
        x, sr = read_audio(u["wav"])
        if rate and rate != sr:
            x, sr = resample(x, sr, rate), rate
        utt = align_recording(parse(read_transcript(text_file=u["txt"])), phoneset, x, sr, language="en-us")
        out[u["name"]] = {"phones": [(p.phone, repr(p.start), repr(p.end), p.word) for p in utt.phones],
                          "words": [(w.text, repr(w.start), repr(w.end), w.confidence) for w in utt.words],
                          "warnings": list(utt.warnings)}
    return out


def compare(a: dict, b: dict) -> list[str]:
    """One line per utterance whose output differs: how many phones moved and the largest move (ms)."""
    out = []
    for name in sorted(set(a) | set(b)):
        x, y = a.get(name), b.get(name)
        if x == y:
            continue
        if x is None or y is None or len(x["phones"]) != len(y["phones"]):
            out.append(f"{name}: different phones")
            continue
        moved = [max(abs(float(p[1]) - float(q[1])), abs(float(p[2]) - float(q[2])))
                 for p, q in zip(x["phones"], y["phones"]) if p != q]
        worst = f", up to {1000 * max(moved):.2f} ms" if moved else ""
        rest = "" if x["warnings"] == y["warnings"] else ", warnings differ"
        out.append(f"{name}: {len(moved)} phone(s) differ{worst}{rest}")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?", type=Path)
    p.add_argument("--group", choices=("tune", "check", "all"), default="all")
    p.add_argument("--rate", type=int, help="resample each recording to this rate first")
    p.add_argument("--compare", nargs=2, type=Path, metavar=("OLD", "NEW"))
    args = p.parse_args(argv)
    if args.compare:
        a, b = (json.loads(f.read_text(encoding="utf-8")) for f in args.compare)
        lines = compare(a, b)
        print("\n".join(lines) if lines else f"the same: {len(a)} lines")
        return 1 if lines else 0
    if args.out is None:
        p.error("name the output file (or --compare OLD NEW)")
    if not (DATA / "MANIFEST.tsv").exists():
        print(f"no human-speech data at {DATA}: nothing to dump")
        return 0
    args.out.write_text(json.dumps(timings(args.group, args.rate), indent=0), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
