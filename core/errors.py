"""The documented errors of the core: every bad input ends in one of these, each with what and where."""

from __future__ import annotations


class SpeechError(Exception):
    """Base of every error the core raises on bad input; ``str()`` is one clear line."""


class TagError(SpeechError):
    """A malformed emotion tag or an empty text, with the character position (0-based)."""

    def __init__(self, message: str, position: int, text: str = ""):
        self.reason = " ".join(message.split())  # one line even when the tag it quotes spans lines
        self.position = position
        self.text = text
        super().__init__(f"{self.reason} (at character {position + 1})")


class RuleError(SpeechError):
    """A broken rule or preset file: names the file, the rule (or table) and the key."""

    def __init__(self, file: str, message: str, rule: str | None = None, key: str | None = None):
        self.file, self.rule, self.key, self.reason = file, rule, key, message
        where = file
        if rule:
            where += f", rule {rule!r}"
        if key:
            where += f", key {key!r}"
        super().__init__(f"{where}: {message}")


class BackendError(SpeechError):
    """The speech engine could not produce an utterance (missing library, bad voice …)."""


class AudioError(SpeechError):
    """Audio could not be read or written (path, format)."""


class Cancelled(SpeechError):
    """The user cancelled a long run (Esc); nothing was produced."""
