"""A swing searched through the leg's reach where the corner paths leave it
(asterisk_logs.gait.pathsearch): around the rungs, inside the reach, none where there is none."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.gait.pathsearch import search_path
from asterisk_logs.gait.swing import sample_path, swing_waypoints
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import Kinematics

Point = tuple[float, float]

#: Leg 0 at l = 300 mm with the body pitched towards the ladder (simulator, previous-text,
#: ideal servos): the hook has left its rung in front, the next rung is 7 mm nearer the body.
OLD, NEW = (0.0962, -0.0020), (0.0891, 0.2976)
START, GOAL = (0.0663, -0.0001), (0.0650, 0.2561)
CLEAR = 0.8 * 0.036


def _reach_with_a_hole(p: Point) -> bool:
    """Near its J1 the leg cannot fold: no x below 64 mm between 160 and 265 mm of height."""
    return 0.0 <= p[0] <= 0.2 and not (p[0] < 0.064 and 0.160 < p[1] < 0.265)


def _clear_of(path: list[Point], rung: Point, end: Point) -> bool:
    """Every point ``CLEAR`` from the rung, or no nearer than the path's end by it (to 0.1 mm:
    the search checks its grid steps at their ends and midpoints)."""
    floor = min(CLEAR, math.dist(end, rung)) - 1e-4
    return all(
        math.dist(p, rung) >= CLEAR - 1e-4
        or (math.dist(p, end) <= CLEAR and math.dist(p, rung) >= floor)
        for p in path
    )


def test_the_corner_path_in_front_leaves_a_reach_with_a_hole() -> None:
    """The case the search is for: the vertical pass in front of the rungs at every clearance
    the planner tries (0.8-1.25 side_clearance) runs through the hole."""
    for clear in (1.25, 1.0, 0.8):
        pts = swing_waypoints(START, GOAL, (OLD, NEW), 0.15, clear * 0.036)
        assert not all(_reach_with_a_hole(p) for p in sample_path(pts, 0.01))


def test_a_searched_path_stays_in_reach_and_clear_of_the_rungs() -> None:
    pts = search_path(START, GOAL, _reach_with_a_hole, [OLD, NEW], CLEAR)
    assert pts is not None
    assert pts[0] == START and pts[-1] == GOAL
    path = sample_path(pts, 0.001)
    assert all(_reach_with_a_hole(p) for p in path)
    assert _clear_of(path, OLD, START) and _clear_of(path, NEW, GOAL)
    assert len(pts) <= 4  # shortened to a few straight segments


def test_a_searched_path_goes_around_a_rung_in_its_way() -> None:
    """From below a rung to above it: the straight line runs through the rung, the path
    passes it at the clearance."""
    rung = (0.1, 0.15)
    start, goal = (0.1, 0.05), (0.1, 0.25)
    pts = search_path(start, goal, lambda p: True, [rung], CLEAR)
    assert pts is not None and len(pts) > 2
    path = sample_path(pts, 0.001)
    assert min(math.dist(p, rung) for p in path) >= CLEAR - 1e-9
    # Not a detour: within 30 % of the shortest way around the disc.
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(pts))
    assert length < 1.3 * (0.2 - 2 * CLEAR + math.pi * CLEAR)


def test_no_path_where_the_reach_is_cut() -> None:
    def cut(p: Point) -> bool:
        return not 0.10 < p[1] < 0.12

    assert search_path(START, GOAL, cut, [OLD, NEW], CLEAR) is None


def test_an_end_nearer_a_rung_than_the_clearance_may_leave_it() -> None:
    """A hook leaves its rung 21 mm out (the smallest clearance), nearer than the pass."""
    start = (OLD[0] - 0.021, OLD[1])
    pts = search_path(start, GOAL, _reach_with_a_hole, [OLD, NEW], CLEAR)
    assert pts is not None
    assert _clear_of(sample_path(pts, 0.001), OLD, start)


@pytest.mark.parametrize("leg", range(6))
def test_the_search_finds_the_nominal_swings_too(
    model: RobotModel, kin: Kinematics, leg: int
) -> None:
    """From the end of a lift to the start of the next at the nominal posture, through the
    leg's real reach (the others at their feet)."""
    post = lift_postures(model, 2)
    end, start = kin.forward(post.q[1]), kin.forward(post.q[0])
    s_end, s_start = kin.supporting_direction(post.q[1]), kin.supporting_direction(post.q[0])
    old, new = (end[leg, 0], end[leg, 2]), (start[leg, 0], start[leg, 2])
    c = 0.021
    ex = (old[0] + c * s_end[leg, 0], old[1] + c * s_end[leg, 1])
    ap = (new[0] + c * s_start[leg, 0], new[1] + c * s_start[leg, 1])

    def reach(p: Point) -> bool:
        t = end.copy()
        t[leg, 0], t[leg, 2] = p
        return bool(kin.inverse(t[None]).reachable[0, leg])

    pts = search_path(ex, ap, reach, [old, new], CLEAR)
    assert pts is not None
    path = sample_path(pts, 0.002)
    assert all(reach(p) for p in path)
    assert _clear_of(path, old, ex) and _clear_of(path, new, ap)
    assert np.isfinite(np.array(pts)).all()
