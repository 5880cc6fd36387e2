"""Recording conditions the human set is also scored under (tests/eval/human.py --condition): noise, mains hum and a
take recorded far too quietly, each made from the clean file, deterministically."""

from __future__ import annotations

import numpy as np

CONDITIONS = ("white20", "pink15", "hum", "quiet")


def _speech_level(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x[np.abs(x) > 0.02 * np.abs(x).max()] ** 2)))


def degrade(x: np.ndarray, sample_rate: int, condition: str, seed: int = 0) -> np.ndarray:
    """``x`` (mono float) under ``condition``: white20 / pink15 (white noise 20 dB, pink noise 15 dB under the
    speech), hum (50 Hz mains hum and its third harmonic, 20 dB under), quiet (45 dB down in a 16-bit file)."""
    rng = np.random.default_rng(seed)
    x = np.asarray(x, np.float64)
    level = _speech_level(x)
    if condition == "white20":
        y = x + rng.normal(0.0, level * 10 ** (-20 / 20), x.size)
    elif condition == "pink15":
        spec = np.fft.rfft(rng.normal(0.0, 1.0, x.size))
        f = np.fft.rfftfreq(x.size, 1.0 / sample_rate)
        spec[1:] /= np.sqrt(f[1:])
        spec[0] = 0.0
        n = np.fft.irfft(spec, x.size)
        y = x + n / n.std() * level * 10 ** (-15 / 20)
    elif condition == "hum":
        t = np.arange(x.size) / sample_rate
        y = x + 0.1 * level * (np.sin(2 * np.pi * 50 * t) + 0.5 * np.sin(2 * np.pi * 150 * t))
    elif condition == "quiet":
        y = np.round(x * 0.006 * 32767) / 32767
    else:
        raise ValueError(f"unknown condition {condition!r} (one of {', '.join(CONDITIONS)})")
    return np.clip(y, -1.0, 1.0).astype(np.float32)
