"""Every bad argument a user can give: exit 2, one ``error:`` line naming the problem and the
fix, no traceback, nothing written, and no work started (the fit, the simulation, the replay,
the emulator and the views are replaced by tripwires)."""

from __future__ import annotations

import importlib
import socket
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from asterisk_logs.cli import main
from recorder.record import RecordResult

#: Functions that do the work of a verb: none may run before every argument was checked.
WORK = (
    "asterisk_logs.analysis.calibration.calibrate",
    "recorder.simulated.record_sim",
    "recorder.hardware.record_dynamixel",
    "recorder.backends.record",
    "sim.experiment.simulate",
    "replay.replay.replay",
    "replay.replay.load_inputs",
    "replay.resim.resimulate",
    "replay.views.build_recording",
    "asterisk_logs.dynamixel.emulator.BusEmulator",
    "asterisk_logs.log.load.open_log",
)


class WorkStartedError(AssertionError):
    """A verb started its work before refusing a bad argument."""


@pytest.fixture
def tripwires(monkeypatch: pytest.MonkeyPatch) -> None:
    def trip(*args: Any, **kwargs: Any) -> Any:
        raise WorkStartedError("work started before the arguments were checked")

    # Import every module first: one imported while another's function is replaced would keep
    # the tripwire after the test.
    for target in WORK:
        importlib.import_module(target.rpartition(".")[0])
    for target in WORK:
        monkeypatch.setattr(target, trip)


@pytest.fixture
def busy_port() -> Iterator[int]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
    }


#: (argv with {log} {tmp} {file} {busy} placeholders, text the error must contain)
CASES = [
    # tracebacks before
    (["sim", "paper-lift", "--sim", "nope=1"], "--sim nope=1; give NAME=VALUE"),
    (["sim", "paper-lift", "--sim", "compliance_slope=1.5"], "whole servo counts"),
    (["record", "--scenario", "hold", "--sim", "hook_gap_m=x", "--out", "{tmp}/h.mcap"], "metres"),
    (
        [
            *("record", "--backend", "dynamixel", "--port", "/dev/null"),
            *("--sim", "hook_gap_m=0.002", "--out", "{tmp}/d.mcap"),
        ],
        "--sim hook_gap_m is for --backend sim",
    ),
    (["calibrate", "--fit", "--write", "{tmp}/nodir/x.toml"], "the folder {tmp}/nodir does not"),
    (["calibrate", "--fit", "--write", "{tmp}/x.txt"], "not a .toml file"),
    (["calibrate", "--fit", "--write", "{file}.toml"], "exists; choose another --write or add"),
    (["replay", "{log}", "--report", "{tmp}/nodir/x.json"], "the folder {tmp}/nodir does not"),
    (["replay", "{log}", "--report", "{file}.json"], "exists; choose another --report or add"),
    (["replay", "{log}", "--report", "{log}"], "--report is the input log"),
    (["replay", "{log}", "--out", "{tmp}/r.mcap", "--report", "{tmp}/r.mcap"], "same file"),
    (["replay", "{log}", "--out", "{tmp}/nodir/r.mcap"], "the folder {tmp}/nodir does not"),
    (["demo", "--out", "{file}.mcap"], "--out {file}.mcap is a file"),
    (["demo", "--out", "{tmp}/full"], "paper-lift.mcap exists; choose another --out or add"),
    (["emulate", "--return-delay", "-4"], "return delay -4; give 0..254"),
    (["emulate", "--return-delay", "255"], "return delay 255; give 0..254"),
    (["emulate", "--baud", "-1"], "baud rate -1; give a DX-117 rate"),
    (["emulate", "--baud", "5"], "baud rate 5 bps is not one a DX-117 can set"),
    # flags ignored, nonsense accepted
    (["emulate", "--realistic"], "--realistic without --sim; add --sim"),
    (["controllers", "--set", "K1z=0.2"], "without a controller name; name the controller"),
    (["sim", "paper-lift", "--rungs", "5"], "--rungs 5 with --scenario paper-lift"),
    (["record", "--scenario", "hold", "--rungs", "2", "--out", "{tmp}/x.mcap"], "--rungs 2"),
    (["controllers", "proposed", "--set", "K1z=1e9"], "K1z = 1e+09 is outside its range 0..1"),
    (["controllers", "proposed", "--set", "r=5"], "r = 5 m is outside its range 0.001..0.1 m"),
    (["controllers", "proposed", "--set", "d_ramp=-1"], "d_ramp = -1 samples is outside"),
    (["controllers", "previous", "--set", "K3=50"], "K3 = 50 is outside its range 0..5"),
    (["sim", "hold", "--set", "K1z=1e9"], "outside its range"),
    (["demo", "--set", "K2x=7", "--out", "{tmp}/d"], "K2x = 7 is outside its range"),
    (["demo", "--set", "K1z=abc", "--out", "{tmp}/d"], "K1z = 'abc' is not a number"),
    (["analyze", "forces", "--l", "5000"], "--l 5000 mm; give 100..600 mm"),
    (["analyze", "support", "--l", "300", "5000"], "--l 5000 mm; give 100..600 mm"),
    (["analyze", "torque", "--d", "5000"], "--d 5000 mm; give 10..300 mm"),
    (["record", "--port", "/dev/null", "--out", "{tmp}/x.mcap"], "--port with --backend sim"),
    (["record", "--baud", "57600", "--out", "{tmp}/x.mcap"], "--baud with --backend sim"),
    (["record", "--bus-config", "b.toml", "--out", "{tmp}/x.mcap"], "--bus-config with"),
    (
        ["record", "--backend", "dynamixel", "--port", "p", "--realistic", "--out", "{tmp}/x"],
        "--realistic with --backend dynamixel",
    ),
    (
        ["record", "--backend", "dynamixel", "--port", "p", "--baud", "5", "--out", "{tmp}/x"],
        "baud",
    ),
    (["record", "--out", "{tmp}/nodir/x.mcap"], "the folder {tmp}/nodir does not exist"),
    (["record", "--out", "{file}.mcap"], "{file}.mcap exists; choose another --out or add"),
    (["record", "--out", "{tmp}/x.mcap", "--view-save", "v.txt"], "--view-save v.txt is not"),
    (["record", "--out", "{tmp}/x.mcap", "--view-save", "{file}.rrd"], "exists; choose another"),
    (["record", "--out", "{tmp}/x.mcap", "--view", "--view-save", "{tmp}/v.rrd"], "together"),
    (["record", "--out", "{tmp}/x.mcap", "--flush-interval", "0"], "--flush-interval 0"),
    # the viewer without a display
    (["view", "{log}", "--spawn"], "--spawn: no display"),
    (["view", "{log}", "--web", "--spawn"], "--web and --spawn together"),
    (["view", "{log}", "--web", "--web-port", "{busy}"], "is in use"),
    (["view", "{log}", "--web", "--grpc-port", "{busy}"], "is in use"),
    (["view", "{log}", "--web", "--web-port", "0"], "--web-port 0; give a TCP port"),
    (["view", "{log}", "--web", "--web-port", "9876"], "--web-port and --grpc-port are the same"),
]


@pytest.fixture
def fill(
    tmp_path: Path, tiny_log: RecordResult, busy_port: int, monkeypatch: pytest.MonkeyPatch
) -> Callable[[str], str]:
    """Existing files to refuse, no display, cwd in ``tmp_path``; fills the placeholders."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(tmp_path)
    file = tmp_path / "existing"
    for suffix in (".toml", ".json", ".mcap", ".rrd"):
        file.with_suffix(suffix).write_text("keep me\n")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "paper-lift.mcap").write_text("keep me\n")
    values = {"{log}": str(tiny_log.path), "{tmp}": str(tmp_path), "{file}": str(file)}
    values["{busy}"] = str(busy_port)

    def fill(text: str) -> str:
        for key, value in values.items():
            text = text.replace(key, value)
        return text

    return fill


@pytest.mark.usefixtures("tripwires")
@pytest.mark.parametrize(("argv", "message"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_argument_exits_2_before_any_work(
    argv: list[str],
    message: str,
    fill: Callable[[str], str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    before = _tree(tmp_path)
    code = main([fill(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert fill(message) in err
    assert "; " in err  # the problem, then the fix
    assert out == ""
    assert _tree(tmp_path) == before  # nothing written or overwritten
