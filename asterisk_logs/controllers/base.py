"""The Controller protocol, its per-tick state record, and parameter handling.

A controller is a plain object: each tick it is given the measured joint angles (rad, shape
(6, 3)) and the body motion demanded by the gait for this sample (d_move, m), and returns the
joint commands. It never reads a clock, a file or a global, so the same object runs live, in
simulation and in replay. What it computed on the tick is exposed as a ControllerState record.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Protocol, Self, runtime_checkable

from asterisk_logs.controllers.state import ControllerState
from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray

__all__ = [
    "Controller",
    "ControllerParams",
    "ControllerState",
    "controller_record",
    "param",
    "parse_overrides",
    "switch",
]


def param(default: float, unit: str, source: str, bounds: tuple[float, float] | None = None) -> Any:
    """A parameter field with its unit and source, for the frozen parameter dataclasses.

    ``bounds``: the documented range (inclusive, in ``unit``); a value outside it is refused.
    """
    metadata: dict[str, Any] = {"unit": unit, "source": source}
    if bounds is not None:
        metadata["range"] = (float(bounds[0]), float(bounds[1]))
    return field(default=default, metadata=metadata)


def switch(default: bool, source: str) -> Any:
    """An on/off parameter: a bool, given as 1/0 or true/false (on the command line, in logs)."""
    metadata: dict[str, Any] = {"unit": "1", "source": source, "range": (0.0, 1.0), "switch": True}
    return field(default=default, metadata=metadata)


_ON = {"1", "1.0", "true", "on", "yes"}
_OFF = {"0", "0.0", "false", "off", "no"}


def _switch_value(name: str, raw: object) -> bool:
    """``raw`` (bool, 1/0, or its text) as the value of the switch ``name``."""
    if isinstance(raw, bool):
        return raw
    if isinstance(raw, int | float) and raw in (0, 1):
        return bool(raw)
    if isinstance(raw, str) and raw.strip().lower() in _ON | _OFF:
        return raw.strip().lower() in _ON
    raise ParameterError(f"parameter {name} = {raw!r}", "give 1 (on) or 0 (off)")


def _unit_text(unit: str) -> str:
    return "" if unit in ("", "1") else f" {unit}"


@dataclass(frozen=True)
class ControllerParams:
    """Base of the per-controller frozen parameter dataclasses (fields made with ``param``).

    ``legacy``: values of parameters added later, as the code behaved before them; replay uses
    them for a log whose metadata lacks the parameter, so an older log replays as recorded.
    """

    legacy: ClassVar[dict[str, float]] = {}

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.metadata.get("switch"):
                object.__setattr__(self, f.name, _switch_value(f.name, value))
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
            ):
                raise ParameterError(f"parameter {f.name} is {value!r}", "give a finite number")
            bounds = f.metadata.get("range")
            if bounds is not None and not bounds[0] <= value <= bounds[1]:
                unit = _unit_text(f.metadata.get("unit", ""))
                raise ParameterError(
                    f"parameter {f.name} = {value:g}{unit} is outside its range "
                    f"{bounds[0]:g}..{bounds[1]:g}{unit}",
                    f"give {f.name} within {bounds[0]:g}..{bounds[1]:g}"
                    f" (default {f.default:g}; asterisk controllers shows each range)",
                )

    def with_overrides(self, overrides: Mapping[str, float | str]) -> Self:
        """Return a copy with parameters changed by name (``{"K1z": 0.2}``), validated."""
        known = {f.name: f for f in fields(self)}
        changes: dict[str, float | bool] = {}
        for name, raw in overrides.items():
            if name not in known:
                raise ParameterError(
                    f"unknown parameter {name!r} for {type(self).__name__}",
                    f"use one of {', '.join(known)}",
                )
            if known[name].metadata.get("switch"):
                changes[name] = _switch_value(name, raw)
                continue
            try:
                changes[name] = float(raw)
            except ValueError as err:
                unit = known[name].metadata.get("unit", "")
                raise ParameterError(
                    f"parameter {name} = {raw!r} is not a number",
                    f"give a number in {unit}" if unit not in ("", "1") else "give a number",
                ) from err
        return dataclasses.replace(self, **changes)

    @classmethod
    def logged_values(
        cls, logged: Mapping[str, float | str], legacy: bool = True
    ) -> dict[str, float | str]:
        """The values of a log's parameters that this class knows, and (``legacy``, when the
        log has parameters at all) the :attr:`legacy` value of each one it lacks."""
        known = {f.name for f in fields(cls)}
        out: dict[str, float | str] = {k: v for k, v in logged.items() if k in known}
        if legacy and logged:
            out.update({k: v for k, v in cls.legacy.items() if k in known and k not in logged})
        return out

    def describe(self) -> list[dict[str, Any]]:
        """Every parameter with its value, unit and source (for logs and ``--help``)."""
        return [
            {
                "name": f.name,
                "value": getattr(self, f.name),
                "unit": f.metadata.get("unit", ""),
                "source": f.metadata.get("source", ""),
                "range": list(f.metadata["range"]) if "range" in f.metadata else None,
            }
            for f in fields(self)
        ]


def controller_record(controller: Controller, reference: str) -> dict[str, str]:
    """The log's ``controller`` metadata record: the reference it was made from, its name and
    class, its parameters (:meth:`ControllerParams.describe`, JSON)."""
    cls = type(controller)
    return {
        "ref": reference,
        "name": controller.name,
        "class": f"{cls.__module__}:{cls.__qualname__}",
        "params": json.dumps(controller.params.describe()),
    }


def parse_overrides(items: list[str]) -> dict[str, str]:
    """Parse ``["K1z=0.2", "r=0.02"]`` into a mapping; raise ParameterError if malformed."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise ParameterError(f"override {item!r} is not NAME=VALUE", "write it like K1z=0.2")
        out[name.strip()] = value.strip()
    return out


@runtime_checkable
class Controller(Protocol):
    """What every controller offers: used unchanged live, in simulation and in replay.

    What some offer besides (``restore`` for forced replay, a gait's own program) is declared
    in :mod:`asterisk_logs.controllers.capabilities`."""

    name: str
    model: RobotModel

    @property
    def params(self) -> ControllerParams:
        """The controller's frozen parameters."""
        ...

    def reset(self, q_measured: FloatArray) -> None:
        """Start from the measured posture: commanded foot positions := measured ones."""
        ...

    def step(self, q_measured: FloatArray, d_move: float) -> FloatArray:
        """One control period: measured angles (6, 3) [rad], body motion [m] -> commands (6, 3)."""
        ...

    @property
    def state(self) -> ControllerState:
        """The record of the last step."""
        ...
