"""``resim`` replay: the logged scenario re-run in the simulator with a new controller."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.capabilities import gait_of
from asterisk_logs.loop import Observer
from asterisk_logs.run import RunSpec, split_overrides
from asterisk_logs.scenarios import Scenario, climb
from recorder.record import RecordResult
from recorder.simulated import record_sim
from replay.replay import DEFAULT_TOLERANCE, ReplayError, ReplayInputs, compare, sha256

__all__ = ["compare_resim", "resim_spec", "resimulate"]


def compare_resim(
    original: ReplayInputs, new: ReplayInputs, tolerance: float = DEFAULT_TOLERANCE
) -> dict[str, Any]:
    """The report of a resimulated log against the original, over the ticks both have.

    The same signals, first divergence and per-leg figures as free and forced replay; a run
    that stopped at another tick is compared up to the shorter one (``ticks`` of each).
    """
    common, at_old, at_new = np.intersect1d(original.tick, new.tick, return_indices=True)

    def take(inputs: ReplayInputs, at: np.ndarray) -> ReplayInputs:
        req = inputs.q_requested
        return dataclasses.replace(
            inputs,
            q=inputs.q[at],
            values=inputs.values[at],
            e_zsum=inputs.e_zsum[at],
            z_ref=inputs.z_ref[at],
            d_move=inputs.d_move[at],
            tick=inputs.tick[at],
            log_time_ns=inputs.log_time_ns[at],
            q_requested=None if req is None else req[at],
        )

    old, cut = take(original, at_old), take(new, at_new)
    report = compare(old, cut.values, cut.e_zsum, cut.z_ref, tolerance, commands=cut.q_requested)
    report["identical"] = bool(
        report["identical"] and len(common) == len(original.tick) == len(new.tick)
    )
    report |= {
        "mode": "resim",
        "source": str(original.log.path),
        "source_sha256": sha256(original.log.path),
        "resim": str(new.log.path),
        "ticks_source": len(original.tick),
        "ticks_resim": len(new.tick),
    }
    return report


def resim_spec(inputs: ReplayInputs, reference: str, overrides: Mapping[str, str]) -> RunSpec:
    """The description of a resimulation: the log's run with the controller ``reference`` and
    the user's ``overrides`` on top of the log's own."""
    logged = RunSpec.from_log(inputs.log.metadata)
    controller, gait = split_overrides(overrides, climb=logged.scenario == "climb")
    return logged.replace(
        controller=reference,
        overrides=dict(logged.overrides) | controller,
        gait_overrides=dict(logged.gait_overrides) | gait,
    )


def resimulate(  # noqa: PLR0917 (what a resimulation is made of)
    inputs: ReplayInputs,
    controller: Controller,
    reference: str,
    out: str | Path,
    progress: Callable[[Scenario], Observer | None] | None = None,
    spec: RunSpec | None = None,
) -> RecordResult:
    """Re-run the log's scenario (its d_move schedule, geometry, servo mode and, for a seeded
    run, its drawn world) closed loop; ``progress(scenario)`` may give a tick observer;
    ``spec``: the run's description for the new log (default :func:`resim_spec` without
    overrides)."""
    run = inputs.log.metadata.get("run", {})
    sim = inputs.log.metadata.get("sim", {})
    world = None
    if "perturbation" in sim:  # the drawn values, not the seed (sim.perturb)
        from sim.perturb import Perturbation  # noqa: PLC0415

        try:
            world = Perturbation.from_dict(json.loads(sim["perturbation"]))
        except ValueError as err:
            raise ReplayError(
                f"{inputs.log.path}: its sim.perturbation record is not JSON ({err})",
                "resimulate a log whose metadata is intact (asterisk info checks it)",
            ) from err
    if run.get("backend") != "sim" or "d_move_m" not in run:
        raise ReplayError(
            f"{inputs.log.path} was not recorded in simulation (backend {run.get('backend')!r})",
            "use --mode free or forced for hardware logs",
        )
    if run.get("scenario") == "climb":  # the gait around the new controller, climbing again
        gait = gait_of(controller)
        rungs = int(gait.gait.rungs) if gait is not None else int(run.get("rungs", "3"))
        scenario = climb(rungs)
    else:
        schedule = tuple(float(v) for v in json.loads(run["d_move_m"]))
        scenario = Scenario(
            run.get("scenario", "resim"),
            schedule,
            lift_start=int(run.get("lift_start", len(schedule))),
            lift_end=int(run.get("lift_end", len(schedule))),
        )
    realistic = sim.get("servo") == "realistic"
    return record_sim(
        inputs.model,
        controller,
        reference,
        scenario,
        out,
        realistic=realistic,
        perturbation=world,
        progress=None if progress is None else progress(scenario),
        spec=resim_spec(inputs, reference, {}) if spec is None else spec,
    )
