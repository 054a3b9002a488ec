"""Parameters, phases and roles of the climbing gait (:mod:`asterisk_logs.gait.climb`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from asterisk_logs.controllers.base import ControllerParams, param
from asterisk_logs.errors import ParameterError
from asterisk_logs.lift import lift_moves
from asterisk_logs.phases import GaitPhase, LegRole

__all__ = [
    "PAIRS",
    "PHASES",
    "ROLES",
    "GaitParams",
    "lift_schedule",
    "max_tries",
]

#: Phase names (the log's /controller/state ``phase`` indexes them).
PHASES = tuple(p.name.lower() for p in GaitPhase)
#: Per-leg roles (the log's ``role`` codes index them).
ROLES = tuple(r.name.lower() for r in LegRole)
#: The legs of phases 2-4, upper leg first.
PAIRS = ((1, 2), (0, 3), (5, 4))
#: Sources of the gait's own parameters: the docs sections that explain them.
MOVE = "ours, docs/gait.md#moving-a-leg: "
HOLD = "ours, docs/gait.md#holding: "
#: Farthest the rung of a released hook is taken to lie from the hook's centre towards the
#: U's mouth [m] (about half the prongs' length past the rung axis).
CHANNEL_M = 0.008
#: Largest body motion per sample while the lift settles onto the transfer height [m].
TRIM_STEP_M = 0.0005
#: Knee bend [rad] an unhooking leg keeps (or the bend it has, if less): 15 deg.
MIN_BEND_RAD = 0.26
#: Samples over which a released foot rises by ``unload_rise``.
RISE_TICKS = 20
#: Tries to unhook a leg: the U's exit shifted across by these multiples of ``hook_play``,
#: towards the side the first catch showed the rung on (in line, 1, 2, then the other side).
UNHOOK_SHIFTS = (0.0, 1.0, 2.0, -1.0, -2.0)
#: Fresh swing plans after a swinging hook struck something, before the gait stops.
SWING_REPLANS = 2
#: Samples between two looks at a swinging leg's rung (``swing_track``).
TRACK_TICKS = 10
#: Per sample, the share of its error a squeezing leg lets go (squeeze_error).
RELIEF_GAIN = 0.05
#: Samples a hook presses on after first contact, to prove it is the U's base (~3 mm).
PRESS_TICKS = 5
#: Largest turn of a moving leg's J1 towards its rung's roll [rad] (15 deg), and per sample
#: (0.5 deg: 15 deg in 30 samples, within an unload's 40).
ALIGN_MAX_RAD = 0.26
ALIGN_STEP_RAD = 0.0087
#: Samples a leg waits, released or at its approach point, before its hook moves near a rung.
SETTLE_TICKS = 10


@dataclass(frozen=True)
class GaitParams(ControllerParams):
    """Parameters of the climbing gait (units and sources with each)."""

    rungs: float = param(3, "1", "the user: body lifts (rungs climbed) before the gait ends")
    swing_speed: float = param(0.15, "m/s", MOVE + "foot speed while swinging")
    approach_speed: float = param(0.04, "m/s", MOVE + "out of and onto the rung")
    clearance: float = param(0.030, "m", MOVE + "exit and approach distance along s_d")
    min_clearance: float = param(0.021, "m", MOVE + "the rung clears the prong tips")
    side_clearance: float = param(0.036, "m", MOVE + "hook centre to a rung it passes")
    hook_play: float = param(0.0025, "m", "estimate (docs/gait.md#the-simulated-hook): U's play")
    release_error: float = param(0.002, "m", MOVE + "E below this: the leg carries no load")
    seat_error: float = param(0.003, "m", MOVE + "error rise that means the U met its rung")
    caught_error: float = param(0.008, "m", MOVE + "error that means a hook is caught or struck")
    overshoot: float = param(0.015, "m", MOVE + "approach this far past the rung estimate")
    seat_depth: float = param(0.007, "m", MOVE + "contact farther out is a prong's tip")
    seat_wiggle: float = param(0.0055, "m", MOVE + "proof of a seat: travel across the U; 0: off")
    seat_hold: float = param(0.001, "m", MOVE + "the press a proven seat keeps on both sides")
    press_ladder: float = param(1, "1", MOVE + "1: a press read against the holding hooks")
    align_roll: float = param(1, "1", MOVE + "1: a moving leg turns J1 to the rung's roll")
    path_search: float = param(1, "1", MOVE + "1: a swing searched where no corner path is")
    swing_track: float = param(0.009, "m", MOVE + "the rung moved this far: swing planned again")
    search_step: float = param(0.002, "m", MOVE + "lateral step between approach tries")
    tries: float = param(25, "1", MOVE + "approach tries before the gait stops")
    unload_gain: float = param(0.2, "1", MOVE + "per sample, command -> measured foot")
    unload_rise: float = param(0.003, "m", MOVE + "the released foot rises this much")
    unload_ticks: float = param(40, "samples", MOVE + "shortest unload")
    hold_gain_x: float = param(0.1, "1", "paper eq. (8) gain K1x (IV-D), holding legs")
    hold_gain_z: float = param(0.05, "1", HOLD + "per sample, body height to its target")
    pose_yaw: float = param(0.05, "1", HOLD + "per sample, share of the body's yaw turned back")
    hold_error_limit: float = param(0.020, "m", "paper r (IV-D): stop pushing at this error")
    reach_press: float = param(1, "1", HOLD + "1: height presses pass r while a swing waits")
    hold_ticks: float = param(30, "samples", HOLD + "shortest phase 1")
    still_ticks: float = param(200, "samples", "paper IV-D: d_move = 0 for 200 samples first")
    settle_ticks: float = param(60, "samples", HOLD + "after the lift, onto the transfer height")
    timeout_ticks: float = param(400, "samples", MOVE + "longest unload or approach")
    free_travel: float = param(0.005, "m", HOLD + "most an unloaded foot moves; 0: no limit")
    seat_travel: float = param(0.012, "m", HOLD + "phase 1: farthest press; 0: no presses")
    squeeze_error: float = param(0.003, "m", HOLD + "phase 1: a squeeze to let go; 0: never")
    press_still: float = param(5, "samples", HOLD + "phase 1: a press stands, proving it; 0: no")
    servo_spare: float = param(
        0.85, "1", HOLD + "share of the stall error a holding J2/J3 keeps under"
    )

    #: Logs recorded before these parameters existed ran without them.
    legacy: ClassVar[dict[str, float]] = {
        "free_travel": 0.0,
        "seat_travel": 0.0,
        "squeeze_error": 0.0,
        "seat_wiggle": 0.0,
        "press_still": 0.0,
        "press_ladder": 0.0,
        "align_roll": 0.0,
        "path_search": 0.0,
        "swing_track": 0.0,
        "servo_spare": 0.0,
        "pose_yaw": 0.0,
        "reach_press": 0.0,
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.rungs < 1 or self.rungs != int(self.rungs):
            raise ParameterError(f"rungs = {self.rungs}", "give a whole number of rungs >= 1")
        if not 0 < self.min_clearance <= self.clearance:
            raise ParameterError(
                f"min_clearance {self.min_clearance} m, clearance {self.clearance} m",
                "give 0 < min_clearance <= clearance",
            )
        if 0 < self.squeeze_error < self.release_error:
            raise ParameterError(
                f"squeeze_error {self.squeeze_error} m below release_error {self.release_error} m",
                "give squeeze_error 0 (off) or at least release_error (a relieved leg lets its "
                "load go down to release_error)",
            )
        if not 0 <= self.pose_yaw <= 1:
            raise ParameterError(
                f"pose_yaw = {self.pose_yaw}", "give a share per sample in [0, 1] (0: off)"
            )
        if not 0 <= self.servo_spare <= 1:
            raise ParameterError(
                f"servo_spare = {self.servo_spare}",
                "give a share of the stall error in [0, 1] (0: off)",
            )
        if self.seat_wiggle < 0:
            raise ParameterError(f"seat_wiggle = {self.seat_wiggle}", "give >= 0 (0: off)")
        if self.press_still < 0 or self.press_still != int(self.press_still):
            raise ParameterError(
                f"press_still = {self.press_still}", "give a whole number of samples >= 0 (0: off)"
            )
        if self.seat_travel < 0 or self.free_travel < 0 or self.squeeze_error < 0:
            raise ParameterError(
                f"seat_travel {self.seat_travel} m, free_travel {self.free_travel} m, "
                f"squeeze_error {self.squeeze_error} m",
                "give seat_travel, free_travel and squeeze_error >= 0 (0: off)",
            )
        for name in ("swing_speed", "approach_speed", "side_clearance", "seat_error"):
            if getattr(self, name) <= 0:
                raise ParameterError(f"{name} = {getattr(self, name)}", "give a positive value")


def max_tries(g: GaitParams) -> int:
    """Approach tries per leg."""
    return max(1, int(g.tries))


def lift_schedule(spacing_m: float, step_m: float, g: GaitParams) -> tuple[float, ...]:
    """d_move of phase 5: still samples, the lift of one spacing at ``step_m``, settling."""
    moves = lift_moves(spacing_m, step_m)
    return (0.0,) * int(g.still_ticks) + moves + (0.0,) * int(g.settle_ticks)
