"""A campaign spec expanded into jobs: one run description (or replay) each, validated.

Each :class:`Job` has a run id: the SHA-256 of what decides the run (a RunSpec's canonical
JSON, or the replayed log's SHA-256 with the controller and parameters), the package version
and, for a ``file.py:Class`` controller, the file's own SHA-256, so an edited controller
file is a new run. A parameter that only some of the campaign's controllers have varies only
their runs; the others run once with their own parameters.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from asterisk_logs import __version__
from asterisk_logs.campaign.errors import CampaignError
from asterisk_logs.campaign.spec import AXES, Pairs, Value, _text
from asterisk_logs.errors import AsteriskError
from asterisk_logs.run import RunSpec

if TYPE_CHECKING:
    from asterisk_logs.campaign.spec import CampaignSpec

__all__ = ["RUN_ID_CHARS", "Job", "expand", "iter_jobs", "replay_job", "run_job", "unique"]

#: Length of a run id (hex digits of a SHA-256).
RUN_ID_CHARS = 16


@dataclass(frozen=True)
class Job:
    """One run of a campaign: its id, its kind, what the worker needs (JSON), its columns."""

    run_id: str
    #: ``run`` (record a RunSpec) or ``replay`` (replay a log through a controller).
    kind: str
    #: The task's input as JSON: a RunSpec's canonical JSON, or a replay's description.
    payload: str
    #: The catalogue's parameter columns of this run.
    params: Pairs


def _number_text(value: Value) -> str:
    """A parameter value as one text for one number (0.10 and 0.1 are the same run)."""
    if isinstance(value, bool):
        return _text(value)
    try:
        number = float(value)
    except ValueError:
        return str(value)
    if not math.isfinite(number):
        return str(value)
    return str(int(number)) if number.is_integer() and abs(number) < 1e15 else repr(number)


def _file_hash(reference: str) -> str | None:
    """SHA-256 of the file a ``file.py:Class`` controller reference names (None otherwise):
    an edited controller file is a new run."""
    path, sep, _ = reference.rpartition(":")
    if not sep or not path.endswith(".py") or not Path(path).is_file():
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _run_id(parts: Mapping[str, Any]) -> str:
    text = json.dumps({**parts, "version": __version__}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:RUN_ID_CHARS]


def expand(spec: CampaignSpec) -> list[Job]:
    """One :class:`Job` per run, every one validated (a bad name or value raises
    :class:`CampaignError` naming the run); a run given twice runs once."""
    return unique(iter_jobs(spec))


def iter_jobs(spec: CampaignSpec) -> Iterator[Job]:
    """The jobs of ``spec`` one by one, each validated as it comes (a run given twice comes
    twice: :func:`unique`)."""
    return _run_jobs(spec) if spec.mode == "run" else _replay_jobs(spec)


def unique(jobs: Iterable[Job]) -> list[Job]:
    """The jobs in their order, each run id once."""
    out: dict[str, Job] = {}
    for job in jobs:
        out.setdefault(job.run_id, job)
    return list(out.values())


def _run_jobs(spec: CampaignSpec) -> Iterator[Job]:
    points = spec.points()
    known = _parameter_names(points, spec.controller_ref)
    everywhere: frozenset[str] = frozenset().union(*known.values())
    for point in points:
        names = known.get(spec.controller_ref(str(point.get("controller", "proposed"))))
        settings = dict(point)
        if names is not None:  # a parameter another controller has: not this run's
            settings = {
                k: v for k, v in point.items() if k in AXES or k in names or k not in everywhere
            }
        yield run_job(spec, settings)


def _replay_jobs(spec: CampaignSpec) -> Iterator[Job]:
    pairs = [(log, point) for log in spec.log_files() for point in spec.points()]
    taken = [_replay_names(log, spec.given_ref(point)) for log, point in pairs]
    everywhere: frozenset[str] = frozenset().union(*taken)
    for (log, point), known in zip(pairs, taken, strict=True):
        settings = {
            k: v for k, v in point.items() if k == "controller" or k in known or k not in everywhere
        }
        yield replay_job(spec, log, settings)


def run_job(spec: CampaignSpec, point: Mapping[str, Any]) -> Job:
    """The job of one run's settings (validated: the RunSpec built once)."""
    fields: dict[str, Any] = {}
    overrides: list[str] = []
    for name, value in point.items():
        if name in AXES:
            field, convert, _ = AXES[name]
            fields[field] = convert(name, value)
        else:
            overrides.append(f"{name}={_number_text(value)}")
    if "controller" in fields:
        fields["controller"] = spec.controller_ref(fields["controller"])
    if fields.get("geometry"):
        fields["geometry"] = str(spec.path(fields["geometry"]).resolve())
    where = ", ".join(f"{k}={_text(v)}" for k, v in point.items()) or "the base run"
    try:
        run = RunSpec.from_settings(overrides, **fields)
        from recorder.backends import check_options  # noqa: PLC0415 (recorder is optional)

        check_options(run)
        run.build()  # the controller and its parameters, validated by their own code
    except CampaignError:
        raise
    except AsteriskError as err:
        raise CampaignError(f"run {where}: {err.problem}", err.fix) from err
    return Job(
        _run_id({"spec": run.to_json(), "controller_file": _file_hash(run.controller)}),
        "run",
        run.to_json(),
        _spec_columns(run),
    )


def replay_job(spec: CampaignSpec, log: Path, point: Mapping[str, Any]) -> Job:
    """The job of one log replayed with one point's controller and parameters."""
    ref = spec.given_ref(point)
    overrides = {n: _number_text(v) for n, v in point.items() if n != "controller"}
    _check_replay(log, ref, overrides)
    payload = {
        "log": str(log),
        "controller": ref,
        "overrides": overrides,
        "mode": spec.replay_mode,
        "tolerance": spec.tolerance,
    }
    digest = hashlib.sha256(log.read_bytes()).hexdigest()
    key = payload | {"log": digest, "controller_file": _file_hash(ref or "")}
    columns: list[tuple[str, Any]] = [
        ("log_source", str(log)),
        ("log_name", log.stem),
        ("log_sha256", digest),
        ("controller", ref),
        ("replay_mode", spec.replay_mode),
        ("tolerance", spec.tolerance),
        ("overrides", ", ".join(f"{k}={v}" for k, v in sorted(overrides.items())) or None),
        *sorted(overrides.items()),
    ]
    return Job(_run_id(key), "replay", json.dumps(payload, sort_keys=True), tuple(columns))


def _parameter_names(
    points: Sequence[Mapping[str, Any]], ref_of: Callable[[str], str]
) -> dict[str, frozenset[str]]:
    """The parameter names (controller's and, in a climb, the gait's) of each controller the
    points run; a controller that cannot be built is left out (its run's build says why)."""
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.geometry import default_model  # noqa: PLC0415
    from asterisk_logs.run import gait_parameter_names  # noqa: PLC0415

    model = default_model()
    out: dict[str, frozenset[str]] = {}
    climbs = any(str(p.get("scenario", "")) == "climb" for p in points)
    gait = gait_parameter_names() if climbs else frozenset()
    for point in points:
        ref = ref_of(str(point.get("controller", "proposed")))
        if ref in out:
            continue
        try:
            params = make_controller(ref, model).params
        except AsteriskError:
            continue
        out[ref] = frozenset(str(d["name"]) for d in params.describe()) | gait
    return out


def _replay_names(log: Path, ref: str | None) -> frozenset[str]:
    """The parameter names the replay of ``log`` through ``ref`` (None: the log's own
    controller) takes: the controller's, and the gait's for a climb."""
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.log.load import open_log  # noqa: PLC0415
    from asterisk_logs.log.model import recorded_model  # noqa: PLC0415
    from asterisk_logs.run import gait_parameter_names  # noqa: PLC0415

    try:
        opened = open_log(log, topics=None)
        logged = opened.metadata.get("controller", {}).get("ref", "proposed")
        params = make_controller(ref or logged, recorded_model(opened), builtin_only=not ref)
    except AsteriskError as err:
        raise CampaignError(f"replay of {log.name}: {err.problem}", err.fix) from err
    except KeyError as err:
        raise CampaignError(f"{log} is not a log asterisk record wrote", "give another") from err
    names = frozenset(str(d["name"]) for d in params.params.describe())
    return names | (gait_parameter_names() if "gait" in opened.metadata else frozenset())


def _check_replay(log: Path, ref: str | None, overrides: Mapping[str, str]) -> None:
    """Refuse a controller or parameter the replay could not take, before anything runs."""
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.log.load import open_log  # noqa: PLC0415
    from asterisk_logs.log.model import recorded_model  # noqa: PLC0415
    from asterisk_logs.run import split_overrides  # noqa: PLC0415

    try:
        opened = open_log(log, topics=None)
        meta = opened.metadata
        logged = meta.get("controller", {}).get("ref", "proposed")
        controller_overrides, _ = split_overrides(dict(overrides), "gait" in meta)
        model = recorded_model(opened)
        make_controller(ref or logged, model, controller_overrides, builtin_only=ref is None)
    except AsteriskError as err:
        raise CampaignError(f"replay of {log.name}: {err.problem}", err.fix) from err
    except KeyError as err:
        raise CampaignError(f"{log} is not a log asterisk record wrote", "give another") from err


def _spec_columns(spec: RunSpec) -> Pairs:
    """The catalogue's parameter columns of a run: its description's fields, then each
    controller and gait parameter it changes as its own column."""
    l_mm = None if spec.rung_spacing_m is None else round(spec.rung_spacing_m * 1000.0, 9)
    columns: list[tuple[str, Any]] = [
        ("scenario", spec.scenario),
        ("controller", spec.controller),
        ("backend", spec.backend),
        ("servo", spec.servo),
        ("l_mm", l_mm),
        ("rungs", spec.rungs),
        ("duration_s", spec.duration_s),
        ("seed", spec.seed),
        ("geometry", spec.geometry),
    ]
    columns += [*spec.overrides, *spec.gait_overrides]
    return tuple(columns)
