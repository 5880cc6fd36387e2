"""Alignment quality harness: eSpeak renditions with known phone times (other voices, rates, pitches, noise,
reverb, silences, a long pause, tempo/formant perturbation) aligned back; onset, boundary and viseme figures.

    python tests/eval/eval_align.py [--set ci|full|festival|festival-dev|festival-test|flite-test|voice-range]
                                    [--json out.json]

The Festival sets (another synthesizer; ground truth from its Word/Segment relations) run only where `festival`
is on PATH: tune on festival-dev (kal, ked diphone voices), report festival-test (slt, HTS) as held out. The
Flite set (a third synthesizer, three more speakers; its printed segment times) runs where `flite` is on PATH
and is never tuned on.
"""

from __future__ import annotations

import argparse
import difflib
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: make the repository importable as expressive_speech
    import os
    import tempfile
    import zlib

    root = Path(__file__).resolve().parents[2]
    link = Path(tempfile.gettempdir()) / f"es-eval-pkg-{zlib.crc32(str(root).encode()):08x}"
    link.mkdir(exist_ok=True)
    if not (link / "expressive_speech").exists():
        os.symlink(root, link / "expressive_speech", target_is_directory=True)
    sys.path.insert(0, str(link))

from expressive_speech.core import RuleBook, Settings, parse, speak  # noqa: E402
from expressive_speech.core.align import align_transcript, resample  # noqa: E402
from expressive_speech.core.align.boundaries import closure_onsets  # noqa: E402
from expressive_speech.core.align.features import RATE, raw_frames, resample_blocks  # noqa: E402
from expressive_speech.core.visemes import MOUTH_SHAPES  # noqa: E402

TEXTS = [
    "The quick brown fox jumps over the lazy dog.",
    "She sells sea shells by the sea shore, and the shells she sells are surely seashells.",
    "Could you please bring me a cup of warm milk before you leave for work tomorrow morning?",
    "Round the rugged rocks the ragged rascal ran, while everyone watched from the bridge.",
    "My grandmother kept seven yellow birds in a cage beside the kitchen window.",
    "Thank you for calling. Your appointment has been moved to Thursday at half past four.",
    "Big black bugs bleed blue blood, but baby bugs bleed pink blood.",
    "If the weather stays fine, we will walk along the river and have lunch at the old mill.",
]

# coarse viseme classes over the abstract mouth shapes
CLASS_OF = {"rest": "rest", "bmp": "closed", "fv": "lip-teeth", "oh": "round", "oohq": "round", "w": "round",
            "r": "round", "aah": "open", "bigaah": "open", "ee": "spread", "i": "spread", "eh": "spread",
            "dst": "tongue", "th": "tongue", "n": "tongue", "k": "tongue", "chjsh": "postalveolar"}


@dataclass(frozen=True)
class Case:
    voice: str
    rate: int
    pitch: int
    noise: str | None = None       # "white" | "pink"
    snr: float = 20.0
    reverb: float = 0.0            # RT60 in s
    speed: float = 1.0             # tempo + formant + pitch factor (resampling), like a different vocal tract
    lead: float = 0.6
    tail: float = 0.9
    pause: float = 1.2
    rate_out: int = 22050
    stereo: bool = False


SETS: dict[str, list[Case]] = {
    "clean-voices": [Case("en-us+f3", 150, 60), Case("en-gb", 200, 40), Case("en-us+m3", 130, 50),
                     Case("en-us+f4", 175, 75, rate_out=44100, stereo=True)],
    "noise-20dB": [Case("en-us+f2", 160, 55, "white"), Case("en-gb+m1", 185, 45, "pink"),
                   Case("en-us+m7", 140, 35, "pink", rate_out=16000)],
    "reverb+noise": [Case("en-us+f3", 170, 50, "pink", reverb=0.35), Case("en-gb", 140, 65, "white", reverb=0.25),
                     Case("en-us+m3", 210, 40, "pink", reverb=0.45, rate_out=48000)],
    "rates-120-220": [Case("en-us+f5", 120, 50, "white", reverb=0.2), Case("en-us+m2", 220, 60, "pink"),
                      Case("en-gb+f3", 200, 30, "pink", reverb=0.3)],
    "perturbed": [Case("en-us+f3", 160, 50, "pink", reverb=0.25, speed=0.9),
                  Case("en-gb+m3", 170, 50, "white", speed=1.1), Case("en-us", 175, 50, "pink", speed=1.15)],
}
CI = {"ci": [Case("en-us+f3", 150, 60, "pink", reverb=0.3), Case("en-gb", 210, 40, "white"),
             Case("en-us+m3", 125, 50, "pink", speed=0.92, rate_out=44100, stereo=True)]}
CI_TEXTS = TEXTS[:3]
# another synthesizer (optional: only where `festival` is on PATH): same perturbations; tune on dev, report test
FESTIVAL_SETS = {
    "festival-dev": [Case("festival:kal_diphone", 0, 0),
                     Case("festival:ked_diphone", 0, 0, "pink", reverb=0.25),
                     Case("festival:kal_diphone", 0, 0, "white", rate_out=44100, stereo=True),
                     Case("festival:ked_diphone", 0, 0, "pink", speed=1.08)],
    "festival-test": [Case("festival:cmu_us_slt_arctic_hts", 0, 0),
                      Case("festival:cmu_us_slt_arctic_hts", 0, 0, "pink", reverb=0.25),
                      Case("festival:cmu_us_slt_arctic_hts", 0, 0, "white", rate_out=16000),
                      Case("festival:cmu_us_slt_arctic_hts", 0, 0, "pink", speed=0.93)],
}


def pink(n: int, rng: np.random.Generator) -> np.ndarray:
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.arange(spec.size, dtype=float)
    f[0] = 1.0
    return np.fft.irfft(spec / np.sqrt(f), n)


def reverb(x: np.ndarray, sr: int, rt60: float, rng: np.random.Generator) -> np.ndarray:
    """Exponentially decaying noise impulse response, convolved by FFT; direct sound kept."""
    n = int(sr * rt60 * 1.2)
    t = np.arange(n) / sr
    ir = rng.standard_normal(n) * np.exp(-6.9 * t / rt60)
    ir *= 0.35 / np.sqrt((ir ** 2).sum())
    ir[0] = 1.0
    m = x.size + n - 1
    size = 1 << (m - 1).bit_length()
    return np.fft.irfft(np.fft.rfft(x, size) * np.fft.rfft(ir, size), size)[:x.size]


FESTIVAL = "festival:"  # Case.voice prefix: a Festival voice (another synthesizer), e.g. "festival:kal_diphone"
# Festival's English phone sets (radio / mrpa) → our ids, for the viseme classes and the boundary figures
FESTIVAL_PHONES = {"pau": "sil", "h#": "sil", "#": "sil", "axr": "er", "el": "l", "em": "m", "en": "n",
                   "hv": "hh", "ix": "ih", "ux": "uw", "nx": "n", "zh": "zh", "@": "ax", "@@": "er", "a": "ae",
                   "aa": "aa", "ai": "ay", "au": "aw", "e": "eh", "e@": "eh", "ei": "ey", "i": "ih", "i@": "iy",
                   "ii": "iy", "o": "ao", "oi": "oy", "oo": "ao", "ou": "ow", "u": "uh", "u@": "uw", "uu": "uw",
                   "uh": "ah", "y": "y", "j": "y", "h": "hh", "dx": "dx"}
FLITE_SETS = {"flite-test": [Case("flite:rms", 0, 0), Case("flite:awb", 0, 0, "pink", reverb=0.25),
                             Case("flite:slt", 0, 0, "white", rate_out=44100, stereo=True),
                             Case("flite:rms", 0, 0, "pink", speed=0.93)]}
# voices far from eSpeak's: held-out voices played faster or slower (formants, pitch and tempo all scale): a
# child's vocal tract (female ×1.25–1.3), a very deep voice (×0.75), fast male speech (×1.3), slow female (×0.8)
RANGE_SETS = {"child-like": [Case("festival:cmu_us_slt_arctic_hts", 0, 0, speed=1.25),
                             Case("flite:slt", 0, 0, "pink", speed=1.3)],
              "deep-fast-slow": [Case("flite:awb", 0, 0, speed=0.75), Case("festival:kal_diphone", 0, 0, speed=1.3),
                                 Case("festival:cmu_us_slt_arctic_hts", 0, 0, speed=0.8)]}
# dev voices (anything may be tuned on these) and a held-out test voice (report only)
FESTIVAL_DEV = ("kal_diphone", "ked_diphone")
FESTIVAL_TEST = ("cmu_us_slt_arctic_hts",)


def festival_available() -> bool:
    import shutil

    return shutil.which("festival") is not None


def festival_synth(text: str, voice: str, phoneset) -> tuple[np.ndarray, int, list, list]:
    """Festival renders ``text``: samples, rate, phones (id, start, end, word) and word starts from its relations."""
    import subprocess
    import tempfile

    import soundfile as sf

    clean = text.replace("\\", " ").replace('"', " ")
    with tempfile.TemporaryDirectory() as tmp:
        wav = Path(tmp) / "f.wav"
        scm = (f'(voice_{voice})(set! utt (Utterance Text "{clean}"))(utt.synth utt)'
               f'(utt.save.wave utt "{wav}" \'riff)'
               '(mapcar (lambda (w) (format t "W %s %f\\n" (item.name w) (item.feat w "word_start"))) '
               "(utt.relation.items utt 'Word))"
               '(mapcar (lambda (s) (format t "S %s %f %f %s\\n" (item.name s) (item.feat s "segment_start") '
               '(item.feat s "end") (item.feat s "R:SylStructure.parent.parent.name"))) '
               "(utt.relation.items utt 'Segment))")
        out = subprocess.run(["festival", "-b", "--pipe"], input=scm, capture_output=True, text=True,
                             timeout=120).stdout
        x, sr = sf.read(str(wav), dtype="float64")
    if x.ndim == 2:
        x = x.mean(axis=1)
    words = [float(line.split()[2]) for line in out.splitlines() if line.startswith("W ")]
    starts = np.array(words)
    phones = []
    for line in out.splitlines():
        if not line.startswith("S "):
            continue
        _, name, start, end = line.split()[:4]
        ph = FESTIVAL_PHONES.get(name, name)
        ph = ph if ph in phoneset.ids else (phoneset.canonical(ph) or "sil")
        word = None if ph == "sil" else max(int(np.searchsorted(starts, float(start) + 1e-6)) - 1, 0)
        phones.append((ph, float(start), float(end), word))
    return x, int(sr), phones, words


FLITE = "flite:"  # Case.voice prefix: a Flite voice (CMU Flite, clustergen/diphone), e.g. "flite:rms"
# held out entirely: never tuned on, reported only (third synthesizer, three more speakers)
FLITE_TEST = ("rms", "awb", "slt")


def flite_available() -> bool:
    import shutil

    return shutil.which("flite") is not None


def flite_synth(text: str, voice: str, rules) -> tuple[np.ndarray, int, list, list]:
    """Flite renders ``text``: samples, rate, phones (id, start, end, word) and word starts. Flite prints its
    segments' end times but not its words: a segment's word is that of the eSpeak phone it matches (same
    phone id, in order); a word whose first phone has no match has no start (None) and is not scored."""
    import subprocess
    import tempfile

    import soundfile as sf

    with tempfile.TemporaryDirectory() as tmp:
        wav = Path(tmp) / "f.wav"
        out = subprocess.run(["flite", "-voice", voice, "-psdur", "-t", text, "-o", str(wav)],
                             capture_output=True, text=True, timeout=120).stdout
        x, sr = sf.read(str(wav), dtype="float64")
    if x.ndim == 2:
        x = x.mean(axis=1)
    phones, t0 = [], 0.0
    for item in out.split():
        name, _, end = item.rpartition(":")
        ph = FESTIVAL_PHONES.get(name, name)
        ph = ph if ph in rules.phoneset.ids else (rules.phoneset.canonical(ph) or "sil")
        phones.append([ph, t0, float(end), None])
        t0 = float(end)
    script, ours = speak(text, Settings(), rules)
    mine = [p for p in ours.phones if p.phone != "sil"]
    theirs = [i for i, p in enumerate(phones) if p[0] != "sil"]
    sm = difflib.SequenceMatcher(a=[p.phone for p in mine], b=[phones[i][0] for i in theirs], autojunk=False)
    for blk in sm.get_matching_blocks():
        for k in range(blk.size):
            phones[theirs[blk.b + k]][3] = mine[blk.a + k].word
    # unmatched segments take the word of the segment before (inside a word) or stay wordless at a gap
    for i in range(1, len(phones)):
        if phones[i][0] != "sil" and phones[i][3] is None and phones[i - 1][0] != "sil":
            phones[i][3] = phones[i - 1][3]
    first = {}
    for k, p in enumerate(mine):
        first.setdefault(p.word, k)
    matched = {blk.a + k: theirs[blk.b + k] for blk in sm.get_matching_blocks() for k in range(blk.size)}
    words = [phones[matched[first[w]]][1] if w in first and first[w] in matched else None
             for w in range(len(script.words))]
    return x, int(sr), [tuple(p) for p in phones], words


_FESTIVAL_CACHE: dict = {}


def clean_energy(x: np.ndarray, sr: int) -> np.ndarray:
    """5 ms frame energies (dB) of the undegraded rendition, as the aligner computes them."""
    n16 = int(round(x.size * RATE / sr))
    return raw_frames(resample_blocks(x.astype(np.float32), sr, RATE), n16)[1]


def render(text: str, case: Case, rules, seed: int):
    """Ground-truth (phones, words) in output time and the degraded audio."""
    rng = np.random.default_rng(seed)
    if case.voice.startswith((FESTIVAL, FLITE)):
        script = parse(text)
        key = (text, case.voice)
        if key not in _FESTIVAL_CACHE:
            _FESTIVAL_CACHE[key] = (festival_synth(text, case.voice[len(FESTIVAL):], rules.phoneset)
                                    if case.voice.startswith(FESTIVAL) else
                                    flite_synth(text, case.voice[len(FLITE):], rules))
        x, sr, phones, words = _FESTIVAL_CACHE[key]
        x, phones, words = x.copy(), list(phones), list(words)
    else:
        script, utt = speak(text, Settings(voice=case.voice, rate=case.rate, pitch=case.pitch), rules)
        sr = utt.sample_rate
        x = utt.samples.astype(np.float64)
        phones = [(p.phone, p.start, p.end, p.word) for p in utt.phones]
        # the labelling convention of speech corpora and other synthesizers (and of the lips): a stop starts
        # with its closure, which eSpeak leaves in the phone before (it times stops from the release)
        starts = closure_onsets([p[:3] for p in phones], clean_energy(x, sr))
        phones = [(ph, float(s0), float(starts[i + 1]) if i + 1 < len(phones) else e, w)
                  for i, ((ph, _, e, w), s0) in enumerate(zip(phones, starts))]
        first = {}
        for ph, s0, _, w in phones:
            if w is not None and w not in first:
                first[w] = s0
        words = [first.get(i, w.start) for i, w in enumerate(utt.words)]
    if not phones or phones[0][1] > 0:
        phones.insert(0, ("sil", 0.0, phones[0][1] if phones else x.size / sr, None))
    # a long pause before the middle word (the nearest one with a known start)
    known = [i for i, t in enumerate(words) if t is not None]
    k = min(known, key=lambda i: abs(i - len(words) // 2))
    at = words[k]
    cut = int(round(at * sr))
    x = np.concatenate((x[:cut], np.zeros(int(case.pause * sr)), x[cut:]))
    shift = int(case.pause * sr) / sr

    def moved(t):
        return t + shift if t >= at - 1e-9 else t

    phones = [(ph, moved(s), moved(e) if e > at + 1e-9 else e, w) for ph, s, e, w in phones]
    # the split phone (a pause ending at `at`) stays contiguous: fill the gap with silence
    fixed = []
    for ph, s, e, w in phones:
        if fixed and s > fixed[-1][2] + 1e-9:
            fixed.append(("sil", fixed[-1][2], s, None))
        fixed.append((ph, s, e, w))
    phones = fixed
    words = [None if t is None else moved(t) for t in words]
    lead, tail = int(case.lead * sr), int(case.tail * sr)
    x = np.concatenate((np.zeros(lead), x, np.zeros(tail)))
    phones = [("sil", 0.0, case.lead, None)] + [(ph, s + case.lead, e + case.lead, w) for ph, s, e, w in phones]
    phones.append(("sil", phones[-1][2], x.size / sr, None))
    words = [None if t is None else t + case.lead for t in words]
    if case.speed != 1.0:  # play faster/slower: tempo, pitch and formants all scale
        x = resample(x.astype(np.float32), int(round(sr * case.speed)), sr).astype(np.float64)
        phones = [(ph, s / case.speed, e / case.speed, w) for ph, s, e, w in phones]
        words = [None if t is None else t / case.speed for t in words]
    if case.reverb:
        x = reverb(x, sr, case.reverb, rng)
    if case.noise:
        speech_power = np.mean(x[np.abs(x) > 1e-4] ** 2)
        noise = rng.standard_normal(x.size) if case.noise == "white" else pink(x.size, rng)
        noise *= np.sqrt(speech_power / 10 ** (case.snr / 10) / np.mean(noise ** 2))
        x = x + noise
    x = x / max(np.abs(x).max(), 1e-9) * 0.8
    out = x.astype(np.float32)
    if case.rate_out != sr:
        out = resample(out, sr, case.rate_out)
    if case.stereo:
        out = np.stack((out, 0.7 * out), axis=1)
    return script, out, case.rate_out, phones, words


def viseme_class(phone: str, frac: float, visemes) -> str:
    if phone == "sil":
        return "rest"
    acc = 0.0
    for seg in visemes.recipe(phone):
        acc += seg.fraction
        if frac < acc + 1e-9:
            break
    w = seg.weights
    return CLASS_OF[MOUTH_SHAPES[int(np.argmax(w))]] if w.max() > 0 else "rest"


def frame_classes(phones, duration: float, fps: float, visemes) -> list[str]:
    starts = np.array([p[1] for p in phones])
    out = []
    for t in np.arange(0.0, duration, 1.0 / fps):
        k = max(int(np.searchsorted(starts, t, side="right")) - 1, 0)
        ph, s, e = phones[k][0], phones[k][1], phones[k][2]
        out.append(viseme_class(ph, (t - s) / (e - s) if e > s else 0.0, visemes))
    return out


def evaluate_case(text: str, case: Case, rules, seed: int) -> dict:
    script, audio, sr, gt_phones, gt_words = render(text, case, rules, seed)
    if len(gt_words) != len(script.words):  # another synthesizer may tokenise differently: not comparable
        return None
    mono = audio.mean(axis=1) if audio.ndim == 2 else audio
    t0 = time.perf_counter()
    utt = align_transcript(mono, sr, script, rules.phoneset)
    conf = [w.confidence for w, g in zip(utt.words, gt_words) if g is not None]
    elapsed = time.perf_counter() - t0
    signed = [w.start - g for w, g in zip(utt.words, gt_words) if g is not None]
    onset = [abs(d) for d in signed]
    a = [(p.phone, p.start) for p in utt.phones if p.phone != "sil"]
    g = [(p[0], p[1]) for p in gt_phones if p[0] != "sil"]
    sm = difflib.SequenceMatcher(a=[x[0] for x in a], b=[x[0] for x in g], autojunk=False)
    boundary = [abs(a[blk.a + i][1] - g[blk.b + i][1]) for blk in sm.get_matching_blocks() for i in range(blk.size)]
    duration = mono.size / sr
    ours = frame_classes([(p.phone, p.start, p.end) for p in utt.phones], duration, 30.0, rules.visemes)
    theirs = frame_classes(gt_phones, duration, 30.0, rules.visemes)
    n = min(len(ours), len(theirs))
    agree = sum(x == y for x, y in zip(ours[:n], theirs[:n]))
    return {"onset": onset, "signed": signed, "boundary": boundary, "agree": agree, "frames": n, "audio": duration,
            "elapsed": elapsed, "confidence": list(conf)}


def run(sets: dict[str, list[Case]], texts: list[str], rules=None) -> dict[str, dict]:
    rules = rules or RuleBook.load()
    report = {}
    for name, cases in sets.items():
        onset, boundary, agree, frames, audio, elapsed, conf, signed = [], [], 0, 0, 0.0, 0.0, [], []
        for ci, case in enumerate(cases):
            for ti, text in enumerate(texts):
                r = evaluate_case(text, case, rules, seed=1000 * ci + ti)
                if r is None:
                    continue
                onset += r["onset"]
                signed += r["signed"]
                boundary += r["boundary"]
                agree += r["agree"]
                frames += r["frames"]
                audio += r["audio"]
                elapsed += r["elapsed"]
                conf += r["confidence"]
        on, bd = np.array(onset) * 1000, np.array(boundary) * 1000
        report[name] = {"onset_median_ms": float(np.median(on)), "onset_p90_ms": float(np.percentile(on, 90)),
                        "onset_signed_median_ms": float(np.median(signed) * 1000),
                        "boundary_median_ms": float(np.median(bd)), "boundary_p90_ms": float(np.percentile(bd, 90)),
                        "viseme_agreement": agree / frames, "words": len(onset), "boundaries": len(boundary),
                        "audio_s": audio, "speed_x": audio / elapsed, "confidence_median": float(np.median(conf))}
    return report


def format_report(report: dict[str, dict]) -> str:
    lines = [f"{'set':16} {'words':>5} {'onset med':>9} {'p90':>6} {'phone bd med':>12} {'p90':>6} "
             f"{'viseme':>7} {'conf':>5} {'speed':>6} {'bias':>6}"]
    for name, r in report.items():
        lines.append(f"{name:16} {r['words']:5d} {r['onset_median_ms']:7.1f}ms {r['onset_p90_ms']:4.1f}ms "
                     f"{r['boundary_median_ms']:10.1f}ms {r['boundary_p90_ms']:4.1f}ms "
                     f"{100 * r['viseme_agreement']:6.1f}% {r['confidence_median']:5.2f} {r['speed_x']:5.0f}× {r['onset_signed_median_ms']:+5.1f}ms")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--set", choices=("ci", "full", "festival", "festival-dev", "festival-test", "flite-test",
                                     "voice-range"), default="full")
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    if args.set in ("flite-test", "voice-range"):
        if not (flite_available() and festival_available()):
            print("flite or festival is not on PATH: the set is skipped")
            return 0
        report = run(FLITE_SETS if args.set == "flite-test" else RANGE_SETS, TEXTS)
    elif args.set.startswith("festival"):
        if not festival_available():
            print("festival is not on PATH: the Festival sets are skipped")
            return 0
        sets = FESTIVAL_SETS if args.set == "festival" else {args.set: FESTIVAL_SETS[args.set]}
        report = run(sets, TEXTS)
    else:
        report = run(CI, CI_TEXTS) if args.set == "ci" else run(SETS, TEXTS)
    print(format_report(report))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
