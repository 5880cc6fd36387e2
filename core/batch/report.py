"""The batch report, streamed: DIR/report.json written entry by entry (never all lines in memory) and the table
printed at the end."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import TextIO

TABLE_ROWS = 40  # a longer run prints only its failed lines (up to this many); report.json has every line


class Report:
    """Streams line entries to ``DIR/report.json`` (through a temp file, replaced at `close`), keeps counts."""

    def __init__(self, out: Path, manifest: Path, total: int):
        self.path = out / "report.json"
        self.tmp = out / f".report.json.{os.getpid()}.tmp"
        self.total = total
        self.counts = {"ok": 0, "failed": 0, "skipped": 0}
        self.warned = 0
        self.speech_seconds = 0.0
        self.rows: list[dict] = []      # the first TABLE_ROWS entries
        self.failed: list[dict] = []    # the first TABLE_ROWS failures
        self._file = open(self.tmp, "w", encoding="utf-8")
        self._file.write('{"version": 1, "manifest": %s, "lines": [' % json.dumps(str(manifest)))
        self._first = True

    def add(self, entry: dict) -> None:
        """One line's entry: id, line, status, duration, seconds, warnings, error …"""
        self._file.write(("\n" if self._first else ",\n") + json.dumps(entry, ensure_ascii=False))
        self._first = False
        self.counts[entry["status"]] += 1
        self.warned += bool(entry.get("warnings"))
        self.speech_seconds += entry.get("duration") or 0.0
        if len(self.rows) < TABLE_ROWS:
            self.rows.append(entry)
        if entry["status"] == "failed" and len(self.failed) < TABLE_ROWS:
            self.failed.append(entry)

    def close(self, **summary) -> dict:
        """Write the summary and move report.json into place; returns the summary."""
        doc = {"lines": sum(self.counts.values()), **self.counts, "with_warnings": self.warned,
               "speech_seconds": round(self.speech_seconds, 3), **summary}
        self._file.write("\n], \"summary\": %s}\n" % json.dumps(doc))
        self._file.close()
        os.replace(self.tmp, self.path)
        return doc

    def abandon(self) -> None:
        self._file.close()
        Path(self.tmp).unlink(missing_ok=True)

    def print_table(self, summary: dict, out: TextIO = sys.stdout) -> None:
        """The per-line table (every line of a short run, else the failed ones), then the totals."""
        rows = self.rows if summary["lines"] <= TABLE_ROWS else self.failed
        if rows:
            width = max(len(r["id"]) for r in rows)
            width = max(width, 2)
            print(f"{'id':<{width}}  {'status':<7}  {'speech':>7}  {'warn':>4}  error", file=out)
            for r in rows:
                speech = f"{r['duration']:.2f}s" if r.get("duration") else "-"
                print(f"{r['id']:<{width}}  {r['status']:<7}  {speech:>7}  {len(r.get('warnings') or ()):>4}  "
                      f"{r.get('error') or ''}", file=out)
            if rows is self.failed and summary["failed"] > len(rows):
                print(f"… {summary['failed'] - len(rows)} more failed lines in {self.path}", file=out)
        print(f"{summary['lines']} lines: {summary['ok']} ok, {summary['failed']} failed, {summary['skipped']} skipped"
              f" (unchanged), {summary['with_warnings']} with warnings; {summary['speech_seconds']:.1f} s of speech "
              f"in {summary['seconds']:.1f} s → {self.path}", file=out)
