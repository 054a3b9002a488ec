"""The description of a run: one frozen, validated, serialisable record of what a run is.

A :class:`RunSpec` names everything that decides a run: the backend and its options, the
scenario and its length, the ladder, the controller and its parameter overrides, the gait's
overrides, the servo model, the geometry file and the seed of a perturbed world. ``asterisk
record``, ``sim``, ``replay --mode resim`` and ``demo`` build one and run it; the recorder
writes it into the log's metadata (record ``run_spec``), from which :meth:`RunSpec.from_log`
reads it back. :meth:`RunSpec.content_hash` is stable: the same run, the same hash, on any
machine.

:meth:`RunSpec.build` makes the :class:`Experiment` of a spec: the robot model, the scenario
and the controller that runs it (the climbing gait around the controller for ``climb``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from asterisk_logs.controllers.base import Controller, parse_overrides
from asterisk_logs.controllers.registry import REGISTRY
from asterisk_logs.errors import ParameterError
from asterisk_logs.gait.params import GaitParams
from asterisk_logs.geometry import RobotModel, default_model, load_model
from asterisk_logs.scenarios import SCENARIOS, Scenario, prepare

__all__ = [
    "RUN_SPEC_RECORD",
    "SERVOS",
    "Experiment",
    "RunSpec",
    "gait_parameter_names",
    "split_overrides",
]

#: Servo models of the simulation (docs/simulation.md).
SERVOS = ("ideal", "realistic")
#: The metadata record a log keeps its run description in.
RUN_SPEC_RECORD = "run_spec"
#: Version of the serialised form (a field added keeps old specs readable with its default).
SPEC_VERSION = 1
#: Default rungs of a climb.
DEFAULT_RUNGS = 3
#: Rung spacings a run may have [m] (the CLI's --l 100..600 mm).
SPACING_RANGE_M = (0.1, 0.6)

Pairs = tuple[tuple[str, str], ...]


def gait_parameter_names() -> frozenset[str]:
    """The names of the climbing gait's parameters (an override by one goes to the gait)."""
    return frozenset(str(d["name"]) for d in GaitParams().describe())


def split_overrides(
    overrides: Mapping[str, str], climb: bool
) -> tuple[dict[str, str], dict[str, str]]:
    """(controller overrides, gait overrides): in a climb, a gait parameter's name goes to the
    gait; every other name (and every name outside a climb) to the controller."""
    names = gait_parameter_names() if climb else frozenset()
    gait = {k: v for k, v in overrides.items() if k in names}
    return {k: v for k, v in overrides.items() if k not in gait}, gait


def _pairs(value: Mapping[str, Any] | Sequence[Sequence[Any]] | None) -> Pairs:
    """Overrides as sorted (name, text) pairs: one order, whatever order they were given in."""
    if value is None:
        return ()
    items = value.items() if isinstance(value, Mapping) else value
    out: dict[str, str] = {}
    for name, text in items:
        out[str(name)] = str(text)
    return tuple(sorted(out.items()))


@dataclass(frozen=True)
class RunSpec:
    """What a run is (module docstring). Units: SI; ``None`` means the default of the field."""

    scenario: str = "paper-lift"
    #: A registry name or a ``module:Class`` / ``file.py:Class`` reference.
    controller: str = "proposed"
    #: Controller parameters changed by name, as given (validated by the controller).
    overrides: Pairs = ()
    #: Gait parameters changed by name (climb only).
    gait_overrides: Pairs = ()
    backend: str = "sim"
    #: Options of the backend (dynamixel: port, baud, bus_config, torque_off).
    backend_options: Pairs = ()
    #: Rungs a climb climbs (None: 3).
    rungs: int | None = None
    #: Rung spacing of the ladder [m] (None: the geometry file's).
    rung_spacing_m: float | None = None
    #: Length of the run [s] (None: the scenario's).
    duration_s: float | None = None
    #: Servo model of the simulation: ideal or realistic.
    servo: str = "ideal"
    #: The geometry TOML (None: the packaged, calibrated one).
    geometry: str | None = None
    #: Seed >= 1 of a perturbed simulated world (None: the nominal world).
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("overrides", "gait_overrides", "backend_options"):
            object.__setattr__(self, name, _pairs(getattr(self, name)))
        # One form per value, so that equal runs hash equal (5 and 5.0 s, "3" and 3 rungs).
        for name, kind in (("duration_s", float), ("rung_spacing_m", float)):
            object.__setattr__(self, name, _number(name, getattr(self, name), kind))
        for name in ("rungs", "seed"):
            value = _number(name, getattr(self, name), int)
            if value is not None and value < 1:
                raise ParameterError(f"{name} = {value}", f"give a whole {name} >= 1")
            object.__setattr__(self, name, value)
        if self.scenario not in SCENARIOS:
            raise ParameterError(
                f"unknown scenario {self.scenario!r}", f"choose one of {', '.join(SCENARIOS)}"
            )
        if self.servo not in SERVOS:
            raise ParameterError(f"servo model {self.servo!r}", f"choose {' or '.join(SERVOS)}")
        if self.rung_spacing_m is not None:
            lo, hi = SPACING_RANGE_M
            if not (math.isfinite(self.rung_spacing_m) and lo <= self.rung_spacing_m <= hi):
                raise ParameterError(
                    f"--l {self.rung_spacing_m * 1e3:g} mm",
                    f"give a rung spacing of {lo * 1e3:g}..{hi * 1e3:g} mm",
                )
        if self.duration_s is not None and not (
            math.isfinite(self.duration_s) and self.duration_s > 0
        ):
            raise ParameterError(
                f"--duration {self.duration_s}", "give a positive number of seconds"
            )
        if self.rungs is not None and self.scenario != "climb":
            raise ParameterError(
                f"--rungs {self.rungs} with --scenario {self.scenario}",
                "--rungs is the length of a climb: add --scenario climb, or drop --rungs",
            )
        if self.gait_overrides and self.scenario != "climb":
            names = ", ".join(k for k, _ in self.gait_overrides)
            raise ParameterError(
                f"gait parameters ({names}) in a {self.scenario} run",
                "they apply to --scenario climb only",
            )
        if self.backend != "sim" and self.seed is not None:
            raise ParameterError(
                f"--seed {self.seed} with --backend {self.backend}",
                "a seed perturbs the simulated world: drop --seed on the robot",
            )

    # ----------------------------------------------------------- building
    @classmethod
    def from_settings(cls, set_items: Sequence[str] = (), **fields: Any) -> RunSpec:
        """A spec from the CLI's ``--set NAME=VALUE`` items (split between the controller and,
        in a climb, the gait) and the other fields by name."""
        climb = fields.get("scenario", cls.scenario) == "climb"
        controller, gait = split_overrides(parse_overrides(list(set_items)), climb)
        return cls(overrides=_pairs(controller), gait_overrides=_pairs(gait), **fields)

    def replace(self, **changes: Any) -> RunSpec:
        """A copy with fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def model(self) -> RobotModel:
        """The robot model: the geometry file's, with the spec's rung spacing."""
        model = load_model(self.geometry) if self.geometry else default_model()
        if self.rung_spacing_m is not None:
            model = model.with_ladder(rung_spacing_m=self.rung_spacing_m)
        return model

    def build(self, model: RobotModel | None = None) -> Experiment:
        """The model, scenario and controller of the run (``model``: one already built from
        this spec, or the recorded one of a log)."""
        from asterisk_logs.controllers import make_controller  # noqa: PLC0415

        model = self.model() if model is None else model
        controller = make_controller(self.controller, model, dict(self.overrides))
        scenario, runner = prepare(
            self.scenario,
            controller,
            model.ladder.rung_spacing_m,
            duration_s=self.duration_s,
            rungs=DEFAULT_RUNGS if self.rungs is None else self.rungs,
            gait_overrides=dict(self.gait_overrides),
        )
        return Experiment(self, model, scenario, runner)

    # ------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """The spec as plain JSON values (overrides as name -> text objects)."""
        out: dict[str, Any] = {"version": SPEC_VERSION}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = dict(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        """The spec of :meth:`to_dict` (unknown keys refused, missing ones default)."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known - {"version"}
        if unknown:
            raise ParameterError(
                f"run description with unknown fields {sorted(unknown)}",
                "write it with this asterisk-logs version (RunSpec.to_dict)",
            )
        return cls(**{k: v for k, v in data.items() if k in known})

    def to_json(self) -> str:
        """Canonical JSON: sorted keys, no spaces; the text :meth:`content_hash` hashes."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str) -> RunSpec:
        """The spec of :meth:`to_json`."""
        try:
            data = json.loads(text)
        except ValueError as err:
            raise ParameterError(f"run description is not JSON ({err})", "") from err
        if not isinstance(data, dict):
            raise ParameterError("run description is not a JSON object", "")
        return cls.from_dict(data)

    def content_hash(self) -> str:
        """Hex SHA-256 of :meth:`to_json`: equal for equal runs."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    def metadata(self) -> dict[str, str]:
        """The log's :data:`RUN_SPEC_RECORD` metadata record."""
        return {"json": self.to_json(), "sha256": self.content_hash()}

    @classmethod
    def from_log(cls, metadata: Mapping[str, Mapping[str, str]]) -> RunSpec:
        """The spec a log was recorded from: its ``run_spec`` record, or for a log written
        before that record existed, what its run, controller, gait and sim records say."""
        record = metadata.get(RUN_SPEC_RECORD)
        if record is not None and "json" in record:
            return cls.from_json(record["json"])
        run = metadata.get("run", {})
        sim = metadata.get("sim", {})
        seed = sim.get("seed")
        scenario = run.get("scenario", "paper-lift")
        rungs = run.get("rungs") if scenario == "climb" else None
        spacing = metadata.get("robot_geometry", {}).get("ladder.rung_spacing_m")
        controller = metadata.get("controller", {})
        return cls(
            scenario=scenario,
            controller=controller.get("ref", "proposed"),
            overrides=_changed_parameters(controller),
            backend=run.get("backend", "sim"),
            rungs=None if rungs is None else int(rungs),
            rung_spacing_m=None if spacing is None else float(spacing),
            servo=sim.get("servo", "ideal"),
            seed=None if seed is None else int(seed),
        )


@dataclass(frozen=True)
class Experiment:
    """A spec made runnable: the model, the scenario, and the controller that runs it."""

    spec: RunSpec
    model: RobotModel
    scenario: Scenario
    controller: Controller


def _number(name: str, value: Any, kind: type[float] | type[int]) -> Any:
    """``value`` as ``kind`` (None stays None); a ParameterError naming ``name`` otherwise."""
    if value is None:
        return None
    try:
        out = kind(value)
    except (TypeError, ValueError) as err:
        raise ParameterError(f"{name} = {value!r}", f"give a number for {name}") from err
    if kind is int and out != float(value):
        raise ParameterError(f"{name} = {value!r}", f"give a whole number for {name}")
    return out


def _changed_parameters(record: Mapping[str, str]) -> tuple[tuple[str, str], ...]:
    """The parameters a log's ``controller`` record gives other values than a built-in
    controller's defaults (an older log's overrides); none for a controller not built in,
    which is never imported for this."""
    cls = REGISTRY.get(record.get("ref", ""))
    if cls is None or "params" not in record:
        return ()
    try:
        logged = {p["name"]: p["value"] for p in json.loads(record["params"])}
    except (ValueError, TypeError, KeyError):
        return ()
    defaults = {p["name"]: p["value"] for p in cls.params_type().describe()}
    return tuple(
        (k, json.dumps(v) if isinstance(v, bool) else str(v))
        for k, v in sorted(logged.items())
        if k in defaults and v != defaults[k]
    )
