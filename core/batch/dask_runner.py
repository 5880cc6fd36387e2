"""``--scheduler tcp://HOST:PORT``: the lines as tasks on a Dask distributed cluster (``pip install
expressive_speech[dask]``); results come back to this client, which writes them into its ``--out``."""

from __future__ import annotations

from .jobs import Job, run_job
from .. import SpeechError


class DaskPool:
    """Submits each job as one task keyed by line id and input hash; a task lost with its worker is re-run by the
    scheduler elsewhere (Dask's ``allowed-failures``), and only the client writes files."""

    local = False  # workers share no filesystem with the client: each result carries its files' bytes back

    def __init__(self, address: str, timeout: float = 10.0):
        try:
            from distributed import Client
        except ImportError:
            raise SpeechError("--scheduler needs Dask: pip install 'expressive_speech[dask]'") from None
        try:
            self._client = Client(address, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise SpeechError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        threads = sum(self._client.nthreads().values())
        self.workers = max(1, threads)

    def submit(self, job: Job):
        return self._client.submit(run_job, job, key=f"expressive-speech-{job.id}-{job.hash[:16]}", pure=False)

    def retry(self, job: Job, exc: BaseException):
        return None  # the scheduler already retried it on other workers; KilledWorker means it kept killing them

    def close(self, cancel: bool = False) -> None:
        self._client.close()
