"""`python -m expressive_speech batch`: manifests of text, recordings and timing files → per-line folders, the
report, exit codes, up-front validation, resume and byte-for-byte determinism."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from expressive_speech.core import RuleBook, Settings, SpeechError, perform, write_outputs, write_timings
from expressive_speech.core.batch.checks import LineChecker
from expressive_speech.core.batch.config import BatchConfig
from expressive_speech.core.batch.manifest import ManifestError, validate
from expressive_speech.core.batch.outputs import STAMP, is_current, write_line
from expressive_speech.core.cli import main

PARENT = os.environ["EXPRESSIVE_SPEECH_TEST_PARENT"]


def cli(*args, cwd=None):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "expressive_speech", "batch", *args], capture_output=True,
                          text=True, env=env, timeout=300, cwd=cwd)


@pytest.fixture(scope="module")
def script(tmp_path_factory):
    """A folder with a recording (take.wav), a TextGrid and a manifest of one line of each kind."""
    root = tmp_path_factory.mktemp("script")
    (root / "media").mkdir()
    perf = perform("<happy>Good morning, captain.", Settings(voice="en-gb"))
    write_outputs(perf, root / "media")
    (root / "media" / "speech.wav").rename(root / "media" / "take.wav")
    write_timings(perf, root / "media" / "line.TextGrid", phoneset=RuleBook.load().phoneset)
    (root / "dialogue.csv").write_text(
        "id,text,audio,timings,voice,character,start\n"
        "intro_01,<surprised>Hi <happy*0.8>Susie,,,,anna,0\n"
        'intro_02,"<sad>Well, goodbye then.",,,en-gb,bob,48\n'
        "take_03,<happy>Good morning captain,media/take.wav,,en-gb,anna,\n"
        "grid_04,,,media/line.TextGrid,,bob,\n", encoding="utf-8")
    return root


def words(doc: dict) -> list[str]:
    return [w["text"].strip(",.") for w in doc["words"]]


def read_tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != "report.json"}


@pytest.fixture(scope="module")
def first_run(script, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    r = cli(str(script / "dialogue.csv"), "--out", str(out), "--jobs", "1", "--export", "textgrid",
            cwd=tmp_path_factory.mktemp("elsewhere"))  # manifest paths are relative to its folder, not the cwd
    return out, r


def test_every_kind_of_line_gets_its_folder_and_the_report(first_run):
    out, r = first_run
    assert r.returncode == 0, r.stderr
    for ident in ("intro_01", "intro_02"):
        assert {p.name for p in (out / ident).iterdir()} == {"animation.json", "speech.wav", "timings.TextGrid", STAMP}
    doc = json.loads((out / "intro_02" / "animation.json").read_text())
    assert words(doc) == ["Well", "goodbye", "then"] and doc["words"][0]["emotion"] == "sad"
    take = json.loads((out / "take_03" / "animation.json").read_text())
    assert words(take) == ["Good", "morning", "captain"]
    assert take["words"][0]["confidence"] is not None          # aligned to the recording
    grid = json.loads((out / "grid_04" / "animation.json").read_text())
    assert words(grid) == ["Good", "morning", "captain"]  # words from the TextGrid alone
    assert not (out / "grid_04" / "speech.wav").exists()
    report = json.loads((out / "report.json").read_text())
    lines = {e["id"]: e for e in report["lines"]}
    assert [e["id"] for e in report["lines"]] == ["intro_01", "intro_02", "take_03", "grid_04"]
    assert {e["status"] for e in lines.values()} == {"ok"}
    assert lines["intro_02"]["character"] == "bob" and lines["intro_02"]["start"] == 48
    assert lines["take_03"]["kind"] == "recording" and lines["grid_04"]["kind"] == "timings"
    assert lines["intro_01"]["duration"] == pytest.approx(
        json.loads((out / "intro_01" / "animation.json").read_text())["duration"])
    assert report["summary"]["ok"] == 4 and report["summary"]["failed"] == 0
    assert "4 lines: 4 ok, 0 failed" in r.stdout and "intro_02" in r.stdout


def test_same_input_same_bytes_on_any_number_of_workers(script, first_run, tmp_path):
    out, _ = first_run
    assert main(["batch", str(script / "dialogue.csv"), "--out", str(tmp_path), "--jobs", "2",
                 "--export", "textgrid", "--no-progress"]) == 0
    assert read_tree(tmp_path) == read_tree(out)


def test_resume_redoes_only_what_changed(script, tmp_path):
    manifest = tmp_path / "m.jsonl"
    rows = [{"id": "a", "text": "<happy>One line"}, {"id": "b", "text": "Two lines"}, {"id": "c", "text": "Three"}]
    manifest.write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = tmp_path / "out"
    run = ["batch", str(manifest), "--out", str(out), "--jobs", "1", "--no-progress"]
    assert main(run) == 0
    before = read_tree(out)
    stamps = {i: (out / i / "speech.wav").stat().st_mtime_ns for i in "abc"}

    def statuses():
        return {e["id"]: e["status"] for e in json.loads((out / "report.json").read_text())["lines"]}

    assert main(run + ["--resume"]) == 0
    assert statuses() == {"a": "skipped", "b": "skipped", "c": "skipped"}
    assert {i: (out / i / "speech.wav").stat().st_mtime_ns for i in "abc"} == stamps
    rows[1]["text"] = "<sad>Two lines"                          # an edited line
    manifest.write_text("".join(json.dumps(r) + "\n" for r in rows))
    (out / "c" / "speech.wav").write_bytes(before["c/speech.wav"][:100])  # a write cut short by a kill
    assert main(run + ["--resume"]) == 0
    assert list(statuses().items()) == [("a", "skipped"), ("b", "ok"), ("c", "ok")]  # in manifest order
    assert (out / "c" / "speech.wav").read_bytes() == before["c/speech.wav"]
    assert main(run + ["--resume", "--rate", "200"]) == 0      # other settings: every line again
    assert set(statuses().values()) == {"ok"}


def test_a_killed_write_leaves_nothing_resume_trusts(tmp_path):
    write_line(tmp_path, "h1", (("animation.json", b"{}"), ("speech.wav", b"RIFF")))
    assert is_current(tmp_path, "h1") and not is_current(tmp_path, "h2")
    (tmp_path / STAMP).unlink()                                  # killed before the stamp: redo
    assert not is_current(tmp_path, "h1")
    (tmp_path / ".speech.wav.4242.tmp").write_bytes(b"RI")     # killed inside a write
    write_line(tmp_path, "h2", (("animation.json", b"{}"),))     # neither it nor the old speech.wav is left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["animation.json", STAMP]


def test_one_bad_line_never_stops_the_others(tmp_path):
    (tmp_path / "broken.wav").write_bytes(b"not audio at all")
    (tmp_path / "m.tsv").write_text("id\ttext\taudio\nok_1\tHello\t\nbad_2\tHello\tbroken.wav\nok_3\tBye\t\n")
    r = cli(str(tmp_path / "m.tsv"), "--out", str(tmp_path / "out"), "--jobs", "2")
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    by_id = {e["id"]: e for e in report["lines"]}
    assert by_id["ok_1"]["status"] == by_id["ok_3"]["status"] == "ok"
    error = by_id["bad_2"]["error"]
    assert by_id["bad_2"]["status"] == "failed" and "broken.wav" in error and "\n" not in error
    assert "es-batch-" not in error                            # the worker's temp folder is not in the message
    assert not (tmp_path / "out" / "bad_2" / STAMP).exists()
    assert "bad_2" in r.stdout and "1 failed" in r.stdout


@pytest.mark.parametrize("name, content, needles", [
    ("m.csv", "id,txt\na,hi\n", ["line 1, column 'txt': unknown column; did you mean 'text'?"]),
    ("m.csv", "text\nhi\n", ["no 'id' column"]),
    ("m.csv", "id,text\na,hi\nA,again\n", ["line 3 (id A), column 'id': duplicate id 'A' (first on line 2)"]),
    ("m.csv", "id,text\n../up,hi\n", ["line 2 (id ../up), column 'id': id '../up' is not safe as a folder name"]),
    ("m.csv", "id,text,voice\na,hi,vulcan\n", ["line 2 (id a), column 'voice': unknown eSpeak voice 'vulcan'"]),
    ("m.csv", "id,text,rig\na,hi,nope\n", ["column 'rig'", "no rig preset named 'nope'"]),
    ("m.csv", "id,text,audio\na,hi,missing.wav\n", ["line 2 (id a), column 'audio': cannot read", "missing.wav"]),
    ("m.csv", "id,audio\na,x.wav\n", ["column 'text': a recording needs its transcript"]),
    ("m.csv", "id,text,fps\na,hi,0\n", ["column 'fps': fps = 0.0 is outside"]),
    ("m.csv", "id,text\na,<hapy>hi\n", ["line 2 (id a), column 'text': unknown emotion 'hapy'"]),
    ("m.jsonl", '{"id": "a", "text": "hi"}\n{oops\n', ["line 2: not valid JSON"]),
    ("m.csv", "", ["the manifest is empty"]),
    ("m.csv", "id,text\n", ["the manifest has no lines"]),
])
def test_bad_manifests_are_clear_errors_before_any_work(tmp_path, name, content, needles):
    (tmp_path / name).write_text(content)
    (tmp_path / "x.wav").write_bytes(b"")
    r = cli(str(tmp_path / name), "--out", str(tmp_path / "out"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    for needle in needles:
        assert needle in r.stderr, r.stderr
    assert str(tmp_path / name) in r.stderr.splitlines()[0]
    assert not (tmp_path / "out").exists()


def test_lines_run_while_a_worker_checks_the_voices_but_a_bad_one_writes_nothing(tmp_path):
    rows = [f"l{n:02d},Line number {n}.,{'vulcan' if n == 25 else ''}" for n in range(30)]
    (tmp_path / "m.csv").write_text("id,text,voice\n" + "\n".join(rows) + "\n")
    r = cli(str(tmp_path / "m.csv"), "--out", str(tmp_path / "out"), "--jobs", "2", "--silent", "--no-progress")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "line 27 (id l25), column 'voice': unknown eSpeak voice 'vulcan'" in r.stderr
    assert not (tmp_path / "out").exists()                      # the lines that ran meanwhile wrote nothing
    (tmp_path / "m.csv").write_text("id,text\n" + "\n".join(f"l{n:02d},Line {n}." for n in range(30)) + "\n")
    r = cli(str(tmp_path / "m.csv"), "--out", str(tmp_path / "out"), "--jobs", "2", "--voice", "vulcan")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--voice: " in r.stderr
    assert not (tmp_path / "out").exists()


def test_a_bad_option_is_said_once(tmp_path):
    (tmp_path / "m.csv").write_text("id,text\na,hi\nb,there\n")
    r = cli(str(tmp_path / "m.csv"), "--out", str(tmp_path / "o"), "--rig", "nope", "--dry-run")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--rig: " in r.stderr and "'nope'" in r.stderr


def test_every_problem_listed_and_dry_run_only_validates(tmp_path):
    manifest = tmp_path / "m.csv"
    manifest.write_text("id,text,voice\na,hi,vulcan\nb,fine,\nc,<hapy>x,\n")
    assert validate(manifest)["lines"] == 3  # the structure alone is fine: voices and tags need the core's checks
    with pytest.raises(ManifestError) as info:
        validate(manifest, LineChecker(BatchConfig({"voice": "en-us"})))
    assert [p.split(", column")[0].split(", ")[-1] for p in info.value.problems] == ["line 2 (id a)", "line 4 (id c)"]
    r = cli(str(manifest), "--out", str(tmp_path / "out"), "--dry-run")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 2   # the voice and the tag, one line each
    manifest.write_text("id,text\na,hi\nb,there\n")
    r = cli(str(manifest), "--out", str(tmp_path / "out"), "--dry-run")
    assert r.returncode == 0 and "2 lines (2 synthesised)" in r.stdout and not (tmp_path / "out").exists()


def test_silent_lines_and_rig_and_fps_columns(tmp_path):
    (tmp_path / "m.csv").write_text("id,text,rig,fps,language,comment\na,Hello there,arkit,30,,first\n"
                                    "b,Hello there,,,,\nc,Bonjour,,,fr,the language is the voice\n")
    assert main(["batch", str(tmp_path / "m.csv"), "--out", str(tmp_path / "o"), "--silent", "--jobs", "1",
                 "--no-progress"]) == 0
    a = json.loads((tmp_path / "o" / "a" / "animation.json").read_text())
    b = json.loads((tmp_path / "o" / "b" / "animation.json").read_text())
    assert a["fps"] == 30 and b["fps"] == 24 and a["rig"] != b["rig"] and a["audio"] is None
    assert not (tmp_path / "o" / "a" / "speech.wav").exists()
    assert json.loads((tmp_path / "o" / "c" / "animation.json").read_text())["voice"] == "fr" and b["voice"] == "en-us"


def test_an_unwritable_line_folder_fails_that_line_only(tmp_path):
    (tmp_path / "m.csv").write_text("id,text\na,Hello\nb,Hello\n")
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "a").write_text("a file where the folder goes")
    assert main(["batch", str(tmp_path / "m.csv"), "--out", str(tmp_path / "o"), "--jobs", "1", "--silent",
                 "--no-progress"]) == 1
    lines = json.loads((tmp_path / "o" / "report.json").read_text())["lines"]
    assert [(e["id"], e["status"]) for e in lines] == [("a", "failed"), ("b", "ok")]
    assert lines[0]["error"].startswith(f"cannot write {tmp_path / 'o' / 'a'}")


@pytest.mark.parametrize("tqdm_present", [True, False])
def test_progress_bar_on_stderr_and_runs_without_tqdm(tmp_path, tqdm_present):
    (tmp_path / "m.csv").write_text("id,text\na,Hello\nb,There\n")
    block = "" if tqdm_present else "sys.modules['tqdm'] = None; "  # the Blender extension bundles no tqdm
    code = (f"import sys; {block}from expressive_speech.core.cli import main; "
            f"sys.exit(main(['batch', {str(tmp_path / 'm.csv')!r}, '--out', {str(tmp_path / 'o')!r}, '--silent', "
            "'--jobs', '1']))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert ("2/2" in r.stderr) is tqdm_present and "Traceback" not in r.stderr
    assert "2 lines: 2 ok, 0 failed" in r.stdout


def test_a_run_killed_midway_resumes_to_the_same_bytes(tmp_path):
    import signal
    import time

    manifest = tmp_path / "m.jsonl"
    manifest.write_text("".join(json.dumps({"id": f"k{n}", "text": f"<happy>Line number {n} of the killed run."})
                                + "\n" for n in range(40)))  # many: a loaded machine still kills it midway
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    out = tmp_path / "out"
    run = [sys.executable, "-m", "expressive_speech", "batch", str(manifest), "--out", str(out), "--jobs", "1",
           "--no-progress"]
    proc = subprocess.Popen(run, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline and len(list(out.glob("*/" + STAMP))) < 3:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stamped = {p.parent.name for p in out.glob("*/" + STAMP)}
    assert 3 <= len(stamped) < 40, "the run was not killed midway"
    assert not (out / "report.json").exists()                  # no report from a killed run …
    r = subprocess.run(run + ["--resume"], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    statuses = {e["id"]: e["status"] for e in json.loads((out / "report.json").read_text())["lines"]}
    assert {i for i, s in statuses.items() if s == "skipped"} == stamped  # … and only complete lines trusted
    assert main(["batch", str(manifest), "--out", str(tmp_path / "clean"), "--jobs", "1", "--no-progress"]) == 0
    assert read_tree(out) == read_tree(tmp_path / "clean")     # no temp file or half-written file left


def test_a_file_gone_since_validation_fails_its_line_only(tmp_path):
    from expressive_speech.core.batch.runner import InlinePool, run_batch

    (tmp_path / "m.csv").write_text("id,text,audio\na,Hello,\nb,Hello,gone.wav\nc,Bye,\n")
    config = BatchConfig({"backend": "silent"})
    _, summary = run_batch(tmp_path / "m.csv", tmp_path / "o", config, InlinePool(), 3, progress=False)
    lines = json.loads((tmp_path / "o" / "report.json").read_text())["lines"]
    assert [(e["id"], e["status"]) for e in lines] == [("a", "ok"), ("b", "failed"), ("c", "ok")]
    assert "gone.wav" in lines[1]["error"] and summary["failed"] == 1


def test_a_local_worker_killed_midway_loses_no_line(tmp_path):
    import signal
    import time

    psutil = pytest.importorskip("psutil", reason="psutil (a dask[distributed] dependency) finds the worker")
    manifest = tmp_path / "m.jsonl"
    manifest.write_text("".join(json.dumps({"id": f"w{n:02d}", "text": "<sad>We walked along the river for hours, "
                                            f"talking about everything and nothing, line {n}."}) + "\n"
                                for n in range(16)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "expressive_speech", "batch", str(manifest), "--out", str(out),
                             "--jobs", "2", "--no-progress"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and proc.poll() is None and time.monotonic() < deadline:
        workers = [p for p in psutil.Process(proc.pid).children(recursive=True) if p.is_running()
                   and not (p.ppid() == proc.pid and "from multiprocessing" in " ".join(p.cmdline()))]
        # forks of the client (Linux), or of a forkserver, or spawned: not a forkserver or resource tracker
        if workers and list(out.glob("*/" + STAMP)):
            workers[0].send_signal(signal.SIGKILL)
            killed = len(list(out.glob("*/" + STAMP)))
        time.sleep(0.02)
    stdout, stderr = proc.communicate(timeout=300)
    assert killed is not None and killed < 16, "the batch ended before a worker could be killed"
    assert proc.returncode == 0, stderr
    lines = json.loads((out / "report.json").read_text())["lines"]
    assert [e["id"] for e in lines] == [f"w{n:02d}" for n in range(16)] and {e["status"] for e in lines} == {"ok"}


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_no_scratch_folder_is_left_behind(tmp_path, jobs):
    (tmp_path / "m.csv").write_text("id,text\na,Hello there.\nb,Goodbye.\nc,Again.\n")
    (tmp_path / "tmp").mkdir()
    env = {**os.environ, "TMPDIR": str(tmp_path / "tmp"),
           "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, "-m", "expressive_speech", "batch", str(tmp_path / "m.csv"), "--out",
                        str(tmp_path / "out"), "--jobs", jobs, "--no-progress"], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "out").glob("*/animation.json"))) == 3
    assert list((tmp_path / "tmp").glob("es-batch-*")) == []  # each worker's scratch folder went with it


def test_a_local_job_is_written_by_its_worker_and_a_remote_one_carries_its_bytes(tmp_path):
    from expressive_speech.core.batch.jobs import make_job, run_job
    from expressive_speech.core.batch.manifest import Line

    config = BatchConfig({"voice": "en-us"})
    line = Line(2, "a", text="<happy>Hello there")
    remote = run_job(make_job(line, config))                   # Dask: the bytes come back, nothing is written
    assert remote.status == "ok" and remote.written == () and [n for n, _ in remote.files] == [
        "animation.json", "speech.wav"]
    local_job = make_job(line, config, folder=tmp_path / "a")
    local = run_job(local_job)                                 # local: the worker writes the folder itself
    assert local.status == "ok" and local.files == () and local.written == ("animation.json", "speech.wav")
    assert {n: (tmp_path / "a" / n).read_bytes() for n in local.written} == dict(remote.files)
    assert is_current(tmp_path / "a", local_job.hash) and local.duration == remote.duration > 0
    (tmp_path / "a" / ".speech.wav.4242.tmp").write_bytes(b"RI")   # a worker lost mid-write before
    bad = run_job(make_job(Line(2, "a", text="Hello", voice="vulcan"), config, folder=tmp_path / "a"))
    assert bad.status == "failed" and "vulcan" in bad.error
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == []  # a failed line leaves nothing stale
    (tmp_path / "b").write_text("a file where the folder goes")
    blocked = run_job(make_job(line, config, folder=tmp_path / "b"))
    assert blocked.status == "failed" and blocked.error.startswith(f"cannot write {tmp_path / 'b'}")
    assert blocked.files == () and blocked.duration == remote.duration


def test_local_workers_check_the_voices_and_rigs(tmp_path):
    from expressive_speech.core.batch.checks import validate_lines
    from expressive_speech.core.batch.runner import ProcessPool

    manifest = tmp_path / "m.csv"
    manifest.write_text("id,text,voice,rig,fps\na,hi,vulcan,,\nb,fine,,nope,\nc,<hapy>x,,,\nd,ok,en-gb,arkit,0\n"
                        "a,dup,,,\n")
    config = BatchConfig({"voice": "en-us"})
    with pytest.raises(ManifestError) as here:
        validate_lines(manifest, config)
    pool = ProcessPool(2)
    try:
        with pytest.raises(ManifestError) as there:                # the same problems, in the same order
            validate_lines(manifest, config, pool.submit_call)
        with pytest.raises(SpeechError, match="^--rig: .*'nope'"):  # a bad option: said once, by the worker
            validate_lines(manifest, BatchConfig({"voice": "en-us", "rig": "nope"}), pool.submit_call)
        manifest.write_text("id,text,voice\na,hi,en-gb\nb,there,\n")
        assert validate_lines(manifest, config, pool.submit_call) == {"lines": 2, "synthesised": 2, "recording": 0,
                                                               "timings": 0}
    finally:
        pool.close()
    assert there.value.problems == here.value.problems and len(here.value.problems) == 5


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux forks its workers; elsewhere they spawn")
def test_workers_are_forks_of_the_client_only_while_it_has_no_other_thread():
    import threading

    from expressive_speech.core.batch.workers import worker_context

    code = ("from expressive_speech.core.batch.workers import worker_context; "
            "print(worker_context().get_start_method())")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.stdout.split() == ["fork"], r.stderr  # a fresh client: no second interpreter to start
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:  # a fork of a threaded process may deadlock in a lock another thread held (a broken pool's replacement)
        assert worker_context().get_start_method() == "forkserver"
    finally:
        stop.set()
        thread.join()


def test_the_last_lines_go_longest_first_and_the_report_keeps_the_manifest_order(tmp_path):
    from expressive_speech.core.batch.runner import InlinePool, ProcessPool, run_batch

    manifest = tmp_path / "m.jsonl"
    words = [3, 1, 4, 1, 5, 9, 2, 6, 5, 3, 5, 8]  # the last 4 × 2 workers are held, then sent longest first
    rows = [{"id": f"t{n:02d}", "text": " ".join(["word"] * k)} for n, k in enumerate(words)]
    manifest.write_text("".join(json.dumps(r) + "\n" for r in rows))
    config = BatchConfig({"backend": "silent"})
    run_batch(manifest, tmp_path / "one", config, InlinePool(), len(rows), progress=False)
    sent: list[str] = []

    class Noting(ProcessPool):  # the real pool; it only notes the order the lines are given to it
        def submit(self, job):
            sent.append(job.id)
            return super().submit(job)

    run_batch(manifest, tmp_path / "two", config, Noting(2), len(rows), progress=False)
    assert sent == ["t00", "t01", "t02", "t03", "t05", "t11", "t07", "t04", "t08", "t10", "t09", "t06"]
    assert read_tree(tmp_path / "two") == read_tree(tmp_path / "one")
    lines = json.loads((tmp_path / "two" / "report.json").read_text())["lines"]
    assert [e["id"] for e in lines] == [r["id"] for r in rows]


def test_chunked_tasks_keep_the_order_the_bytes_and_resume(tmp_path):
    from expressive_speech.core.batch.runner import InlinePool, ProcessPool, chunk_size, run_batch

    assert [chunk_size(n, 2, 8) for n in (1000, 64, 40, 8, 7, 1)] == [8, 8, 5, 1, 1, 1]  # smaller toward the end
    manifest = tmp_path / "m.jsonl"
    rows = [{"id": f"c{n:02d}", "text": f"<happy>Chunk line {n}."} for n in range(40)]
    manifest.write_text("".join(json.dumps(r) + "\n" for r in rows))
    config = BatchConfig({"backend": "silent"})
    run_batch(manifest, tmp_path / "one", config, InlinePool(), 40, progress=False)
    tasks: list[int] = []

    class Counting(ProcessPool):  # the real pool; it only notes the size of each task it is given
        def submit(self, job):
            tasks.append(1)
            return super().submit(job)

        def submit_chunk(self, jobs):
            tasks.append(len(jobs))
            return super().submit_chunk(jobs)

    run_batch(manifest, tmp_path / "two", config, Counting(2), 40, progress=False, chunk=8, window=16)
    assert read_tree(tmp_path / "two") == read_tree(tmp_path / "one")
    assert sum(tasks) == 40 and max(tasks) == 5 and tasks[-1] == 1 and len(tasks) < 25
    for n in (3, 17, 38):                                       # three edited lines among unchanged ones
        rows[n]["text"] = "<sad>Edited."
    manifest.write_text("".join(json.dumps(r) + "\n" for r in rows))
    _, summary = run_batch(manifest, tmp_path / "two", config, ProcessPool(2), 40, progress=False, chunk=8,
                           resume=True)
    lines = json.loads((tmp_path / "two" / "report.json").read_text())["lines"]
    assert [e["id"] for e in lines] == [r["id"] for r in rows]
    assert [e["id"] for e in lines if e["status"] == "ok"] == ["c03", "c17", "c38"] and summary["skipped"] == 37


@pytest.mark.skipif(os.name != "posix", reason="a process's liveness is asked with kill(pid, 0) on POSIX only")
def test_a_killed_workers_scratch_folder_goes_with_the_next_run(tmp_path):
    (tmp_path / "m.csv").write_text("id,text\na,Hello there.\n")
    tmp = tmp_path / "tmp"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp / f"es-batch-{int(dead.stdout)}-x1y2z3" / "out"   # its process is gone
    alive = tmp / f"es-batch-{os.getpid()}-a1b2c3" / "out"        # this one's is not
    old = tmp / "es-batch-q9w8e7"                                 # no process in its name: not ours to judge
    for folder in (stale, alive, old):
        folder.mkdir(parents=True)
    (stale / "speech.wav").write_bytes(b"RIFF")
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, "-m", "expressive_speech", "batch", str(tmp_path / "m.csv"), "--out",
                        str(tmp_path / "out"), "--jobs", "1", "--no-progress"], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp.iterdir()) == sorted([alive.parent.name, old.name])
