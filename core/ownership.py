"""Which word an engine's phoneme belongs to: a word the engine reported inside the word before gets its phones."""

from __future__ import annotations

from typing import Callable, Sequence

from .script import Script


def own_words(script: Script, symbols: Sequence, count: Callable[[str], int] | None = None) -> list:
    """``symbols`` (TimedSymbol: ipa, start, end, char) with their ``char`` moved where eSpeak reported a word a
    few characters early, inside the word before ("too much": ``much`` at a character of ``too``). A spoken
    word that no engine word starts in takes the last engine word of the word before, when that word got two
    or more engine words; when it got one (eSpeak says "in the", "out of", "that the" as one word), the word
    takes as many of its last phonemes as ``count`` (the word's own phonemes said alone) gives it, the word
    before keeping one at least. Every spoken word then has phones of its own and a duration."""
    out = list(symbols)
    groups: dict[int, list[int]] = {}   # script word → the distinct engine chars reported in it, in order
    for sym in out:
        if sym.ipa:
            chars = groups.setdefault(script.word_at(sym.char), [])
            if sym.char not in chars:
                chars.append(sym.char)
    moved: dict[int, int] = {}
    for w in range(1, len(script.words)):
        word = script.words[w]
        if w in groups or not any(ch.isalnum() for ch in word.text):
            continue
        prev = groups.get(w - 1, [])
        if len(prev) >= 2 and prev[-1] > script.words[w - 1].start:
            moved[prev.pop()] = word.start
            groups[w] = [word.start]
    if moved:
        out = [type(s)(s.ipa, s.start, s.end, moved.get(s.char, s.char)) if s.ipa else s for s in out]
    if count is None:
        return out
    w = len(script.words) - 1
    while w >= 1:       # right to left: in a run of joined words the last one takes the very end
        word = script.words[w]
        j = w - 1
        while j >= 0 and not groups.get(j):
            j -= 1
        if w in groups or not any(ch.isalnum() for ch in word.text) or j < 0:
            w -= 1
            continue
        char = groups[j][-1]
        idx = [k for k, sym in enumerate(out) if sym.ipa and sym.char == char]
        n = min(count(word.text), len(idx) - 1)
        if n > 0:
            for k in idx[-n:]:
                sym = out[k]
                out[k] = type(sym)(sym.ipa, sym.start, sym.end, word.start)
            groups[w] = [word.start]
        w -= 1
    return out
