"""Alignment on real human speech (TIMIT sample, hand-labelled; ../shared/human-dev): word onsets, phone boundaries,
viseme class per 30 fps frame and a naive baseline, for a tuning group of six speakers and a check group of two.

    python tests/eval/human.py [--group tune|check|all] [--only SUBSTR] [--json out.json]

The data's licence allows evaluation only: it is read from ../shared/human-dev beside the repository root
(or $EXPRESSIVE_SPEECH_HUMAN_DEV) and never copied into the repository.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

if __package__ in (None, ""):  # run as a script: this checkout importable as expressive_speech (a link per checkout)
    import tempfile
    import zlib

    _root = Path(__file__).resolve().parents[2]
    _link = Path(tempfile.gettempdir()) / f"es-eval-pkg-{zlib.crc32(str(_root).encode()):08x}"
    _link.mkdir(exist_ok=True)
    if not (_link / "expressive_speech").exists():
        os.symlink(_root, _link / "expressive_speech", target_is_directory=True)
    sys.path.insert(0, str(_link))
    from conditions import CONDITIONS, degrade
else:
    from .conditions import CONDITIONS, degrade

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get("EXPRESSIVE_SPEECH_HUMAN_DEV", ROOT.parent / "shared" / "human-dev"))
# fixed before any tuning: one woman and one man from two dialect regions are only ever checked against
CHECK_SPEAKERS = ("dr2-marc0", "dr4-falr0")
TUNE_SPEAKERS = ("dr1-fvmh0", "dr1-mcpm0", "dr2-faem0", "dr3-falk0", "dr3-madc0", "dr4-maeb0")
FPS = 30.0
NEAR = 0.020          # s: "within 20 ms"

# TIMIT-61 → ARPAbet (39 classes); closures join the stop they release (a stop starts at its closure)
SILENT = {"h#", "pau", "epi", "sil", ""}
FOLD = {"ao": "aa", "ax": "ah", "ax-h": "ah", "axr": "er", "hv": "hh", "ix": "ih", "el": "l", "em": "m",
        "en": "n", "nx": "n", "eng": "ng", "zh": "sh", "ux": "uw"}
CLOSURES = {"bcl": ("b",), "dcl": ("d", "jh"), "gcl": ("g",), "pcl": ("p",), "tcl": ("t", "ch"), "kcl": ("k",)}
VISEME = {}
for _cls, _phones in {"sil": "sil", "bilabial": "p b m", "labiodental": "f v", "rounded": "w uw uh ow oy r er",
                      "open": "aa ae ah aw ay", "front": "iy ih eh ey y",
                      "alveolar": "t d n s z th dh l dx", "postalveolar": "ch jh sh",
                      "velar": "k g ng hh"}.items():
    for _p in _phones.split():
        VISEME[_p] = _cls


def fold(label: str) -> str:
    label = label.lower()
    return "sil" if label in SILENT else FOLD.get(label, label)


def same(a: str, b: str) -> bool:
    return a == b or (a == "dx" and b in ("t", "d")) or (b == "dx" and a in ("t", "d"))


def gold_phones(rows: list[tuple[float, float, str]],
                word_starts: Sequence[float] = ()) -> list[tuple[str, float, float]]:
    """TIMIT rows → folded (phone, start, end): a closure followed by its stop starts that stop, an unreleased
    closure is its stop, a glottal stop q gives its time to the phone after when it starts a word (``word_starts``,
    as ../shared/tools/score_human.py does), else to the phone before."""
    out: list[list] = []
    i = 0
    while i < len(rows):
        s, e, lab = rows[i]
        if lab in CLOSURES:
            nxt = rows[i + 1] if i + 1 < len(rows) else None
            if nxt is not None and nxt[2] in CLOSURES[lab]:
                out.append([nxt[2], s, nxt[1]])
                i += 2
                continue
            out.append([CLOSURES[lab][0], s, e])
        elif lab == "q":
            if any(abs(s - w) < 1e-4 for w in word_starts) and i + 1 < len(rows):
                rows[i + 1] = (s, rows[i + 1][1], rows[i + 1][2])
            elif out and out[-1][0] != "sil":
                out[-1][2] = e
            elif i + 1 < len(rows):
                rows[i + 1] = (s, rows[i + 1][1], rows[i + 1][2])
        else:
            out.append([fold(lab), s, e])
        i += 1
    return [tuple(x) for x in out]


def read_tsv(path: Path) -> list[tuple[float, float, str]]:
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines()[1:]:
        a, b, lab = line.split("\t")
        rows.append((float(a), float(b), lab.strip()))
    return rows


def utterances(group: str = "all", only: str | None = None) -> list[dict]:
    """The human set's utterances: name, speaker, paths; ``group`` tune / check / all."""
    speakers = {"tune": TUNE_SPEAKERS, "check": CHECK_SPEAKERS}.get(group, TUNE_SPEAKERS + CHECK_SPEAKERS)
    out = []
    for line in (DATA / "MANIFEST.tsv").read_text(encoding="utf-8").splitlines()[1:]:
        name, speaker = line.split("\t")[:2]
        if speaker in speakers and (only is None or only in name):
            out.append({"name": name, "speaker": speaker, "wav": DATA / f"{name}.wav", "txt": DATA / f"{name}.txt",
                        "words": DATA / f"{name}.words.tsv", "phones": DATA / f"{name}.phones.tsv"})
    return out


def _key(text: str) -> str:
    return re.sub(r"[^a-z0-9']", "", text.lower().replace("\u2019", "'"))


def match_words(gold: list[str], pred: list[str]) -> list[tuple[int, int]]:
    """(gold index, pred index) of the words both have; a predicted "test-run" is matched to gold "test"."""
    import difflib

    parts, owner = [], []
    for j, w in enumerate(pred):
        for k, part in enumerate(p for p in re.split(r"[-/]", w) if _key(p)):
            parts.append(_key(part))
            owner.append(j if k == 0 else None)
    sm = difflib.SequenceMatcher(None, [_key(g) for g in gold], parts, autojunk=False)
    pairs = []
    for a, b, n in sm.get_matching_blocks():
        pairs.extend((a + k, owner[b + k]) for k in range(n) if owner[b + k] is not None)
    return pairs


def align_labels(a: list[str], b: list[str]) -> list[tuple[int, int]]:
    """Edit-distance alignment of two label sequences → index pairs whose labels are the same."""
    n, m = len(a), len(b)
    d = np.zeros((n + 1, m + 1), np.int32)
    d[:, 0] = np.arange(n + 1)
    d[0, :] = np.arange(m + 1)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            d[i, j] = min(d[i - 1, j] + 1, d[i, j - 1] + 1, d[i - 1, j - 1] + (0 if same(a[i - 1], b[j - 1]) else 1))
    i, j, pairs = n, m, []
    while i > 0 and j > 0:
        if d[i, j] == d[i - 1, j - 1] + (0 if same(a[i - 1], b[j - 1]) else 1):
            if same(a[i - 1], b[j - 1]):
                pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif d[i, j] == d[i - 1, j] + 1:
            i -= 1
        else:
            j -= 1
    return pairs[::-1]


def frame_classes(phones: list[tuple[str, float, float]], duration: float) -> list[str]:
    """The viseme class at the centre of every 30 fps frame."""
    out = []
    k = 0
    for f in range(int(duration * FPS)):
        t = (f + 0.5) / FPS
        while k < len(phones) and phones[k][2] <= t:
            k += 1
        out.append(VISEME.get(phones[k][0], "sil") if k < len(phones) and phones[k][1] <= t else "sil")
    return out


def score(gold_w, gold_p, pred_w, pred_p, duration: float) -> dict:
    """Raw figures of one utterance: onset errors (s), boundary errors (s), viseme frames agreeing / total."""
    pairs = match_words([w[2] for w in gold_w], [w[0] for w in pred_w])
    onsets = [pred_w[j][1] - gold_w[i][0] for i, j in pairs]
    first = [pred_w[j][1] - gold_w[i][0] for i, j in pairs if i == 0]
    zero = sum(1 for w in pred_w if _key(w[0]) and w[2] <= w[1])
    g = [p for p in gold_p if p[0] != "sil"]
    q = [p for p in pred_p if p[0] != "sil"]
    bounds = [q[j][1] - g[i][1] for i, j in align_labels([p[0] for p in g], [p[0] for p in q])]
    gf, pf = frame_classes(gold_p, duration), frame_classes(pred_p, duration)
    agree = sum(a == b for a, b in zip(gf, pf))
    return {"onsets": onsets, "bounds": bounds, "frames": len(gf), "agree": agree, "words": len(gold_w),
            "matched": len(onsets), "first": first, "zero": zero}


def naive(gold_w, pred_w, pred_p) -> tuple[list, list]:
    """Words spread over the gold speech span in proportion to their letters, each word's phones evenly."""
    start, end = gold_w[0][0], gold_w[-1][1]
    sizes = np.array([max(len(_key(w[0])), 1) for w in pred_w], float)
    edges = start + (end - start) * np.concatenate(([0.0], np.cumsum(sizes) / sizes.sum()))
    words = [(w[0], float(a), float(b)) for w, a, b in zip(pred_w, edges[:-1], edges[1:])]
    phones = [("sil", 0.0, start)]
    for k, (_, a, b) in enumerate(words):
        labs = [p[0] for p in pred_p if p[3] == k] or ["sil"]
        cut = np.linspace(a, b, len(labs) + 1)
        phones.extend((lab, float(x), float(y)) for lab, x, y in zip(labs, cut[:-1], cut[1:]))
    phones.append(("sil", end, end + 3600.0))
    return words, phones


def align_one(u: dict, phoneset, wav: Path | None = None) -> tuple[list, list, float, tuple]:
    """The tool on one utterance (its audio from ``wav`` when given): words (text, start, end), phones (folded,
    start, end, word), wall seconds."""
    from expressive_speech.core.speech.recording import from_file

    t0 = time.perf_counter()
    _, utt = from_file(wav or u["wav"], text_file=u["txt"], phoneset=phoneset)
    wall = time.perf_counter() - t0
    words = [(w.text, w.start, w.end) for w in utt.words]
    phones = [(fold(p.phone), p.start, p.end, p.word) for p in utt.phones]
    return words, phones, wall, utt.warnings


def _summary(rows: list[dict]) -> dict:
    on = np.abs(np.concatenate([r["onsets"] for r in rows])) * 1000
    bd = np.abs(np.concatenate([r["bounds"] for r in rows])) * 1000
    return {"utterances": len(rows), "words": int(sum(r["matched"] for r in rows)),
            "onset_median_ms": float(np.median(on)), "onset_p90_ms": float(np.percentile(on, 90)),
            "boundary_median_ms": float(np.median(bd)), "boundary_p90_ms": float(np.percentile(bd, 90)),
            "boundary_within20": float(np.mean(bd <= NEAR * 1000)),
            "viseme_agreement": sum(r["agree"] for r in rows) / max(sum(r["frames"] for r in rows), 1),
            "first_words_off_100ms": int(sum(abs(e) > 0.1 for r in rows for e in r["first"])),
            "zero_length_words": int(sum(r["zero"] for r in rows))}


def run(group: str = "all", only: str | None = None, progress: bool = False,
        condition: str | None = None) -> dict[str, dict]:
    """Scores per group (tune, check, all) for the tool and for the naive baseline; each file under a recording
    ``condition`` of tests/eval/conditions.py when given (written to a temporary file, read as a user's is)."""
    import tempfile

    import soundfile

    from expressive_speech.core.phonemes import load_phoneset

    scratch = tempfile.TemporaryDirectory(prefix="es-human-") if condition else None

    phoneset = load_phoneset()
    ours: dict[str, list] = {"tune": [], "check": []}
    base: dict[str, list] = {"tune": [], "check": []}
    wall = audio = 0.0
    for u in utterances(group, only):
        gw = read_tsv(u["words"])
        gp = gold_phones(read_tsv(u["phones"]), [w[0] for w in gw])
        duration = soundfile.info(str(u["wav"])).duration
        wav = None
        if scratch is not None:
            x, sr = soundfile.read(str(u["wav"]), dtype="float32")
            wav = Path(scratch.name) / f"{u['name']}.wav"
            soundfile.write(str(wav), degrade(x, sr, condition), sr, subtype="PCM_16")
        pw, pp, t, _ = align_one(u, phoneset, wav)
        wall, audio = wall + t, audio + duration
        side = "check" if u["speaker"] in CHECK_SPEAKERS else "tune"
        ours[side].append(score(gw, gp, pw, [p[:3] for p in pp], duration))
        nw, np_ = naive(gw, pw, pp)
        base[side].append(score(gw, gp, nw, np_, duration))
        if progress:
            r = ours[side][-1]
            print(f"{u['name']}: onset median {1000 * np.median(np.abs(r['onsets'])):.0f} ms, {t:.2f} s",
                  file=sys.stderr)
    if scratch is not None:
        scratch.cleanup()
    report = {}
    for side in ("tune", "check"):
        if ours[side]:
            report[side] = _summary(ours[side])
            report[f"{side}-naive"] = _summary(base[side])
    if ours["tune"] and ours["check"]:
        report["all"] = _summary(ours["tune"] + ours["check"])
        report["all-naive"] = _summary(base["tune"] + base["check"])
    for r in report.values():
        r["speed_x"] = audio / wall if wall else 0.0
    return report


def format_report(report: dict[str, dict]) -> str:
    lines = [f"{'group':12} {'utt':>4} {'words':>5} {'onset med':>9} {'p90':>7} {'bound med':>9} {'p90':>7} "
             f"{'<=20ms':>6} {'viseme':>7} {'1st>100ms':>9} {'zero':>4}"]
    for name, r in report.items():
        lines.append(f"{name:12} {r['utterances']:4d} {r['words']:5d} {r['onset_median_ms']:7.1f}ms "
                     f"{r['onset_p90_ms']:5.1f}ms {r['boundary_median_ms']:7.1f}ms {r['boundary_p90_ms']:5.1f}ms "
                     f"{100 * r['boundary_within20']:5.1f}% {100 * r['viseme_agreement']:6.1f}% "
                     f"{r['first_words_off_100ms']:9d} {r['zero_length_words']:4d}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--group", choices=("tune", "check", "all"), default="all")
    p.add_argument("--only")
    p.add_argument("--json", type=Path)
    p.add_argument("--condition", choices=CONDITIONS, help="score the files under this recording condition")
    args = p.parse_args(argv)
    if not (DATA / "MANIFEST.tsv").exists():
        print(f"no human-speech data at {DATA}: nothing to score")
        return 0
    report = run(args.group, args.only, progress=True, condition=args.condition)
    print(format_report(report))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
