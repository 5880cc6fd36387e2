"""Alignment: resampling, features, the banded DTW against a full one, pauses, confidence."""

import numpy as np
import pytest

from expressive_speech.core import AudioError, RuleBook, Settings, SpeechError, parse, speak
from expressive_speech.core.align import align_transcript, features, resample
from expressive_speech.core.align.boundaries import closure_onsets
from expressive_speech.core.align.dtw import _band_dtw, dtw
from expressive_speech.core.align.features import FRAME, N_CEPS
from expressive_speech.core.align.reference import CHUNK_CHARS, _chunks
from expressive_speech.core.align.transcript import CONFIDENCE_THRESHOLD, MISMATCH_MEDIAN, MISMATCH_SHARE, _fit_pauses
from expressive_speech.core.align.warp import Alignment


@pytest.fixture(scope="module")
def rules():
    return RuleBook.load()


def test_resample_keeps_a_tone_and_the_length():
    sr = 44100
    t = np.arange(sr) / sr
    x = np.sin(2 * np.pi * 440 * t).astype(np.float32)
    y = resample(x, sr, 16000)
    assert y.size == 16000
    ref = np.sin(2 * np.pi * 440 * np.arange(16000) / 16000)
    assert np.abs(y[200:-200] - ref[200:-200]).max() < 0.02


def test_resample_48k_keeps_a_tone_across_its_blocks():
    sr = 48000
    t = np.arange(5 * sr) / sr   # 240 000 samples: four blocks
    y = resample(np.sin(2 * np.pi * 440 * t).astype(np.float32), sr, 16000)
    assert y.size == 80000
    ref = np.sin(2 * np.pi * 440 * np.arange(80000) / 16000)
    assert np.abs(y[200:-200] - ref[200:-200]).max() < 0.02


def _largest_prime_factor(n):
    f, top = 2, 1
    while n > 1:
        while n % f == 0:
            n, top = n // f, f
        f += 1
    return top


@pytest.mark.parametrize("sr", [8000, 11025, 12000, 22050, 24000, 32000, 44100, 48000, 88200, 96000, 192000])
def test_resampling_blocks_have_fast_fft_lengths(sr):
    """48 kHz blocks were 3 · 13 · 1733 samples long: numpy's FFT then takes ~15x longer (58 ms for a 3 s line)."""
    from math import gcd

    from expressive_speech.core.align.features import _block

    g = gcd(sr, 16000)
    p, q = 16000 // g, sr // g
    core, margin = _block(p, q)
    n = core + 2 * margin
    assert core % q == 0 and margin % q == 0 and margin >= 1024 and 60000 < core < 70000
    assert _largest_prime_factor(n) <= 11 and _largest_prime_factor(n * p // q) <= 11


def test_features_are_normalised_and_find_the_silence():
    sr = 16000
    rng = np.random.default_rng(0)
    x = np.concatenate((np.zeros(sr), rng.standard_normal(sr) * 0.3, np.zeros(sr))).astype(np.float32)
    f = features(x, sr)

    def k(t):
        return int(round(t / FRAME))

    assert f.frames == k(3.0) and f.mfcc.shape == (k(3.0), 2 * N_CEPS)
    assert not f.speech[:k(0.9)].any() and f.speech[k(1.1):k(1.9)].all() and not f.speech[k(2.1):].any()
    assert np.abs(f.mfcc[f.speech, :N_CEPS].mean(axis=0)).max() < 1e-3


def _full_dtw(a, b):
    n, m = len(a), len(b)
    c = np.linalg.norm(a[:, None] - b[None], axis=2)
    d = np.full((n + 1, m + 1), np.inf)
    d[0, 0] = 0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            d[i, j] = c[i - 1, j - 1] + min(d[i - 1, j - 1], d[i - 1, j], d[i, j - 1])
    return d[n, m]


def test_banded_dtw_finds_the_optimal_path_when_unconstrained():
    rng = np.random.default_rng(1)
    a, b = rng.standard_normal((40, 3)), rng.standard_normal((55, 3))
    pi, pj, pc = _band_dtw(a, b, np.zeros(40, np.int64), np.full(40, 55, np.int64), 0.0)
    assert pi[0] == 0 and pj[0] == 0 and pi[-1] == 39 and pj[-1] == 54
    steps = np.stack((np.diff(pi), np.diff(pj)), 1)
    assert ((steps >= 0) & (steps <= 1)).all() and (steps.sum(1) >= 1).all()
    assert pc.sum() == pytest.approx(_full_dtw(a, b), rel=1e-5)


def test_multiscale_dtw_follows_a_known_warp():
    rng = np.random.default_rng(2)
    base = np.cumsum(rng.standard_normal((3000, 4)), axis=0) * 0.1
    warp = np.clip((np.arange(4500) / 1.5 + 40 * np.sin(np.arange(4500) / 300)).astype(int), 0, 2999)
    pi, pj, _ = dtw(base[warp], base)
    assert np.median(np.abs(pj - warp[pi])) <= 1


def test_alignment_of_another_voice_with_a_long_pause(rules):
    text = "Round the rugged rocks the ragged rascal ran, while everyone watched."
    script, gt = speak(text, Settings(voice="en-us+f3", rate=140, pitch=65), rules)
    sr = gt.sample_rate
    k = 5
    cut = int(gt.words[k].start * sr)
    x = np.concatenate((np.zeros(sr), gt.samples[:cut], np.zeros(sr), gt.samples[cut:], np.zeros(sr // 2)))
    utt = align_transcript(x, sr, script, rules.phoneset)
    truth = [w.start + 1.0 + (1.0 if i >= k else 0.0) for i, w in enumerate(gt.words)]
    err = np.abs(np.array([w.start for w in utt.words]) - truth)
    # the truth here is eSpeak's own event times; the aligner places boundaries by the labelled-speech
    # convention, about 11 ms before eSpeak's events (README), so the median sits near 18 ms
    assert np.median(err) < 0.03 and err.max() < 0.08
    assert any(p.phone == "sil" and p.start <= truth[k] - 0.9 and p.end >= truth[k] - 0.05 for p in utt.phones)
    assert utt.phones[0].phone == "sil" and utt.phones[0].end >= 0.95
    assert all(0 <= w.confidence <= 1 for w in utt.words)
    assert utt.phones[-1].end == pytest.approx(x.size / sr)


def test_a_wrong_transcript_gives_low_confidence_and_a_warning(rules):
    _, gt = speak("My grandmother kept seven yellow birds in a cage beside the kitchen window.", Settings(), rules)
    wrong = parse("Thank you for calling, your appointment has been moved to Thursday at half past four.")
    utt = align_transcript(gt.samples, gt.sample_rate, wrong, rules.phoneset)
    conf = np.array([w.confidence for w in utt.words])
    # (its median is 0.31 since "has been" got their own phones; 7 of its 15 words are below the threshold)
    assert np.median(conf) < MISMATCH_MEDIAN or np.mean(conf < CONFIDENCE_THRESHOLD) >= MISMATCH_SHARE, conf
    assert any("may not match" in w for w in utt.warnings)


def test_silence_only_is_an_audio_error(rules):
    with pytest.raises(AudioError, match="silence only"):
        align_transcript(np.zeros(22050, np.float32), 22050, parse("hello"), rules.phoneset)


def test_a_stop_starts_at_its_closure_not_at_eSpeak_s_release():
    # vowel 0.00–0.30 s whose last 60 ms are the closure's silence, then the stop's release event at 0.30
    energy = np.full(int(round(0.6 / FRAME)), 20.0, np.float32)
    energy[int(round(0.24 / FRAME)):int(round(0.30 / FRAME))] = -60.0
    phones = [("aa", 0.0, 0.30), ("k", 0.30, 0.40), ("s", 0.40, 0.60)]
    starts = closure_onsets(phones, energy)
    assert starts[0] == 0.0 and abs(starts[1] - 0.24) < 1e-9 and starts[2] == 0.40
    # after silence there is no closure to see: left where it is; nor is a non-stop moved
    assert closure_onsets([("sil", 0.0, 0.3), ("k", 0.3, 0.4)], energy)[1] == 0.3
    assert closure_onsets([("aa", 0.0, 0.3), ("s", 0.3, 0.4)], energy)[1] == 0.3


def test_too_short_audio_and_a_wordless_transcript_are_clear_errors(rules):
    _, gt = speak("Hello there.", Settings(), rules)
    with pytest.raises(AudioError, match="too short"):
        align_transcript(gt.samples[:gt.sample_rate // 50], gt.sample_rate, parse("Hello"), rules.phoneset)
    for text in ("...", "— …", "(...)"):
        with pytest.raises(SpeechError, match="no words|nothing to speak"):
            align_transcript(gt.samples, gt.sample_rate, parse(text), rules.phoneset)


def test_an_unpunctuated_transcript_is_spoken_in_pieces():
    text = "and then we went on " * 400
    chunks = _chunks(text)
    assert chunks[0][0] == 0 and chunks[-1][1] == len(text)
    assert all(a[1] == b[0] for a, b in zip(chunks, chunks[1:]))
    assert max(e - s for s, e in chunks) <= 2 * CHUNK_CHARS
    assert all(text[e - 1] == " " for _, e in chunks[:-1])  # cut between words


def test_a_phone_the_warp_maps_into_a_pause_is_kept():
    # word 1 ("k ae t") after a pause 1.0–1.5 s: the warp put its k at 1.44–1.47, inside the pause's edge
    labels = [("sil", "", None, None), ("ax", "", 0, None), ("sil", "", None, None), ("k", "", 1, None),
              ("ae", "", 1, None), ("t", "", 1, None), ("sil", "", None, None)]
    times = np.array([0.0, 0.5, 1.0, 1.44, 1.47, 1.7, 1.8, 3.0])
    al = Alignment(times, np.ones(2), ((0.0, 0.5), (1.0, 1.5), (1.8, 3.0)), (0.5, 1.8))
    out = _fit_pauses(labels, times, al, 3.0)
    ids = [lab[0] for lab, _, _ in out]
    assert ids == ["sil", "ax", "sil", "k", "ae", "t", "sil"]
    assert all(e > s for _, s, e in out)
