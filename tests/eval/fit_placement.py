"""Fit core/align/placement.py's WEIGHTS on the tuning speakers of the human set (never the check speakers):
each boundary between two phones that the refinement would place, its candidates and the hand label's nearest,
a softmax per boundary with L2, then the weights printed to paste into placement.py.

    python tests/eval/fit_placement.py [--l2 0.01] [--iterations 400]

Also reports within 20 ms of those boundaries left where they are, leaving one tuning speaker out in turn, and
fitted on all six.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
import human  # noqa: E402  (makes this checkout importable as expressive_speech)

from expressive_speech.core.align import fine, pauses, placement, sphinx  # noqa: E402
from expressive_speech.core.align.english import refine  # noqa: E402
from expressive_speech.core.audio import read_audio  # noqa: E402
from expressive_speech.core.phonemes import load_phoneset  # noqa: E402
from expressive_speech.core.script import parse  # noqa: E402
from expressive_speech.core.speech.recording import read_transcript  # noqa: E402


def boundaries(u: dict, phoneset) -> list[dict]:
    """One utterance's boundaries as the placement stage sees them, each with the hand label's time."""
    samples, sr = read_audio(u["wav"])
    fp = sphinx.first_pass(samples, sr, parse(read_transcript(None, u["txt"])), phoneset)
    if fp is None:
        return []
    ff = fine.fine_frames(samples, sr)
    segs = pauses.insert_pauses(refine(samples, sr, fp.segments, fine=False), ff)
    labels, end = [s.phone for s in segs], segs[-1].end
    starts = fine.speech_onsets(labels, np.array([s.start for s in segs]), end, ff)
    starts = fine.transition_offsets(labels, starts, end)
    feats = placement.frame_features(ff)
    word_starts = [w[0] for w in human.read_tsv(u["words"])]
    gold = [p for p in human.gold_phones(human.read_tsv(u["phones"]), word_starts) if p[0] != "sil"]
    ours = [k for k, lab in enumerate(labels) if lab != "sil"]
    out = []
    for i, j in human.align_labels([p[0] for p in gold], [human.fold(labels[k]) for k in ours]):
        s = ours[j]
        if s == 0 or labels[s - 1] == "sil":
            continue
        hi = (starts[s + 1] if s + 1 < len(starts) else end) - fine.MIN_PHONE
        ts, x = placement.candidates(feats, ff, starts[s], (starts[s - 1], starts[s]), (starts[s], hi + fine.MIN_PHONE))
        ok = (ts >= starts[s - 1] + fine.MIN_PHONE) & (ts <= hi)
        if ok.any():
            out.append({"speaker": u["speaker"], "group": placement.group(labels[s - 1], labels[s]), "ts": ts,
                        "x": x, "ok": ok, "gold": gold[i][1], "t0": starts[s]})
    return out


def pack(rows: list[dict]) -> dict[str, np.ndarray]:
    c, f = 2 * placement.REACH + 1, len(placement.FEATURES)
    x, ok, ts = np.zeros((len(rows), c, f)), np.zeros((len(rows), c), bool), np.zeros((len(rows), c))
    for i, r in enumerate(rows):
        m = r["ts"].size
        x[i, :m], ok[i, :m], ts[i, :m] = r["x"], r["ok"], r["ts"]
    return {"x": x, "ok": ok, "ts": ts, "group": np.array([r["group"] for r in rows]),
            "gold": np.array([r["gold"] for r in rows]), "t0": np.array([r["t0"] for r in rows]),
            "speaker": np.array([r["speaker"] for r in rows])}


def fit(d: dict[str, np.ndarray], l2: float, iterations: int, rate: float = 0.05) -> np.ndarray:
    """Adam on the mean softmax cross-entropy (target: the candidate nearest the hand label, boundaries ≤ 30 ms
    off) + l2 · |W|², from a Gaussian prior around the first pass's boundary."""
    w = np.zeros((len(placement.GROUPS), len(placement.FEATURES)))
    w[:, placement.FEATURES.index("d2")] = -1.0
    use = np.abs(d["gold"] - d["t0"]) <= placement.REACH * fine.HOP / fine.RATE
    x, ok, ts, g = d["x"][use], d["ok"][use], d["ts"][use], d["group"][use]
    target = np.argmin(np.abs(ts - d["gold"][use, None]) + np.where(ok, 0.0, 1e9), axis=1)
    n = g.size
    m1, m2 = np.zeros_like(w), np.zeros_like(w)
    for t in range(1, iterations + 1):
        s = np.where(ok, np.einsum("ncf,nf->nc", x, w[g]), -1e9)
        p = np.exp(s - s.max(axis=1, keepdims=True))
        p /= p.sum(axis=1, keepdims=True)
        grad = np.zeros_like(w)
        np.add.at(grad, g, np.einsum("nc,ncf->nf", p, x) - x[np.arange(n), target])
        grad = grad / n + 2 * l2 * w
        m1, m2 = 0.9 * m1 + 0.1 * grad, 0.999 * m2 + 0.001 * grad ** 2
        w -= rate * (m1 / (1 - 0.9 ** t)) / (np.sqrt(m2 / (1 - 0.999 ** t)) + 1e-8)
    return w


def within20(w: np.ndarray, d: dict[str, np.ndarray]) -> float:
    s = np.where(d["ok"], np.einsum("ncf,nf->nc", d["x"], w[d["group"]]), -np.inf)
    picked = d["ts"][np.arange(s.shape[0]), np.argmax(s, axis=1)]
    return float(np.mean(np.abs(picked - d["gold"]) <= human.NEAR))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--l2", type=float, default=0.01)
    p.add_argument("--iterations", type=int, default=400)
    args = p.parse_args(argv)
    if not (human.DATA / "MANIFEST.tsv").exists():
        print(f"no human-speech data at {human.DATA}: nothing to fit")
        return 0
    phoneset = load_phoneset()
    d = pack([b for u in human.utterances("tune") for b in boundaries(u, phoneset)])
    left = np.mean(np.abs(d["t0"] - d["gold"]) <= human.NEAR)
    print(f"{d['group'].size} boundaries; within 20 ms left in place: {left:.4f}")
    held = []
    for sp in human.TUNE_SPEAKERS:
        w = fit({k: v[d["speaker"] != sp] for k, v in d.items()}, args.l2, args.iterations)
        held.append(within20(w, {k: v[d["speaker"] == sp] for k, v in d.items()}) * np.sum(d["speaker"] == sp))
    print(f"leaving one tuning speaker out: {sum(held) / d['group'].size:.4f}")
    w = fit(d, args.l2, args.iterations)
    print(f"fitted on all six: {within20(w, d):.4f}\nWEIGHTS = np.array([")
    for row in w:
        head, tail = (", ".join(f"{v:.3f}" for v in part) for part in (row[:10], row[10:]))
        print(f"    ({head},\n     {tail}),")
    print("])")
    return 0


if __name__ == "__main__":
    sys.exit(main())
