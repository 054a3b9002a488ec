"""``resim`` replay: the logged scenario re-run in the simulator with a new controller."""

from __future__ import annotations

import json
from pathlib import Path

from asterisk_logs.controllers.base import Controller
from asterisk_logs.scenarios import Scenario, climb
from recorder.record import RecordResult, record_sim
from replay.replay import ReplayError, ReplayInputs

__all__ = ["resimulate"]


def resimulate(
    inputs: ReplayInputs, controller: Controller, reference: str, out: str | Path
) -> RecordResult:
    """Re-run the log's scenario (its d_move schedule, geometry, servo mode) closed loop."""
    run = inputs.log.metadata.get("run", {})
    if run.get("backend") != "sim" or "d_move_m" not in run:
        raise ReplayError(
            f"{inputs.log.path} was not recorded in simulation (backend {run.get('backend')!r})",
            "use --mode free or forced for hardware logs",
        )
    if run.get("scenario") == "climb":  # the gait around the new controller, climbing again
        gait = getattr(controller, "gait", None)
        rungs = int(gait.rungs) if gait is not None else int(run.get("rungs", "3"))
        realistic = inputs.log.metadata.get("sim", {}).get("servo") == "realistic"
        return record_sim(
            inputs.model, controller, reference, climb(rungs), out, realistic=realistic
        )
    schedule = tuple(float(v) for v in json.loads(run["d_move_m"]))
    scenario = Scenario(
        run.get("scenario", "resim"),
        schedule,
        lift_start=int(run.get("lift_start", len(schedule))),
        lift_end=int(run.get("lift_end", len(schedule))),
    )
    realistic = inputs.log.metadata.get("sim", {}).get("servo") == "realistic"
    return record_sim(inputs.model, controller, reference, scenario, out, realistic=realistic)
