"""Perturbations of the simulated world, drawn from a seed (``asterisk sim|record --seed N``).

A real robot meets a ladder that is not placed to the millimetre, carries a battery that is
not weighed to the gram, and has servos that differ from one another; a simulated climb whose
outcome holds only on the nominal world holds nowhere. Each seed draws, independently and
uniformly within the bounds of :class:`Bounds`:

* every rung's height and its distance from the body plane, ±2 mm (rungs set by hand);
* the ladder's yaw (turned about the vertical) and pitch (leaning towards or away from the
  robot), ±1°, about the axis of the rung the lower legs start on;
* the robot's mass, ±5 % (every link and the body by one factor: cables, battery);
* each servo's compliance, ±10 % (DX-117 units differ; the e-manual gives no tolerance);
* each joint of the start posture, ±1°: the servos start commanded to a posture off the one
  in which the hooks sit on the (perturbed) rungs, as a robot placed on a ladder by hand.

Encoder quantisation (0.29° per count, DX-117 Protocol 1.0) comes with the realistic servo
law (``--realistic``), which also applies it to the angle the servo itself controls.

The drawn values, not the seed, define the world: they go into the summary (``--json``) and
the log's metadata, so a run is rebuilt from them on any machine and numpy version.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import N_JOINTS, N_LEGS

__all__ = ["BOUNDS", "Bounds", "Perturbation", "draw"]

_SERVOS = N_LEGS * N_JOINTS


@dataclass(frozen=True)
class Bounds:
    """Half-widths of the uniform distributions a seed draws from (units in the names)."""

    #: Each rung's height and distance [m] (a ladder's rungs placed by hand; estimate).
    rung_m: float = 0.002
    #: The ladder's yaw and pitch [rad] (a ladder stood against a wall; estimate): 1 deg.
    ladder_rad: float = math.radians(1.0)
    #: The robot's mass, as a fraction (paper II: 2.6 kg; a battery and cables): 5 %.
    mass: float = 0.05
    #: Each servo's compliance, as a fraction (spread between DX-117 units; estimate): 10 %.
    compliance: float = 0.10
    #: Each joint's start command [rad] (a robot placed on the ladder by hand): 1 deg.
    start_rad: float = math.radians(1.0)


BOUNDS = Bounds()


@dataclass(frozen=True)
class Perturbation:
    """One drawn world (SI units). Rung tuples run from the lowest rung up."""

    seed: int
    rung_dz_m: tuple[float, ...]
    rung_dx_m: tuple[float, ...]
    ladder_yaw_rad: float
    ladder_pitch_rad: float
    mass_scale: float
    compliance_scale: tuple[float, ...]
    start_offset_rad: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.rung_dz_m) != len(self.rung_dx_m) or not self.rung_dz_m:
            raise ParameterError(
                f"perturbation of {len(self.rung_dz_m)} rung heights and {len(self.rung_dx_m)} "
                "distances",
                "give one height and one distance per rung",
            )
        for name, n in (("compliance_scale", _SERVOS), ("start_offset_rad", _SERVOS)):
            if len(getattr(self, name)) != n:
                raise ParameterError(
                    f"perturbation {name} of {len(getattr(self, name))}", f"give {n}"
                )
        values = [
            *self.rung_dz_m,
            *self.rung_dx_m,
            self.ladder_yaw_rad,
            self.ladder_pitch_rad,
            self.mass_scale,
            *self.compliance_scale,
            *self.start_offset_rad,
        ]
        if not all(math.isfinite(v) for v in values):
            raise ParameterError("a perturbation value is not finite", "give finite values")
        if not (self.mass_scale > 0 and min(self.compliance_scale) > 0):
            raise ParameterError(
                f"mass scale {self.mass_scale}, compliance scales down to "
                f"{min(self.compliance_scale)}",
                "give positive scales",
            )

    @property
    def n_rungs(self) -> int:
        """Rungs of the ladder this was drawn for."""
        return len(self.rung_dz_m)

    def compliance_array(self) -> np.ndarray[Any, np.dtype[np.float64]]:
        """(6, 3) each servo's compliance over the nominal (stiffness = nominal / this)."""
        return np.array(self.compliance_scale, dtype=np.float64).reshape(N_LEGS, N_JOINTS)

    def start_offset(self) -> np.ndarray[Any, np.dtype[np.float64]]:
        """(6, 3) [rad] the start command minus the posture hooked on the rungs."""
        return np.array(self.start_offset_rad, dtype=np.float64).reshape(N_LEGS, N_JOINTS)

    def to_dict(self) -> dict[str, Any]:
        """The drawn values as JSON-ready lists (units in the keys)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    def to_json(self) -> str:
        """:meth:`to_dict` as compact JSON (repr-exact floats)."""
        return json.dumps(self.to_dict(), separators=(",", ":"))

    @classmethod
    def from_dict(cls, data: Any) -> Perturbation:
        """Rebuild from :meth:`to_dict` (a log's metadata); ParameterError if malformed."""
        fields = cls.__dataclass_fields__
        if not isinstance(data, dict) or set(data) != set(fields):
            raise ParameterError(
                "a perturbation record without the fields " + ", ".join(sorted(fields)),
                "give the record a seeded run wrote (sim.perturbation in the log's metadata)",
            )
        try:
            seed = int(data["seed"])
            scalars = {
                k: float(data[k]) for k in ("ladder_yaw_rad", "ladder_pitch_rad", "mass_scale")
            }
            tuples = {
                k: tuple(float(v) for v in data[k])
                for k in ("rung_dz_m", "rung_dx_m", "compliance_scale", "start_offset_rad")
            }
        except (TypeError, ValueError) as err:
            raise ParameterError(
                f"a malformed perturbation record ({err})", "re-run the seed"
            ) from err
        return cls(seed=seed, **scalars, **tuples)  # type: ignore[arg-type]


def draw(seed: int, n_rungs: int, bounds: Bounds = BOUNDS) -> Perturbation:
    """The world of ``seed`` (>= 1) for a ladder of ``n_rungs`` rungs.

    numpy's PCG64 generator: the same seed and rung count give the same values on every
    machine with the same numpy (its ``uniform`` stream may change between versions, and the
    rungs are drawn first, so another rung count draws another world); the values themselves
    are what a log keeps, and rebuild the run anywhere.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 1:
        raise ParameterError(
            f"seed {seed!r}", "give a whole number >= 1 (no seed: the nominal run)"
        )
    rng = np.random.default_rng(seed)

    def uniform(half: float, n: int) -> tuple[float, ...]:
        return tuple(float(v) for v in rng.uniform(-half, half, n))

    b = bounds
    dz = uniform(b.rung_m, n_rungs)
    dx = uniform(b.rung_m, n_rungs)
    yaw, pitch = uniform(b.ladder_rad, 2)
    (mass,) = uniform(b.mass, 1)
    compliance = tuple(1.0 + c for c in uniform(b.compliance, _SERVOS))
    start = uniform(b.start_rad, _SERVOS)
    return Perturbation(seed, dz, dx, yaw, pitch, 1.0 + mass, compliance, start)
