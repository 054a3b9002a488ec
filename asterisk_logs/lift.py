"""The paper's lift (IV-D): its constants and its d_move schedule, defined once for the
``paper-lift`` scenario and the climbing gait's phase 5.

A controller declares the speed its body reference moves at (``lift_speed_m_s``, a class
attribute of :class:`~asterisk_logs.controllers.footspace.FootSpaceController`): None for the
paper's d_move of -1 mm per sample, the previous method's 0.067 m/s (IV-E.2).
"""

from __future__ import annotations

from asterisk_logs.backend import CONTROL_PERIOD_NS

__all__ = [
    "LIFT_STEP_M",
    "PREVIOUS_SPEED_M_S",
    "SETTLE_SAMPLES",
    "STILL_SAMPLES",
    "lift_moves",
    "lift_step_m",
]

#: Paper IV-D: samples of d_move = 0 before the lift.
STILL_SAMPLES = 200
#: Paper IV-D: d_move of the proposed method during the lift [m per sample].
LIFT_STEP_M = -0.001
#: Paper IV-E.2: speed of the previous method's reference position [m/s].
PREVIOUS_SPEED_M_S = 0.067
#: Samples of d_move = 0 after the lift (ours: the body settles, ~1.8 s).
SETTLE_SAMPLES = 100


def lift_step_m(controller: object) -> float:
    """d_move per sample [m] of a lift with ``controller``: its declared ``lift_speed_m_s``
    over one control period, else the paper's :data:`LIFT_STEP_M`."""
    # Read by name: the controllers import this module's constants.
    speed = getattr(controller, "lift_speed_m_s", None)
    if not isinstance(speed, int | float):
        return LIFT_STEP_M
    return -speed * CONTROL_PERIOD_NS * 1e-9


def lift_moves(rung_spacing_m: float, step_m: float) -> tuple[float, ...]:
    """The moving samples of a lift of one spacing: ``step_m`` each, then the remainder."""
    full = int(rung_spacing_m // -step_m)
    rest = rung_spacing_m - full * -step_m
    return (step_m,) * full + ((-rest,) if rest > 1e-12 else ())
