"""The per-tick record of a controller: one flat float64 buffer with named views.

The controllers fill one buffer per tick (a single numpy call) and the recorder writes it as it
is; the named properties are read-only views into it. The layout is the single source for the
recorder's fixed-layout message and the loader's column names.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from asterisk_logs.kinematics import BoolArray, FloatArray

__all__ = [
    "STATE_LAYOUT",
    "STATE_SIZE",
    "STATE_SLICES",
    "ControllerState",
    "fill_states",
    "state_values",
]

#: (name, shape) of the per-leg arrays in :attr:`ControllerState.values`, in buffer order.
STATE_LAYOUT: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("p", (6, 3)),
    ("p_d", (6, 3)),
    ("e", (6, 3)),
    ("q_cmd", (6, 3)),
    ("s_d", (6, 2)),
    ("E", (6,)),
    ("s_x", (6,)),
    ("s_z", (6,)),
    ("f_m", (6,)),
    ("p_ave", (2, 2)),
    ("reachable", (6,)),  # 1.0 / 0.0; the property gives bools
)


def _offsets() -> dict[str, tuple[int, int, tuple[int, ...]]]:
    out = {}
    start = 0
    for name, shape in STATE_LAYOUT:
        size = int(np.prod(shape))
        out[name] = (start, start + size, shape)
        start += size
    return out


_AT = _offsets()
#: Number of float64 values in :attr:`ControllerState.values`.
STATE_SIZE = max(stop for _, stop, _ in _AT.values())
#: Where each field of :data:`STATE_LAYOUT` sits in a buffer: ``values[STATE_SLICES["q_cmd"]]``.
STATE_SLICES: dict[str, slice] = {name: slice(a, b) for name, (a, b, _) in _AT.items()}


def state_values(
    *,
    p: Sequence[float],
    p_d: Sequence[float],
    e: Sequence[float],
    q_cmd: Sequence[float],
    s_d: Sequence[float],
    E: Sequence[float],
    s_x: Sequence[float],
    s_z: Sequence[float],
    f_m: Sequence[float],
    p_ave: Sequence[float],
    reachable: Sequence[float],
) -> list[float]:
    """One tick's state buffer as a flat list, from its fields by name (each flat, leg-major),
    in :data:`STATE_LAYOUT` order (the parameters' order; a test holds them equal)."""
    return [*p, *p_d, *e, *q_cmd, *s_d, *E, *s_x, *s_z, *f_m, *p_ave, *reachable]


def fill_states(out: FloatArray, **fields: ArrayLike) -> FloatArray:
    """Many ticks' state buffers: ``out[:, STATE_SLICES[name]]`` from each field (T, ...) by
    name, every field of :data:`STATE_LAYOUT` given; returns ``out``."""
    missing = [name for name, _ in STATE_LAYOUT if name not in fields]
    if missing or len(fields) != len(STATE_LAYOUT):
        raise ValueError(f"fill_states needs exactly the fields {[n for n, _ in STATE_LAYOUT]}")
    n = out.shape[0]
    for name, _ in STATE_LAYOUT:
        out[:, STATE_SLICES[name]] = np.reshape(fields[name], (n, -1))
    return out


def _view(values: FloatArray, name: str) -> FloatArray:
    start, stop, shape = _AT[name]
    return values[start:stop].reshape(shape)


class ControllerState:
    """What a controller computed on one tick (SI units, body frame, legs 0–5).

    Per leg: ``p`` measured foot positions (6, 3) [m]; ``p_d`` commanded foot positions for the
    next sample (6, 3) [m]; ``e`` = p_d - p of this sample,
    commanded minus measured (paper eq. (11); a foot pushed up by its rung has e_z < 0) (6, 3)
    [m]; ``E`` = √(e_x² + e_z²)
    (6,) [m]; ``s_d`` supporting directions (6, 2) as (x, z); ``s_x``, ``s_z`` support flags
    (6,) [1]; ``f_m`` force margins (6,) [m, position-error units of eq. (5)]; ``q_cmd`` joint
    commands (6, 3) [rad]; ``reachable`` (6,) the command reached p_d without clamping.
    Scalars: ``f_x1``, ``f_x2`` [N]; ``e_zsum`` [m]; ``p_ave`` (2, 2) average (x, z) of the
    supporting legs of the upper and of the lower rung [m]; ``d_move`` [m per sample];
    ``z_ref`` reference of the body motion [m] (proposed: Σ d_move; previous: p̂_dz3, the ideal
    position of the mid lower foot). ``phase``, ``role``: set by a gait (else None).

    The arrays are read-only views of ``values`` (:data:`STATE_LAYOUT`).
    """

    __slots__ = ("d_move", "e_zsum", "f_x1", "f_x2", "phase", "role", "tick", "values", "z_ref")

    ARRAY_FIELDS: ClassVar[tuple[str, ...]] = tuple(name for name, _ in STATE_LAYOUT)
    SCALAR_FIELDS: ClassVar[tuple[str, ...]] = (
        "tick",
        "f_x1",
        "f_x2",
        "e_zsum",
        "d_move",
        "z_ref",
    )

    def __init__(  # noqa: PLR0917 (a record)
        self,
        tick: int,
        values: FloatArray,
        f_x1: float,
        f_x2: float,
        e_zsum: float,
        d_move: float,
        z_ref: float,
        phase: int | None = None,
        role: tuple[int, ...] | None = None,
    ) -> None:
        if values.shape != (STATE_SIZE,) or values.dtype != np.float64:
            raise ValueError(f"values must be float64 of shape ({STATE_SIZE},), got {values.shape}")
        values.flags.writeable = False
        self.tick = tick
        self.values = values
        self.f_x1 = f_x1
        self.f_x2 = f_x2
        self.e_zsum = e_zsum
        self.d_move = d_move
        self.z_ref = z_ref
        #: A gait's phase index and per-leg roles (:mod:`asterisk_logs.gait`); None for a
        #: controller on its own (the scenario then gives the phase; every leg supports).
        self.phase = phase
        self.role = role

    @classmethod
    def from_arrays(cls, **fields: object) -> ControllerState:
        """Build a record from named arrays and scalars (e.g. read back from a log)."""
        missing = [n for n in (*cls.ARRAY_FIELDS, *cls.SCALAR_FIELDS) if n not in fields]
        if missing:
            raise ValueError(f"missing state fields: {', '.join(missing)}")
        values = np.concatenate(
            [np.asarray(fields[name], dtype=np.float64).reshape(-1) for name, _ in STATE_LAYOUT]
        )
        return cls(
            tick=int(fields["tick"]),  # type: ignore[call-overload]
            values=values,
            f_x1=float(fields["f_x1"]),  # type: ignore[arg-type]
            f_x2=float(fields["f_x2"]),  # type: ignore[arg-type]
            e_zsum=float(fields["e_zsum"]),  # type: ignore[arg-type]
            d_move=float(fields["d_move"]),  # type: ignore[arg-type]
            z_ref=float(fields["z_ref"]),  # type: ignore[arg-type]
        )

    @property
    def p(self) -> FloatArray:
        """Measured foot positions (6, 3) [m]."""
        return _view(self.values, "p")

    @property
    def p_d(self) -> FloatArray:
        """Commanded foot positions for the next sample (6, 3) [m]."""
        return _view(self.values, "p_d")

    @property
    def e(self) -> FloatArray:
        """Position errors p_d - p (commanded minus measured) of this sample (6, 3) [m]."""
        return _view(self.values, "e")

    @property
    def q_cmd(self) -> FloatArray:
        """Joint commands (6, 3) [rad]."""
        return _view(self.values, "q_cmd")

    @property
    def s_d(self) -> FloatArray:
        """Supporting directions (6, 2) as (x, z) [1]."""
        return _view(self.values, "s_d")

    @property
    def E(self) -> FloatArray:  # noqa: N802 (the paper's symbol)
        """|e| in the side view, √(e_x² + e_z²) (6,) [m]."""
        return _view(self.values, "E")

    @property
    def s_x(self) -> FloatArray:
        """Horizontal support flags (6,) [1]."""
        return _view(self.values, "s_x")

    @property
    def s_z(self) -> FloatArray:
        """Vertical support flags (6,) [1]."""
        return _view(self.values, "s_z")

    @property
    def f_m(self) -> FloatArray:
        """Force margins of eq. (5) (6,) [m]."""
        return _view(self.values, "f_m")

    @property
    def p_ave(self) -> FloatArray:
        """Average (x, z) of the supporting legs of the upper and lower rung (2, 2) [m]."""
        return _view(self.values, "p_ave")

    @property
    def reachable(self) -> BoolArray:
        """(6,) the command reached p_d without clamping."""
        out: BoolArray = _view(self.values, "reachable") != 0.0
        return out

    def identical(self, other: ControllerState) -> bool:
        """Bit-for-bit equality of every field."""
        return (
            self.values.tobytes() == other.values.tobytes()
            and all(
                np.asarray(getattr(self, n)).tobytes() == np.asarray(getattr(other, n)).tobytes()
                for n in self.SCALAR_FIELDS
            )
            and (self.phase, self.role) == (other.phase, other.role)
        )

    def __repr__(self) -> str:
        return (
            f"ControllerState(tick={self.tick}, e_zsum={self.e_zsum:.6g}, z_ref={self.z_ref:.6g})"
        )
