"""`batch --scheduler`: the lines as tasks on a real dask.distributed scheduler with worker processes on localhost;
a worker killed mid-batch loses nothing and nothing is written twice; the bytes equal a local run's."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

distributed = pytest.importorskip("distributed", reason="dask[distributed] is not installed "
                                                        "(pip install 'expressive_speech[dask]')")

from expressive_speech.core.cli import main  # noqa: E402

PARENT = os.environ["EXPRESSIVE_SPEECH_TEST_PARENT"]
LINE = "<happy>We crossed the river before sunrise and <sad*0.6>the whole valley was still asleep, line {n}."


def tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != "report.json"}


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1", silence_logs=40) as c:
        yield c


def test_a_worker_killed_mid_batch_loses_nothing(cluster, tmp_path):
    n_lines = 16
    manifest = tmp_path / "m.jsonl"
    manifest.write_text("".join(json.dumps({"id": f"l{n:02d}", "text": LINE.format(n=n)}) + "\n"
                                for n in range(n_lines)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    out = tmp_path / "dask"
    batch = subprocess.Popen([sys.executable, "-m", "expressive_speech", "batch", str(manifest), "--out", str(out),
                              "--scheduler", cluster.scheduler_address, "--no-progress"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        killed = None
        deadline = time.monotonic() + 120
        while killed is None and time.monotonic() < deadline and batch.poll() is None:
            done = len(list(out.glob("*/batch.json"))) if out.exists() else 0
            busy = {w: keys for w, keys in client.processing().items() if keys}
            if done >= 1 and busy:  # results are coming back and a worker is running a line: kill it
                victim = next(iter(busy))
                pid = client.run(os.getpid, workers=[victim])[victim]
                os.kill(pid, signal.SIGKILL)
                killed = (victim, done)
            time.sleep(0.05)
        stdout, stderr = batch.communicate(timeout=300)
    assert killed is not None, "the batch ended before a worker could be killed"
    assert killed[1] < n_lines
    assert batch.returncode == 0, stderr
    report = json.loads((out / "report.json").read_text())
    ids = [e["id"] for e in report["lines"]]
    assert ids == [f"l{n:02d}" for n in range(n_lines)]           # every line once, in manifest order
    assert {e["status"] for e in report["lines"]} == {"ok"}
    assert report["summary"]["duplicates_ignored"] == 0
    assert killed[0] not in cluster.scheduler.workers             # the killed worker is gone; others did its lines
    # the cluster's bytes are the local run's: workers need nothing but the job
    assert main(["batch", str(manifest), "--out", str(tmp_path / "local"), "--jobs", "1", "--no-progress"]) == 0
    assert tree(out) == tree(tmp_path / "local")


def test_unreachable_scheduler_is_one_clear_error(tmp_path):
    (tmp_path / "m.csv").write_text("id,text\na,hi\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([PARENT, os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, "-m", "expressive_speech", "batch", str(tmp_path / "m.csv"), "--out",
                        str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9",
                        "--scheduler-timeout", "1"], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in r.stderr
