"""Campaigns on a 2-worker local cluster and on a scheduler started here: the same logs as
one run at a time, resume, failures recorded, replay regressions, the CLI's refusals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from asterisk_logs.campaign import CampaignSpec, Progress, run_campaign, runs
from asterisk_logs.campaign.jobs import expand
from asterisk_logs.cli import main
from asterisk_logs.log.load import open_log
from asterisk_logs.run import RunSpec
from recorder.backends import record

LIFT = {
    "base": {"scenario": "paper-lift", "duration": 0.5},
    "grid": {"controller": ["proposed", "previous"], "K1z": [0.05, 0.1]},
}

CONTROLLERS = textwrap.dedent("""
    from asterisk_logs.controllers import ForceDistributionController


    class Raises(ForceDistributionController):
        def step(self, q, d_move):
            if self._tick >= 6:
                raise ZeroDivisionError("boom\\nsecond line")
            return super().step(q, d_move)


    class Dies(ForceDistributionController):
        def step(self, q, d_move):
            import os

            os._exit(9)  # the worker process dies mid-run


    class NoMargin(ForceDistributionController):
        def force_margin(self, s_z, e_x):
            return s_z * 0.02
""")


def _payloads(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Every message of a log, by topic (its metadata differs: the wall clock of its start)."""
    log = open_log(path)
    out = {}
    for topic in log.topics:
        out[topic] = list(zip(log.times(topic).tolist(), log.payloads(topic), strict=True))
    return out


@pytest.fixture(scope="module")
def lift(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """A 3-run campaign (proposed at two K1z, previous) on 2 local workers."""
    folder = tmp_path_factory.mktemp("lift") / "camp"
    return run_campaign(CampaignSpec.from_dict(LIFT), folder, workers=2)


def test_campaign_logs_equal_the_same_runs_one_by_one(lift: Any, tmp_path: Path) -> None:
    frame = lift.runs
    assert (lift.ran, lift.failed, len(frame)) == (3, 0, 3)
    assert list(frame["status"]) == ["done"] * 3
    for row in frame.itertuples():
        spec = RunSpec.from_json(row.description)
        alone = record(spec, tmp_path / f"{row.run_id}.mcap")
        mine, theirs = _payloads(lift.folder / row.log), _payloads(alone.path)
        assert mine.keys() == theirs.keys()
        for topic in mine:
            assert mine[topic] == theirs[topic], topic  # bit for bit, every message
        # The row's metrics are those of the run done alone.
        assert row.ticks == alone.summary["ticks"] and row.rise_m == alone.summary["rise_m"]
        E = open_log(alone.path).records("/controller/state")["e_norm"]
        assert row.peak_E_mm == round(float(np.max(E)) * 1e3, 3)
    # previous has no K1z: its one run has no value in that column
    assert frame.loc[frame["controller"] == "previous", "K1z"].isna().all()
    stored = json.loads((lift.folder / "environment.json").read_text())
    assert stored["packages"]["distributed"] and stored["cpus"] == os.cpu_count()
    workers = stored["worker_environments"]
    assert len(workers) == 2 and all(w["packages"]["asterisk-logs"] for w in workers.values())
    assert expand(CampaignSpec.from_toml(lift.folder / "spec.toml")) == expand(
        CampaignSpec.from_dict(LIFT)
    )


class StopAfter(Progress):
    """Ctrl-C after ``n`` runs have finished."""

    def __init__(self, n: int) -> None:
        self.n, self.seen = n, 0

    def finished(self, row: dict[str, Any]) -> None:
        self.seen += 1
        if self.seen == self.n:
            raise KeyboardInterrupt


GAINS = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5]


def test_an_interrupted_campaign_resumes_with_only_the_rest(tmp_path: Path) -> None:
    spec = CampaignSpec.from_dict(
        {"base": {"scenario": "hold", "duration": 0.2}, "grid": {"K1z": GAINS}}
    )
    # Workers as threads of this process here (the recorder then runs off the main thread).
    with pytest.raises(KeyboardInterrupt):
        run_campaign(spec, tmp_path, workers=2, processes=False, progress=StopAfter(2))
    half = runs(tmp_path)  # a whole catalogue: the rows finished before the interrupt
    n = len(half)
    assert 2 <= n < len(GAINS) and set(half["status"]) == {"done"}
    assert all((tmp_path / p).is_file() for p in half["log"])
    again = run_campaign(spec, tmp_path, workers=2, processes=False)
    assert (again.skipped, again.ran, again.failed) == (n, len(GAINS) - n, 0)
    assert sorted(again.runs["K1z"]) == GAINS
    assert len(list((tmp_path / "runs").glob("*.mcap"))) == len(GAINS)
    # A log lost since counts as not done; the same spec again runs that one only.
    (tmp_path / again.runs["log"][0]).unlink()
    third = run_campaign(spec, tmp_path, workers=1, processes=False)
    assert (third.skipped, third.ran) == (len(GAINS) - 1, 1)


def test_a_failing_run_is_recorded_and_the_others_go_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "ctl.py").write_text(CONTROLLERS)
    out = tmp_path / "camp"
    argv = ["sweep", "--scenario", "hold", "--duration", "0.3", "--out", str(out)]
    argv += ["--grid", f"controller=proposed,{tmp_path / 'ctl.py'}:Raises", "--workers", "2"]
    assert main(argv) == 1  # the campaign ran; one run failed
    frame = runs(out).set_index("controller")
    failed = frame.loc[f"{tmp_path / 'ctl.py'}:Raises"]
    assert failed["status"] == "failed" and pd.isna(failed["log"])
    assert "raised ZeroDivisionError at tick 6: boom" in failed["error"]
    assert "second line" not in failed["error"]
    assert frame.loc["proposed", "status"] == "done"
    assert "failed: run" in capsys.readouterr().err
    assert not list((out / "runs").glob(".*"))  # no partial log left behind
    # Run again: only the failed one runs (and fails again).
    assert main(argv) == 1
    assert "1 ran now (1 failed), 1 already done" in capsys.readouterr().out


def test_a_killed_worker_fails_its_run_only(tmp_path: Path) -> None:
    import dask  # noqa: PLC0415

    (tmp_path / "ctl.py").write_text(CONTROLLERS)
    grid = {"controller": ["proposed", f"{tmp_path / 'ctl.py'}:Dies"]}
    spec = CampaignSpec.from_dict({"base": {"scenario": "hold", "duration": 0.2}, "grid": grid})
    # Dask retries a task whose worker died on another worker; once is enough here.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        result = run_campaign(spec, tmp_path / "camp", workers=2)
    frame = runs(tmp_path / "camp").set_index("controller")
    assert (result.ran, result.failed) == (2, 1)
    assert frame.loc["proposed", "status"] == "done"
    dead = frame.loc[f"{tmp_path / 'ctl.py'}:Dies"]
    assert dead["status"] == "failed" and "KilledWorker" in dead["error"]


def test_replay_campaign_flags_a_modified_controller(
    lift: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    refs = lift.folder / "runs"
    same = ["sweep", "--replay", str(refs), "--check", "--workers", "2"]
    assert main([*same, "--out", str(tmp_path / "same")]) == 0
    text = capsys.readouterr().out
    assert text.count("identical, bit for bit") == 3
    (tmp_path / "ctl.py").write_text(CONTROLLERS)
    variant = ["--grid", f"controller=proposed,{tmp_path / 'ctl.py'}:NoMargin"]
    logs = [str(refs / p.split("/")[-1]) for p in lift.runs["log"][:2]]  # the proposed logs
    argv = ["sweep", "--replay", *logs, "--check", *variant, "--out", str(tmp_path / "mod")]
    assert main(argv) == 1
    captured = capsys.readouterr()
    assert "diverged beyond the tolerance" in captured.err
    frame = runs(tmp_path / "mod")
    modified = frame[frame["controller"].str.endswith(":NoMargin")]
    assert len(modified) == 2 and not modified["identical"].any()
    assert (modified["first_divergence_tick"] >= 0).all()
    assert (modified["max_abs_f_m"] > 0).all()
    # The log recorded at K1z = 0.05 replays identically through proposed: its own K1z.
    assert frame[frame["controller"] == "proposed"]["identical"].all()
    assert "diverges at tick" in captured.out


def _start(args: list[str]) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def test_sweep_runs_on_an_existing_scheduler(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    file = tmp_path / "scheduler.json"
    procs = [
        _start(
            [
                *("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0"),
                *("--no-dashboard", "--scheduler-file", str(file)),
            ]
        )
    ]
    try:
        for _ in range(200):
            if file.is_file() and file.stat().st_size:
                break
            time.sleep(0.05)
        address = json.loads(file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(
            _start(
                [
                    *("distributed.cli.dask_worker", address, "--nthreads", "1"),
                    *("--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"),
                ]
            )
        )
        out = tmp_path / "camp"
        argv = ["sweep", "--scenario", "hold", "--duration", "0.2", "--grid", "K1z=0.05,0.1"]
        argv += ["--grid", "controller=proposed,previous"]
        assert main([*argv, "--scheduler", address, "--out", str(out)]) == 0
        assert "note: 4 combinations are 3 runs" in capsys.readouterr().err
        frame = runs(out)
        assert list(frame["status"]) == ["done"] * 3
        assert all((out / p).is_file() for p in frame["log"])
    finally:
        for p in procs:
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            p.wait(timeout=30)


def test_a_scheduler_that_does_not_answer_is_refused_before_anything_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from asterisk_logs.campaign import engine  # noqa: PLC0415

    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", "1s")
    argv = ["sweep", "--grid", "K1z=0.1", "--scheduler", "tcp://127.0.0.1:9", "--out"]
    assert main([*argv, str(tmp_path / "out")]) == 2
    assert "no Dask scheduler answers at tcp://127.0.0.1:9" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "--grid", "Kzz=1,2"],
        ["sweep", "--grid", "K1z=0.1,9"],
        ["sweep", "--grid", "K1z"],
        ["sweep", "--grid", "controller=nope"],
        ["sweep", "--grid", "l=50,300"],
        ["sweep", "--grid", "seed=a"],
        ["sweep", "--grid", "K1z=0.1", "--grid", "K1z=0.2"],
        ["sweep", "--grid", "K1z=0.1", "--set", "K1z=0.2"],
        ["sweep", "--grid", "K1z=0.1", "--workers", "0"],
        ["sweep", "--grid", "K1z=0.1", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
        ["sweep", "--grid", "K1z=0.1", "--check"],
        ["sweep", "--grid", "K1z=0.1", "--tolerance", "0"],
        ["sweep", "--replay", "missing.mcap"],
        ["sweep", "--replay", "missing.mcap", "--scenario", "hold"],
        ["sweep"],
        ["sweep", "spec.toml"],
        ["sweep", "spec.toml", "--grid", "K1z=0.1"],
        ["runs", "nowhere"],
        ["runs", "nowhere", "--x", "K1z"],
        ["runs", "nowhere", "--plot", "peak_E_mm"],
    ],
)
def test_bad_input_exits_2_with_one_error_line_and_writes_nothing(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: Any
) -> None:
    monkeypatch.chdir(tmp_path)
    if argv[0] == "sweep":
        argv = [*argv, "--out", "out"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0]
    assert not (tmp_path / "out").exists()


def test_runs_prints_queries_and_plots(
    lift: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = str(lift.folder)
    assert main(["runs", folder, "--where", "controller == 'proposed'", "--csv"]) == 0
    frame = pd.read_csv(__import__("io").StringIO(capsys.readouterr().out))
    assert sorted(frame["K1z"]) == [0.05, 0.1]
    assert main(["runs", folder, "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 3
    assert main(["runs", folder]) == 0
    assert "3 run(s), 3 done, 0 failed" in capsys.readouterr().out
    png = tmp_path / "map.png"
    argv = ["runs", folder, "--plot", "peak_E_mm", "--x", "K1z", "--by", "controller"]
    assert main([*argv, "--out", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main([*argv, "--out", str(png)]) == 2  # refuses to overwrite


def test_view_shows_the_runs_of_a_campaign_a_query_selects(lift: Any, tmp_path: Path) -> None:
    from asterisk_logs.cli.view import _expand_campaigns  # noqa: PLC0415

    folder = str(lift.folder)
    chosen = _expand_campaigns([folder], "controller == 'proposed' and K1z == 0.05")
    assert len(chosen) == 1 and Path(chosen[0]).is_file()
    assert len(_expand_campaigns([folder], None)) == 3
    out = tmp_path / "picked.rrd"
    where = "controller == 'proposed'"
    assert main(["view", folder, "--where", where, "--save", str(out)]) == 0
    assert out.stat().st_size > 0
    assert main(["view", folder, "--where", "K1z == 9", "--save", str(tmp_path / "n.rrd")]) == 2
    log = str(Path(chosen[0]))
    assert main(["view", log, "--where", where, "--save", str(tmp_path / "w.rrd")]) == 2
