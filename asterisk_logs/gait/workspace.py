"""Where the legs' workspaces cross (paper III-C, Fig. 3): the body height of the transfers.

In phases 2-4 the upper legs leave the rung at the body centre and the lower legs hook onto the
same rung, so that rung must lie where both can work: an upper leg at the end of a lift must
reach the rung and a point ``clearance`` out of its hook along its supporting direction, and a
lower leg at the start of the next lift must reach it and its approach point. With the packaged
geometry that window is about 10 mm high at the ladder distance d (and closes 10 mm further
out): the gait holds the rung in it.
"""

from __future__ import annotations

import functools

import numpy as np

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import LOWER_LEGS, UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import FloatArray, kinematics

__all__ = ["crossover_window"]

#: Heights scanned [m] around the body centre, 0.5 mm apart.
_SCAN = np.arange(-0.040, 0.0401, 0.0005)


def _works(model: RobotModel, q: FloatArray, legs: tuple[int, ...], z: float, c: float) -> bool:
    """The legs of posture ``q`` reach (d, z) and the point ``c`` out along s_d there."""
    k = kinematics(model)
    p = k.forward(q)
    for leg in legs:
        p[leg, 0] = model.ladder.body_distance_m
        p[leg, 2] = z
    sol = k.inverse(p)
    if not sol.reachable[list(legs)].all():
        return False
    s_d = k.supporting_direction(sol.q)
    out = p.copy()
    out[:, 0] += c * s_d[:, 0]
    out[:, 2] += c * s_d[:, 1]
    return bool(k.inverse(out).reachable[list(legs)].all())


@functools.cache
def crossover_window(model: RobotModel, clearance_m: float) -> tuple[float, float]:
    """Lowest and highest height [m] of the centre rung that both leg groups can work at.

    Raises ParameterError if there is none (a ladder this geometry cannot climb).
    """
    ends = lift_postures(model, 2).q
    ok = [
        z
        for z in _SCAN
        if _works(model, ends[1], UPPER_LEGS, float(z), clearance_m)
        and _works(model, ends[0], LOWER_LEGS, float(z), clearance_m)
    ]
    if not ok:
        raise ParameterError(
            f"the upper and lower legs cannot both work at the centre rung for rung spacing "
            f"{model.ladder.rung_spacing_m * 1e3:.0f} mm and body distance "
            f"{model.ladder.body_distance_m * 1e3:.0f} mm",
            "climb a ladder the geometry reaches (asterisk sim climb reports the window)",
        )
    return float(min(ok)), float(max(ok))
