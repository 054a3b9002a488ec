"""Reliability: a recorder killed at random moments, stopped by signals, and mutated logs."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from asterisk_logs.cli import main
from asterisk_logs.log.load import LogDamageWarning, LogFormatError, open_log
from asterisk_logs.log.read import scan
from asterisk_logs.log.writer import LogWriteError, check_flush_interval
from recorder.record import RecordResult

CHILD = Path(__file__).with_name("crash_child.py")
ROOT = Path(__file__).resolve().parents[2]
FLUSH_S = 0.2
#: Margin for the scheduler: a tick older than FLUSH_S + this at the kill must be on disk.
SLACK_S = 0.15


def _start(
    out: Path, stall_at: int | None = None, backend: str = "sim"
) -> tuple[subprocess.Popen[str], list[tuple[int, float]]]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    stall = [] if stall_at is None else [str(stall_at), backend]
    proc = subprocess.Popen(
        [sys.executable, str(CHILD), str(out), str(FLUSH_S), *stall],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    ticks: list[tuple[int, float]] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            parts = line.split()
            if parts and parts[0] == "tick":
                ticks.append((int(parts[1]), float(parts[2])))

    threading.Thread(target=read, daemon=True).start()
    return proc, ticks


def _wait_for_ticks(ticks: list[tuple[int, float]], n: int, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while len(ticks) < n:
        if time.monotonic() - t0 > timeout:
            raise TimeoutError("the recorder did not start")
        time.sleep(0.01)


@pytest.mark.parametrize("trial", range(10))
def test_sigkill_loses_at_most_the_flush_interval(tmp_path: Path, trial: int) -> None:
    rng = random.Random(trial)
    out = tmp_path / "killed.mcap"
    proc, ticks = _start(out)
    _wait_for_ticks(ticks, 1)
    time.sleep(rng.uniform(0.3, 1.5))
    killed_at = time.monotonic()
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    safe = [n for n, t in ticks if t < killed_at - FLUSH_S - SLACK_S]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = open_log(out)
    assert any(issubclass(w.category, LogDamageWarning) for w in caught)
    state = log.frame("/controller/state")
    on_disk = set(state["tick"])
    missing = [n for n in safe if n not in on_disk]
    assert not missing, f"ticks {missing[:5]}... older than the flush interval were lost"
    # nothing corrupt: every recovered tick has every channel, values finite
    joints = log.frame("/joint_states")
    assert (
        len(joints) >= len(state) - 1 and np.isfinite(joints.filter(like="position/")).all().all()
    )
    assert list(state["tick"]) == list(range(len(state)))
    fixed = tmp_path / "fixed.mcap"
    # exit 3 only when the kill cut a chunk (messages lost); a cut between records loses none
    lost = scan(out).messages_lost
    assert main(["recover", str(out), "--out", str(fixed)]) == (0 if lost == 0 else 3)
    with open(fixed, "rb") as f:
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) > 0
    assert set(open_log(fixed, strict=True).frame("/controller/state")["tick"]) == on_disk


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_and_sigint_finish_the_file(tmp_path: Path, sig: signal.Signals) -> None:
    out = tmp_path / "stopped.mcap"
    proc, ticks = _start(out)
    _wait_for_ticks(ticks, 20)
    proc.send_signal(sig)
    assert proc.wait(timeout=30) == 0
    log = open_log(out, strict=True)  # complete: summary and footer
    assert log.damage is None
    msgs = list(log.frame("/events")["msg"])
    assert msgs[-1] == f"end: stopped by {sig.name}"


STALL_AT = 30


def test_a_stalled_run_is_flushed_on_time_before_a_sigkill(tmp_path: Path) -> None:
    """Flushes follow the clock: every tick before the stall is on disk though no tick ends."""
    out = tmp_path / "stalled.mcap"
    proc, ticks = _start(out, stall_at=STALL_AT)
    _wait_for_ticks(ticks, STALL_AT + 1)
    time.sleep(4 * FLUSH_S)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        state = open_log(out).frame("/controller/state")
    assert list(state["tick"]) == list(range(STALL_AT + 1))


@pytest.mark.parametrize(
    ("sig", "backend"),
    [(signal.SIGTERM, "sim"), (signal.SIGINT, "sim"), (signal.SIGTERM, "dynamixel")],
)
def test_a_signal_finishes_the_log_of_a_stalled_run(
    tmp_path: Path, sig: signal.Signals, backend: str
) -> None:
    out = tmp_path / "stalled.mcap"
    proc, ticks = _start(out, stall_at=STALL_AT, backend=backend)
    _wait_for_ticks(ticks, STALL_AT + 1)
    proc.send_signal(sig)
    assert proc.wait(timeout=30) == 128 + sig.value
    assert proc.stderr is not None
    assert "did not return from its step" in proc.stderr.read()
    log = open_log(out, strict=True)  # finished: summary, footer, every CRC
    assert log.frame("/controller/state")["tick"].max() == STALL_AT
    assert list(log.frame("/events")["msg"])[-1].startswith(f"end: stopped by {sig.name}")


@pytest.mark.parametrize("value", ["inf", "nan", "0", "-1", "1e9"])
def test_flush_interval_out_of_bounds_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str
) -> None:
    out = tmp_path / "run.mcap"
    argv = ["record", "--scenario", "hold", "--duration", "0.1", "--out", str(out)]
    assert main([*argv, "--flush-interval", value]) == 2
    assert "flush" in capsys.readouterr().err.replace("-", " ")
    assert not out.exists()
    with pytest.raises(LogWriteError, match=r"0\.01\.\.60 s"):
        check_flush_interval(float(value))


def _chunk_boundaries(path: Path) -> list[int]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    out = []
    for c in summary.chunk_indexes:
        out += [c.chunk_start_offset, c.chunk_start_offset + c.chunk_length]
    return sorted(set(out))


def _mutants(src: Path) -> list[tuple[str, bytes]]:
    data = src.read_bytes()
    rng = random.Random(7)
    out: list[tuple[str, bytes]] = [("empty", b""), ("random", rng.randbytes(4096))]
    out.append(("text", b"not an mcap file at all\n" * 20))
    out.append(("magic only", data[:8]))
    for b in _chunk_boundaries(src):
        out.append((f"cut at chunk boundary {b}", data[:b]))
        out.append((f"cut inside the record at {b + 5}", data[: b + 5]))
    for k in range(20):
        pos = rng.randrange(8, len(data))
        flipped = bytearray(data)
        flipped[pos] ^= 1 << rng.randrange(8)
        out.append((f"bit flip {k} at {pos}", bytes(flipped)))
    return out


def test_mutated_logs_give_typed_errors_never_a_traceback(
    recorded: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name, data in _mutants(recorded.path):
        path = tmp_path / "mutant.mcap"
        path.write_bytes(data)
        t0 = time.monotonic()
        code = main(["info", str(path)])
        err = capsys.readouterr().err
        assert "Traceback" not in err, name
        # every byte is under a CRC: each mutant is detected (2: not a log, 3: damaged)
        assert code in (2, 3), (name, code)
        assert err.startswith("error: " if code == 2 else "damaged: "), (name, code, err)
        # the library path: a typed error, or a load up to the damage with a warning
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                log = open_log(path)
                log.frames()
            except LogFormatError:
                pass
        assert time.monotonic() - t0 < 10, f"{name} took too long"
