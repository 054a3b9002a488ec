"""Holding servos kept short of their stall (docs/gait.md#holding, ``servo_spare``).

A DX-117 gives its stall torque at an error of one compliance slope (32 counts, 9.4 deg, at
the factory setting); farther, its torque stays there and a command farther out moves nothing.
While one leg moves, the weight and the hooks' couple can ask more of a holding leg's J2 or J3
than that: leg 3's J3 at 335-350 mm while leg 0 is off its rung, where only leg 3's supporting
direction points up. Such a servo then sits at stall, and the load it cannot take rests on
the hooks across their U's instead (a lower hook pressed on a plate cannot leave its rung).

:func:`spare_servos` gives way: the command of a holding leg whose J2 or J3 error passes
``servo_spare`` of the stall error moves back towards the measured foot by :data:`SPARE_GAIN`
of the excess per sample. The servo then gives slightly less than its stall torque, and the
other legs' compliance takes the rest.

The stall error is the factory slope's: a robot whose servos are set to another compliance
slope (``[compliance]`` of its configuration) gives way at ``servo_spare`` times 32 / slope
of its own stall error.
"""

from __future__ import annotations

from collections.abc import Sequence

from asterisk_logs.backend import Compliance
from asterisk_logs.dynamixel.table import RAD_PER_COUNT
from asterisk_logs.geometry import N_LEGS
from asterisk_logs.legmath import Flat

__all__ = ["SPARE_GAIN", "STALL_ERROR_RAD", "spare_servos"]

#: The error at which a DX-117 at its factory compliance slope gives its stall torque [rad]:
#: 32 counts of 0.29 deg (e-manual; the margin's 1 count comes on top in the real servo).
STALL_ERROR_RAD = Compliance().slope * RAD_PER_COUNT
#: Per sample, the share of a joint error's excess over the limit that the command gives up.
SPARE_GAIN = 0.2


def spare_servos(
    p_d: Flat, feet: Flat, q: Flat, q_cmd: Flat, holding: Sequence[bool], *, spare: float
) -> list[int]:
    """Move back the commanded foot (x, z in ``p_d``, in place) of each ``holding`` leg whose
    J2 or J3 error, last command ``q_cmd`` minus measured ``q`` [rad], passes ``spare`` times
    :data:`STALL_ERROR_RAD`; the legs moved. The foot error shrinks by the factor that takes
    :data:`SPARE_GAIN` of the excess off (joint and foot errors are nearly proportional at
    these sizes). J1 is left alone: the gait holds it at its command (paper IV-A)."""
    if spare <= 0 or not q_cmd:
        return []
    limit = spare * STALL_ERROR_RAD
    moved = []
    for leg in range(N_LEGS):
        if not holding[leg]:
            continue
        i = 3 * leg
        err = max(abs(q_cmd[i + j] - q[i + j]) for j in (1, 2))
        if err > limit:
            k = 1.0 - SPARE_GAIN * (1.0 - limit / err)
            for j in (i, i + 2):
                p_d[j] = feet[j] + k * (p_d[j] - feet[j])
            moved.append(leg)
    return moved
