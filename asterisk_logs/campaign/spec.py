"""A campaign spec: a grid and/or a list over the run description, or logs × controller variants.

The TOML form (``asterisk sweep SPEC.toml``; docs/campaigns.md)::

    mode = "run"                 # or "replay"
    [base]                       # settings every run has (any axis name)
    scenario = "paper-lift"
    duration = 0.5
    [grid]                       # one axis per name: every combination, in this order
                                 # ([[grid]] sections instead: several grids, one after another)
    controller = ["proposed", "previous"]
    K1z = [0.05, 0.1]
    [[runs]]                     # single runs added after the grid (base settings apply)
    controller = "previous"
    seed = 3
    [replay]                     # mode = "replay" only
    logs = ["refs/"]             # .mcap files or folders of them (relative to the spec file)
    mode = "free"                # free or forced
    tolerance = 1e-9

A parameter that only some of the campaign's controllers have (``K1z``: the proposed
method's, not the previous one's) varies the runs of those; the others run once with their own
parameters. Axis names: those of :data:`AXES` (``controller``, ``scenario``, ``l`` [mm], ``seed``,
``realistic``, ``servo``, ``rungs``, ``duration`` [s], ``geometry``); any other name is a
controller parameter or, in a climb, a gait parameter. A replay campaign takes ``controller``
and parameters only. :func:`asterisk_logs.campaign.jobs.expand` expands the spec into one
:class:`~asterisk_logs.campaign.jobs.Job` per run and validates every one of them (a
:class:`~asterisk_logs.run.RunSpec` each, built once) before anything runs.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from asterisk_logs.campaign.errors import CampaignError
from asterisk_logs.tomlfile import read_toml

__all__ = ["AXES", "MODES", "REPLAY_MODES", "CampaignSpec", "grid_from_items", "parse_grid_item"]

#: What a campaign runs: new recorded runs, or replays of recorded logs.
MODES = ("run", "replay")
#: Replay modes a replay campaign may use (resim is a run: give it as a run campaign).
REPLAY_MODES = ("free", "forced")
#: |Δ| counted as a divergence in a replay campaign (m, rad, 1), as ``asterisk replay``.
DEFAULT_TOLERANCE = 1e-9

Value = str | int | float | bool
Pairs = tuple[tuple[str, Any], ...]
Grid = tuple[tuple[str, tuple[Any, ...]], ...]


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _as_int(name: str, value: Value) -> int:
    try:
        if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
            raise ValueError(value)
        return int(value)
    except ValueError as err:
        raise CampaignError(f"{name} = {_text(value)!r}", f"give {name} a whole number") from err


def _as_float(name: str, value: Value) -> float:
    try:
        if isinstance(value, bool):
            raise ValueError(value)
        out = float(value)
    except ValueError as err:
        raise CampaignError(f"{name} = {_text(value)!r}", f"give {name} a number") from err
    if not math.isfinite(out):
        raise CampaignError(f"{name} = {_text(value)!r}", f"give {name} a finite number")
    return out


def _as_bool(name: str, value: Value) -> bool:
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("true", "yes", "1", "on"):
        return True
    if text in ("false", "no", "0", "off"):
        return False
    raise CampaignError(f"{name} = {value!r}", f"give {name} true or false")


#: Axis name -> (RunSpec field, value -> field value, what it is). Any other name is a parameter.
AXES: dict[str, tuple[str, Callable[[str, Value], Any], str]] = {
    "controller": (
        "controller",
        lambda n, v: str(v),
        "proposed, previous, module:Class or file.py:Class",
    ),
    "scenario": ("scenario", lambda n, v: str(v), "hold, paper-lift or climb"),
    "l": ("rung_spacing_m", lambda n, v: _as_float(n, v) / 1000.0, "rung spacing [mm]"),
    "seed": ("seed", _as_int, "perturbed world, seed >= 1"),
    "realistic": (
        "servo",
        lambda n, v: "realistic" if _as_bool(n, v) else "ideal",
        "realistic servo law: true or false",
    ),
    "servo": ("servo", lambda n, v: str(v), "ideal or realistic"),
    "rungs": ("rungs", _as_int, "rungs a climb climbs"),
    "duration": ("duration_s", _as_float, "length of each run [s]"),
    "geometry": ("geometry", lambda n, v: str(v), "robot geometry TOML"),
}
#: The axes a replay campaign takes besides parameters.
REPLAY_AXES = frozenset({"controller"})


def parse_grid_item(item: str) -> tuple[str, tuple[str, ...]]:
    """``NAME=V1,V2,...`` (the CLI's ``--grid``) as (name, values)."""
    name, sep, values = item.partition("=")
    name = name.strip()
    parts = tuple(v.strip() for v in values.split(","))
    if not sep or not name or not all(parts):
        raise CampaignError(f"--grid {item!r}", "write --grid NAME=V1,V2,... (e.g. K1z=0.05,0.1)")
    return name, parts


def _pairs(table: Any, where: str) -> Pairs:
    if not isinstance(table, Mapping):
        raise CampaignError(f"{where} is not a table", f"write [{where}] with NAME = VALUE lines")
    for name, value in table.items():
        if not isinstance(value, str | int | float | bool):
            raise CampaignError(
                f"{where}.{name} = {value!r}", "give a string, a number or true/false"
            )
    return tuple(table.items())


@dataclass(frozen=True)
class CampaignSpec:
    """A campaign (module docstring): what it runs, before it is expanded into jobs."""

    mode: str = "run"
    #: Settings every run has, (name, value).
    base: Pairs = ()
    #: Axes of the grid, (name, values), in order: every combination runs.
    grid: Grid = ()
    #: More grids, each expanded as ``grid`` is, after it (TOML: ``[[grid]]`` sections).
    grids: tuple[Grid, ...] = ()
    #: Single runs added after the grid, each its own (name, value) settings.
    runs: tuple[Pairs, ...] = ()
    #: Replay: the logs (.mcap files or folders) to replay.
    logs: tuple[str, ...] = ()
    replay_mode: str = "free"
    tolerance: float = DEFAULT_TOLERANCE
    #: The folder relative paths (logs, geometry, controller files) are taken from.
    root: str = "."

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise CampaignError(f"mode = {self.mode!r}", f"choose {' or '.join(MODES)}")
        if self.replay_mode not in REPLAY_MODES:
            raise CampaignError(
                f"replay mode {self.replay_mode!r}", f"choose {' or '.join(REPLAY_MODES)}"
            )
        if not (math.isfinite(self.tolerance) and self.tolerance >= 0):
            raise CampaignError(f"tolerance {self.tolerance!r}", "give a finite number >= 0")
        for name, values in (axis for g in self.all_grids() for axis in g):
            if not values:
                raise CampaignError(f"grid axis {name} has no values", "give it at least one")
            if len(set(map(_text, values))) != len(values):
                raise CampaignError(f"grid axis {name} repeats a value", "give each value once")
        if self.mode == "replay" and not self.logs:
            raise CampaignError("a replay campaign without logs", "give logs = [...] or --replay")
        if self.mode == "run" and self.logs:
            raise CampaignError("logs in a run campaign", 'add mode = "replay", or drop logs')
        if self.mode == "replay":
            for name, _ in self.settings_names():
                if name in AXES and name not in REPLAY_AXES:
                    raise CampaignError(
                        f"{name} in a replay campaign",
                        "a replay takes the log's run: vary controller and parameters only "
                        "(a new experiment is a run campaign)",
                    )

    def settings_names(self) -> list[tuple[str, str]]:
        """(name, where it is set) of every setting of the spec."""
        out = [(n, "base") for n, _ in self.base]
        out += [(n, "grid") for g in self.all_grids() for n, _ in g]
        return out + [(n, "runs") for r in self.runs for n, _ in r]

    # ------------------------------------------------------------ reading
    @classmethod
    def from_toml(cls, path: str | Path) -> CampaignSpec:
        """The spec of a TOML file (relative paths are taken from its folder)."""
        p = Path(path)
        data = read_toml(p, CampaignError)
        return cls.from_dict(data, root=str(p.resolve().parent))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], root: str = ".") -> CampaignSpec:
        """The spec of a parsed TOML document (module docstring)."""
        unknown = set(data) - {"mode", "base", "grid", "runs", "replay"}
        if unknown:
            raise CampaignError(
                f"unknown keys {sorted(unknown)} in the campaign spec",
                "use mode, [base], [grid], [[runs]] and [replay]",
            )
        tables = data.get("grid", {})
        grids = [
            tuple((name, tuple(values)) for name, values in _pairs_or_lists(table))
            for table in (tables if isinstance(tables, list) else [tables])
        ]
        runs = data.get("runs", [])
        if not isinstance(runs, list):
            raise CampaignError("runs is not a list of tables", "write [[runs]] sections")
        replay = data.get("replay", {})
        if not isinstance(replay, Mapping):
            raise CampaignError("replay is not a table", "write a [replay] section")
        extra = set(replay) - {"logs", "mode", "tolerance"}
        if extra:
            raise CampaignError(
                f"unknown keys {sorted(extra)} in [replay]", "use logs, mode, tolerance"
            )
        logs = replay.get("logs", [])
        if isinstance(logs, str):
            logs = [logs]
        return cls(
            mode=str(data.get("mode", "run")),
            base=_pairs(data.get("base", {}), "base"),
            grid=grids[0] if grids else (),
            grids=tuple(grids[1:]),
            runs=tuple(_pairs(r, "runs") for r in runs),
            logs=tuple(str(x) for x in logs),
            replay_mode=str(replay.get("mode", "free")),
            tolerance=_as_float("tolerance", replay.get("tolerance", DEFAULT_TOLERANCE)),
            root=root,
        )

    def to_toml(self) -> str:
        """The spec as TOML text (what ``DIR/spec.toml`` keeps; paths as resolved)."""
        lines = [f"mode = {_toml(self.mode)}"]
        if self.base:
            lines += ["", "[base]", *(f"{_key(n)} = {_toml(v)}" for n, v in self.base)]
        many = bool(self.grids)
        for grid in self.all_grids():
            lines += ["", "[[grid]]" if many else "[grid]"]
            lines += [f"{_key(n)} = [{', '.join(_toml(v) for v in vs)}]" for n, vs in grid]
        for run in self.runs:
            lines += ["", "[[runs]]", *(f"{_key(n)} = {_toml(v)}" for n, v in run)]
        if self.mode == "replay":
            logs = ", ".join(_toml(str(self.path(x))) for x in self.logs)
            lines += ["", "[replay]", f"logs = [{logs}]", f"mode = {_toml(self.replay_mode)}"]
            lines.append(f"tolerance = {self.tolerance!r}")
        return "\n".join(lines) + "\n"

    # ---------------------------------------------------------- expanding
    def all_grids(self) -> list[Grid]:
        """``grid`` (when it has axes), then ``grids``."""
        return ([self.grid] if self.grid else []) + [g for g in self.grids if g]

    def points(self) -> list[dict[str, Any]]:
        """The settings of every run: base, then each combination of each grid (none: one
        run of the base alone, unless the list has runs), then the list's runs."""
        base = dict(self.base)
        out: list[dict[str, Any]] = []
        grids = self.all_grids() or ([] if self.runs else [()])
        for grid in grids:
            names = [n for n, _ in grid]
            for combo in itertools.product(*(vs for _, vs in grid)):
                out.append(base | dict(zip(names, combo, strict=True)))
        out += [base | dict(r) for r in self.runs]
        return out

    def path(self, text: str) -> Path:
        """A path of the spec, taken from its folder when relative."""
        p = Path(text).expanduser()
        return p if p.is_absolute() else Path(self.root) / p

    def controller_ref(self, ref: str) -> str:
        """A ``file.py:Class`` reference with its file taken from the spec's folder."""
        path, sep, cls = ref.rpartition(":")
        if sep and path.endswith(".py"):
            return f"{self.path(path).resolve()}:{cls}"
        return ref

    def log_files(self) -> list[Path]:
        """The logs of a replay campaign: each file given, and each folder's ``*.mcap``."""
        out: list[Path] = []
        for text in self.logs:
            p = self.path(text)
            if p.is_dir():
                found = sorted(p.glob("*.mcap"))
                if not found:
                    raise CampaignError(f"{p} holds no .mcap log", "give a folder of logs")
                out += found
            elif p.is_file():
                out.append(p)
            else:
                raise CampaignError(f"log {p} does not exist", "give an .mcap file or a folder")
        return [p.resolve() for p in out]

    def given_ref(self, point: Mapping[str, Any]) -> str | None:
        ref = point.get("controller")
        return None if ref is None else self.controller_ref(str(ref))


def _pairs_or_lists(table: Any) -> list[tuple[str, list[Any]]]:
    if not isinstance(table, Mapping):
        raise CampaignError("grid is not a table", "write [grid] with NAME = [V1, V2] lines")
    out = []
    for name, values in table.items():
        vs = values if isinstance(values, list) else [values]
        for v in vs:
            if not isinstance(v, str | int | float | bool):
                raise CampaignError(f"grid.{name} has {v!r}", "give strings, numbers or booleans")
        out.append((str(name), vs))
    return out


def _key(name: str) -> str:
    bare = name.replace("_", "").replace("-", "").isalnum() and name.isascii()
    return name if bare else json.dumps(name)


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    return json.dumps(str(value))  # a JSON string is a TOML basic string


def grid_from_items(items: Sequence[str]) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """The ``--grid`` items as grid axes (a name given twice refused)."""
    out: dict[str, tuple[str, ...]] = {}
    for item in items:
        name, values = parse_grid_item(item)
        if name in out:
            raise CampaignError(f"--grid {name} given twice", "give each axis once")
        out[name] = values
    return tuple(out.items())
