"""Rig presets (presets/rigs/*.toml): a linear map from abstract shapes to a rig's shape-key names,
tolerant name matching, and detection of the preset that fits a mesh's shape keys.

A preset may also have a ``[phones]`` table: phone → the rig's own shape (a key name, a table of key
weights, or a transition ``[{shapes = "E", fraction = 0.6}, {shapes = "B", fraction = 0.4}]``). Those
phones show it instead of their abstract mouth shapes: a 2D mouth chart (Rhubarb, Preston Blair) keeps
its documented meaning where the linear map of the 16 abstract shapes cannot give it."""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, NamedTuple

import numpy as np

from .errors import RuleError
from .expressions import EXPRESSION_SHAPES
from .gesture_rules import GESTURE_CHANNELS
from .rulefile import RIGS_DIR, Checker, read_toml
from .visemes import MOUTH_SHAPES, PAPER_NAMES, Segment

ABSTRACT_CHANNELS = MOUTH_SHAPES + EXPRESSION_SHAPES + GESTURE_CHANNELS  # gestures: brows and gaze
CHANNEL_INDEX = {name: i for i, name in enumerate(ABSTRACT_CHANNELS)}
DEFAULT_RIG = "facegen"
BLINK_SIDES = ("left", "right")

# What tools put in front of a shape-key name: a Maya/FBX namespace ("Head:") or blendShape node
# ("blendShape1."), then a category word. The category must be followed by a separator or a capital
# ("PhonemeAah"), so a key that merely starts with the letters (e.g. "visemeless") is left alone.
_CONTAINER = re.compile(r"^(?:[^:|]*[:|])+|^blend_?shapes?\d*\.", re.IGNORECASE)
_CATEGORY = re.compile(r"^(?i:vrc[._ ]v|vrc|phonemes?|expressions?|visemes?)(?:[\s._\-,]+|(?=[A-Z]))")


def normalise_name(name: str) -> str:
    """A shape-key name folded for matching: no namespace or category prefix (``Phoneme``, ``Expression``,
    ``viseme``, ``vrc.v_``), no case, no separators, ``Left``/``Right`` suffixes as ``l``/``r``.

    ``Phoneme_B,M,P`` → ``bmp``, ``Expression-SmileOpen`` → ``smileopen``, ``Viseme PP`` → ``pp``,
    ``vrc.v_aa`` → ``aa``, ``eyeBlink_L`` and ``eyeBlinkLeft`` → ``eyeblinkl``.
    """
    text = _CONTAINER.sub("", name.strip()) or name.strip()
    stripped = _CATEGORY.sub("", text)
    if any(c.isalnum() for c in stripped):
        text = stripped
    folded = "".join(c for c in text.casefold() if c.isalnum())
    for word, letter in (("left", "l"), ("right", "r")):
        if folded.endswith(word) and len(folded) > len(word):
            return folded[: -len(word)] + letter
    return folded


class _MeshNames:
    """A mesh's shape-key names, looked up exactly, then case-insensitively, then normalised."""

    def __init__(self, names: Iterable[str]):
        self.names = [n for n in dict.fromkeys(names) if isinstance(n, str) and n]
        self.exact = set(self.names)
        self.folded: dict[str, str] = {}
        self.normal: dict[str, str] = {}
        for n in self.names:  # the first of several equal spellings wins: mesh order is the user's order
            self.folded.setdefault(n.casefold(), n)
            self.normal.setdefault(normalise_name(n), n)

    def find(self, spellings: tuple[str, ...]) -> tuple[str | None, bool]:
        """The mesh key for the first spelling that matches, and whether it matched without normalising."""
        for s in spellings:
            if s in self.exact:
                return s, True
        for s in spellings:
            if s.casefold() in self.folded:
                return self.folded[s.casefold()], True
        for s in spellings:
            hit = self.normal.get(normalise_name(s))
            if hit is not None:
                return hit, False
        return None, False


@dataclass(frozen=True)
class RigPreset:
    name: str
    keys: tuple[str, ...]         # the rig's shape-key names, in output order
    matrix: np.ndarray            # len(ABSTRACT_CHANNELS) × len(keys)
    blink: dict[str, str]
    description: str = ""
    file: str = ""
    id: str = ""
    aliases: dict[str, tuple[str, ...]] = field(default_factory=dict)  # key → other spellings of it
    # phone → its segments with weights over ``keys`` (the [phones] table); shown instead of the abstract shapes
    phones: dict[str, tuple[Segment, ...]] = field(default_factory=dict)

    def unmapped(self) -> list[str]:
        """Abstract shapes that drive no shape key on this rig."""
        return [ABSTRACT_CHANNELS[i] for i in np.flatnonzero(~self.matrix.any(axis=1))]

    def wanted(self) -> tuple[str, ...]:
        """Every shape key the preset can drive: the mapped keys, then the blink keys."""
        return tuple(dict.fromkeys(self.keys + tuple(self.blink.values())))

    def match(self, shape_key_names: Iterable[str]) -> dict[str, str]:
        """Preset key → the mesh's shape-key name for it (exact, alias, or by :func:`normalise_name`)."""
        return {k: v for k, (v, _) in self._lookup(_MeshNames(shape_key_names)).items()}

    def _lookup(self, mesh: _MeshNames) -> dict[str, tuple[str, bool]]:
        found = {}
        for key in self.wanted():
            hit, exact = mesh.find((key,) + self.aliases.get(key, ()))
            if hit is not None:
                found[key] = (hit, exact)
        return found

    def bind(self, shape_key_names: Iterable[str]) -> "RigPreset":
        """This preset with its keys renamed to the mesh's own names; keys the mesh lacks are dropped, so the
        abstract shapes that only drove them show up as missing in the tracks."""
        found = self.match(shape_key_names)
        keys = list(dict.fromkeys(found[k] for k in self.keys if k in found))
        matrix = np.zeros((len(ABSTRACT_CHANNELS), len(keys)))
        for c, key in enumerate(self.keys):
            if key in found:
                matrix[:, keys.index(found[key])] += self.matrix[:, c]  # two preset keys on one mesh key add up
        blink = {side: found[key] for side, key in self.blink.items() if key in found}
        phones = {}
        for phone, segments in self.phones.items():
            bound = []
            for seg in segments:
                w = np.zeros(len(keys))
                for c, key in enumerate(self.keys):
                    if key in found:
                        w[keys.index(found[key])] += seg.weights[c]
                bound.append(Segment(seg.fraction, w))
            phones[phone] = tuple(bound)
        return replace(self, keys=tuple(keys), matrix=matrix, blink=blink, aliases={}, phones=phones)


class RigMatch(NamedTuple):
    """How well a preset fits a mesh: ``preset`` name, ``mapped`` preset key → mesh key, ``wanted`` preset
    keys (mapped + blink), ``missing`` wanted keys the mesh lacks."""

    preset: str
    mapped: dict[str, str]
    wanted: tuple[str, ...]
    missing: tuple[str, ...]

    @property
    def score(self) -> int:
        return len(self.mapped)


def rig_from_data(data: dict, file: str, default_name: str) -> RigPreset:
    top = Checker(file)
    top.only(data, {"name", "description", "shapes", "blink", "aliases", "phones"})
    shapes = top.table(top.get(data, "shapes", dict), "shapes")
    check = Checker(file, "shapes")
    keys: list[str] = []
    entries: list[tuple[int, str, float]] = []
    for abstract, value in shapes.items():
        name = PAPER_NAMES.get(abstract, abstract)
        if name not in CHANNEL_INDEX:
            raise check.error(f"unknown abstract shape; expected one of {', '.join(ABSTRACT_CHANNELS)}", abstract)
        table = {value: 1.0} if isinstance(value, str) else value
        if not isinstance(table, dict) or not table or not all(isinstance(k, str) and k for k in table):
            raise check.error("expected a shape-key name or a table of shape-key weights", abstract)
        for key, weight in table.items():
            if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not -1 <= weight <= 1:
                raise check.error(f"weight of {key!r} must be a number in [-1, 1], got {weight!r}", abstract)
            if key not in keys:
                keys.append(key)
            entries.append((CHANNEL_INDEX[name], key, float(weight)))
    matrix = np.zeros((len(ABSTRACT_CHANNELS), len(keys)))
    for row, key, weight in entries:
        matrix[row, keys.index(key)] += weight
    matrix.setflags(write=False)  # presets are cached and shared
    blink = top.table(top.get(data, "blink", dict, {}), "blink")
    bcheck = Checker(file, "blink")
    bcheck.only(blink, set(BLINK_SIDES))
    for side in blink:
        bcheck.get(blink, side, str)
    aliases = top.table(top.get(data, "aliases", dict, {}), "aliases")
    acheck = Checker(file, "aliases")
    known = set(keys) | set(blink.values())
    for key, spellings in aliases.items():
        if key not in known:
            raise acheck.error("not a shape key of this preset (aliases name other spellings of a mapped key)", key)
        if not isinstance(spellings, list) or not all(isinstance(s, str) and s for s in spellings):
            raise acheck.error("expected a list of shape-key names", key)
    phones = _phone_table(top.table(top.get(data, "phones", dict, {}), "phones"), keys, file)
    return RigPreset(top.get(data, "name", str, default_name), tuple(keys), matrix, dict(blink),
                     top.get(data, "description", str, ""), file, default_name,
                     {k: tuple(v) for k, v in aliases.items()}, phones)


def _key_weights(value: object, keys: list[str], check: Checker, key: str) -> np.ndarray:
    """"E" / {E = 0.7, C = 0.3} → weights over ``keys``; every name must be a key the [shapes] table maps."""
    table = {value: 1.0} if isinstance(value, str) else value
    if not isinstance(table, dict) or not table:
        raise check.error("expected a shape-key name, a table of shape-key weights or a list of segments", key)
    w = np.zeros(len(keys))
    for name, weight in table.items():
        if name not in keys:
            raise check.error(f"unknown shape {name!r}; this preset's shapes are {', '.join(keys)}", key)
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not 0 <= weight <= 1:
            raise check.error(f"weight of {name!r} must be a number in [0, 1], got {weight!r}", key)
        w[keys.index(name)] += float(weight)
    return w


def _phone_table(table: dict, keys: list[str], file: str) -> dict[str, tuple[Segment, ...]]:
    """The [phones] table: phone id or alias → segments over the preset's keys (validated like the rest)."""
    if not table:
        return {}
    from .phonemes import load_phoneset

    phoneset = load_phoneset()
    check = Checker(file, "phones")
    out: dict[str, tuple[Segment, ...]] = {}
    for name, value in table.items():
        phone = phoneset.canonical(name)
        if phone is None or phone == "sil":
            raise check.error(f"unknown phone {name!r} (not an id or alias in {phoneset.file}; silence is the "
                              "rest mouth)", name)
        if phone in out:
            raise check.error(f"phone {phone!r} is listed twice", name)
        if isinstance(value, list):
            if not value:
                raise check.error("a transition needs at least one segment", name)
            segments = []
            for i, seg in enumerate(value):
                seg_check = Checker(file, f"phones.{name}[{i}]")
                seg = seg_check.table(seg)
                seg_check.only(seg, {"shapes", "fraction"})
                fraction = seg_check.number(seg, "fraction", 0.0, 1.0)
                segments.append(Segment(fraction, _key_weights(seg_check.get(seg, "shapes", (str, dict)), keys,
                                                               seg_check, "shapes")))
            total = sum(s.fraction for s in segments)
            if abs(total - 1.0) > 1e-6:
                raise check.error(f"segment fractions must add up to 1, they add up to {total:g}", name)
            out[phone] = tuple(segments)
        else:
            out[phone] = (Segment(1.0, _key_weights(value, keys, check, name)),)
    return out


def available_rigs() -> list[str]:
    return sorted(p.stem for p in RIGS_DIR.glob("*.toml"))


_cache: dict[Path, tuple[tuple[int, int] | None, RigPreset]] = {}


def load_rig(name_or_path: str | Path = DEFAULT_RIG) -> RigPreset:
    """A shipped preset by name (``facegen`` …) or a TOML file path."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = RIGS_DIR / f"{name_or_path}.toml"
        if not path.exists():
            raise RuleError(str(path), f"no rig preset named {str(name_or_path)!r}; available: "
                            + ", ".join(available_rigs()))
    try:
        st = path.stat()
        stamp = (st.st_mtime_ns, st.st_size)
    except OSError:
        stamp = None
    hit = _cache.get(path)
    if hit is not None and hit[0] == stamp:
        return hit[1]
    rig = rig_from_data(read_toml(path), str(path), path.stem)
    if stamp is not None:
        _cache[path] = (stamp, rig)
    return rig


def rank_rigs(shape_key_names: Iterable[str], presets: Iterable[str | RigPreset] | None = None) -> list[RigMatch]:
    """Every preset scored against a mesh's shape-key names, best first.

    Order: more preset keys found on the mesh; on a tie, more of them spelt exactly as the preset (or an
    alias) spells them, ignoring case; then the larger preset (it says more about the face); then the name.
    """
    mesh = _MeshNames(shape_key_names)
    scored = []
    for p in (available_rigs() if presets is None else presets):
        rig = p if isinstance(p, RigPreset) else load_rig(p)
        found = rig._lookup(mesh)
        wanted = rig.wanted()
        match = RigMatch(rig.id or rig.name, {k: v for k, (v, _) in found.items()}, wanted,
                         tuple(k for k in wanted if k not in found))
        exact = sum(1 for _, e in found.values() if e)
        scored.append(((-match.score, -exact, -len(wanted), match.preset), match))
    return [m for _, m in sorted(scored, key=lambda s: s[0])]


def detect_rig(shape_key_names: Iterable[str]) -> RigMatch:
    """The shipped preset that fits a mesh best (see :func:`rank_rigs`); ``facegen`` when nothing matches."""
    names = list(shape_key_names)
    ranked = rank_rigs(names)
    if ranked and ranked[0].score > 0:
        return ranked[0]
    return rank_rigs(names, [DEFAULT_RIG])[0]
