"""Rule tables as editable rows (the sidebar's), rule-set TOML files (load and save), recipe text.

A rule-set file uses the schema of rules/: any of `[[rule]]` (coarticulation), `[phones]`
(visemes), `[emotions]` and `[[constraint]]` (expressions), `[prosody]` and `[gestures]` (the
schemas of prosody.toml and gestures.toml, one level down); sections it lacks are left alone.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from .coarticulation import RULE_FIELDS, RuleSet, parse_rule, rules_from_data
from .errors import RuleError
from .expressions import EXPRESSION_SHAPES, ExpressionRules, expressions_from_data
from .gesture_rules import EMOTION_FIELDS, FIELDS, GestureRules, gestures_from_data
from .phonemes import PhoneSet
from .prosody import KEYS as PROSODY_KEYS
from .prosody import LIMITS as PROSODY_LIMITS
from .prosody import ProsodyRules, prosody_from_data
from .rulefile import Checker, read_toml
from .visemes import MOUTH_SHAPES, VisemeMap, parse_recipe, visemes_from_data

SECTIONS = {"rule": "coarticulation", "phones": "visemes", "emotions": "expressions", "constraint": "expressions",
            "prosody": "prosody", "gestures": "gestures"}


# --- coarticulation rows -------------------------------------------------------------------------

def rule_rows(rules: RuleSet) -> list[dict[str, Any]]:
    return [{"name": r.name, "enabled": r.enabled, "direction": r.direction,
             "sources": ", ".join(r.source_names), "targets": ", ".join(r.target_names),
             "strength": r.strength, "reach": r.reach, "decay": r.decay} for r in rules.rules]


def split_names(text: str) -> list[str]:
    return [t for t in re.split(r"[\s,;]+", text.strip()) if t]


def rule_row_to_data(row: dict[str, Any]) -> dict[str, Any]:
    data = {k: row[k] for k in ("name", "direction", "strength", "reach", "decay", "enabled") if k in row}
    data["sources"] = split_names(row.get("sources", ""))
    data["targets"] = split_names(row.get("targets", ""))
    return data


def check_rule_row(row: dict[str, Any], phoneset: PhoneSet, index: int = 0, file: str = "sidebar") -> str:
    """'' when the row is a valid rule, else the reason (for a red row)."""
    try:
        parse_rule(rule_row_to_data(row), index, file, phoneset)
    except RuleError as exc:
        return f"{exc.key}: {exc.reason}" if exc.key else exc.reason
    return ""


def rules_from_rows(rows: list[dict[str, Any]], phoneset: PhoneSet, file: str = "sidebar") -> RuleSet:
    """The valid rows as a RuleSet (invalid rows are skipped: the sidebar shows them red)."""
    good = [rule_row_to_data(r) for i, r in enumerate(rows) if not check_rule_row(r, phoneset, i, file)]
    seen: set[str] = set()
    unique = [r for r in good if not (r["name"] in seen or seen.add(r["name"]))]
    return rules_from_data({"rule": unique}, phoneset, file)


# --- recipes and shape weights as text ------------------------------------------------------------

def _weights_text(vec: np.ndarray, names: tuple[str, ...]) -> str:
    parts = [(names[i], float(vec[i])) for i in np.flatnonzero(vec)]
    if not parts:
        return "rest"
    if len(parts) == 1 and parts[0][1] == 1.0:
        return parts[0][0]
    return " + ".join(f"{w:g} {n}" for n, w in parts)


def recipe_text(segments) -> str:
    """Segments → ``aah`` / ``0.5 aah + 0.5 bigaah`` / ``aah @0.6 -> oohq @0.4``."""
    if len(segments) == 1:
        return _weights_text(segments[0].weights, MOUTH_SHAPES)
    return " -> ".join(f"{_weights_text(s.weights, MOUTH_SHAPES)} @{s.fraction:g}" for s in segments)


def value_text(value: Any) -> str:
    """A recipe as written in a TOML file → its text, keeping the author's order."""
    def weights(v):
        if isinstance(v, str):
            return v
        items = list(v.items())
        if len(items) == 1 and items[0][1] == 1:
            return str(items[0][0])
        return " + ".join(f"{float(w):g} {n}" for n, w in items)

    if isinstance(value, list):
        return " -> ".join(f"{weights(seg['shapes'])} @{float(seg['fraction']):g}" for seg in value)
    return weights(value)


def _weights_value(text: str, where: str) -> str | dict[str, float]:
    text = text.strip()
    if not text:
        raise ValueError(f"{where}: empty")
    if "+" not in text and " " not in text:
        return text
    out: dict[str, float] = {}
    for term in text.split("+"):
        bits = term.split()
        if len(bits) == 1:
            weight, name = 1.0, bits[0]
        elif len(bits) == 2:
            try:
                weight, name = float(bits[0]), bits[1]
            except ValueError:
                raise ValueError(f"{where}: expected 'weight shape', got {term.strip()!r}") from None
        else:
            raise ValueError(f"{where}: expected 'weight shape', got {term.strip()!r}")
        out[name] = out.get(name, 0.0) + weight
    return out


def recipe_value(text: str) -> Any:
    """Recipe text → the TOML value (shape name, weight table, or list of segments)."""
    pieces = [p for p in re.split(r"\s*(?:->|→)\s*", text.strip())]
    if len(pieces) == 1 and "@" not in pieces[0]:
        return _weights_value(pieces[0], "recipe")
    segments = []
    for i, piece in enumerate(pieces):
        shape, sep, fraction = piece.rpartition("@")
        if not sep:
            raise ValueError(f"segment {i + 1} {piece!r} needs '@fraction' (e.g. 'aah @0.6 -> oohq @0.4')")
        try:
            frac = float(fraction)
        except ValueError:
            raise ValueError(f"segment {i + 1}: fraction {fraction!r} is not a number") from None
        segments.append({"shapes": _weights_value(shape, f"segment {i + 1}"), "fraction": frac})
    return segments


def check_recipe(phone: str, text: str, phoneset: PhoneSet) -> str:
    try:
        if phoneset.canonical(phone) is None:
            return f"unknown phone {phone!r}"
        parse_recipe(recipe_value(text), Checker("sidebar", "visemes"), phone)
    except (ValueError, RuleError) as exc:
        return exc.reason if isinstance(exc, RuleError) else str(exc)
    return ""


def viseme_rows(visemes: VisemeMap) -> list[dict[str, str]]:
    return [{"phone": p, "recipe": recipe_text(s)} for p, s in visemes.recipes.items()]


def visemes_from_rows(rows: list[dict[str, str]], phoneset: PhoneSet, fallback: VisemeMap) -> VisemeMap:
    """Valid rows over the fallback map (a removed or broken row keeps the shipped recipe)."""
    table: dict[str, Any] = {p: recipe_text(s) for p, s in fallback.recipes.items()}
    table = {p: recipe_value(t) for p, t in table.items()}
    for row in rows:
        if not check_recipe(row["phone"], row["recipe"], phoneset):
            table[phoneset.canonical(row["phone"])] = recipe_value(row["recipe"])
    return visemes_from_data({"phones": table}, phoneset, "sidebar")


def shapes_text(vec: np.ndarray) -> str:
    return ", ".join(f"{EXPRESSION_SHAPES[i]} {float(vec[i]):g}" for i in np.flatnonzero(vec))


def shapes_value(text: str) -> dict[str, float]:
    """``Anger.upper 1, SmileClosed 0.5`` → {"Anger.upper": 1.0, "SmileClosed": 0.5}."""
    out: dict[str, float] = {}
    for term in [t for t in text.split(",") if t.strip()]:
        bits = term.split()
        try:
            out[bits[0]] = float(bits[1]) if len(bits) == 2 else 1.0
        except (IndexError, ValueError):
            raise ValueError(f"expected 'Shape weight', got {term.strip()!r}") from None
        if len(bits) > 2:
            raise ValueError(f"expected 'Shape weight', got {term.strip()!r}")
    return out


def expression_rows(expr: ExpressionRules) -> tuple[list[dict], list[dict]]:
    emotions = [{"emotion": e, "shapes": shapes_text(v)} for e, v in expr.emotions.items()]
    constraints = [{"name": c.name, "emotion": c.emotion, "phones": ", ".join(c.phone_names),
                    "shapes": shapes_text(c.shapes)} for c in expr.constraints]
    return emotions, constraints


def _expression_data(emotions: list[dict], constraints: list[dict]) -> dict[str, Any]:
    return {"emotions": {r["emotion"]: shapes_value(r["shapes"]) for r in emotions},
            "constraint": [{"name": r["name"], "emotion": r["emotion"], "phones": split_names(r["phones"]),
                            "shapes": shapes_value(r["shapes"])} for r in constraints]}


def check_constraint(row: dict, phoneset: PhoneSet) -> str:
    try:
        expressions_from_data(_expression_data([], [row]), phoneset, "sidebar")
    except (ValueError, RuleError) as exc:
        return (f"{exc.key}: {exc.reason}" if exc.key else exc.reason) if isinstance(exc, RuleError) else str(exc)
    return ""


def check_emotion(row: dict, phoneset: PhoneSet) -> str:
    try:
        expressions_from_data(_expression_data([row], []), phoneset, "sidebar")
    except (ValueError, RuleError) as exc:
        return exc.reason if isinstance(exc, RuleError) else str(exc)
    return ""


def expressions_from_rows(emotions: list[dict], constraints: list[dict], phoneset: PhoneSet) -> ExpressionRules:
    good_e = [r for r in emotions if not check_emotion(r, phoneset)]
    good_c = [r for r in constraints if not check_constraint(r, phoneset)]
    return expressions_from_data(_expression_data(good_e, good_c), phoneset, "sidebar")


# --- prosody and gesture rows ---------------------------------------------------------------------

def prosody_rows(rules: ProsodyRules) -> list[dict[str, Any]]:
    """One row per emotion: its pitch, range, rate, volume and rise in percent (rules/prosody.toml)."""
    return [{"emotion": name, **dict(zip(PROSODY_KEYS, (*voice.prosody.values(), voice.rise)))}
            for name, voice in rules.emotions.items()]


def prosody_from_rows(rows: list[dict[str, Any]], lead_in: float) -> ProsodyRules:
    """Rows → ProsodyRules (a RuleError names the row and key, as for the file)."""
    return prosody_from_data({"ramp": {"lead_in": lead_in},
                              "emotions": {r["emotion"]: {k: r[k] for k in PROSODY_KEYS} for r in rows}}, "sidebar")


def gesture_rows(rules: GestureRules) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The gestures table as rows: ``{"name": "accent.raise", "value", "min", "max"}`` per setting and one row of
    ``raise lower speed motion blink_rate`` per emotion (emotions the file leaves out: neutral values)."""
    from .gesture_rules import EmotionGesture
    from .script import EMOTIONS

    values = [{"name": f"{table}.{key}", "value": float(getattr(rules, attr)), "min": lo, "max": hi}
              for table, fields in FIELDS.items() for key, (attr, lo, hi) in fields.items()]
    emotions = [{"emotion": e, **{key: float(getattr(rules.emotions.get(e, EmotionGesture()), attr))
                                  for key, (attr, _lo, _hi) in EMOTION_FIELDS.items()}}
                for e in EMOTIONS if e != "neutral"]
    return values, emotions


def check_gesture_value(name: str, value: float) -> str:
    """'' when ``value`` is in range for the gestures setting ``name`` ("accent.raise"), else the problem."""
    table, _, key = name.partition(".")
    spec = FIELDS.get(table, {}).get(key)
    if spec is None:
        return f"unknown gestures setting {name!r}"
    _attr, lo, hi = spec
    return "" if lo <= value <= hi else f"{name}: {value:g} is outside {lo:g}…{hi:g}"


def gestures_from_rows(values: list[dict[str, Any]], emotions: list[dict[str, Any]]) -> GestureRules:
    """Rows → GestureRules; a value out of range (or a minimum above its maximum) is a RuleError naming it."""
    data: dict[str, Any] = {"emotions": {r["emotion"]: {k: r[k] for k in EMOTION_FIELDS} for r in emotions}}
    for row in values:
        table, _, key = row["name"].partition(".")
        data.setdefault(table, {})[key] = row["value"]
    return gestures_from_data(data, "sidebar")


# --- rule-set files -------------------------------------------------------------------------------

def load_ruleset(path: str | Path, phoneset: PhoneSet) -> dict[str, Any]:
    """Validate a rule-set file completely; returns {"coarticulation": RuleSet, "visemes": …, …} for the
    sections it has. Any problem is a RuleError naming file, rule and key (nothing half-loaded)."""
    path = Path(path)
    data = read_toml(path)
    file = str(path)
    Checker(file).only(data, set(SECTIONS))
    out: dict[str, Any] = {}
    if "rule" in data:
        out["coarticulation"] = rules_from_data({"rule": data["rule"]}, phoneset, file)
    if "phones" in data:
        out["visemes_partial"] = {k: v for k, v in data["phones"].items()} if isinstance(data["phones"], dict) \
            else Checker(file).table(data["phones"], "phones")
        for name, value in out["visemes_partial"].items():
            if phoneset.canonical(name) is None:
                raise RuleError(file, f"unknown phone {name!r}", "phones", name)
            parse_recipe(value, Checker(file, "phones"), name)
    if "emotions" in data or "constraint" in data:
        out["expressions"] = expressions_from_data(
            {"emotions": data.get("emotions", {}), "constraint": data.get("constraint", [])}, phoneset, file)
    if "prosody" in data:
        out["prosody"] = prosody_from_data(Checker(file).table(data["prosody"], "prosody"), file)
    if "gestures" in data:
        out["gestures"] = gestures_from_data(Checker(file).table(data["gestures"], "gestures"), file)
    return out


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(int(value)) if isinstance(value, int) else f"{value:g}"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(type(value))


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_value(key)


def dump_ruleset(rules: list[dict] | None = None, visemes: list[dict] | None = None,
                 emotions: list[dict] | None = None, constraints: list[dict] | None = None,
                 title: str = "Expressive Speech rule set", prosody: tuple[list[dict], float] | None = None,
                 gestures: tuple[list[dict], list[dict]] | None = None) -> str:
    """Rows → a rule-set TOML file (the schema of rules/); ``prosody``: (rows, lead-in), ``gestures``: (value
    rows, emotion rows)."""
    lines = [f"# {title}", ""]
    for row in rules or []:
        data = rule_row_to_data(row)
        lines.append("[[rule]]")
        lines += [f"{k} = {_toml_value(data[k])}" for k in ("name", "direction", "sources", "targets",
                                                             "strength", "reach", "decay", "enabled") if k in data]
        lines.append("")
    if visemes:
        lines.append("[phones]")
        lines += [f"{_toml_key(r['phone'])} = {_toml_value(recipe_value(r['recipe']))}" for r in visemes]
        lines.append("")
    if emotions is not None or constraints:
        lines.append("[emotions]")
        lines += [f"{r['emotion']} = {_toml_value(shapes_value(r['shapes']))}" for r in emotions or []]
        lines.append("")
        for r in constraints or []:
            lines += ["[[constraint]]", f"name = {_toml_value(r['name'])}", f"emotion = {_toml_value(r['emotion'])}",
                      f"phones = {_toml_value(split_names(r['phones']))}",
                      f"shapes = {_toml_value(shapes_value(r['shapes']))}", ""]
    if prosody is not None:
        rows, lead_in = prosody
        lines += ["[prosody.ramp]", f"lead_in = {_toml_value(float(lead_in))}", ""]
        for r in rows:
            lines += [f"[prosody.emotions.{r['emotion']}]", *(f"{k} = {_toml_value(float(r[k]))}" for k in PROSODY_KEYS),
                      ""]
    if gestures is not None:
        values, emotion_rows = gestures
        tables: dict[str, list[str]] = {}
        for r in values:
            table, _, key = r["name"].partition(".")
            tables.setdefault(table, []).append(f"{key} = {_toml_value(float(r['value']))}")
        for table, entries in tables.items():
            lines += [f"[gestures.{table}]", *entries, ""]
        for r in emotion_rows:
            lines += [f"[gestures.emotions.{r['emotion']}]",
                      *(f"{k} = {_toml_value(float(r[k]))}" for k in EMOTION_FIELDS), ""]
    return "\n".join(lines)


assert set(RULE_FIELDS) >= {"name", "direction", "sources", "targets", "strength", "reach", "decay", "enabled"}
