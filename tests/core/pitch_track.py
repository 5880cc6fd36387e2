"""A small YIN pitch tracker (de Cheveigné & Kawahara 2002) and the voice measures the prosody tests compare."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FRAME, HOP = 0.040, 0.010          # seconds
F0_MIN, F0_MAX = 50.0, 600.0       # Hz
THRESHOLD = 0.15                   # YIN's absolute threshold on the cumulative mean normalised difference


def f0_track(samples: np.ndarray, sr: int) -> np.ndarray:
    """F0 in Hz of each voiced 10 ms frame (unvoiced and silent frames left out)."""
    x = np.asarray(samples, dtype=np.float64)
    w, hop = int(FRAME * sr), int(HOP * sr)
    tmin, tmax = int(sr / F0_MAX), int(sr / F0_MIN)
    if x.size < w + tmax:
        return np.zeros(0)
    starts = np.arange(0, x.size - w - tmax, hop)
    idx = starts[:, None] + np.arange(w + tmax)[None, :]
    frames = x[idx]
    loud = np.sqrt((frames[:, :w] ** 2).mean(axis=1)) > 0.02 * np.abs(x).max()
    frames = frames[loud]
    head = frames[:, :w]
    d = np.empty((frames.shape[0], tmax + 1))
    d[:, 0] = 0.0
    for tau in range(1, tmax + 1):
        diff = head - frames[:, tau:tau + w]
        d[:, tau] = (diff * diff).sum(axis=1)
    cum = np.cumsum(d[:, 1:], axis=1)
    cmnd = np.ones_like(d)
    cmnd[:, 1:] = d[:, 1:] * np.arange(1, tmax + 1) / np.maximum(cum, 1e-12)
    out = []
    for row in cmnd:
        below = np.flatnonzero(row[tmin:] < THRESHOLD)
        if below.size == 0:
            continue
        tau = tmin + below[0]
        while tau + 1 <= tmax and row[tau + 1] < row[tau]:  # walk down to the dip's minimum
            tau += 1
        if 1 <= tau < tmax:  # parabolic interpolation between the neighbours
            a, b, c = row[tau - 1], row[tau], row[tau + 1]
            shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
            out.append(sr / (tau + shift))
        else:
            out.append(sr / tau)
    return np.array(out)


@dataclass(frozen=True)
class VoiceMeasures:
    """What the ear hears of the prosody: F0 median and range (10th–90th percentile, Hz), duration (s), RMS."""

    f0_median: float
    f0_range: float
    duration: float
    rms: float


def measure(samples: np.ndarray, sr: int) -> VoiceMeasures:
    """The measures of one rendition; RMS over the samples louder than 1 % of the peak (pauses left out)."""
    f0 = f0_track(samples, sr)
    x = np.asarray(samples, dtype=np.float64)
    active = x[np.abs(x) > 0.01 * np.abs(x).max()]
    return VoiceMeasures(float(np.median(f0)), float(np.percentile(f0, 90) - np.percentile(f0, 10)),
                         x.size / sr, float(np.sqrt((active ** 2).mean())))


def change(base: VoiceMeasures, other: VoiceMeasures) -> dict[str, float]:
    """Relative change of each measure against ``base`` (0.1 = 10 % more)."""
    return {k: getattr(other, k) / getattr(base, k) - 1.0 for k in ("f0_median", "f0_range", "duration", "rms")}
