"""Replay a log through a controller, possibly modified, and compare it with the log.

* ``free``: the controller starts from the log's first measurement and is fed the logged joint
  angles and d_move tick after tick, keeping its own memory (p_d, z_ref). The unmodified
  controller with the logged parameters reproduces every logged state bit for bit.
* ``forced``: before each tick the controller's memory is set from the logged state of the tick
  before, so each row is the new controller's one-step answer to the logged situation, with no
  drift; evaluated vectorised over the whole log (``FootSpaceController.forced``). Its numpy
  kinematics may differ from the step path in the last bits.
* ``resim``: the logged scenario re-run closed loop in the simulator with the new controller
  (see :func:`resimulate`).

The controller's parameters start from those in the log (for names the new controller has), then
``overrides`` apply. Nothing is executed from the log: without a controller from the user, the
log's reference must name a built-in controller (``proposed``, ``previous``); a log that names
any other code is refused (its code is never imported), and the user gives the controller as
``path/to/file.py:Class``: their choice and their file.
"""

from __future__ import annotations

import array
import gc
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from asterisk_logs.controllers import REGISTRY, NotBuiltinError, make_controller
from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.footspace import FootSpaceController
from asterisk_logs.controllers.state import STATE_LAYOUT, STATE_SIZE, ControllerState
from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.log import schema
from asterisk_logs.log.load import Log, _state_columns, open_log
from asterisk_logs.log.model import recorded_model

__all__ = ["ReplayError", "ReplayInputs", "ReplayResult", "load_inputs", "replay"]

MODES = ("free", "forced", "resim")
#: Ticks per vectorised block of forced replay: fits the caches (measured best of 256-40,000).
FORCED_BLOCK = 2048
#: |Δ| above this counts as a divergence in the report (m, rad, 1).
DEFAULT_TOLERANCE = 1e-9
_SCALARS = ("e_zsum", "z_ref")


class ReplayError(AsteriskError):
    """A log cannot be replayed (missing channels, bad controller)."""


@dataclass(frozen=True)
class ReplayInputs:
    """What replay needs from a log, as arrays (T ticks with a controller state)."""

    log: Log
    model: RobotModel
    q: FloatArray  # (T, 6, 3) measured joint angles of those ticks
    values: FloatArray  # (T, STATE_SIZE) logged state buffers
    e_zsum: FloatArray
    z_ref: FloatArray
    d_move: FloatArray
    tick: np.ndarray
    log_time_ns: np.ndarray
    controller_ref: str
    params: dict[str, float]


def load_inputs(path: str | Path) -> ReplayInputs:
    """Read the channels and metadata replay needs; :class:`ReplayError` names what is missing."""
    log = open_log(path, topics=None, strict=True)
    for topic in ("/joint_states", "/controller/state"):
        if topic not in log.topics:
            raise ReplayError(
                f"{path} has no {topic} channel", "replay needs a log written by asterisk record"
            )
    try:
        model = recorded_model(log)
    except KeyError as err:
        raise ReplayError(f"{path} has no geometry.toml attachment", "record it again") from err
    meta = log.metadata.get("controller", {})
    params = {p["name"]: float(p["value"]) for p in json.loads(meta.get("params", "[]"))}
    state = state_array(log)
    joints = log.frame("/joint_states")
    times = np.asarray(log._channels["/controller/state"].times, dtype=np.int64)
    js_times = joints.index.to_numpy()
    at = np.searchsorted(js_times, times)
    if np.any(at >= len(js_times)) or np.any(js_times[np.minimum(at, len(js_times) - 1)] != times):
        raise ReplayError(f"{path}: a controller state has no joint reading", "record it again")
    q = joints[[f"position/{n}" for n in schema.JOINT_NAMES]].to_numpy()[at].reshape(-1, 6, 3)
    names = [("e_norm" if n == "E" else n) for n, _ in STATE_LAYOUT]
    values = np.concatenate([state[n].reshape(len(state), -1) for n in names], axis=1)
    return ReplayInputs(
        log=log,
        model=model,
        q=q,
        values=values,
        e_zsum=state["e_zsum"].copy(),
        z_ref=state["z_ref"].copy(),
        d_move=state["d_move"].copy(),
        tick=state["tick"].astype(np.int64),
        log_time_ns=times,
        controller_ref=meta.get("ref", "proposed"),
        params=params,
    )


def state_array(log: Log, topic: str = "/controller/state") -> np.ndarray:
    """The channel's messages as a structured array (this schema's layout or an older one)."""
    ch = log._channels[topic]
    if not ch.times:
        raise ReplayError(f"{log.path} has no {topic} messages", "record it again")
    layout = log.fixed_layout(ch)
    if layout is None:
        raise ReplayError(
            f"{log.path}: the {topic} messages are not the asterisk-logs layout",
            "replay reads logs written by asterisk record (schema 1.0 or 1.1)",
        )
    return np.frombuffer(log._scan.payload_bytes(ch), dtype=layout.dtype)


def build_controller(
    inputs: ReplayInputs, reference: str | None, overrides: dict[str, str]
) -> Controller:
    """The replay controller: logged parameters it knows, then the user's overrides.

    ``reference``: the user's choice (any registry reference); None or empty: the log's, which
    must name a built-in controller (module docstring).
    """
    logged = not reference
    ref = inputs.controller_ref if logged else str(reference)
    try:
        probe = make_controller(ref, inputs.model, builtin_only=logged)
    except NotBuiltinError as err:
        shown = ref if len(ref) <= 120 else ref[:117] + "..."
        raise ReplayError(
            f"{inputs.log.path} names controller {shown!r}, which is not built in "
            f"({', '.join(REGISTRY)}); replay runs no code a log names",
            "give the controller yourself: --controller path/to/file.py:Class "
            "(or package.module:Class, proposed, previous)",
        ) from err
    gait_meta = inputs.log.metadata.get("gait")
    gait_over: dict[str, str] = {}
    if gait_meta is not None:  # a climb: the gait's overrides are the user's gait names
        from asterisk_logs.gait.climb import GaitParams  # noqa: PLC0415

        names = {d["name"] for d in GaitParams().describe()}
        gait_over = {k: v for k, v in overrides.items() if k in names}
        overrides = {k: v for k, v in overrides.items() if k not in names}
    # Parameters added after the log was recorded run as the code then ran, when the log is
    # replayed through the controller that recorded it.
    base = type(probe.params).logged_values(inputs.params, ref == inputs.controller_ref)
    base.update(overrides)
    ctl = make_controller(ref, inputs.model, base, builtin_only=logged)
    if gait_meta is None:
        return ctl
    return climb_gait(ctl, gait_meta, gait_over)


def climb_gait(
    controller: Controller, gait_meta: dict[str, str], overrides: dict[str, str]
) -> Controller:
    """The climbing gait of a log (its metadata record ``gait``) around ``controller``."""
    from asterisk_logs.controllers.footspace import FootSpaceController  # noqa: PLC0415
    from asterisk_logs.gait.climb import ClimbGait, GaitParams  # noqa: PLC0415

    if not isinstance(controller, FootSpaceController):
        raise ReplayError(
            f"controller {controller.name!r} cannot run the climbing gait of this log",
            "give a controller derived from FootSpaceController",
        )
    logged = {d["name"]: str(d["value"]) for d in json.loads(gait_meta.get("params", "[]"))}
    params = GaitParams().with_overrides(GaitParams.logged_values(logged))
    return ClimbGait(controller, params.with_overrides(overrides))


@dataclass(frozen=True)
class ReplayResult:
    """New states beside the logged ones, and the comparison report."""

    mode: str
    controller: Controller
    values: FloatArray
    e_zsum: FloatArray
    z_ref: FloatArray
    report: dict[str, Any]
    inputs: ReplayInputs | None = None
    #: A gait's phase index and per-leg roles of each replayed tick (None: a plain controller).
    phase: np.ndarray | None = None
    role: np.ndarray | None = None

    def frame(self) -> pd.DataFrame:
        """The replayed /controller/state as a DataFrame, with the loader's columns and index."""
        if self.inputs is None:
            raise ReplayError("this result has no inputs", "use replay() to make it")
        return state_frame(self.inputs, self.values, self.e_zsum, self.z_ref)

    def diff(self) -> pd.DataFrame:
        """Replayed minus logged, column by column (numbers only), same index."""
        if self.inputs is None:
            raise ReplayError("this result has no inputs", "use replay() to make it")
        new = self.frame()
        old = state_frame(self.inputs, self.inputs.values, self.inputs.e_zsum, self.inputs.z_ref)
        numeric = [c for c in new.columns if c not in ("time_s", "tick", "phase", "held")]
        return new[numeric].astype(float) - old[numeric].astype(float)


def state_frame(
    inputs: ReplayInputs, values: FloatArray, e_zsum: FloatArray, z_ref: FloatArray
) -> pd.DataFrame:
    """Controller-state buffers as the loader's /controller/state DataFrame."""
    arr = np.zeros(len(values), dtype=schema.CONTROLLER_STATE.dtype)
    start = 0
    for name, shape in STATE_LAYOUT:
        size = int(np.prod(shape))
        arr["e_norm" if name == "E" else name] = values[:, start : start + size].reshape(
            arr["e_norm" if name == "E" else name].shape
        )
        start += size
    arr["tick"] = inputs.tick
    arr["d_move"] = inputs.d_move
    arr["e_zsum"] = e_zsum
    arr["z_ref"] = z_ref
    columns = _state_columns(arr)
    times = inputs.log_time_ns
    frame = pd.DataFrame(columns, index=pd.Index(times, name="log_time_ns"))
    frame.insert(0, "time_s", (times - inputs.log.start_ns) * 1e-9)
    return frame


_Replayed = tuple[FloatArray, FloatArray, FloatArray, np.ndarray | None, np.ndarray | None]


def _free(inputs: ReplayInputs, ctl: Controller) -> _Replayed:
    n = len(inputs.q)
    ctl.reset(inputs.q[0])
    advance = getattr(ctl, "advance", None)
    if advance is None:  # a Controller that is not a FootSpaceController: the protocol's step()
        values = np.empty((n, STATE_SIZE))
        e_zsum = np.empty(n)
        z_ref = np.empty(n)
        gait = getattr(ctl, "gait", None) is not None
        phase = np.zeros(n, dtype=np.uint8) if gait else None
        role = np.zeros((n, 6), dtype=np.uint8) if gait else None
        for t in range(n):
            ctl.step(inputs.q[t], float(inputs.d_move[t]))
            st = ctl.state
            values[t], e_zsum[t], z_ref[t] = st.values, st.e_zsum, st.z_ref
            if phase is not None and role is not None and st.phase is not None and st.role:
                phase[t] = st.phase
                role[t] = st.role
            ended = getattr(ctl, "stop_reason", None)
            if ended is not None and t + 1 < n:
                raise ReplayError(
                    f"the gait ended at tick {t} ({ended}), the log goes on to {n - 1}",
                    "the changed controller climbs differently on these measurements: compare "
                    "it closed loop with --mode resim",
                )
        return values, e_zsum, z_ref, phase, role
    # The step's own float path, the angles flattened once, the results gathered in one buffer.
    flat = array.array("d")
    sums: list[float] = []
    refs: list[float] = []
    # The loop allocates only short-lived lists: the cyclic GC would rescan the 18-float rows
    # of the whole log at every collection for nothing (measured: 385x -> 520x real time).
    finite = bool(np.isfinite(inputs.q).all() and np.isfinite(inputs.d_move).all())
    enabled = gc.isenabled()
    gc.disable()
    try:
        for q, d_move in zip(inputs.q.reshape(n, -1).tolist(), inputs.d_move.tolist(), strict=True):
            v, s, r = advance(q, d_move, finite)
            flat.extend(v)
            sums.append(s)
            refs.append(r)
    finally:
        if enabled:
            gc.enable()
    return (
        np.frombuffer(flat, dtype=np.float64).reshape(n, STATE_SIZE),
        np.array(sums),
        np.array(refs),
        None,
        None,
    )


def _forced(inputs: ReplayInputs, ctl: Controller) -> _Replayed:
    if getattr(ctl, "gait", None) is not None:
        raise ReplayError(
            f"{inputs.log.path} is a climb: forced replay restores a controller from each "
            "logged record, and the gait's memory (swing paths, tries) is not in it",
            "replay climbs with --mode free or --mode resim",
        )
    forced = getattr(ctl, "forced", None)
    n = len(inputs.q)
    # Tick 0: from reset, as the recording did.
    ctl.reset(inputs.q[0])
    ctl.step(inputs.q[0], float(inputs.d_move[0]))
    first = ctl.state
    if n == 1:
        return (
            first.values[None].copy(),
            np.array([first.e_zsum]),
            np.array([first.z_ref]),
            None,
            None,
        )
    p_d = inputs.values[:-1, 18:36].reshape(-1, 6, 3)
    if forced is not None:
        # The measured feet and supporting directions of each tick are in its logged state.
        p = inputs.values[1:, 0:18].reshape(-1, 6, 3)
        s_d = inputs.values[1:, 72:84].reshape(-1, 6, 2)
        # In blocks that stay in the CPU caches: the elementwise passes are memory bound.
        args = (inputs.q[1:], p_d, inputs.z_ref[:-1], inputs.d_move[1:], p, s_d)
        since = inputs.tick[1:].astype(np.float64)  # samples since the reset at tick 0
        full = np.empty((n, STATE_SIZE + 2))
        full[0, :STATE_SIZE] = first.values
        full[0, STATE_SIZE:] = (first.e_zsum, first.z_ref)
        for i in range(0, n - 1, FORCED_BLOCK):
            block = slice(i, i + FORCED_BLOCK)
            forced(
                *(a[block] for a in args),
                out=full[1 + i : 1 + i + FORCED_BLOCK],
                since_reset=since[block],
            )
        values, e_zsum, z_ref = full[:, :STATE_SIZE], full[:, STATE_SIZE], full[:, STATE_SIZE + 1]
        return values, e_zsum, z_ref, None, None
    # A controller without a vectorised path: restore and step each tick.
    values = np.empty((n, STATE_SIZE))
    e_zsum = np.empty(n)
    z_ref = np.empty(n)
    values[0], e_zsum[0], z_ref[0] = first.values, first.e_zsum, first.z_ref
    for t in range(1, n):
        if isinstance(ctl, FootSpaceController):  # it remembers its start (tick 0)
            ctl.restore(_state(inputs, t - 1), start=first)
        else:  # a user's Controller need not
            ctl.restore(_state(inputs, t - 1))
        ctl.step(inputs.q[t], float(inputs.d_move[t]))
        values[t], e_zsum[t], z_ref[t] = ctl.state.values, ctl.state.e_zsum, ctl.state.z_ref
    return values, e_zsum, z_ref, None, None


def _state(inputs: ReplayInputs, t: int) -> ControllerState:
    return ControllerState(
        tick=int(inputs.tick[t]),
        values=np.array(inputs.values[t]),
        f_x1=0.0,
        f_x2=0.0,
        e_zsum=float(inputs.e_zsum[t]),
        d_move=float(inputs.d_move[t]),
        z_ref=float(inputs.z_ref[t]),
    )


def compare(
    inputs: ReplayInputs,
    values: FloatArray,
    e_zsum: FloatArray,
    z_ref: FloatArray,
    tolerance: float = DEFAULT_TOLERANCE,
) -> dict[str, Any]:
    """Per signal (and leg): max |Δ|, RMS Δ, first tick with |Δ| > tolerance; bit identity."""
    signals: dict[str, Any] = {}
    start = 0
    ticks = inputs.tick
    for name, shape in STATE_LAYOUT:
        size = int(np.prod(shape))
        new = values[:, start : start + size]
        old = inputs.values[:, start : start + size]
        start += size
        signals[name] = _delta(
            new.reshape(len(new), 6, -1) if shape[0] == 6 else new,
            old.reshape(len(old), 6, -1) if shape[0] == 6 else old,
            ticks,
            tolerance,
        )
    signals["e_zsum"] = _delta(e_zsum[:, None], inputs.e_zsum[:, None], ticks, tolerance)
    signals["z_ref"] = _delta(z_ref[:, None], inputs.z_ref[:, None], ticks, tolerance)
    identical = (
        values.tobytes() == inputs.values.tobytes()
        and e_zsum.tobytes() == inputs.e_zsum.tobytes()
        and z_ref.tobytes() == inputs.z_ref.tobytes()
    )
    return {
        "identical": bool(identical),
        "ticks": len(values),
        "tolerance": tolerance,
        "signals": signals,
    }


def _delta(new: FloatArray, old: FloatArray, ticks: np.ndarray, tol: float) -> dict[str, Any]:
    d = np.abs(new - old)
    d = np.where(np.isnan(d), np.inf, d)
    flat = d.reshape(len(d), -1)
    over = np.flatnonzero(flat.max(axis=1) > tol) if len(flat) else np.zeros(0, dtype=int)
    out: dict[str, Any] = {
        "max_abs": float(flat.max()) if flat.size else 0.0,
        "rms": float(np.sqrt(np.mean((new - old) ** 2))) if flat.size else 0.0,
        "first_divergence_tick": int(ticks[over[0]]) if len(over) else None,
    }
    if d.ndim == 3:  # per leg
        legs = d.reshape(len(d), 6, -1).max(axis=2)
        out["per_leg"] = {
            f"leg {i}": {
                "max_abs": float(legs[:, i].max()) if len(legs) else 0.0,
                "first_divergence_tick": (
                    int(ticks[np.flatnonzero(legs[:, i] > tol)[0]])
                    if np.any(legs[:, i] > tol)
                    else None
                ),
            }
            for i in range(6)
        }
    return out


def replay(
    path: str | Path,
    reference: str | None = None,
    overrides: dict[str, str] | None = None,
    mode: str = "free",
    tolerance: float = DEFAULT_TOLERANCE,
) -> ReplayResult:
    """Replay ``path`` (module docstring) in ``free`` or ``forced`` mode."""
    if mode not in ("free", "forced"):
        raise ReplayError(f"mode {mode!r}", "choose free or forced (resim: see resimulate)")
    inputs = load_inputs(path)
    ctl = build_controller(inputs, reference, overrides or {})
    values, e_zsum, z_ref, phase, role = (_free if mode == "free" else _forced)(inputs, ctl)
    report = compare(inputs, values, e_zsum, z_ref, tolerance)
    report |= {
        "mode": mode,
        "source": str(path),
        "source_sha256": sha256(path),
        "controller": reference or inputs.controller_ref,
        "params": {d["name"]: d["value"] for d in ctl.params.describe()},
        "overrides": dict(overrides or {}),
    }
    if phase is not None and role is not None:  # the gait's decisions belong to the comparison
        logged = state_array(inputs.log)
        has_role = "role" in (logged.dtype.names or ())
        same = has_role and bool(
            np.array_equal(phase, logged["phase"]) and np.array_equal(role, logged["role"])
        )
        report["phases_and_roles_identical"] = same
        report["identical"] = bool(report["identical"] and same)
    return ReplayResult(mode, ctl, values, e_zsum, z_ref, report, inputs, phase, role)


def sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
