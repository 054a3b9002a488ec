"""The loader's columns of our fixed-layout channels: one function per schema, and the table
(:data:`FAST`) that maps a schema name to its layouts and its columns.

A new fixed-layout channel is one entry here beside its layout in :mod:`asterisk_logs.log.schema`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from asterisk_logs.geometry import N_JOINTS, N_LEGS
from asterisk_logs.log import schema
from asterisk_logs.log.cdr import FixedLayout

__all__ = ["FAST", "FIXED_SCHEMAS", "state_columns"]

_LEGS = [f"leg{i}" for i in range(N_LEGS)]


def _per_leg(name: str, values: npt.NDArray[Any], axes: str = "") -> dict[str, Any]:
    """Columns of a (n, 6*len(axes)) or (n, 6) array: ``name_x/leg0`` ... or ``name/leg0``."""
    out: dict[str, Any] = {}
    if not axes:
        for i, leg in enumerate(_LEGS):
            out[f"{name}/{leg}"] = values[:, i]
        return out
    k = len(axes)
    for i, leg in enumerate(_LEGS):
        for j, axis in enumerate(axes):
            out[f"{name}_{axis}/{leg}"] = values[:, k * i + j]
    return out


def _joint_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for field in ("position", "velocity", "effort"):
        values = arr[field]
        for j, name in enumerate(schema.JOINT_NAMES):
            out[f"{field}/{name}"] = values[:, j]
    return out


def state_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out: dict[str, Any] = {"tick": arr["tick"].astype(np.int64), "phase": arr["phase"]}
    out["held"] = arr["held"]
    for name in ("p", "p_d", "e"):
        out |= _per_leg(name, arr[name], "xyz")
    q = arr["q_cmd"]
    for i, leg in enumerate(_LEGS):
        for k in range(N_JOINTS):
            out[f"q_cmd/{leg}/j{k + 1}"] = q[:, N_JOINTS * i + k]
    out |= _per_leg("s_d", arr["s_d"], "xz")
    for name in ("e_norm", "s_x", "s_z", "f_m"):
        out |= _per_leg(name, arr[name])
    out |= {f"reachable/{leg}": arr["reachable"][:, i] != 0 for i, leg in enumerate(_LEGS)}
    p_ave = arr["p_ave"]
    for g, group in enumerate(("upper", "lower")):
        out[f"p_ave_x/{group}"] = p_ave[:, 2 * g]
        out[f"p_ave_z/{group}"] = p_ave[:, 2 * g + 1]
    for name in ("f_x1", "f_x2", "e_zsum", "d_move", "z_ref"):
        out[name] = arr[name]
    if "role" in (arr.dtype.names or ()):  # schema 1.1
        out |= _per_leg("role", arr["role"])
    return out


def _contact_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out = _per_leg("force", arr["force"], "xyz")
    out |= _per_leg("rung", arr["rung"])
    for j, axis in enumerate("xyz"):
        out[f"body_{axis}"] = arr["body_position"][:, j]
    for j, axis in enumerate("wxyz"):
        out[f"body_q{axis}"] = arr["body_orientation"][:, j]
    return out


def _tf_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, (_, child) in enumerate(schema.robot_frames()):
        t = arr[f"t{k}_translation"]
        r = arr[f"t{k}_rotation"]
        for j, axis in enumerate("xyz"):
            out[f"{child}/{axis}"] = t[:, j]
        for j, axis in enumerate("xyzw"):
            out[f"{child}/q{axis}"] = r[:, j]
    return out


def _bus_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for field in ("latency_us", "timeouts", "corrupt", "error_bits"):
        for j, name in enumerate(schema.JOINT_NAMES):
            out[f"{field}/{name}"] = arr[field][:, j]
    out["cycle_period_s"] = arr["cycle_period_s"]
    out["overruns"] = arr["overruns"]
    return out


#: Schema name -> (fixed layout, columns of its structured array) for our channels.
_Columns = Callable[[npt.NDArray[np.void]], dict[str, Any]]
#: Schema name -> the fixed layouts its messages may have (newest first) and their columns.
FAST: dict[str, tuple[tuple[FixedLayout, ...], _Columns]] = {
    "sensor_msgs/msg/JointState": ((schema.joint_state_layout(),), _joint_columns),
    "asterisk_msgs/msg/ControllerState": (
        (schema.CONTROLLER_STATE, schema.CONTROLLER_STATE_1_0),
        state_columns,
    ),
    "asterisk_msgs/msg/ContactForces": ((schema.CONTACT_FORCES,), _contact_columns),
    "tf2_msgs/msg/TFMessage": ((schema.tf_layout(schema.robot_frames()),), _tf_columns),
    "asterisk_msgs/msg/BusStats": ((schema.BUS_STATS,), _bus_columns),
}
#: Schemas read through a fixed layout: a message of another shape is not an asterisk-logs one.
FIXED_SCHEMAS = frozenset(FAST)
