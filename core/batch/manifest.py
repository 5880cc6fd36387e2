"""Batch manifests: CSV/TSV with a header or JSON lines, read as a stream of validated `Line`s.

Every problem is a `ManifestError` naming the file, the line and the column; paths are relative to the manifest's
folder.
"""

from __future__ import annotations

import csv
import difflib
import json
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from .. import SpeechError

COLUMNS = ("id", "text", "audio", "timings", "voice", "rig", "character", "language", "fps", "start")
IGNORED = ("comment", "notes")  # free-text columns a script keeps for people; never read
MAX_ERRORS = 20                 # a bad manifest lists at most this many problems
_SAFE_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}")
_RESERVED = {"con", "prn", "aux", "nul", *(f"com{i}" for i in range(10)), *(f"lpt{i}" for i in range(10))}


class ManifestError(SpeechError):
    """A bad manifest: one line per problem, each naming the file, line and column."""

    def __init__(self, problems: list[str], more: int = 0):
        self.problems = problems
        text = "\n".join(problems) + (f"\n… and {more} more problems" if more else "")
        super().__init__(text)


@dataclass(frozen=True)
class Line:
    """One manifest line, typed; ``audio``/``timings``/``rig`` paths are already resolved against the manifest."""

    lineno: int
    id: str
    text: str | None = None
    audio: Path | None = None
    timings: Path | None = None
    voice: str | None = None
    rig: str | None = None
    character: str | None = None
    language: str | None = None
    fps: float | None = None
    start: float | None = None

    @property
    def kind(self) -> str:
        """``timings``, ``recording`` or ``synthesised``: what the line's outputs come from."""
        return "timings" if self.timings else "recording" if self.audio else "synthesised"


def safe_id_problem(value: str) -> str | None:
    """Why ``value`` cannot be a folder name on every OS, or None when it can."""
    if not _SAFE_ID.fullmatch(value):
        return (f"id {value!r} is not safe as a folder name: use 1–128 letters, digits, '.', '_' or '-', "
                "starting with a letter or digit")
    if value.endswith(".") or value.split(".")[0].lower() in _RESERVED:
        return f"id {value!r} is not safe as a folder name on Windows"
    if value.lower() == "report.json":
        return "id 'report.json' is the name of the batch report in the output folder"
    return None


def _format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in (".jsonl", ".ndjson", ".json"):
        return "jsonl"
    if suffix in (".tsv", ".tab"):
        return "tsv"
    return "csv"


def raw_rows(path: Path) -> Iterator[tuple[int, dict[str, object] | str]]:
    """(file line number, raw row) for each data row, or (line, problem) for a row that cannot be read at all."""
    try:
        handle = open(path, encoding="utf-8-sig", newline="")
    except OSError as exc:
        raise ManifestError([f"{path}: cannot read the manifest: {exc.strerror or exc}"]) from None
    try:
        with handle:
            if _format(path) == "jsonl":
                yield from _json_rows(handle)
            else:
                yield from _table_rows(path, handle, "\t" if _format(path) == "tsv" else ",")
    except UnicodeDecodeError as exc:
        raise ManifestError([f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})"]) from None


def _json_rows(handle) -> Iterator[tuple[int, dict[str, object] | str]]:
    for n, text in enumerate(handle, start=1):
        if not text.strip():
            continue
        try:
            row = json.loads(text)
        except json.JSONDecodeError as exc:
            yield n, f"not valid JSON ({exc.msg}, column {exc.colno})"
            continue
        yield (n, row) if isinstance(row, dict) else (n, "expected a JSON object {\"id\": …, \"text\": …}")


def _table_rows(path: Path, handle, delimiter: str) -> Iterator[tuple[int, dict[str, object] | str]]:
    reader = csv.reader(handle, delimiter=delimiter)
    try:
        header = next(reader)
    except StopIteration:
        raise ManifestError([f"{path}: the manifest is empty (expected a header line: id,text,…)"]) from None
    except csv.Error as exc:
        raise ManifestError([f"{path}, line 1: {exc}"]) from None
    header = [h.strip() for h in header]
    problems = check_header(path, header)
    if problems:
        raise ManifestError(problems)
    while True:
        start = reader.line_num + 1
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            yield start, str(exc)
            continue
        if not any(c.strip() for c in cells):
            continue
        if len(cells) > len(header):
            yield start, f"{len(cells)} fields but the header has {len(header)} (an unquoted {delimiter!r}?)"
            continue
        yield start, dict(zip(header, cells))


def check_header(path: Path, columns: list[str], lineno: int = 1, table: bool = True) -> list[str]:
    """Problems with column names: unknown or duplicate ones; a table's header also needs ``id`` and a source."""
    problems = []
    for name in columns:
        if name not in COLUMNS and name not in IGNORED:
            close = difflib.get_close_matches(name, COLUMNS, 1)
            hint = f"; did you mean {close[0]!r}?" if close else f"; columns: {', '.join(COLUMNS)}"
            problems.append(f"{path}, line {lineno}, column {name!r}: unknown column{hint}")
    if len(set(columns)) != len(columns):
        dup = next(c for c in columns if columns.count(c) > 1)
        problems.append(f"{path}, line {lineno}: column {dup!r} appears twice")
    if not table:
        return problems
    if "id" not in columns:
        problems.append(f"{path}, line {lineno}: no 'id' column")
    if not {"text", "audio", "timings"} & set(columns):
        problems.append(f"{path}, line {lineno}: no 'text', 'audio' or 'timings' column")
    return problems


def _cell(row: dict[str, object], name: str) -> str | None:
    value = row.get(name)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise ValueError(f"expected text or a number, got {type(value).__name__}")
    value = str(value).strip() if name != "text" else str(value)
    return value if value.strip() else None


def _number(value: str | None, name: str) -> float | None:
    if value is None:
        return None
    try:
        number = float(value)
    except ValueError:
        raise ValueError(f"{name} {value!r} is not a number") from None
    if number != number or number in (float("inf"), float("-inf")) or (name == "start" and number < 0):
        raise ValueError(f"{name} {value!r} is out of range")
    return number


def parse_row(row: dict[str, object], lineno: int, base: Path) -> tuple[Line | None, list[tuple[str, str]]]:
    """A raw row → (Line, []) or (None, [(column, problem), …])."""
    values: dict[str, object] = {}
    problems: list[tuple[str, str]] = []
    for name in COLUMNS:
        try:
            values[name] = _cell(row, name)
            if name in ("fps", "start"):
                values[name] = _number(values[name], name)  # type: ignore[arg-type]
        except ValueError as exc:
            problems.append((name, str(exc)))
    ident = values.get("id")
    if ident is None:
        problems.append(("id", "empty id"))
    elif (why := safe_id_problem(str(ident))) is not None:
        problems.append(("id", why))
    if not any(values.get(k) for k in ("text", "audio", "timings")):
        problems.append(("text", "the line has no text, audio or timings"))
    elif values.get("audio") and not values.get("timings") and not values.get("text"):
        problems.append(("text", "a recording needs its transcript in 'text'"))
    for name in ("audio", "timings"):
        if values.get(name):
            values[name] = base / str(values[name])
    rig = values.get("rig")
    if rig and str(rig).endswith(".toml"):
        values["rig"] = str(base / str(rig))
    if problems:
        return None, problems
    return Line(lineno, **values), []  # type: ignore[arg-type]


def _readable(path: Path) -> str | None:
    try:
        with open(path, "rb") as f:
            f.read(1)
    except IsADirectoryError:
        return f"{path} is a folder, not a file"
    except OSError as exc:
        return f"cannot read {path}: {exc.strerror or exc}"
    return None


def read_lines(path: str | Path, check: Callable[[Line], list[tuple[str, str]]] | None = None,
               collect: list[str] | None = None, ids: dict[str, int] | None = None,
               check_files: bool = True) -> Iterator[Line]:
    """Stream the manifest's lines; problems go to ``collect`` (validation) or raise at the first one; ``ids``
    (id casefolded → line) catches duplicates; ``check_files`` opens each audio/timing file."""
    path = Path(path)
    base = path.parent
    keys_checked: set[tuple[str, ...]] = set()

    def problem(text: str) -> None:
        if collect is None:
            raise ManifestError([text])
        collect.append(text)

    for lineno, row in raw_rows(path):
        if isinstance(row, str):
            problem(f"{path}, line {lineno}: {row}")
            continue
        columns = tuple(row)
        if columns not in keys_checked:  # JSON lines: each new key set (a table's header was checked already)
            keys_checked.add(columns)
            for text in check_header(path, list(columns), lineno, table=False):
                problem(text)
        line, problems = parse_row(row, lineno, base)
        ident = row.get("id")
        if ids is not None and isinstance(ident, (str, int)) and not isinstance(ident, bool) and str(ident).strip():
            key = str(ident).strip().casefold()  # folders on macOS and Windows ignore case
            if key in ids:
                problems.insert(0, ("id", f"duplicate id {str(ident).strip()!r} (first on line {ids[key]})"))
            else:
                ids[key] = lineno
        if line is not None and not problems and check_files:
            for name in ("audio", "timings"):
                file = getattr(line, name)
                if file is not None and (why := _readable(file)) is not None:
                    problems.append((name, why))
        if line is not None and not problems and check is not None:
            problems.extend(check(line))
        where = f"{path}, line {lineno}" + (f" (id {row.get('id')!s})" if row.get("id") not in (None, "") else "")
        for column, text in problems:
            problem(f"{where}, column {column!r}: {text}")
        if line is not None and not problems:
            yield line


def validate(path: str | Path, check: Callable[[Line], list[tuple[str, str]]] | None = None) -> dict[str, int]:
    """Read the whole manifest once (streaming); raise one `ManifestError` listing its problems, else count kinds."""
    path = Path(path)
    problems: list[str] = []
    counts = {"lines": 0, "synthesised": 0, "recording": 0, "timings": 0}
    for line in read_lines(path, check, problems, {}):
        counts["lines"] += 1
        counts[line.kind] += 1
    if not problems and counts["lines"] == 0:
        problems.append(f"{path}: the manifest has no lines")
    if problems:
        raise ManifestError(problems[:MAX_ERRORS], max(0, len(problems) - MAX_ERRORS))
    return counts
