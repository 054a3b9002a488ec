"""The control loop stops on a controller that raises or produces unusable values; a recorder's
log is then finished (closed, readable) and the CLI exits 2 without a traceback."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from asterisk_logs.cli import main
from asterisk_logs.controllers import make_controller
from asterisk_logs.controllers.state import STATE_SIZE
from asterisk_logs.errors import ControllerError, MeasurementError
from asterisk_logs.geometry import default_model
from asterisk_logs.log.load import open_log
from asterisk_logs.loop import check_states, step_checked

CONTROLLERS = textwrap.dedent("""
    import numpy as np

    from asterisk_logs.controllers import ForceDistributionController


    class NanMargin(ForceDistributionController):
        def force_margin(self, s_z, e_x):
            return super().force_margin(s_z, e_x) * np.nan


    class Raises(ForceDistributionController):
        def step(self, q, d_move):
            if self._tick >= 6:
                raise ZeroDivisionError("boom\\nsecond line")
            return super().step(q, d_move)


    class Flat(ForceDistributionController):
        def step(self, q, d_move):
            return super().step(q, d_move).ravel()


    class InfStep(ForceDistributionController):
        def step(self, q, d_move):
            out = super().step(q, d_move).copy()
            out[3, 2] = np.inf
            return out
""")

CASES = [
    (
        "NanMargin",
        "controller NanMargin (proposed) computed a non-finite f_m[0] = nan at tick 0",
        0,
    ),
    ("Raises", "controller Raises (proposed) raised ZeroDivisionError at tick 6: boom", 6),
    ("Flat", "controller Flat (proposed) returned commands of shape (18,) at tick 0", 0),
    ("InfStep", "returned a non-finite command at tick 0 (leg 3 joint 2 = inf)", 0),
]


@pytest.fixture(scope="module")
def user(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("controllers") / "misbehaving.py"
    path.write_text(CONTROLLERS)
    return path


@pytest.mark.parametrize("case", CASES, ids=[c for c, _, _ in CASES])
def test_sim_stops_with_a_clean_error(
    user: Path, case: tuple[str, str, int], capsys: pytest.CaptureFixture[str]
) -> None:
    cls, message, _ = case
    assert main(["sim", "hold", "--duration", "0.3", "--controller", f"{user}:{cls}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err
    assert "Traceback" not in err and "second line" not in err


@pytest.mark.parametrize("case", CASES, ids=[c for c, _, _ in CASES])
def test_record_stops_with_a_clean_error_and_a_finished_log(
    user: Path, case: tuple[str, str, int], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cls, message, ticks = case
    out = tmp_path / "run.mcap"
    argv = ["record", "--scenario", "hold", "--duration", "0.3", "--controller", f"{user}:{cls}"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert main(["info", str(out)]) == 0  # closed: summary and index written
    log = open_log(out, strict=True)
    state = log.frame("/controller/state")
    assert len(state) == ticks  # the ticks before the bad one, every value finite
    assert np.isfinite(state.select_dtypes("number").to_numpy(dtype=float)).all()


class _Fake:
    """A protocol controller returning what it is told to."""

    name = "fake"

    def __init__(self, out: object, error: Exception | None = None) -> None:
        self.out = out
        self.error = error
        self.inner = make_controller("proposed", default_model())

    def step(self, q: np.ndarray, d_move: float) -> object:
        self.inner.step(q, d_move)
        if self.error is not None:
            raise self.error
        return self.out

    @property
    def state(self) -> object:
        return self.inner.state


Q0 = np.zeros((6, 3))


def test_step_checked_passes_good_commands_and_domain_errors_through() -> None:
    q = default_model().ladder_q1_rad
    q0 = np.column_stack([q, np.full(6, -0.6), np.full(6, 1.2)])
    ctl = make_controller("proposed", default_model())
    ctl.reset(q0)
    q_cmd, state = step_checked(ctl, 0, q0, 0.0)  # type: ignore[arg-type]
    assert q_cmd.shape == (6, 3) and state is ctl.state
    with pytest.raises(MeasurementError):  # the controller's own domain error, unchanged
        step_checked(ctl, 1, np.full((6, 3), np.nan), 0.0)
    fake = _Fake(None, ValueError("first\nsecond"))
    with pytest.raises(
        ControllerError, match=re.escape("_Fake (fake) raised ValueError at tick 4: first;")
    ):
        step_checked(fake, 4, q0, 0.0)  # type: ignore[arg-type]
    with pytest.raises(ControllerError, match=r"shape \(\) at tick 2"):
        step_checked(_Fake(None), 2, q0, 0.0)  # type: ignore[arg-type]


def test_check_states_names_the_first_bad_tick_and_field() -> None:
    values = np.zeros((4, STATE_SIZE))
    values[2, 102 + 3] = np.nan  # f_m of leg 3
    values[3, 0] = np.inf
    with pytest.raises(ControllerError, match=re.escape("f_m[3] = nan at tick 12")):
        check_states("c", [10, 11, 12, 13], values, np.zeros(4), np.zeros(4))
    ok = np.zeros((2, STATE_SIZE))
    with pytest.raises(ControllerError, match="z_ref = inf at tick 1"):
        check_states("c", [0, 1], ok, np.zeros(2), np.array([0.0, np.inf]))
    check_states("c", [0, 1], ok, np.zeros(2), np.zeros(2))
