"""Reading rule and preset TOML files into plain dicts, with errors that name file, rule and key."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .errors import RuleError

PACKAGE_ROOT = Path(__file__).resolve().parent.parent
RULES_DIR = PACKAGE_ROOT / "rules"
PRESETS_DIR = PACKAGE_ROOT / "presets"
RIGS_DIR = PRESETS_DIR / "rigs"

_MISSING = object()


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing or malformed file is a :class:`RuleError` naming it (and the line)."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise RuleError(str(path), "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RuleError(str(path), f"cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise RuleError(str(path), f"not valid TOML: {exc}") from None


class Checker:
    """Typed access to one table of a rule file; every complaint names file, rule and key."""

    def __init__(self, file: str, rule: str | None = None):
        self.file, self.rule = file, rule

    def error(self, message: str, key: str | None = None) -> RuleError:
        return RuleError(self.file, message, self.rule, key)

    def table(self, value: Any, key: str | None = None) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.error(f"expected a table, got {type(value).__name__}", key)
        return value

    def get(self, table: dict[str, Any], key: str, kind: type | tuple[type, ...], default: Any = _MISSING) -> Any:
        if key not in table:
            if default is _MISSING:
                raise self.error("missing field", key)
            return default
        value = table[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if float in kinds and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(value, bool) and bool not in kinds:
            raise self.error(f"expected {_kind_name(kinds)}, got a boolean", key)
        if not isinstance(value, kinds):
            raise self.error(f"expected {_kind_name(kinds)}, got {type(value).__name__} {value!r}", key)
        return value

    def number(self, table: dict[str, Any], key: str, lo: float, hi: float, default: Any = _MISSING) -> float:
        value = self.get(table, key, float, default)
        if not lo <= value <= hi:
            raise self.error(f"{value} is outside [{lo:g}, {hi:g}]", key)
        return value

    def only(self, table: dict[str, Any], allowed: set[str] | tuple[str, ...]) -> None:
        for key in table:
            if key not in allowed:
                raise self.error(f"unknown field; expected one of {', '.join(sorted(allowed))}", key)


def _kind_name(kinds: tuple[type, ...]) -> str:
    names = {str: "a string", float: "a number", int: "an integer", bool: "true/false",
             list: "a list", dict: "a table"}
    return " or ".join(names.get(k, k.__name__) for k in kinds)
