"""Phases and per-leg roles of the climbing gait as enums: the codes a log's /controller/state
``phase`` and ``role`` carry, and their names (the gait's ``PHASES`` and ``ROLES``)."""

from __future__ import annotations

from enum import IntEnum

__all__ = ["GaitPhase", "LegRole"]


class GaitPhase(IntEnum):
    """Phases of the climbing gait (paper III-B): hold, the three leg pairs, the lift, done."""

    HOLD = 0
    LEFT = 1
    MID = 2
    RIGHT = 3
    LIFT = 4
    DONE = 5


class LegRole(IntEnum):
    """What a leg does in the climbing gait: it holds its rung, or it is being moved."""

    STANCE = 0
    UNLOAD = 1
    UNHOOK = 2
    SWING = 3
    APPROACH = 4
