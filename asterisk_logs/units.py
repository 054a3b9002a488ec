"""Unit conversions for the edges (paper and datasheet units) and physical constants.

Inside the package everything is SI: m, rad, kg, N, N·m, s; log times are integer ns.
"""

from __future__ import annotations

import math

__all__ = [
    "GRAVITY_M_S2",
    "KGF_CM_TO_NM",
    "MM_TO_M",
    "UNIT_TO_SI",
    "deg",
    "to_si",
]

#: Standard gravity [m/s²] (CGPM 1901); also defines the kilogram-force.
GRAVITY_M_S2 = 9.80665
#: 1 kgf·cm in N·m: the paper and the DX-117 datasheet give torques in kgf·cm.
KGF_CM_TO_NM = GRAVITY_M_S2 * 0.01
MM_TO_M = 1e-3

#: Multipliers from the units a geometry file may use to SI.
UNIT_TO_SI: dict[str, float] = {
    "m": 1.0,
    "mm": MM_TO_M,
    "rad": 1.0,
    "deg": math.pi / 180.0,
    "kg": 1.0,
    "g": 1e-3,
    "N*m": 1.0,
    "kgf*cm": KGF_CM_TO_NM,
    "s": 1.0,
    "ms": 1e-3,
    "1": 1.0,
}


def deg(value: float) -> float:
    """Convert degrees to radians."""
    return value * math.pi / 180.0


def to_si(value: float, unit: str) -> float:
    """Convert ``value`` given in ``unit`` to SI; raise KeyError for an unknown unit."""
    return value * UNIT_TO_SI[unit]
