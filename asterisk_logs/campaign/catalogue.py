"""The catalogue of a campaign folder: ``runs.parquet``, one row per run, and what is beside it.

A campaign folder holds ``runs.parquet`` (the catalogue), ``runs/`` (one MCAP log per run,
and a replay's report as JSON), ``spec.toml`` (the campaign as run) and ``environment.json``
(package versions and machine). The catalogue is rewritten whole after each finished run,
into a temporary file renamed over the old one (:func:`write_catalogue`): a reader, a Ctrl-C
or a killed process sees the previous catalogue or the new one, never half of one.

Columns: ``run_id``, ``status`` (done or failed), ``error`` (a failed run's first line), the
run's parameters (one column each), its metrics, ``wall_s``, ``log`` (relative to the
folder), ``host`` (the worker's machine) and ``description``: what the worker was given, a
RunSpec's canonical JSON (``RunSpec.from_json``) or a replay's log, controller and
parameters. Queries are pandas' :meth:`pandas.DataFrame.query` (docs/campaigns.md says why
not DuckDB).
"""

from __future__ import annotations

import json
import os
import platform
import sys
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

from asterisk_logs import __version__
from asterisk_logs.campaign.errors import CampaignError

__all__ = [
    "CATALOGUE",
    "ENVIRONMENT",
    "SPEC",
    "environment",
    "missing",
    "query",
    "read_catalogue",
    "write_catalogue",
    "write_environment",
]

CATALOGUE = "runs.parquet"
SPEC = "spec.toml"
ENVIRONMENT = "environment.json"
#: The columns every row has, first, in this order (parameters and metrics follow).
LEADING = ("run_id", "kind", "status", "error")
TRAILING = ("wall_s", "log", "host", "description")
#: Packages whose versions decide a run's numbers or how it ran.
PACKAGES = (
    "asterisk-logs",
    "numpy",
    "scipy",
    "mujoco",
    "mcap",
    "pandas",
    "pyarrow",
    "dask",
    "distributed",
)


def _ordered(frame: pd.DataFrame) -> pd.DataFrame:
    head = [c for c in LEADING if c in frame.columns]
    tail = [c for c in TRAILING if c in frame.columns]
    middle = [c for c in frame.columns if c not in head and c not in tail]
    return frame[head + middle + tail]


def _typed(frame: pd.DataFrame) -> pd.DataFrame:
    """Columns of numbers given as text (parameter values) as numbers; every other column of
    mixed values as text, so that Parquet stores one type per column."""
    out = frame.copy()
    for name in out.columns:
        col = out[name]
        if col.dtype != object and not pd.api.types.is_string_dtype(col):
            continue
        kind = pd.api.types.infer_dtype(col, skipna=True)
        if kind == "empty":
            out[name] = pd.Series([None] * len(col), index=col.index, dtype=object)
        elif kind != "boolean":
            try:  # numbers, numbers as text (a parameter's values), or both (a resumed run's)
                out[name] = pd.to_numeric(col)
            except (ValueError, TypeError):
                if kind != "string":
                    out[name] = col.map(lambda v: None if missing(v) else str(v)).astype(object)
    return out


def missing(value: Any) -> bool:
    """Whether a catalogue cell is empty (None, NaN, pandas' NA); False for any other value,
    lists and arrays included."""
    try:
        return bool(pd.isna(value))
    except (TypeError, ValueError):
        return False


def frame_of(rows: Iterable[dict[str, Any]]) -> pd.DataFrame:
    """Rows as the catalogue's DataFrame (leading columns first, typed columns)."""
    frame = pd.DataFrame(list(rows))
    if frame.empty:
        return pd.DataFrame(columns=list(LEADING))
    return _ordered(_typed(frame))


def write_catalogue(folder: str | Path, rows: Iterable[dict[str, Any]]) -> pd.DataFrame:
    """Write the rows as ``folder/runs.parquet``, atomically (module docstring)."""
    path = Path(folder) / CATALOGUE
    frame = frame_of(rows)
    tmp = path.with_name(f".{CATALOGUE}.{os.getpid()}.tmp")
    frame.to_parquet(tmp, index=False)
    os.replace(tmp, path)
    return frame


def read_catalogue(folder: str | Path) -> pd.DataFrame:
    """The catalogue of a campaign folder (refused: a folder without one)."""
    path = Path(folder) / CATALOGUE
    if not path.is_file():
        raise CampaignError(
            f"{folder} has no {CATALOGUE}", "give a folder written by asterisk sweep --out"
        )
    return pd.read_parquet(path)


def query(frame: pd.DataFrame, where: str | None) -> pd.DataFrame:
    """The rows where ``where`` holds (pandas query syntax: ``controller == "previous" and
    peak_E_mm > 20``; backquote odd column names)."""
    if not where:
        return frame
    try:
        out = frame.query(where, engine="python")
    except Exception as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise CampaignError(
            f"--where {where!r}: {first}",
            f"write a pandas query over the columns ({', '.join(map(str, frame.columns))})",
        ) from err
    if not isinstance(out, pd.DataFrame):
        raise CampaignError(f"--where {where!r} is not a condition", "compare columns")
    return out


def environment() -> dict[str, Any]:
    """Package versions and the machine (what ``environment.json`` keeps)."""
    versions: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    versions["asterisk-logs"] = __version__
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "node": platform.node(),
        "cpus": os.cpu_count(),
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "packages": versions,
    }


def write_environment(folder: str | Path, extra: dict[str, Any] | None = None) -> Path:
    """Write ``folder/environment.json`` (:func:`environment` and ``extra``)."""
    path = Path(folder) / ENVIRONMENT
    path.write_text(json.dumps(environment() | (extra or {}), indent=2) + "\n")
    return path
