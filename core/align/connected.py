"""Pronunciations of connected speech for the English first pass: weak forms of function words that CMUdict
lacks, offered beside the dictionary's for PocketSphinx's acoustic model to choose."""

from __future__ import annotations

from typing import Sequence

Pron = tuple[str, ...]

# the weak forms of function words CMUdict lacks ("had y'r", "bread 'n' butter", "cup o' tea"); on the human
# set's tuning speakers boundaries within 20 ms 85.9 → 86.4 %, word onset p90 33.1 → 31.8 ms, every speaker's
# within 20 ms and viseme agreement up or the same. Tried and dropped there (no gain or a mixed one): h dropped
# from he/him/his/her/had/has/have inside a line, t/d deleted from a final cluster before a consonant, t as a
# flapped d between vowels, syllabic n/l/m, d/t + y as jh/ch, a final consonant shared with the next word's
# first said once, a final t after a vowel dropped before a consonant, weak would/could/should/at/as/are/an/can/
# or/some/us/our
WEAK: dict[str, tuple[Pron, ...]] = {
    "and": (("ah", "n"), ("n",)), "of": (("ah",),), "them": (("ah", "m"),), "from": (("f", "er", "m"),),
    "for": (("f", "r"),), "you": (("y", "ah"),), "your": (("y", "er"),), "were": (("w", "r"),)}


def with_weak_forms(prons: Sequence[Pron], word: str) -> list[Pron]:
    """A token's pronunciations (the dictionary's, for ``word``) followed by its connected-speech forms; none is
    empty, so every word keeps a phone of its own, and a token nobody can say stays unsaid."""
    alts = list(prons)
    if alts:
        alts.extend(p for p in WEAK.get(word, ()) if p not in alts)
    return alts
