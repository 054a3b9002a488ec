"""The backends a run can be recorded on, looked up by name, and :func:`record`, the one
recording path from a :class:`~asterisk_logs.run.RunSpec` to a log.

A new backend is one entry in :data:`BACKENDS`: a function that opens its
:class:`~recorder.record.BackendRecording` for a spec (and refuses the spec's options it cannot
take before anything moves).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from asterisk_logs.backend import Compliance
from asterisk_logs.errors import ParameterError
from asterisk_logs.log.channels import TickChannel
from asterisk_logs.log.writer import DEFAULT_FLUSH_INTERVAL_S
from asterisk_logs.loop import Observer
from asterisk_logs.run import Experiment, RunSpec
from recorder.record import BackendRecording, RecordResult, record_run

if TYPE_CHECKING:
    from sim.mjcf import HookShape

__all__ = [
    "BACKENDS",
    "BACKEND_OPTIONS",
    "SIM_COMPLIANCE",
    "check_options",
    "record",
    "sim_settings",
]

#: The sim options that set the servos' compliance (``sim.servo``; DX-117 control table 26-29
#: and 48, in counts): option name -> :class:`~asterisk_logs.backend.Compliance` field.
SIM_COMPLIANCE = {
    "compliance_margin": "margin",
    "compliance_slope": "slope",
    "compliance_punch": "punch",
}


def _whole(name: str, text: str) -> int:
    try:
        return int(text)
    except ValueError as err:
        raise ParameterError(f"{name} = {text!r}", f"give {name} whole servo counts") from err


def sim_settings(spec: RunSpec) -> tuple[Compliance | None, HookShape | None]:
    """The servo compliance and the U-hook of a sim spec's options (None: the default), each
    validated by its own class (:class:`Compliance`, :class:`sim.mjcf.HookShape`)."""
    options = dict(spec.backend_options)
    compliance = None
    if any(name in options for name in SIM_COMPLIANCE):
        counts = {f: _whole(n, options[n]) for n, f in SIM_COMPLIANCE.items() if n in options}
        compliance = Compliance(**counts)
    hook = None
    if "hook_gap_m" in options:
        from sim.mjcf import HookShape  # noqa: PLC0415 (MuJoCo only when simulating)

        try:
            gap = float(options["hook_gap_m"])
        except ValueError as err:
            raise ParameterError(f"hook_gap_m = {options['hook_gap_m']!r}", "give metres") from err
        hook = HookShape(gap_m=gap)
    return compliance, hook


def _open_sim(spec: RunSpec, experiment: Experiment) -> BackendRecording:
    """The simulated robot, in the spec's servo model and compliance, (seed) perturbed world
    and U-hook."""
    # MuJoCo only when simulating.
    from recorder.simulated import SimRecording  # noqa: PLC0415
    from sim.mjcf import scene_rungs  # noqa: PLC0415
    from sim.perturb import draw  # noqa: PLC0415

    world = None if spec.seed is None else draw(spec.seed, scene_rungs(experiment.scenario.rungs))
    realistic = spec.servo == "realistic"
    compliance, hook = sim_settings(spec)
    return SimRecording(
        experiment.model, experiment.scenario, realistic, world, compliance=compliance, hook=hook
    )


def _open_dynamixel(spec: RunSpec, experiment: Experiment) -> BackendRecording:
    """The Dynamixel bus of the spec's port or bus config (baud, torque off)."""
    from asterisk_logs.dynamixel.backend import DynamixelConfig, load_config  # noqa: PLC0415
    from recorder.hardware import DynamixelRecording  # noqa: PLC0415

    options = dict(spec.backend_options)
    port = options.get("port")
    if options.get("bus_config"):
        config = load_config(options["bus_config"], port=port)
    elif port:
        config = DynamixelConfig(port)
    else:
        raise ParameterError("--backend dynamixel needs --port", "give the bus's serial port")
    if options.get("baud"):
        config = dataclasses.replace(config, baud=int(options["baud"]))
    if options.get("torque_off") == "true":
        config = dataclasses.replace(config, torque_off=True)
    return DynamixelRecording(config, experiment.model)


#: Backend name -> the function (or class) that opens its recording for a spec.
BACKENDS: dict[str, Callable[[RunSpec, Experiment], BackendRecording]] = {
    "sim": _open_sim,
    "dynamixel": _open_dynamixel,
}
#: Backend name -> the options (``RunSpec.backend_options``) it takes; ``servo`` and ``seed``
#: are the simulation's fields. The sim's options (none: the defaults of docs/simulation.md):
#: the DX-117 compliance margin, slope and punch [counts] (:data:`SIM_COMPLIANCE`; the ideal
#: servo's spring follows the slope, the realistic one all three), and ``hook_gap_m``, the
#: U-hook's play between the rung and each rod [m].
BACKEND_OPTIONS: dict[str, frozenset[str]] = {
    "sim": frozenset({*SIM_COMPLIANCE, "hook_gap_m"}),
    "dynamixel": frozenset({"port", "baud", "bus_config", "torque_off"}),
}


def check_options(spec: RunSpec) -> None:
    """Refuse a backend that is not in the table, and options the spec's backend does not take."""
    if spec.backend not in BACKENDS:
        raise ParameterError(
            f"unknown backend {spec.backend!r}", f"choose one of {', '.join(BACKENDS)}"
        )
    if spec.backend != "sim" and spec.servo != "ideal":
        raise ParameterError(
            f"--{spec.servo} with --backend {spec.backend}",
            f"--{spec.servo} is for --backend sim: drop it, or add --backend sim",
        )
    taken = BACKEND_OPTIONS.get(spec.backend, frozenset())
    for name, _ in spec.backend_options:
        if name not in taken:
            owner = next((b for b, names in BACKEND_OPTIONS.items() if name in names), "?")
            # as given on the command line: the sim's options by --sim, the others by name
            option = f"--sim {name}" if owner == "sim" else "--" + name.replace("_", "-")
            raise ParameterError(
                f"{option} with --backend {spec.backend}",
                f"{option} is for --backend {owner}: drop it, or add --backend {owner}",
            )
    if spec.backend == "sim":
        sim_settings(spec)  # values refused before anything runs


def record(
    spec: RunSpec,
    out: str | Path,
    *,
    experiment: Experiment | None = None,
    flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
    progress: Observer | None = None,
    channels: Sequence[TickChannel] = (),
) -> RecordResult:
    """Run ``spec`` on its backend and write the log to ``out`` (``experiment``: the spec
    already built, or one whose controller replaces the spec's, as resim's; ``channels``:
    channels declared besides the format's own)."""
    check_options(spec)
    experiment = spec.build() if experiment is None else experiment
    recording = BACKENDS[spec.backend](spec, experiment)
    return record_run(
        recording,
        experiment.model,
        experiment.controller,
        spec.controller,
        experiment.scenario,
        out,
        geometry_path=spec.geometry,
        flush_interval_s=flush_interval_s,
        progress=progress,
        spec=spec,
        channels=channels,
    )
