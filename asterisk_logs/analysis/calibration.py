"""Fit the unpublished link lengths to every number the paper publishes.

Free parameters: body radius, coxa, femur, tibia (Fig. 1, not available) and the height of the
upper rung at the end of a lift (the gait's body height, not given). Targets, each a residual in
its own unit divided by a tolerance: the torque maxima of III-D.2 (8 values, ±0.5 kgf·cm), Table I
(12 bounds, ±2°), the 880 mm span (±5 mm). Hard constraint: every lift posture of l = 250, 300 and
340 mm within reach (the robot climbs steps up to 340 mm, paper III-C), as a steep penalty.
Reported, not fitted: Table II (our reading of alternate hooking, see support.py), the maximum
step the reach allows, and the standard posture (500 mm wide, 180 mm high), which two free joint
angles always satisfy and so constrains only reachability.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.analysis.support import PAPER_TABLE_I, PAPER_TABLE_II, support_ranges
from asterisk_logs.analysis.torque import PAPER_TORQUE_KGFCM, lift_torques
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray, kinematics
from asterisk_logs.units import KGF_CM_TO_NM

__all__ = ["FIT_FIELDS", "Residual", "calibrate", "max_step_m", "residuals"]

#: Fitted fields, their initial estimates [m] (Fig. 1 proportions) and bounds [m].
FIT_FIELDS: dict[str, tuple[float, float, float]] = {
    "body_radius_m": (0.100, 0.050, 0.150),
    "coxa_m": (0.080, 0.000, 0.200),
    "femur_m": (0.110, 0.050, 0.250),
    "tibia_m": (0.127, 0.050, 0.250),
    "upper_rung_end_height_m": (0.0135, -0.100, 0.100),
}
PAPER_SPAN_M = 0.880
PAPER_MAX_STEP_M = 0.340
_TOL_TORQUE_KGFCM = 0.5
_TOL_DEG = 2.0
_TOL_SPAN_M = 0.005
_REACH_MARGIN_M = 0.002
_SAMPLES = 121


@dataclass(frozen=True)
class Residual:
    """One published number beside ours."""

    target: str
    paper: float
    ours: float
    unit: str
    fitted: bool

    @property
    def diff(self) -> float:
        """ours - paper, in ``unit``."""
        return self.ours - self.paper


def residuals(
    model: RobotModel, samples: int = _SAMPLES, fitted_only: bool = False
) -> list[Residual]:
    """Every published number the model can be compared with, paper beside ours.

    ``fitted_only`` skips the reported-only targets (Table II, maximum step), as the fit does.
    """
    out: list[Residual] = []
    torques = lift_torques(model, np.array([0.9, 0.1]), samples)
    for name, paper in PAPER_TORQUE_KGFCM.items():
        for j, alpha in enumerate((0.9, 0.1)):
            ours = float(torques.max_nm[name][j]) / KGF_CM_TO_NM
            out.append(Residual(f"torque {name} a={alpha}", paper[j], ours, "kgf*cm", True))
    tables = [("Table I", PAPER_TABLE_I, False), ("Table II", PAPER_TABLE_II, True)]
    for label, table, both in tables[:1] if fitted_only else tables:
        for l_mm, paper_groups in table.items():
            ranges = support_ranges(model.with_ladder(rung_spacing_m=l_mm / 1e3), both, samples)
            for group, bounds in zip(("upper", "lower"), paper_groups, strict=True):
                r = ranges[group]
                ours_b = (r.start_deg, r.end_deg)
                for end, paper_v, ours_v in zip(("from", "to"), bounds, ours_b, strict=True):
                    out.append(
                        Residual(
                            f"{label} l={l_mm} {group} {end}",
                            paper_v,
                            float("nan") if ours_v is None else float(ours_v),
                            "deg",
                            not both,
                        )
                    )
    out.append(Residual("span", PAPER_SPAN_M * 1e3, model.span_m * 1e3, "mm", True))
    if fitted_only:
        return out
    out.append(
        Residual("max step (reach)", PAPER_MAX_STEP_M * 1e3, max_step_m(model) * 1e3, "mm", False)
    )
    return out


def max_step_m(model: RobotModel, hi: float = 0.8) -> float:
    """Largest rung spacing [m] whose lift postures are all reachable (bisection, 0.1 mm)."""
    lo = 0.0
    if not lift_postures(model.with_ladder(rung_spacing_m=0.05), 41).all_reachable:
        return 0.0
    lo, top = 0.05, hi
    while top - lo > 1e-4:
        mid = 0.5 * (lo + top)
        if lift_postures(model.with_ladder(rung_spacing_m=mid), 81).all_reachable:
            lo = mid
        else:
            top = mid
    return lo


def _vector(model: RobotModel, samples: int) -> FloatArray:
    parts: list[float] = []
    for r in residuals_fitted(model, samples):
        tol = {"kgf*cm": _TOL_TORQUE_KGFCM, "deg": _TOL_DEG, "mm": _TOL_SPAN_M * 1e3}[r.unit]
        parts.append(r.diff / tol if np.isfinite(r.ours) else 100.0)
    k = kinematics(model)
    for l_mm in PAPER_TABLE_I:
        post = lift_postures(model.with_ladder(rung_spacing_m=l_mm / 1e3), samples)
        j2 = k.joint_positions(post.q)[..., 1, :]
        dist = np.linalg.norm(post.targets - j2, axis=-1)
        # Keep every lift posture at least _REACH_MARGIN_M inside the stretched leg (no
        # singular, fully stretched knee); joint ranges are set after the fit.
        excess = np.maximum(dist - (k.reach_max - _REACH_MARGIN_M), 0.0)
        parts.append(float(np.sqrt(np.mean(excess**2))) / 1e-4)
    return np.asarray(parts)


def residuals_fitted(model: RobotModel, samples: int) -> list[Residual]:
    """The residuals the fit minimises."""
    return residuals(model, samples, fitted_only=True)


def calibrate(
    model: RobotModel, samples: int = _SAMPLES, progress: Callable[[], None] | None = None
) -> RobotModel:
    """Return ``model`` with FIT_FIELDS fitted by bounded least squares (scipy, TRF).

    ``progress`` is called after each evaluation of the residuals (their number is not known
    ahead: the fit stops when it converges)."""
    names = list(FIT_FIELDS)
    x0 = np.array([FIT_FIELDS[n][0] for n in names])
    lo = np.array([FIT_FIELDS[n][1] for n in names])
    hi = np.array([FIT_FIELDS[n][2] for n in names])
    wide = model.replace(
        joint_min_rad=(-np.pi, -np.pi, -np.pi), joint_max_rad=(np.pi, np.pi, np.pi)
    )

    def fun(x: FloatArray) -> FloatArray:
        out = _vector(wide.replace(**dict(zip(names, map(float, x), strict=True))), samples)
        if progress is not None:
            progress()
        return out

    sol = least_squares(fun, x0, bounds=(lo, hi), x_scale=0.01, diff_step=1e-3)
    fitted = {n: round(float(v), 4) for n, v in zip(names, sol.x, strict=True)}
    return model.replace(**fitted)
