"""Core speed, in one run: eSpeak alone vs the whole pipeline and vs the CLI end to end (speech.wav and
animation.json written) on a 12.6-minute script, live re-animation of a 30-second line, and peak memory for a
1-hour script.  Run: python tests/bench/bench_core.py"""

from __future__ import annotations

import random
import resource
import shutil
import subprocess
import contextlib
import io
import os
import sys
import tempfile
import time
from pathlib import Path

SENTENCES = [
    "The quick brown fox jumps over the lazy dog.", "Would you like a cup of tea before we go?",
    "She sells sea shells by the sea shore.", "Round the rugged rocks the ragged rascal ran.",
    "I never thought the story would end like this.", "Please bring the blue books to the store, soon.",
    "We were walking home when it started to rain.", "How much wood would a woodchuck chuck?",
    "It costs forty two dollars and fifty cents.", "Peter Piper picked a peck of pickled peppers.",
]
TAGS = ["<happy>", "<sad*0.6>", "<angry>", "<surprised*0.8>", "<neutral>", "<fearful*0.5>", "<disgusted>"]


def script(words: int, seed: int = 7) -> str:
    rng = random.Random(seed)
    out, n = [], 0
    while n < words:
        s = rng.choice(SENTENCES)
        if rng.random() < 0.3:
            s = rng.choice(TAGS) + s
        out.append(s)
        n += len(s.split())
    return " ".join(out)


def cpu_time() -> float:
    """CPU seconds of this process and its finished children: steadier than the clock on a shared machine."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def best_of(fns: dict, repeat: int) -> dict:
    """(wall, CPU) seconds of the fastest of ``repeat`` runs of each function, taken in turn (a load that
    drifts hits all alike)."""
    times = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            t, c = time.perf_counter(), cpu_time()
            fn()
            times[name].append((time.perf_counter() - t, cpu_time() - c))
    return {name: (min(w for w, _ in t), min(c for _, c in t)) for name, t in times.items()}


def cli_in_process(argv: list[str]) -> None:
    """The CLI's main() as `python -m expressive_speech` runs it, its summary line swallowed."""
    from expressive_speech.core.cli import main as cli_main

    with contextlib.redirect_stdout(io.StringIO()):
        assert cli_main(argv) == 0


def cli_subprocess(argv: list[str], env: dict) -> None:
    subprocess.run([sys.executable, "-m", "expressive_speech", *argv], env=env, check=True, capture_output=True)


def child_peak_memory() -> None:
    """Run in a subprocess: the whole pipeline on a 1-hour script, report peak RSS."""
    from expressive_speech.core import Settings, perform

    text = script(1970 * 6)
    perf = perform(text, Settings())
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{perf.utterance.duration:.0f} {peak:.0f}")


def main() -> None:
    tests = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(tests))
    import conftest  # noqa: F401  (makes the package importable from a checkout)
    from expressive_speech.core import RuleBook, Settings, animate, parse, perform, speak
    from expressive_speech.core.speech import espeak

    rules = RuleBook.load()
    text = script(2500)  # about 12.6 minutes at 175 wpm
    plain = parse(text).text
    work = Path(tempfile.mkdtemp(prefix="bench-core-"))
    (work / "script.txt").write_text(text, encoding="utf-8")
    argv = ["--text-file", str(work / "script.txt"), "--out", str(work / "out")]
    start_argv = ["--text", "Hi", "--out", str(work / "hi")]
    package_parent = str(Path(sys.modules["expressive_speech"].__file__).parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [package_parent, os.environ.get("PYTHONPATH")])),
           "PYTHONPYCACHEPREFIX": tempfile.mkdtemp(prefix="bench-core-pyc-")}  # bytecode cached, as installed
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    perform("warm up", Settings(), rules)
    cli_in_process(start_argv)  # the CLI's modules loaded: what follows times its work, not its imports
    t = best_of({"espeak": lambda: espeak.synthesize(plain), "pipeline": lambda: perform(text, Settings(), rules),
                 "cli": lambda: cli_in_process(argv), "process": lambda: cli_subprocess(argv, env),
                 "start-up": lambda: cli_subprocess(start_argv, env)}, 5)
    dur = perform(text, Settings(), rules).utterance.duration
    thirty = script(85)
    cached = speak(thirty, Settings(), rules)
    c = best_of({"c": lambda: animate(*cached, Settings(), rules)}, 20)["c"][0]
    c_dur = cached[1].duration
    t["e"] = tuple(p - s for p, s in zip(t["process"], t["start-up"]))

    def figure(name: str) -> str:
        (wall, cpu), (a_wall, a_cpu) = t[name], t["espeak"]
        return f"{cpu:.3f} s CPU ({wall:.3f} s wall), ratio {cpu / a_cpu:.2f} ({wall / a_wall:.2f} by the wall clock)"

    print(f"(a) eSpeak alone, {dur / 60:.1f}-minute script: {t['espeak'][1]:.3f} s CPU ({t['espeak'][0]:.3f} s "
          f"wall, {dur / t['espeak'][0]:.0f}x real time)")
    print(f"(b) whole pipeline, same script: {figure('pipeline')} to (a)")
    print(f"(c) re-animate a {c_dur:.0f}-second line from its cached utterance: {c * 1000:.1f} ms")
    print(f"(d) the CLI end to end (speech.wav + animation.json written), same script, main() in-process: "
          f"{figure('cli')} to (a)")
    print(f"(e) the same as `python -m expressive_speech`, less the start-up (a one-word line: "
          f"{t['start-up'][1]:.3f} s CPU): {figure('e')} to (a)")
    out = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(tests)!r}); import conftest; "
                          "sys.path.insert(0, %r); import bench_core; bench_core.child_peak_memory()"
                          % str(Path(__file__).parent)], capture_output=True, text=True, check=True)
    seconds, peak = out.stdout.split()
    print(f"(f) peak memory, whole pipeline on a {float(seconds) / 60:.0f}-minute script: {peak} MB")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
