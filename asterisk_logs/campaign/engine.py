"""Run a campaign on Dask: one task per run, the catalogue written after each one.

:func:`run_campaign` expands and validates the spec, prepares the folder (``runs/``,
``spec.toml``, ``environment.json``), keeps the runs the catalogue already has as done (with
their log), and submits the others, longest first, to a Dask cluster (:mod:`.cluster`): by
default a ``LocalCluster`` on this machine (one process per worker, one thread each: a
controller is Python and holds the GIL; scheduler and dashboard on 127.0.0.1), or the cluster
of ``scheduler`` (``tcp://host:port``). For a new folder the cluster starts while the spec is
expanded. Each finished task's row goes into the catalogue at once (:mod:`.catalogue`; tasks
that finish while it is being written go in with the next rewrite); a task that fails, or
whose worker died, is a ``failed`` row and the others go on. Nothing but data crosses to a
worker: JSON text and paths, the task named by its module."""

from __future__ import annotations

import contextlib
import itertools
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from asterisk_logs.campaign.catalogue import (
    CATALOGUE,
    ENVIRONMENT,
    SPEC,
    environment,
    missing,
    read_catalogue,
    write_catalogue,
    write_environment,
)
from asterisk_logs.campaign.errors import CampaignError
from asterisk_logs.campaign.jobs import Job, iter_jobs, unique
from asterisk_logs.campaign.spec import CampaignSpec
from asterisk_logs.campaign.tasks import RUNS_FOLDER, TASKS, first_line

__all__ = ["CampaignResult", "Progress", "prepare_folder", "run_campaign"]

Row = dict[str, Any]
#: How long to wait for an existing scheduler to answer.
CONNECT_TIMEOUT = "10s"


class Progress:
    """What a campaign tells as it goes (the CLI draws a bar; the default tells nothing)."""

    def start(self, total: int, skipped: int, dashboard: str | None) -> None:
        """``total`` runs to do now, ``skipped`` already done, the dashboard's address."""

    def finished(self, row: Row) -> None:
        """One run finished (its catalogue row)."""

    def close(self) -> None:
        """The campaign ended (or was interrupted)."""


@dataclass(frozen=True)
class CampaignResult:
    """A campaign that ran: its rows in the catalogue, and what this call did."""

    folder: Path
    #: The rows of this spec's runs (done before or now), in the spec's order.
    runs: pd.DataFrame
    #: Runs executed by this call, and those of them that failed.
    ran: int
    failed: int
    #: Runs the catalogue already had as done (not run again).
    skipped: int

    @property
    def all_done(self) -> bool:
        """Every run of the spec is done."""
        return bool((self.runs["status"] == "done").all()) if len(self.runs) else True


def check_folder(spec: CampaignSpec, folder: Path, force: bool = False) -> None:
    """Refuse, before anything is written, a folder that holds another campaign (unless
    ``force``: its rows stay and the new spec's runs are added) or is not a campaign's."""
    if folder.exists() and not folder.is_dir():
        raise CampaignError(f"--out {folder} is a file", "give a folder")
    if not folder.parent.is_dir():
        raise CampaignError(
            f"--out {folder}: the folder {folder.parent} does not exist", "create it first"
        )
    stored = folder / SPEC
    if stored.is_file() and stored.read_text() != spec.to_toml() and not force:
        raise CampaignError(
            f"{folder} holds another campaign (its {SPEC} differs)",
            "give another --out, or add --force to run this spec there too",
        )
    if not stored.is_file() and folder.is_dir() and any(folder.iterdir()) and not force:
        raise CampaignError(
            f"{folder} is a folder that is not empty and not a campaign",
            "give another --out, or add --force",
        )


def prepare_folder(spec: CampaignSpec, folder: Path, force: bool = False) -> None:
    """Make the campaign folder (:func:`check_folder` first) with ``runs/`` and the spec."""
    check_folder(spec, folder, force)
    (folder / RUNS_FOLDER).mkdir(parents=True, exist_ok=True)
    (folder / SPEC).write_text(spec.to_toml())


def _done_rows(folder: Path) -> dict[str, Row]:
    """The catalogue's rows by run id (none for a new folder)."""
    if not (folder / CATALOGUE).is_file():
        return {}
    frame = read_catalogue(folder)
    rows: dict[str, Row] = {}
    for record in frame.to_dict(orient="records"):
        clean = {str(k): (None if missing(v) else v) for k, v in record.items()}
        rows[str(clean["run_id"])] = clean
    return rows


def _is_done(row: Row, folder: Path) -> bool:
    log = row.get("log")
    return row.get("status") == "done" and bool(log) and (folder / str(log)).is_file()


def run_campaign(
    spec: CampaignSpec,
    folder: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    processes: bool = True,
    progress: Progress | None = None,
    submit: Callable[[Job], None] | None = None,
) -> CampaignResult:
    """Run every run of ``spec`` the catalogue of ``folder`` lacks or has as failed (module
    docstring); ``workers``: local workers (default: one per core); ``scheduler``: an
    existing cluster's address instead; ``processes``: False runs the local workers as
    threads of this process (tests, a debugger); ``submit``: called with each submitted job."""
    if workers is not None and workers < 1:
        raise CampaignError(f"--workers {workers}", "give 1 or more workers")
    from asterisk_logs.campaign.cluster import ClusterStart, dashboard_link  # noqa: PLC0415

    out = Path(folder)
    check_folder(spec, out, force)
    tell = progress or Progress()
    ran = failed = 0
    with contextlib.ExitStack() as stack:
        pending = iter_jobs(spec)  # every run validated before anything is written
        first = list(itertools.islice(pending, 1))  # a misspelt name: refused before a start

        def start() -> ClusterStart:
            cluster = ClusterStart(workers, scheduler, processes, CONNECT_TIMEOUT)
            stack.callback(cluster.close)
            return cluster

        # A new folder has every run to do: its cluster starts while the rest is expanded.
        starting = start() if first and not (out / CATALOGUE).is_file() else None
        jobs = unique(itertools.chain(first, pending))
        rows = _done_rows(out) if out.is_dir() else {}
        todo = [j for j in jobs if not _is_done(rows.get(j.run_id, {}), out)]
        skipped = len(jobs) - len(todo)
        if todo and starting is None:
            starting = start()
        # A cluster that cannot be reached is refused before anything is written.
        client = starting.client() if todo and starting is not None else None
        prepare_folder(spec, out, force)
        if todo or not (out / ENVIRONMENT).is_file():  # where the new runs run
            extra: dict[str, Any] = {"scheduler": scheduler or "local", "workers": workers}
            if client is not None:  # each worker's own (on a cluster: other machines)
                extra["worker_environments"] = client.run(environment)
            write_environment(out, extra)
        stack.callback(tell.close)
        link = None if client is None else dashboard_link(client, local=scheduler is None)
        tell.start(len(todo), skipped, link)
        if client is not None:
            ran, failed = _run_jobs(client, todo, jobs, rows, out, tell, submit)
    catalogue = write_catalogue(out, _in_order(rows, jobs))
    mine = catalogue[catalogue["run_id"].isin([j.run_id for j in jobs])].reset_index(drop=True)
    return CampaignResult(out, mine, ran, failed, skipped)


def _run_jobs(  # noqa: PLR0917 (the campaign's state, passed once)
    client: Any,
    todo: list[Job],
    jobs: list[Job],
    rows: dict[str, Row],
    out: Path,
    tell: Progress,
    submit: Callable[[Job], None] | None,
) -> tuple[int, int]:
    """Submit ``todo`` and put each finished run's row into ``rows`` and the catalogue;
    (runs finished, of which failed)."""
    from distributed import as_completed  # noqa: PLC0415

    runs_dir = str((out / RUNS_FOLDER).resolve())
    by_key: dict[str, Job] = {}
    futures = []
    # Longest first, so that no long run is left alone at the end while the other workers
    # idle (Dask starts what was submitted first).
    for job in sorted(todo, key=_expected_s, reverse=True):
        # A key of its own: an existing cluster may remember an earlier try's.
        key = f"asterisk-{job.kind}-{job.run_id}-{uuid.uuid4().hex[:8]}"
        futures.append(
            client.submit(TASKS[job.kind], job.payload, job.run_id, runs_dir, key=key, pure=False)
        )
        by_key[key] = job
        if submit is not None:
            submit(job)
    ran = failed = 0
    # Runs that finished while the catalogue was written go in together: one rewrite per
    # batch keeps a campaign of 10,000 short runs from being spent on it.
    completed = as_completed(futures)  # type: ignore[no-untyped-call]
    for batch in completed.batches():  # type: ignore[no-untyped-call]
        done = [_row_of(future, by_key[future.key]) for future in batch]
        for row in done:
            rows[row["run_id"]] = row
        write_catalogue(out, _in_order(rows, jobs))  # before anything can stop us
        for row in done:
            ran += 1
            failed += row["status"] != "done"
            tell.finished(row)
    return ran, failed


#: Rough simulated length of a run of each scenario without --duration [s] (a climb: per rung).
_SCENARIO_S = {"hold": 5.0, "paper-lift": 10.6, "climb": 12.0}


def _expected_s(job: Job) -> float:
    """A rough length of a job, to submit the long ones first (a replay: its log's size)."""
    params = dict(job.params)
    if job.kind == "replay":
        return float(Path(str(params["log_source"])).stat().st_size) * 1e-6
    if params.get("duration_s") is not None:
        return float(params["duration_s"])
    rungs = params.get("rungs") or 3
    scale = float(rungs) if params.get("scenario") == "climb" else 1.0
    return _SCENARIO_S.get(str(params.get("scenario")), 10.0) * scale


def _row_of(future: Any, job: Job) -> Row:
    """A finished task's row with the job's parameters; a task whose worker died (or that
    could not run at all) as a failed row."""
    try:
        row: Row = dict(future.result())
    except Exception as err:  # a lost worker fails one run, not the campaign
        row = {"status": "failed", "error": first_line(err), "log": None}
    row["run_id"] = job.run_id
    row["kind"] = job.kind
    row["description"] = job.payload
    return {**dict(job.params), **row}


def _in_order(rows: dict[str, Row], jobs: list[Job]) -> list[Row]:
    """This spec's rows in its order, then rows of other specs the folder ran."""
    ids = [j.run_id for j in jobs]
    known = set(ids)
    return [rows[i] for i in ids if i in rows] + [r for i, r in rows.items() if i not in known]
