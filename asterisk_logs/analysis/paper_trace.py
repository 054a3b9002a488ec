"""One paper-lift run as the arrays the reproduction report reads (:mod:`.paper`).

A :class:`PaperTrace` holds, per control tick, what the paper plots (E, e, s_z, f_m) and what
only the simulator knows (which hook touches a rung, the rungs' force on it), plus the
position-error force proxy of :func:`sim.experiment.force_proxy`. It comes from a fresh
simulation (:func:`trace_from_sim`) or from a recorded log (:func:`trace_from_log`); both go
through the same proxy code, so a log gives the numbers its run gave.

MuJoCo and the simulator package load only inside those two functions.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import N_JOINTS, N_LEGS
from asterisk_logs.kinematics import BoolArray, FloatArray

if TYPE_CHECKING:
    from asterisk_logs.log.load import Log
    from sim.experiment import SimRun

__all__ = [
    "METHODS",
    "PaperLogError",
    "PaperTrace",
    "open_paper_log",
    "trace_from_log",
    "trace_from_sim",
]

#: The two methods the paper compares: IV-D (proposed) and IV-E (previous).
METHODS = ("proposed", "previous")
#: The method of IV-D or IV-E each built-in controller runs (``previous-text``: eq. (11) as
#: the text reads it, an IV-E variant).
METHOD_OF = {"proposed": "proposed", "previous": "previous", "previous-text": "previous"}


class PaperLogError(AsteriskError):
    """A log cannot be read as one of the paper's two experiments."""


@dataclass(frozen=True)
class PaperTrace:
    """A paper-lift run, ticks first (SI units; forces in the world frame).

    ``E`` (T, 6) [m], ``e`` (T, 6, 3) [m] = p_d - p, ``s_z``, ``f_m`` (T, 6); ``touching``
    (T, 6) the hook touches a rung and ``force_n`` (T, 6, 3) [N] the rungs' force on it
    (simulator truth; None for a log without it); ``proxy`` the force-proxy scores (None
    without truth). ``lift_start``/``lift_end``: the first and one-past-last tick of the lift.
    """

    method: str
    source: str
    servo: str
    period_s: float
    lift_start: int
    lift_end: int
    weight_n: float
    E: FloatArray
    e: FloatArray
    s_z: FloatArray
    f_m: FloatArray
    touching: BoolArray | None
    force_n: FloatArray | None
    proxy: dict[str, Any] | None
    fell: bool
    rise_m: float | None

    @property
    def ticks(self) -> int:
        """Control ticks in the trace."""
        return int(self.E.shape[0])

    @property
    def time_s(self) -> FloatArray:
        """Time of each tick since the controller's first [s]."""
        return np.arange(self.ticks, dtype=np.float64) * self.period_s

    def lift(self) -> slice:
        """The ticks of the lift (d_move != 0)."""
        return slice(min(self.lift_start, self.ticks), min(self.lift_end, self.ticks))


def _method(name: str, where: str) -> str:
    if name not in METHOD_OF:
        raise PaperLogError(
            f"{where} ran the controller {name!r}",
            "the paper's experiments ran proposed (IV-D) and previous or previous-text (IV-E)",
        )
    return METHOD_OF[name]


def trace_from_sim(run: SimRun) -> PaperTrace:
    """The trace of a finished simulation (:func:`sim.experiment.simulate`)."""
    s = run.summary
    states = [e.state for e in run.log.events]
    if not states or any(st is None for st in states) or not run.truth:
        raise PaperLogError("the run has no controller records", "run the paper-lift again")
    n = min(len(states), len(run.truth))
    st = [x for x in states[:n] if x is not None]
    return PaperTrace(
        method=_method(run.controller.name, "the simulation"),
        source="simulation",
        servo=str(s.get("servo", "ideal")),
        period_s=run.scenario.period_ns * 1e-9,
        lift_start=run.scenario.lift_start,
        lift_end=run.scenario.lift_end,
        weight_n=run.scene.model.weight_n,
        E=np.array([x.E for x in st]),
        e=np.array([x.e for x in st]),
        s_z=np.array([x.s_z for x in st]),
        f_m=np.array([x.f_m for x in st]),
        touching=np.array([t.hook_rung >= 0 for t in run.truth[:n]]),
        force_n=np.array([t.foot_force for t in run.truth[:n]]),
        proxy=s.get("force_proxy"),
        fell=bool(s.get("fell")),
        rise_m=s.get("rise_m"),
    )


def _legs(frame: Any, name: str, axes: str = "") -> FloatArray:
    """(T, 6) or (T, 6, len(axes)) of a loaded frame's per-leg columns."""
    if not axes:
        return np.column_stack([frame[f"{name}/leg{i}"].to_numpy() for i in range(N_LEGS)])
    cols = [[frame[f"{name}_{a}/leg{i}"].to_numpy() for a in axes] for i in range(N_LEGS)]
    return np.asarray(cols, dtype=np.float64).transpose(2, 0, 1)


def _joints(frame: Any, field: str) -> FloatArray:
    from asterisk_logs.log.schema import JOINT_NAMES  # noqa: PLC0415

    cols = np.column_stack([frame[f"{field}/{n}"].to_numpy() for n in JOINT_NAMES])
    return cols.reshape(len(frame), N_LEGS, N_JOINTS)


def open_paper_log(path: str | Path) -> tuple[Log, str]:
    """Open a paper-lift log written by ``asterisk record`` and name its method, reading only
    its summary and metadata.

    Raises :class:`PaperLogError` for a missing file or a log of another scenario or
    controller, and the log package's errors for a file that is not a readable log.
    """
    from asterisk_logs.log.load import open_log  # noqa: PLC0415

    p = Path(path)
    if not p.is_file():
        raise PaperLogError(f"--log {p} is not a file", "give a log written by asterisk record")
    log = open_log(p, strict=True)
    run = log.metadata.get("run", {})
    if run.get("scenario") != "paper-lift":
        raise PaperLogError(
            f"{p} is a {run.get('scenario', 'unknown')!r} log",
            "give logs of asterisk record --scenario paper-lift",
        )
    method = _method(log.metadata.get("controller", {}).get("name", "?"), str(p))
    for topic in ("/controller/state", "/joint_states"):
        if topic not in log.topics:
            raise PaperLogError(f"{p} has no {topic} channel", "record the run again")
    return log, method


def trace_from_log(path: str | Path | Log) -> PaperTrace:
    """The trace of a paper-lift log (:func:`open_paper_log`), simulation or robot."""
    from asterisk_logs.log.model import recorded_model  # noqa: PLC0415

    log, method = open_paper_log(path) if isinstance(path, str | Path) else (path, "")
    method = method or _method(log.metadata.get("controller", {}).get("name", "?"), str(path))
    p = log.path
    run = log.metadata.get("run", {})
    state = log.frame("/controller/state")
    model = recorded_model(log)
    touching = force = proxy = None
    rise: float | None = None
    servo = "robot"
    if "/sim/contact_forces" in log.topics:
        contact = log.frame("/sim/contact_forces")
        if len(contact) != len(state):
            raise PaperLogError(f"{p}: truth and controller records differ in count", "")
        touching = _legs(contact, "rung").astype(np.int64) >= 0
        force = _legs(contact, "force", "xyz")
        servo = log.metadata.get("sim", {}).get("servo", "ideal")
        proxy = _log_proxy(log, model, state, contact, realistic=servo == "realistic")
        body_z = contact["body_z"].to_numpy()
        rise = float(body_z[-1] - body_z[0]) if len(body_z) else None
    period_ns = int(run.get("period_ns", "17600000"))
    events = [e for e in _event_texts(log) if e.startswith("end:")]
    fell = any("fell" in e for e in events)
    return PaperTrace(
        method=method,
        source=str(p),
        servo=servo,
        period_s=period_ns * 1e-9,
        lift_start=int(run.get("lift_start", "0")),
        lift_end=int(run.get("lift_end", "0")),
        weight_n=model.weight_n,
        E=_legs(state, "e_norm"),
        e=_legs(state, "e", "xyz"),
        s_z=_legs(state, "s_z"),
        f_m=_legs(state, "f_m"),
        touching=touching,
        force_n=force,
        proxy=proxy,
        fell=fell,
        rise_m=rise,
    )


def _event_texts(log: Any) -> list[str]:
    if "/events" not in log.topics:
        return []
    frame = log.frame("/events")
    return [str(v) for v in frame["msg"]] if "msg" in frame else []


def _log_proxy(
    log: Any, model: Any, state: Any, contact: Any, *, realistic: bool
) -> dict[str, Any]:
    """:func:`sim.experiment.force_proxy` on the log's records (the same code as the run's).

    The proxy reads the measured angles, the goals the controller asked for, e_z and the
    truth's force, rung and body orientation; the other fields of the records it is given are
    not in a log and stay zero.
    """
    from asterisk_logs.backend import Reading  # noqa: PLC0415
    from asterisk_logs.controllers.state import STATE_SIZE, ControllerState  # noqa: PLC0415
    from asterisk_logs.loop import TickEvent  # noqa: PLC0415
    from sim.backend import Truth  # noqa: PLC0415
    from sim.experiment import TickLog, force_proxy  # noqa: PLC0415
    from sim.servo import ServoModel  # noqa: PLC0415

    joints = log.frame("/joint_states")
    topic = "/joint_commands/requested"
    goals = log.frame(topic if topic in log.topics else "/joint_commands")
    n = len(state)
    if len(joints) < n or len(goals) < n:
        raise PaperLogError(f"{log.path}: joint records are missing", "record the run again")
    q = _joints(joints, "position")[:n]
    goal = _joints(goals, "position")[:n]
    e = _legs(state, "e", "xyz")
    force = _legs(contact, "force", "xyz")
    rung = _legs(contact, "rung").astype(np.int64)
    quat = contact[[f"body_q{a}" for a in "wxyz"]].to_numpy()
    pos = contact[[f"body_{a}" for a in "xyz"]].to_numpy()
    zeros = np.zeros((N_LEGS, N_JOINTS))
    flat = np.zeros((N_LEGS, 2))
    ticks = TickLog()
    truths = []
    for t in range(n):
        values = np.zeros(STATE_SIZE)
        values[_E_AT : _E_AT + N_LEGS * 3] = e[t].ravel()
        record = ControllerState(t, values, 0.0, 0.0, 0.0, 0.0, 0.0)
        reading = Reading(t, q[t], zeros, zeros, np.ones((N_LEGS, N_JOINTS), dtype=bool))
        ticks.events.append(TickEvent(t, reading, 0.0, goal[t], record, False))
        truths.append(Truth(t, pos[t], quat[t], force[t], rung[t], 0.0, flat, flat, flat[:, 0]))
    servo = ServoModel(model.stall_torque_nm, _logged_compliance(log), realistic=realistic)
    return force_proxy(model, ticks, truths, servo)


def _logged_compliance(log: Any) -> Any:
    """The servos' compliance the run had (the ``sim`` record's ``compliance``: margin, slope,
    punch; the DX-117 defaults when the record has none)."""
    from asterisk_logs.backend import Compliance  # noqa: PLC0415

    text = log.metadata.get("sim", {}).get("compliance")
    if not text:
        return Compliance()
    margin, slope, punch = (int(v) for v in text.split(","))
    return Compliance(margin, slope, punch)


def _e_offset() -> int:
    from asterisk_logs.controllers.state import STATE_LAYOUT  # noqa: PLC0415

    at = 0
    for name, shape in STATE_LAYOUT:
        if name == "e":
            return at
        at += int(np.prod(shape))
    raise AssertionError("the state layout has no e")


#: Where e sits in a state buffer.
_E_AT = _e_offset()
