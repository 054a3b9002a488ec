"""Replay a log through a controller, possibly modified, and compare it with the log.

* ``free``: the controller starts from the log's first measurement and is fed the logged joint
  angles and d_move tick after tick, keeping its own memory (p_d, z_ref). The unmodified
  controller with the logged parameters reproduces every logged state bit for bit.
* ``forced``: before each tick the controller's memory is set from the logged state of the tick
  before, so each row is the new controller's one-step answer to the logged situation, with no
  drift; evaluated vectorised over the whole log (``FootSpaceController.forced``) unless the
  controller has its own ``step()``, which then runs tick by tick after ``restore()``. Its numpy
  kinematics may differ from the step path in the last bits.

Both run the controller as the control loop does (:mod:`replay.modes`): an exception, or
commands or a state that are not finite, stop the replay with an error naming the tick.
* ``resim``: the logged scenario re-run closed loop in the simulator with the new controller
  (see :func:`resimulate`).

The controller's parameters start from those in the log (for names the new controller has), then
``overrides`` apply. Nothing is executed from the log: without a controller from the user, the
log's reference must name a built-in controller (``proposed``, ``previous``); a log that names
any other code is refused (its code is never imported), and the user gives the controller as
``path/to/file.py:Class``: their choice and their file.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from asterisk_logs.controllers import REGISTRY, NotBuiltinError, make_controller
from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.registry import params_type_of, resolve
from asterisk_logs.controllers.state import STATE_LAYOUT, STATE_SLICES
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.log import schema
from asterisk_logs.log.columns import state_columns
from asterisk_logs.log.errors import LogFormatError
from asterisk_logs.log.load import Log, open_log
from asterisk_logs.log.model import recorded_model
from asterisk_logs.run import split_overrides
from replay import modes
from replay.errors import ReplayError
from replay.inputs import ReplayInputs

__all__ = [
    "ReplayError",
    "ReplayInputs",
    "ReplayResult",
    "check_tolerance",
    "compare",
    "load_inputs",
    "replay",
]

MODES = ("free", "forced", "resim")
#: |Δ| above this counts as a divergence in the report (m, rad, 1).
DEFAULT_TOLERANCE = 1e-9
_SCALARS = ("e_zsum", "z_ref")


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
    times = log.times("/controller/state")
    js_times = joints.index.to_numpy()
    at = np.searchsorted(js_times, times)
    if np.any(at >= len(js_times)) or np.any(js_times[np.minimum(at, len(js_times) - 1)] != times):
        raise ReplayError(f"{path}: a controller state has no joint reading", "record it again")
    columns = [f"position/{n}" for n in schema.JOINT_NAMES]
    q = joints[columns].to_numpy()[at].reshape(-1, 6, 3)
    q_requested = None
    if "/joint_commands/requested" in log.topics:
        req = log.frame("/joint_commands/requested")
        req_at = np.searchsorted(req.index.to_numpy(), times)
        if len(req) and np.all(req_at < len(req)) and np.array_equal(req.index[req_at], times):
            q_requested = req[columns].to_numpy()[req_at]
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
        q_requested=q_requested,
    )


def state_array(log: Log, topic: str = "/controller/state") -> np.ndarray:
    """The channel's messages as a structured array (this schema's layout or an older one)."""
    if not len(log.times(topic)):
        raise ReplayError(f"{log.path} has no {topic} messages", "record it again")
    try:
        return log.records(topic)
    except LogFormatError as err:
        raise ReplayError(
            f"{log.path}: the {topic} messages are not the asterisk-logs layout",
            "replay reads logs written by asterisk record (schema 1.0 or 1.1)",
        ) from err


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
        params_type = params_type_of(resolve(ref, builtin_only=logged), ref)
    except NotBuiltinError as err:
        shown = ref if len(ref) <= 120 else ref[:117] + "..."
        raise ReplayError(
            f"{inputs.log.path} names controller {shown!r}, which is not built in "
            f"({', '.join(REGISTRY)}); replay runs no code a log names",
            "give the controller yourself: --controller path/to/file.py:Class "
            "(or package.module:Class, proposed, previous)",
        ) from err
    gait_meta = inputs.log.metadata.get("gait")
    # A climb: the user's overrides of gait parameters go to the gait.
    overrides, gait_over = split_overrides(overrides, climb=gait_meta is not None)
    # Parameters added after the log was recorded run as the code then ran, when the log is
    # replayed through the controller that recorded it.
    base = params_type.logged_values(inputs.params, ref == inputs.controller_ref)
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
    #: (T, 18) the commands the controller's step() returned (None: those of ``values``).
    commands: FloatArray | None = None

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
    for name, _ in STATE_LAYOUT:
        column = "e_norm" if name == "E" else name
        arr[column] = values[:, STATE_SLICES[name]].reshape(arr[column].shape)
    arr["tick"] = inputs.tick
    arr["d_move"] = inputs.d_move
    arr["e_zsum"] = e_zsum
    arr["z_ref"] = z_ref
    columns = state_columns(arr)
    times = inputs.log_time_ns
    frame = pd.DataFrame(columns, index=pd.Index(times, name="log_time_ns"))
    frame.insert(0, "time_s", (times - inputs.log.start_ns) * 1e-9)
    return frame


def compare(
    inputs: ReplayInputs,
    values: FloatArray,
    e_zsum: FloatArray,
    z_ref: FloatArray,
    tolerance: float = DEFAULT_TOLERANCE,
    *,
    commands: FloatArray | None = None,
) -> dict[str, Any]:
    """Per signal (and leg): max |Δ|, RMS Δ, first tick with |Δ| > tolerance; bit identity.

    ``commands`` (T, 18): what step() returned, compared as ``q_cmd_returned`` with the
    commands the logged controller returned (/joint_commands/requested), when the log has them.
    """
    check_tolerance(tolerance)
    signals: dict[str, Any] = {}
    ticks = inputs.tick
    for name, shape in STATE_LAYOUT:
        new = values[:, STATE_SLICES[name]]
        old = inputs.values[:, STATE_SLICES[name]]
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
    if commands is not None and inputs.q_requested is not None:
        new, old = commands.reshape(-1, 6, 3), inputs.q_requested.reshape(-1, 6, 3)
        signals["q_cmd_returned"] = _delta(new, old, ticks, tolerance)
        identical = identical and np.ascontiguousarray(commands).tobytes() == old.tobytes()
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


def check_tolerance(tolerance: float) -> None:
    """Refuse a tolerance that is not a finite number >= 0 (NaN and inf hide every divergence)."""
    if not (isinstance(tolerance, int | float) and math.isfinite(tolerance) and tolerance >= 0):
        raise ReplayError(
            f"tolerance {tolerance!r}",
            f"give --tolerance a finite number >= 0 (default {DEFAULT_TOLERANCE:g})",
        )


def replay(
    path: str | Path,
    reference: str | None = None,
    overrides: dict[str, str] | None = None,
    mode: str = "free",
    tolerance: float = DEFAULT_TOLERANCE,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> ReplayResult:
    """Replay ``path`` (module docstring) in ``free`` or ``forced`` mode; ``progress(done,
    total)`` with the ticks replayed so far, now and then."""
    if mode not in ("free", "forced"):
        raise ReplayError(f"mode {mode!r}", "choose free or forced (resim: see resimulate)")
    check_tolerance(tolerance)
    inputs = load_inputs(path)
    ctl = build_controller(inputs, reference, overrides or {})
    run = modes.free if mode == "free" else modes.forced
    n = len(inputs.q)
    report_to = progress
    if report_to is None:
        values, e_zsum, z_ref, phase, role, commands = run(inputs, ctl)
    else:
        values, e_zsum, z_ref, phase, role, commands = run(
            inputs, ctl, lambda done: report_to(done, n)
        )
    report = compare(inputs, values, e_zsum, z_ref, tolerance, commands=commands)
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
    return ReplayResult(mode, ctl, values, e_zsum, z_ref, report, inputs, phase, role, commands)


def sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
