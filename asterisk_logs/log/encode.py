"""Per-tick encoders of our channels: fill a template message in place, no per-field Python.

Each encoder keeps the byte template of its fixed layout (:mod:`asterisk_logs.log.schema`) and
writes the changing values at precomputed offsets: numpy arrays as one ``tobytes`` slice, the
/tf transforms through a float64 view of the message. The tests decode every channel with
rosbags (an independent CDR implementation) and compare values.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from asterisk_logs.controllers.state import STATE_SIZE, ControllerState
from asterisk_logs.geometry import N_LEGS
from asterisk_logs.kinematics import FloatArray, Kinematics
from asterisk_logs.log import schema
from asterisk_logs.log.cdr import CdrWriter

__all__ = [
    "ERROR",
    "INFO",
    "WARN",
    "ContactEncoder",
    "JointStateEncoder",
    "StateEncoder",
    "TfEncoder",
    "event_payload",
    "stamp",
]

_STAMP = struct.Struct("<iI")


#: rcl_interfaces/Log levels.
INFO, WARN, ERROR = 20, 30, 40


def stamp(t_ns: int) -> tuple[int, int]:
    """builtin_interfaces/Time (sec, nanosec) of a log time [ns] (negative times floor)."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return sec, nsec


def event_payload(t_ns: int, level: int, text: str, name: str = "asterisk") -> bytes:
    """An rcl_interfaces/msg/Log message for /events."""
    sec, nsec = stamp(t_ns)
    w = CdrWriter().write("i", sec).write("I", nsec).write("B", level)
    return w.string(name).string(text).string("").string("").write("I", 0).payload()


class JointStateEncoder:
    """sensor_msgs/JointState of the 18 joints (position, velocity, effort)."""

    def __init__(self) -> None:
        layout = schema.joint_state_layout()
        self._template = bytes(layout.template())
        self._stamp = layout.offset("stamp_sec")
        self._at = [layout.offset(n) for n in ("position", "velocity", "effort")]

    def encode(
        self,
        t_ns: int,
        position: FloatArray,
        velocity: FloatArray | None,
        effort: FloatArray | None,
    ) -> bytes:
        """One message; missing velocity/effort are written as NaN (unknown)."""
        buf = bytearray(self._template)
        _STAMP.pack_into(buf, self._stamp, *stamp(t_ns))
        for at, arr in zip(self._at, (position, velocity, effort), strict=True):
            data = _NAN18 if arr is None else np.ascontiguousarray(arr, dtype="<f8").tobytes()
            if len(data) != 144:
                raise ValueError("joint arrays must have 18 values")
            buf[at : at + 144] = data
        return bytes(buf)


_NAN18 = np.full(18, np.nan).tobytes()
_STATE_HEAD = struct.Struct("<iIQB?")
_STATE_TAIL = struct.Struct("<5d")


class StateEncoder:
    """asterisk_msgs/ControllerState: the state's buffer is copied as it is."""

    def __init__(self) -> None:
        layout = schema.CONTROLLER_STATE
        self._template = bytes(layout.template())
        self._head = layout.offset("stamp_sec")
        self._values = layout.offset("p")
        self._tail = layout.offset("f_x1")
        self._role = layout.offset("role")

    def encode(self, t_ns: int, state: ControllerState, phase: int, held: bool) -> bytes:
        """One message for ``state`` (``held``: the controller did not step this tick)."""
        buf = bytearray(self._template)
        sec, nsec = stamp(t_ns)
        _STATE_HEAD.pack_into(buf, self._head, sec, nsec, state.tick, phase, held)
        buf[self._values : self._values + 8 * STATE_SIZE] = state.values.tobytes()
        _STATE_TAIL.pack_into(
            buf, self._tail, state.f_x1, state.f_x2, state.e_zsum, state.d_move, state.z_ref
        )
        if state.role is not None:
            buf[self._role : self._role + 6] = bytes(state.role)
        return bytes(buf)


class ContactEncoder:
    """asterisk_msgs/ContactForces (simulation truth)."""

    def __init__(self) -> None:
        self._layout = schema.CONTACT_FORCES

    def encode(
        self,
        t_ns: int,
        force: FloatArray,
        rung: np.ndarray,
        body_position: FloatArray,
        body_quat_wxyz: FloatArray,
    ) -> bytes:
        """One message."""
        sec, nsec = stamp(t_ns)
        return self._layout.encode(sec, nsec, force, rung, body_position, body_quat_wxyz)


class TfEncoder:
    """tf2_msgs/TFMessage: world→body and every leg link from the joint angles."""

    def __init__(self, k: Kinematics) -> None:
        frames = schema.robot_frames()
        layout = schema.tf_layout(frames)
        self._template = bytes(layout.template())
        self._n = len(frames)
        # Every translation/rotation double sits at 4 + 8m in the message: index m of a view.
        idx = []
        stamps = []
        for t in range(self._n):
            start = (layout.offset(f"t{t}_translation") - 4) // 8
            idx.append(np.arange(start, start + 7))
            stamps.append(layout.offset(f"t{t}_sec"))
        self._idx = np.concatenate(idx)
        # sec, nanosec of every transform's header: 4-byte aligned, indexes of a uint32 view.
        self._stamp_idx = np.array([(at - 4) // 4 for at in stamps])
        assert all((at - 4) % 4 == 0 for at in stamps)
        self._count = (len(self._template) - 4) // 8
        self._k = k
        self._phi = k.phi
        j1 = np.stack((np.zeros(N_LEGS), k.j1_y, k.j1_z), axis=-1)
        self._links = (j1, k.l1, k.l2, k.l3)

    def transforms(
        self, q: FloatArray, body_pos: FloatArray, body_quat_wxyz: FloatArray
    ) -> FloatArray:
        """(25, 7) translation x y z, rotation x y z w of every frame in its parent."""
        out = np.zeros((self._n, 7))
        out[0, :3] = body_pos
        w, x, y, z = body_quat_wxyz
        out[0, 3:] = (x, y, z, w)
        j1, l1, l2, l3 = self._links
        half_psi = 0.5 * (self._phi + q[:, 0])
        legs = out[1:].reshape(N_LEGS, 4, 7)
        legs[:, 0, :3] = j1
        legs[:, 0, 3] = -np.sin(half_psi)  # about -x by ψ
        legs[:, 0, 6] = np.cos(half_psi)
        for link, (length, joint) in enumerate(((l1, 1), (l2, 2)), start=1):
            legs[:, link, 2] = length
            legs[:, link, 4] = np.sin(0.5 * q[:, joint])  # about y
            legs[:, link, 6] = np.cos(0.5 * q[:, joint])
        legs[:, 3, 2] = l3
        legs[:, 3, 6] = 1.0
        return out

    def encode(
        self, t_ns: int, q: FloatArray, body_pos: FloatArray, body_quat_wxyz: FloatArray
    ) -> bytes:
        """One message at ``t_ns`` for joint angles ``q`` (6, 3) and the body pose."""
        buf = bytearray(self._template)
        view = np.frombuffer(buf, dtype="<f8", offset=4, count=self._count)
        view[self._idx] = self.transforms(q, body_pos, body_quat_wxyz).reshape(-1)
        sec, nsec = stamp(t_ns)
        words = np.frombuffer(buf, dtype="<u4", offset=4, count=2 * self._count)
        words[self._stamp_idx] = sec
        words[self._stamp_idx + 1] = nsec
        return bytes(buf)


#: Identity pose for backends without ground truth.
IDENTITY_POSE = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
assert math.isclose(float(np.linalg.norm(IDENTITY_POSE[1])), 1.0)
