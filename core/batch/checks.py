"""The up-front checks of a manifest's lines against the core (voices, rigs, fps, tags), each distinct value once.

The checks that need the pipeline (the options, voices, rigs) are `Values`; with local workers a worker, which has
the pipeline loaded already, answers them (`check_values`) while the first lines run, and the client only reads
the manifest: a first pass collects the values the lines use, and only a manifest with a problem is read a second
time, to name each bad row and column in order exactly as a check in this process would.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future

from .config import BatchConfig, line_settings
from .manifest import Line, ManifestError, validate


class Values:
    """The checks that need the pipeline: the options (a bad one raises `SpeechError`), voices and rigs."""

    def __init__(self, config: BatchConfig):
        from .. import RuleBook, Settings, SpeechError, default_rules

        rules = RuleBook.load(config.rules_dir) if config.rules_dir else default_rules()  # a worker has it loaded
        base = Settings.make(**config.settings)
        base.animation.validate()
        if base.disabled_rules:
            rules.coarticulation.without(base.disabled_rules)
        self._voices: dict[tuple[str, bool], str | None] = {}
        self._rigs: dict[str, str | None] = {}
        for option, why in (("--voice", self.voice_problem(base.voice, False)), ("--rig", self.rig_problem(base.rig))):
            if why is not None:  # an option's problem is said once, not on every line
                raise SpeechError(f"{option}: {why}")

    def voice_problem(self, voice: str, recording: bool) -> str | None:
        if (voice, recording) not in self._voices:
            self._voices[voice, recording] = _voice_problem(voice, recording)
        return self._voices[voice, recording]

    def rig_problem(self, rig: str) -> str | None:
        if rig not in self._rigs:
            from .. import SpeechError, load_rig

            try:
                load_rig(rig)
                self._rigs[rig] = None
            except SpeechError as exc:
                self._rigs[rig] = str(exc)
        return self._rigs[rig]


class Wanted:
    """The first pass: records the voices and rigs the lines use and finds nothing wrong with them."""

    def __init__(self) -> None:
        self.voices: set[tuple[str, bool]] = set()
        self.rigs: set[str] = set()

    def voice_problem(self, voice: str, recording: bool) -> None:
        self.voices.add((voice, recording))

    def rig_problem(self, rig: str) -> None:
        self.rigs.add(rig)


class Verdicts:
    """A worker's answers; a value it was not asked about (the manifest changed in between) is checked here."""

    def __init__(self, config: BatchConfig, voices: dict[tuple[str, bool], str | None], rigs: dict[str, str | None]):
        self.config, self.voices, self.rigs = config, dict(voices), dict(rigs)
        self._here: Values | None = None

    def bad(self) -> bool:
        return any(why is not None for why in (*self.voices.values(), *self.rigs.values()))

    def _values(self) -> Values:
        if self._here is None:
            self._here = Values(self.config)
        return self._here

    def voice_problem(self, voice: str, recording: bool) -> str | None:
        if (voice, recording) not in self.voices:
            self.voices[voice, recording] = self._values().voice_problem(voice, recording)
        return self.voices[voice, recording]

    def rig_problem(self, rig: str) -> str | None:
        if rig not in self.rigs:
            self.rigs[rig] = self._values().rig_problem(rig)
        return self.rigs[rig]


class LineChecker:
    """The checks of one line: voice, rig, fps, tags; ``values`` answers for voices and rigs (default: `Values`,
    which loads the pipeline in this process)."""

    def __init__(self, config: BatchConfig, values: Values | Wanted | Verdicts | None = None):
        self.config = config
        self.values = values if values is not None else Values(config)

    def __call__(self, line: Line) -> list[tuple[str, str]]:
        from .. import SpeechError, parse

        values = line_settings(line, self.config)
        problems = []
        if line.timings is None and (why := self.values.voice_problem(values.get("voice", "en-us"),
                                                                       line.audio is not None)) is not None:
            problems.append(("voice" if line.voice or not line.language else "language", why))
        if (why := self.values.rig_problem(values.get("rig", "facegen"))) is not None:
            problems.append(("rig", why))
        if line.fps is not None:
            from dataclasses import fields

            from .. import AnimationSettings, SettingsError

            names = {f.name for f in fields(AnimationSettings)}
            try:
                AnimationSettings(**{k: v for k, v in values.items() if k in names}).validate()
            except SettingsError as exc:
                problems.append(("fps", str(exc)))
        if line.text is not None:
            try:
                parse(line.text)
            except SpeechError as exc:
                problems.append(("text", str(exc)))
        return problems


def check_values(config: BatchConfig, voices: list[tuple[str, bool]], rigs: list[str]
                 ) -> tuple[str | None, dict[tuple[str, bool], str | None], dict[str, str | None]]:
    """Run in a worker: (the options' problem or None, each voice's problem, each rig's problem)."""
    from .. import SpeechError

    try:
        values = Values(config)
    except SpeechError as exc:  # as text: an exception with its own __init__ may not unpickle
        return str(exc), {}, {}
    return None, {key: values.voice_problem(*key) for key in voices}, {rig: values.rig_problem(rig) for rig in rigs}


class Validation:
    """A manifest read by this process, its voices and rigs being checked by a worker: ``counts`` now, the verdict
    at `confirm` (lines may run meanwhile, but nothing is written before it)."""

    def __init__(self, manifest, config: BatchConfig, counts: dict[str, int], verdict: Future | None = None):
        self.manifest, self.config, self.counts, self._verdict = manifest, config, counts, verdict

    def done(self) -> bool:
        return self._verdict is None or self._verdict.done()

    def confirm(self) -> dict[str, int]:
        """The counts, or one `ManifestError` naming each bad row and column (a bad option: a `SpeechError`)."""
        from .. import SpeechError

        if self._verdict is None:
            return self.counts
        verdict, self._verdict = self._verdict, None
        try:
            option, voices, rigs = verdict.result()
        except Exception:  # noqa: BLE001 - a worker that could not start: the checks run here
            self.counts = validate(self.manifest, LineChecker(self.config))
            return self.counts
        if option is not None:
            raise SpeechError(option)
        verdicts = Verdicts(self.config, voices, rigs)
        if not self.counts or verdicts.bad():  # read again, to list every problem in the manifest's order
            self.counts = validate(self.manifest, LineChecker(self.config, verdicts))
        return self.counts


def start_validation(manifest, config: BatchConfig, submit: Callable[..., Future] | None = None) -> Validation:
    """Read the manifest; with ``submit(fn, *args)`` (run ``fn`` in a worker: a future) its voices and rigs are
    checked there, and this process never loads the pipeline. A problem of the manifest's own is raised at once."""
    if submit is None:
        return Validation(manifest, config, validate(manifest, LineChecker(config)))
    wanted = Wanted()
    try:
        counts = validate(manifest, LineChecker(config, wanted))
    except ManifestError:
        counts = {}
    validation = Validation(manifest, config, counts,
                            submit(check_values, config, sorted(wanted.voices), sorted(wanted.rigs)))
    if not counts:  # the manifest has problems: wait for the worker's, to list them all in order
        validation.confirm()
    return validation


def validate_lines(manifest, config: BatchConfig, submit: Callable[..., Future] | None = None) -> dict[str, int]:
    """Validate the manifest: the kinds' counts, or one `ManifestError` naming each bad row and column (a bad option:
    a `SpeechError`)."""
    return start_validation(manifest, config, submit).confirm()


def _voice_problem(voice: str, recording: bool) -> str | None:
    from .. import SYSTEM_VOICE_PREFIX, SpeechError, list_espeak_voices, list_system_voices, match_espeak_voice

    try:
        if voice.startswith(SYSTEM_VOICE_PREFIX) and not recording:
            want = voice[len(SYSTEM_VOICE_PREFIX):].lower()
            if want and not any(want in ident[len(SYSTEM_VOICE_PREFIX):].lower() or want in name.lower()
                                for ident, name, _ in list_system_voices()):
                return f"unknown system voice {voice!r} (python -m expressive_speech --list-system-voices)"
            return None
        match_espeak_voice(list_espeak_voices(), voice)
    except SpeechError as exc:
        return str(exc)
    return None
