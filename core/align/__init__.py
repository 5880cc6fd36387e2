"""Forced alignment of audio to its transcript: English through PocketSphinx first (sphinx.py, english.py),
every language eSpeak speaks through ``align_transcript`` (transcript.py: the eSpeak reference warped onto the
audio); features, DTW, the reference and its warps, boundary rules and the re-segmentation pass each have a module."""

from __future__ import annotations

from .features import FRAME, RATE, Features, features, resample
from .reference import REFERENCE_VOICE, reference
from .transcript import CONFIDENCE_THRESHOLD, MISMATCH_MEDIAN, align_transcript

__all__ = ["CONFIDENCE_THRESHOLD", "FRAME", "Features", "MISMATCH_MEDIAN", "RATE", "REFERENCE_VOICE",
           "align_transcript", "features", "reference", "resample"]
