"""The paper's analyses as plain report dictionaries (paper beside ours), for the CLI and notebooks.

Lengths at this edge are in mm and torques in kgf·cm, as the paper gives them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from asterisk_logs.analysis.forces import PAPER_F1_DEG, PAPER_F2_DEG, ladder_forces
from asterisk_logs.analysis.support import PAPER_TABLE_I, PAPER_TABLE_II, support_ranges
from asterisk_logs.analysis.torque import PAPER_TORQUE_KGFCM, lift_torques
from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import RobotModel
from asterisk_logs.units import KGF_CM_TO_NM, MM_TO_M

__all__ = [
    "BODY_DISTANCE_RANGE_MM",
    "PAPER_ALPHAS",
    "RUNG_SPACING_RANGE_MM",
    "check_distance",
    "check_spacing",
    "forces_report",
    "support_report",
    "torque_report",
]

#: α from 0.9 to 0.1 (paper III-D.1, III-D.2).
PAPER_ALPHAS = tuple(round(0.9 - 0.1 * i, 1) for i in range(9))
#: The DX-117 limit as the paper quotes it [kgf·cm].
PAPER_DX117_KGFCM = 37.0


#: Rung spacings the analyses and the simulator take [mm]: the legs (span 880 mm) reach at
#: most about 390 mm between rungs, and below 100 mm two rungs sit inside one hook's travel.
RUNG_SPACING_RANGE_MM = (100.0, 600.0)
#: Ladder-to-body distances the analyses take [mm] (paper: 100, near the workspace limit).
BODY_DISTANCE_RANGE_MM = (10.0, 300.0)


def check_spacing(l_mm: float) -> None:
    """Refuse a rung spacing outside :data:`RUNG_SPACING_RANGE_MM`."""
    lo, hi = RUNG_SPACING_RANGE_MM
    if not (np.isfinite(l_mm) and lo <= l_mm <= hi):
        raise AsteriskError(
            f"rung spacing --l {l_mm:g} mm", f"give {lo:g}..{hi:g} mm, e.g. --l 300 (the paper's)"
        )


def check_distance(d_mm: float) -> None:
    """Refuse a body distance outside :data:`BODY_DISTANCE_RANGE_MM`."""
    lo, hi = BODY_DISTANCE_RANGE_MM
    if not (np.isfinite(d_mm) and lo <= d_mm <= hi):
        raise AsteriskError(
            f"body distance --d {d_mm:g} mm", f"give {lo:g}..{hi:g} mm, e.g. --d 100 (the paper's)"
        )


def forces_report(
    model: RobotModel, l_mm: float, d_mm: float, alphas: Sequence[float] = PAPER_ALPHAS
) -> dict[str, Any]:
    """Equations (1)–(4) for one rung spacing l and body distance d [mm] over α."""
    check_spacing(l_mm)
    check_distance(d_mm)
    f = ladder_forces(model.weight_n, l_mm * MM_TO_M, d_mm * MM_TO_M, np.asarray(alphas))
    f1, f2 = f.f1_deg, f.f2_deg
    rows = [
        {
            "alpha": float(a),
            "f_x1_N": float(x1),
            "f_z1_N": float(z1),
            "F1_deg": float(a1),
            "f_x2_N": float(x2),
            "f_z2_N": float(z2),
            "F2_deg": float(a2),
        }
        for a, x1, z1, a1, x2, z2, a2 in zip(
            f.alpha, f.f_x1, f.f_z1, f1, f.f_x2, f.f_z2, f2, strict=True
        )
    ]
    out: dict[str, Any] = {
        "l_mm": l_mm,
        "d_mm": d_mm,
        "mass_kg": model.mass_kg,
        "F1_deg": [round(float(f1.min()), 2), round(float(f1.max()), 2)],
        "F2_deg": [round(float(f2.min()), 2), round(float(f2.max()), 2)],
        "rows": rows,
    }
    if l_mm == 300 and d_mm == 100:
        out["paper"] = {"F1_deg": list(PAPER_F1_DEG), "F2_deg": list(PAPER_F2_DEG)}
    return out


def support_report(
    model: RobotModel, spacings_mm: Sequence[float] = (250, 300, 340)
) -> dict[str, Any]:
    """Tables I and II: supporting ranges of the upper and lower feet during the lift."""
    tables: dict[str, Any] = {}
    for key, both, paper in (("table_I", False, PAPER_TABLE_I), ("table_II", True, PAPER_TABLE_II)):
        rows = []
        for l_mm in spacings_mm:
            check_spacing(l_mm)
            ranges = support_ranges(model.with_ladder(rung_spacing_m=l_mm * MM_TO_M), both)
            ref = paper.get(int(l_mm)) if float(l_mm).is_integer() else None
            rows.append(
                {
                    "l_mm": l_mm,
                    "upper_deg": [ranges["upper"].start_deg, ranges["upper"].end_deg],
                    "lower_deg": [ranges["lower"].start_deg, ranges["lower"].end_deg],
                    "paper_upper_deg": list(ref[0]) if ref else None,
                    "paper_lower_deg": list(ref[1]) if ref else None,
                }
            )
        tables[key] = {"hooking": "both sides" if both else "one side", "rows": rows}
    return tables


def torque_report(model: RobotModel, alphas: Sequence[float] = PAPER_ALPHAS) -> dict[str, Any]:
    """Maximum J2/J3 torques of the upper side legs and the mid lower leg during the lift."""
    t = lift_torques(model, np.asarray(alphas, dtype=np.float64))
    rows = []
    for i, a in enumerate(t.alpha):
        row: dict[str, Any] = {"alpha": float(a)}
        for name, values in t.max_nm.items():
            row[f"{name}_kgfcm"] = float(values[i]) / KGF_CM_TO_NM
        rows.append(row)
    limit = model.stall_torque_nm / KGF_CM_TO_NM
    peak = max(max(float(v.max()) for v in t.max_nm.values()) / KGF_CM_TO_NM, 0.0)
    return {
        "rows": rows,
        "paper_kgfcm": {
            k: {"alpha_0.9": v[0], "alpha_0.1": v[1]} for k, v in PAPER_TORQUE_KGFCM.items()
        },
        "limit_kgfcm": {"datasheet": round(limit, 2), "paper": PAPER_DX117_KGFCM},
        "peak_kgfcm": peak,
        "within_limit": peak <= limit,
        "postures_reachable": t.reachable,
    }
