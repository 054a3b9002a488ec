"""The declared controller capabilities: every built-in controller and the gait around each one
is what it declares, and nothing else."""

from __future__ import annotations

import pytest

from asterisk_logs.controllers import REGISTRY, make_controller
from asterisk_logs.controllers.capabilities import (
    GaitController,
    Restorable,
    gait_of,
    restorable,
)
from asterisk_logs.controllers.footspace import FootSpaceController
from asterisk_logs.gait.climb import ClimbGait
from asterisk_logs.geometry import RobotModel


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_a_plain_controller_is_restorable_and_no_gait(name: str, model: RobotModel) -> None:
    ctl = make_controller(name, model)
    assert isinstance(ctl, Restorable)
    assert restorable(ctl) is ctl
    assert gait_of(ctl) is None


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_the_gait_around_each_controller_is_a_gait_and_not_restored(
    name: str, model: RobotModel
) -> None:
    inner = make_controller(name, model)
    assert isinstance(inner, FootSpaceController)
    gait = ClimbGait(inner)
    assert isinstance(gait, GaitController)
    assert gait_of(gait) is gait
    assert gait.stop_reason is None and gait.rungs_climbed == 0
    assert restorable(gait) is None  # its memory is more than one logged record


def test_the_phase_and_role_enums_name_the_gaits_codes() -> None:
    from asterisk_logs.gait.params import PHASES, ROLES  # noqa: PLC0415
    from asterisk_logs.phases import GaitPhase, LegRole  # noqa: PLC0415

    assert tuple(p.name.lower() for p in GaitPhase) == PHASES
    assert tuple(r.name.lower() for r in LegRole) == ROLES


def test_the_lift_is_defined_once(model: RobotModel) -> None:
    from asterisk_logs import lift  # noqa: PLC0415
    from asterisk_logs.gait import params  # noqa: PLC0415
    from asterisk_logs.gait.climb import ClimbGait  # noqa: PLC0415

    assert not hasattr(params, "LIFT_STEP_M") and not hasattr(params, "PREVIOUS_SPEED_M_S")
    step = lift.lift_step_m(make_controller("previous", model))
    assert step == -lift.PREVIOUS_SPEED_M_S * (17_600_000 * 1e-9)
    assert lift.lift_step_m(make_controller("proposed", model)) == lift.LIFT_STEP_M
    # The gait's phase 5 is the scenario's lift between its own still and settling samples.
    gait = ClimbGait(make_controller("previous", model))
    g = gait.gait
    moves = gait.lift_schedule[int(g.still_ticks) : len(gait.lift_schedule) - int(g.settle_ticks)]
    assert moves == lift.lift_moves(model.ladder.rung_spacing_m, step)


def test_the_state_builders_follow_the_layout() -> None:
    import inspect  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    from asterisk_logs.controllers.state import (  # noqa: PLC0415
        STATE_LAYOUT,
        STATE_SIZE,
        fill_states,
        state_values,
    )

    names = [name for name, _ in STATE_LAYOUT]
    assert list(inspect.signature(state_values).parameters) == names
    sizes = {name: int(np.prod(shape)) for name, shape in STATE_LAYOUT}
    fields = {name: [float(i)] * sizes[name] for i, name in enumerate(names)}
    flat = state_values(**fields)
    block = fill_states(np.empty((1, STATE_SIZE)), **{k: [v] for k, v in fields.items()})
    assert block[0].tolist() == flat == [v for name in names for v in fields[name]]
