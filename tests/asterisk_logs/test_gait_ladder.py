"""The ladder estimate from the seated hooks (``gait.swing.locate_ladder``, docs/gait.md
"Where the rungs are"): exact hooks, a hook off its rung, one hook, the tilt prior's centre."""

from __future__ import annotations

import math

import pytest

from asterisk_logs.gait.swing import LadderEstimate, locate_ladder

TRUE = LadderEstimate(0.104, 0.04, 0.03, -0.002, -0.02, math.sqrt(1 - 0.03**2), 0.3)


def _entries(ladder: LadderEstimate, play_error: float = 0.0) -> list[tuple[float, ...]]:
    """Hooks on rungs 0 and -1 at y = +-51 mm and 0, pinning x and z of their rung."""
    out = []
    for rung, y in ((0, 0.051), (0, 0.0), (0, -0.051), (-1, 0.051), (-1, 0.0), (-1, -0.051)):
        x, z = ladder.at(rung, y)
        out.append((x, y, z + play_error, rung, 1.0, 0.0, 0.0, 1.0))  # pins x
        out.append((x, y, z, rung, 0.0, 1.0, 0.0, 1.0))  # pins z
    return out


def test_ladder_from_exact_hooks_is_recovered_and_extrapolated() -> None:
    est = locate_ladder(_entries(TRUE), 0.3)
    for rung in (-1, 0, 1, 2):
        for y in (-0.051, 0.0, 0.051):
            # The prior (tilts near 0) costs under 1 mm where twelve entries speak.
            assert est.at(rung, y) == pytest.approx(TRUE.at(rung, y), abs=1e-3)


def test_one_hook_off_its_rung_does_not_move_the_estimate() -> None:
    for k in range(0, 12, 2):  # each x entry in turn 20 mm off (a hook slid in its U)
        entries = _entries(TRUE)
        x, y, z, rung, ux, uz, off, w = entries[k]
        entries[k] = (x + 0.020, y, z, rung, ux, uz, off, w)
        est = locate_ladder(entries, 0.3)
        assert est.at(1, 0.0)[0] == pytest.approx(TRUE.at(1, 0.0)[0], abs=0.0015)


def test_one_hook_gives_a_square_ladder_through_it() -> None:
    est = locate_ladder([(0.1, 0.05, 0.0, 0, 1.0, 0.0, 0.0, 1.0)], 0.3)
    assert est.x_y == pytest.approx(0.0, abs=1e-3) and est.x_k == pytest.approx(0.0, abs=1e-3)
    assert est.at(0, 0.05)[0] == pytest.approx(0.1, abs=1e-4)
    with pytest.raises(ValueError, match="at least one"):
        locate_ladder([], 0.3)


def test_the_roll_prior_is_centred_where_the_caller_puts_it() -> None:
    """With hooks on one side of the body only, the entries fix the roll weakly: the estimate
    takes the roll its prior is centred on (the body's roll when six hooks last held), and the
    rung on the other side comes out where that roll puts it; with the prior at 0 the roll
    comes out about half the body's, and that rung 7-8 mm off."""
    rolled = LadderEstimate(0.104, 0.0, 0.0, 0.0, -0.18, 1.0, 0.3)  # the body rolled 10 deg
    one_side = [row for row in _entries(rolled) if row[1] >= 0.0]
    far = rolled.at(1, -0.06)[1]
    centred = locate_ladder(one_side, 0.3, (0.0, 0.0, -0.18))
    assert centred.z_y == pytest.approx(-0.18, abs=0.01)
    assert centred.at(1, -0.06)[1] == pytest.approx(far, abs=0.001)
    square = locate_ladder(one_side, 0.3)  # the prior at 0: about half the roll
    assert abs(square.at(1, -0.06)[1] - far) > 0.005
