"""2D mouth charts on real human speech (TIMIT sample, ../shared/human-dev), scored in each chart's own space.

Gold: TIMIT's hand-labelled phones mapped through the chart's *documented* phone table (below, independent of our
presets, so the score is not circular). Ours: the recording backend aligns the transcript, the rig preset animates
it at 30 fps, and every speech frame (gold not silent) shows the rig key with the largest value at the frame's
centre (none above 0.2: the idle mouth).

    python tests/eval/mouth_charts.py [--group tune|check|all] [--cache DIR]

Rhubarb: a frame agrees when our shape is in the shape set Rhubarb's rule gives that phone (its consonant rules
are sets, the shape closest to the neighbours is picked: t → B or F). Baselines: "always B while speaking".
Closures: % of gold bilabial frames (m, b, p with their closures) shown as A.
Preston Blair: Papagayo's CMU → Preston Blair dictionary gives one mouth per phone; baseline "always etc";
closures as MBP.

The data's licence allows evaluation only: it is read from ../shared/human-dev, never copied into the repository.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: human.py makes this checkout importable as expressive_speech
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import human  # noqa: E402
else:
    from . import human

DATA = human.DATA
FPS = 30.0
IDLE = 0.2           # below this value no key counts as shown: the idle mouth

# --- Rhubarb Lip Sync 1.x, rhubarb/src/animation/animationRules.cpp, getShapeSets() (DanielSWolf/rhubarb-lip-sync)
ANY = frozenset("ABCDEFGHX")
ANY_OPEN = frozenset("BCDEFGH")
_RHUBARB_SINGLE = {
    "ao": "E", "aa": "D", "iy": "B", "uw": "F", "eh": "C", "ih": "B", "uh": "F", "schwa": "BC", "ae": "C",
    "ch": "BF", "jh": "BF", "f": "G", "v": "G", "th": "BF", "dh": "BF", "s": "BF", "z": "BF", "sh": "BF",
    "zh": "BF", "m": "A", "n": "BCFH", "ng": "BCEF", "r": "BEF", "y": "BCF", "w": "F",
}
# plosives: (occlusion, release) — Rhubarb shows the occlusion before the release; TIMIT labels it (bcl …)
_RHUBARB_PLOSIVE = {"b": ("A", ANY), "p": ("A", ANY), "t": ("BF", ANY_OPEN), "d": ("BF", ANY_OPEN),
                    "k": ("BCEFH", ANY_OPEN), "g": ("BCEFH", ANY_OPEN)}
# TIMIT-61 labels → the phones Rhubarb's table names (its own recogniser's set: ARPAbet + schwa)
_TIMIT = {"ax": "schwa", "ax-h": "schwa", "ix": "ih", "axr": "er", "hv": "hh", "el": "l", "em": "m", "en": "n",
          "nx": "n", "eng": "ng", "ux": "uw", "dx": "d"}
_CLOSURE = {"bcl": "b", "pcl": "p", "dcl": "d", "tcl": "t", "gcl": "g", "kcl": "k"}
SILENT = {"h#", "pau", "epi"}
BILABIAL = {"m", "em", "b", "p", "bcl", "pcl"}


def rhubarb_sets(label: str, duration: float) -> list[tuple[float, frozenset[str]]]:
    """One TIMIT segment → Rhubarb's documented shape sets over it: (fraction of the segment, set) pairs."""
    if label in _CLOSURE:
        return [(1.0, frozenset(_RHUBARB_PLOSIVE[_CLOSURE[label]][0]))]
    phone = _TIMIT.get(label, label)
    if phone in _RHUBARB_PLOSIVE:
        return [(1.0, _RHUBARB_PLOSIVE[phone][1])]
    if phone == "hh":
        return [(1.0, ANY)]  # "think m-hm"
    if phone == "er":
        phone = "schwa" if duration < 0.07 else "er"
        if phone == "er":
            return [(1.0, frozenset("E"))]
    if phone == "ah":
        return [(1.0, frozenset("C" if duration < 0.20 else "D"))]
    if phone == "l":
        return [(1.0, frozenset("BEFH" if duration < 0.20 else "H"))]
    diphthongs = {"ey": ("C", "B"), "ay": ("C" if duration < 0.20 else "D", "B"), "ow": ("E", "F"),
                  "aw": ("C" if duration < 0.30 else "D", "E"), "oy": ("E", "B")}
    if phone in diphthongs:
        a, b = diphthongs[phone]
        return [(0.6, frozenset(a)), (0.4, frozenset(b))]
    return [(1.0, frozenset(_RHUBARB_SINGLE[phone]))]


# --- Papagayo's Preston Blair set, phonemes_preston_blair.py `phoneme_conversion` (Mike Clifton, Lost Marble, 2005)
_PAPAGAYO = {"aa": "AI", "ae": "AI", "ah": "AI", "ao": "O", "aw": "O", "ay": "AI", "b": "MBP", "eh": "E", "er": "E",
             "ey": "E", "f": "FV", "ih": "AI", "iy": "E", "l": "L", "m": "MBP", "ow": "O", "oy": "WQ", "p": "MBP",
             "uh": "U", "uw": "U", "v": "FV", "w": "WQ"}  # every other CMU phone → etc
_TIMIT_CMU = {"ax": "ah", "ax-h": "ah", "ix": "ih", "axr": "er", "hv": "hh", "el": "l", "em": "m", "en": "n",
              "nx": "n", "eng": "ng", "ux": "uw", "dx": "d", **_CLOSURE}


def strict(shapes: frozenset[str], label: str) -> frozenset[str]:
    """Rhubarb's set reduced to the one shape its README names for the phone: B ("most consonants") where the set
    has it, H for every L ("long L"); the "any" rules (hh, a plosive's release) stay any."""
    if shapes in (ANY, ANY_OPEN) or len(shapes) == 1:
        return shapes
    if _TIMIT.get(label, label) == "l":
        return frozenset("H")
    return frozenset("B") if "B" in shapes else frozenset(min(shapes))


def blair_sets(label: str, duration: float) -> list[tuple[float, frozenset[str]]]:
    return [(1.0, frozenset({_PAPAGAYO.get(_TIMIT_CMU.get(label, label), "etc")}))]


CHARTS = {"rhubarb": (rhubarb_sets, "B", "A"), "preston_blair": (blair_sets, "etc", "MBP")}


def gold_frames(rows: list[tuple[float, float, str]], duration: float, chart: str) -> list[tuple]:
    """Per 30 fps frame: the documented shape set at its centre (empty = silence), the same reduced to one shape
    (:func:`strict`) and whether it is bilabial.
    A glottal stop q is part of the phone before it (as in human.py)."""
    segments: list[list] = []
    for s, e, lab in rows:
        if lab == "q":
            if segments and segments[-1][2] not in SILENT:
                segments[-1][1] = e
            continue
        segments.append([s, e, lab])
    mapper = CHARTS[chart][0]
    timeline = []  # (start, end, set, strict set, bilabial)
    for s, e, lab in segments:
        if lab in SILENT:
            continue
        at = s
        for frac, shapes in mapper(lab, e - s):
            timeline.append((at, at + frac * (e - s), shapes, strict(shapes, lab), lab in BILABIAL))
            at += frac * (e - s)
    out, k = [], 0
    for f in range(int(duration * FPS)):
        t = (f + 0.5) / FPS
        while k < len(timeline) and timeline[k][1] <= t:
            k += 1
        if k < len(timeline) and timeline[k][0] <= t:
            out.append(timeline[k][2:])
        else:
            out.append((frozenset(), frozenset(), False))
    return out


def shown_frames(tracks, n: int, idle: str) -> list[str]:
    """The dominant rig key at every frame's centre (``idle`` when nothing is above IDLE)."""
    names = list(tracks.channels)
    if not names:
        return [idle] * n
    x = np.arange(n) + 0.5
    values = np.stack([tracks.evaluate(k, x) for k in names], axis=1)
    best = values.argmax(axis=1)
    return [names[b] if values[i, b] > IDLE else idle for i, b in enumerate(best)]


def score_frames(gold: list[tuple], shown: list[str], baseline: str, closed: str) -> dict:
    speech = [(g, one, bil, s) for (g, one, bil), s in zip(gold, shown) if g]
    return {"frames": len(speech), "agree": sum(s in g for g, _, _, s in speech),
            "strict": sum(s in one for _, one, _, s in speech),
            "baseline": sum(baseline in g for g, _, _, _ in speech),
            "strict_baseline": sum(baseline in one for _, one, _, _ in speech),
            "bilabial": sum(bil for _, _, bil, _ in speech),
            "closed": sum(bil and s == closed for _, _, bil, s in speech)}


def _summary(rows: list[dict]) -> dict:
    tot = {k: sum(r[k] for r in rows) for k in rows[0]}
    n = max(tot["frames"], 1)
    return {"utterances": len(rows), "frames": tot["frames"], "agreement": tot["agree"] / n,
            "strict": tot["strict"] / n, "baseline": tot["baseline"] / n, "strict_baseline": tot["strict_baseline"] / n,
            "closures": tot["closed"] / max(tot["bilabial"], 1)}


def _utterance(u: dict, phoneset, cache: Path | None):
    """(Script, Utterance) aligned by our recording backend; cached as text in ``cache`` if given."""
    from expressive_speech.core import dump_utterance, load_utterance, parse
    from expressive_speech.core.speech.recording import from_file, read_transcript

    if cache is not None:
        hit = cache / f"{u['name']}.json"
        if hit.exists():
            return parse(read_transcript(None, u["txt"])), load_utterance(hit.read_text(encoding="utf-8"))
    script, utt = from_file(u["wav"], text_file=u["txt"], phoneset=phoneset)
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
        (cache / f"{u['name']}.json").write_text(dump_utterance(utt), encoding="utf-8")
    return script, utt


def run(group: str = "all", charts=tuple(CHARTS), cache: Path | None = None) -> dict[str, dict]:
    """Scores per chart and speaker group: agreement, the chart's baseline, closures."""
    import soundfile

    from expressive_speech.core import Settings, animate
    from expressive_speech.core.phonemes import load_phoneset

    phoneset = load_phoneset()
    rows: dict[tuple[str, str], list] = {}
    for u in human.utterances(group):
        script, utt = _utterance(u, phoneset, cache)
        duration = soundfile.info(str(u["wav"])).duration
        gold_rows = human.read_tsv(u["phones"])
        side = "check" if u["speaker"] in human.CHECK_SPEAKERS else "tune"
        for chart in charts:
            _, baseline, closed = CHARTS[chart]
            perf = animate(script, utt, Settings.make(rig=chart, fps=FPS))
            gold = gold_frames(gold_rows, duration, chart)
            shown = shown_frames(perf.tracks, len(gold), "X" if chart == "rhubarb" else "rest")
            rows.setdefault((chart, side), []).append(score_frames(gold, shown, baseline, closed))
    report = {}
    for chart in charts:
        for side in ("tune", "check"):
            if (chart, side) in rows:
                report[f"{chart}/{side}"] = _summary(rows[(chart, side)])
        if (chart, "tune") in rows and (chart, "check") in rows:
            report[f"{chart}/all"] = _summary(rows[(chart, "tune")] + rows[(chart, "check")])
    return report


def format_report(report: dict[str, dict]) -> str:
    lines = [f"{'chart/group':22} {'utt':>4} {'frames':>6} {'agree':>6} {'baseline':>8} {'strict':>6} "
             f"{'baseline':>8} {'closures':>8}"]
    for name, r in report.items():
        lines.append(f"{name:22} {r['utterances']:4d} {r['frames']:6d} {100 * r['agreement']:5.1f}% "
                     f"{100 * r['baseline']:7.1f}% {100 * r['strict']:5.1f}% {100 * r['strict_baseline']:7.1f}% "
                     f"{100 * r['closures']:7.1f}%")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--group", choices=("tune", "check", "all"), default="all")
    p.add_argument("--cache", type=Path, help="keep the aligned utterances here (outside the repository)")
    args = p.parse_args(argv)
    if not (DATA / "MANIFEST.tsv").exists():
        print(f"no human-speech data at {DATA}: nothing to score")
        return 0
    print(format_report(run(args.group, cache=args.cache)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
