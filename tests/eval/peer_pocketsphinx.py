"""PocketSphinx 5 off the shelf, as a peer for `score_human.py --peer-cmd`: its bundled US-English model and CMUdict,
word then state alignment, no refinement; writes DIR/animation.json with its words and phones.

    python tests/eval/peer_pocketsphinx.py --audio WAV --text-file TXT --out DIR
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np
import soundfile
from pocketsphinx import Decoder

FRAME = 0.01


def align(wav: Path, text: str) -> dict:
    x, sr = soundfile.read(str(wav), dtype="float32", always_2d=True)
    x = x.mean(axis=1)
    if sr != 16000:
        raise SystemExit(f"{wav}: {sr} Hz (this peer reads 16 kHz audio)")
    data = (np.clip(x, -1, 1) * 32767).astype("<i2").tobytes()
    words = re.findall(r"[a-z']+", text.lower())
    dec = Decoder(lm=None, bestpath=False, loglevel="FATAL")
    dec.set_align_text(" ".join(words))
    for step in ("words", "states"):
        dec.start_utt()
        dec.process_raw(data, full_utt=True)
        dec.end_utt()
        if step == "words":
            dec.set_alignment()
    out_words, out_phones = [], []
    for entry in dec.get_alignment():
        name = re.sub(r"\(\d+\)$", "", entry.name)
        filler = name.startswith(("<", "[", "+"))
        if not filler:
            out_words.append({"text": name, "start": entry.start * FRAME,
                              "end": (entry.start + entry.duration) * FRAME})
        for ph in entry:
            out_phones.append({"phone": "sil" if filler else ph.name.lower(), "start": ph.start * FRAME,
                               "end": (ph.start + ph.duration) * FRAME,
                               "word": None if filler else len(out_words) - 1})
    return {"words": out_words, "phones": out_phones}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--audio", type=Path, required=True)
    p.add_argument("--text-file", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    result = align(args.audio, args.text_file.read_text(encoding="utf-8"))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "animation.json").write_text(json.dumps(result), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
