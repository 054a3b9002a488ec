"""The Dask cluster a campaign runs on: started in the background, its workers warmed.

:class:`ClusterStart` makes the client in a thread of its own, so that a local cluster's
scheduler and worker processes start while this process expands the spec and reads the
catalogue. Each worker imports what a task needs (the recorder, the simulator, MuJoCo, the
log reader, the replay) when it starts, before it takes a task (:func:`warm`: a worker
``preload`` on a local cluster, a :class:`WarmWorker` plugin on an existing one), so the first
task a worker runs takes as long as the others. A local cluster's scheduler, workers and
dashboard listen on 127.0.0.1 only.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
import threading
from collections.abc import Iterator
from typing import Any

from distributed import Client, LocalCluster
from distributed.diagnostics.plugin import WorkerPlugin

from asterisk_logs.campaign.errors import CampaignError
from asterisk_logs.campaign.tasks import first_line

__all__ = ["LOOPBACK", "TASK_MODULES", "ClusterStart", "WarmWorker", "dashboard_link", "warm"]

#: Where a local cluster listens.
LOOPBACK = "127.0.0.1"
#: What a task imports on its first run (recorder, simulator and MuJoCo, log reader, replay).
TASK_MODULES = (
    "asterisk_logs.run",
    "asterisk_logs.log.load",
    "asterisk_logs.log.model",
    "recorder.backends",
    "recorder.simulated",
    "sim.mjcf",
    "sim.perturb",
    "replay.replay",
    "replay.output",
)


def warm() -> None:
    """Import every module a task needs (once per process; later calls cost nothing)."""
    for name in TASK_MODULES:
        importlib.import_module(name)


def dask_setup(worker: Any) -> None:
    """A local worker's preload: warm it before it registers with the scheduler."""
    warm()


class WarmWorker(WorkerPlugin):
    """The same warm-up on the workers of an existing cluster (and those that join later)."""

    name = "asterisk-logs-warm"

    def setup(self, worker: Any) -> None:
        """Warm the worker."""
        warm()


@contextlib.contextmanager
def _client(
    workers: int | None, scheduler: str | None, processes: bool, timeout: str
) -> Iterator[Any]:
    """A client of ``scheduler``'s cluster, or of a local cluster of ``workers`` (worker
    processes, or threads of this process when not ``processes``); its workers warmed."""
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=timeout)  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError) as err:
            raise CampaignError(
                f"no Dask scheduler answers at {scheduler} ({first_line(err)})",
                "start one (dask scheduler --host 127.0.0.1) or drop --scheduler",
            ) from err
        try:
            client.register_plugin(WarmWorker())
            yield client
        finally:
            client.close()  # type: ignore[no-untyped-call]
        return
    n = workers if workers is not None else max(1, os.cpu_count() or 1)
    # Threads of this process talk in-process (no host); worker processes over loopback only.
    where = {"host": LOOPBACK} if processes else {}
    with LocalCluster(  # type: ignore[no-untyped-call]
        n_workers=n,
        threads_per_worker=1,
        processes=processes,
        dashboard_address=f"{LOOPBACK}:0",
        silence_logs=logging.ERROR,
        preload=[__name__],
        **where,
    ) as cluster:
        # Not ``with Client``: that sets a context variable of the thread that starts it.
        client = Client(cluster)  # type: ignore[no-untyped-call]
        try:
            yield client
        finally:
            client.close()  # type: ignore[no-untyped-call]


def dashboard_link(client: Any, local: bool) -> str | None:
    """The dashboard's address, when the scheduler serves one (it needs bokeh): a local
    cluster's on the loopback address it listens on, an existing cluster's as it says."""
    port = client.scheduler_info().get("services", {}).get("dashboard")
    if port is None:
        return None
    if local:  # the link Dask makes names this machine's address, not the one bound
        return f"http://{LOOPBACK}:{port}/status"
    link = client.dashboard_link
    return str(link) if link else None


class ClusterStart:
    """A Dask client being made in a background thread: :meth:`client` waits for it (and
    raises what its start raised); :meth:`close` closes it, or waits for its start and
    closes it."""

    def __init__(
        self, workers: int | None, scheduler: str | None, processes: bool, timeout: str
    ) -> None:
        self.local = scheduler is None
        self._stack = contextlib.ExitStack()
        self._made: Any = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._start,
            args=(workers, scheduler, processes, timeout),
            name="asterisk-campaign-cluster-start",
            daemon=True,
        )
        self._thread.start()

    def _start(self, *args: Any) -> None:
        try:
            self._made = self._stack.enter_context(_client(*args))
        except BaseException as err:  # given to the caller by client()
            self._error = err

    def client(self) -> Any:
        """The client, once its cluster is up."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._made

    def close(self) -> None:
        """Close the client and its local cluster (after its start, if still starting)."""
        self._thread.join()
        self._stack.close()
