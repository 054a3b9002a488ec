"""Reference runs recorded before a change, to hold the change to them bit for bit.

``RUNS``: each golden log and the ``asterisk record`` command that wrote it; ``SUMMARIES``: each
``asterisk sim --json`` command and the summary it printed. ``python -m tests.golden`` writes
them again into ``tests/data/golden/`` (only when the behaviour is meant to change).
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import io
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from asterisk_logs.cli import main

DATA = Path(__file__).resolve().parent / "data" / "golden"

#: Parameters whose defaults changed after the golden files were written, set to the values
#: those runs had (the calibrated start_ramp; the previous method's text reading of eq. (11)).
LEGACY = ["--set", "start_ramp=0"]
LEGACY_PREVIOUS = [*LEGACY, "--set", "balance_load=1"]

#: log file -> the ``asterisk record`` arguments that wrote it (before ``--out``).
RUNS: dict[str, list[str]] = {
    "paper-lift-proposed.mcap": [
        "record", "--scenario", "paper-lift", "--controller", "proposed", "--duration", "6",
        *LEGACY,
    ],
    "paper-lift-previous.mcap": [
        "record", "--scenario", "paper-lift", "--controller", "previous", "--duration", "6",
        *LEGACY_PREVIOUS,
    ],
    "climb-1.mcap": ["record", "--scenario", "climb", "--rungs", "1", *LEGACY],
}  # fmt: skip

#: summary file -> the ``asterisk sim`` arguments that print it.
SUMMARIES: dict[str, list[str]] = {
    "sim-paper-lift-proposed.json": ["sim", "paper-lift", "--controller", "proposed", *LEGACY],
    "sim-paper-lift-previous.json": [
        "sim", "paper-lift", "--controller", "previous", *LEGACY_PREVIOUS,
    ],
    "sim-paper-lift-realistic-K1z.json": [
        "sim", "paper-lift", "--realistic", "--set", "K1z=0.3", "--duration", "6", *LEGACY,
    ],
    "sim-hold-seed.json": ["sim", "hold", "--duration", "1", "--seed", "3", *LEGACY],
    "sim-climb-1.json": ["sim", "climb", "--rungs", "1", *LEGACY],
}  # fmt: skip

#: Summaries of a perturbed world, whose contacts amplify the last bits of a float: between
#: the Haswell and Sandybridge kernels the seeded hold's rise differs by 1e-7 m and its force
#: signal's RMS error by 0.02 N. On another kernel only their other values are compared.
CHAOTIC = frozenset({"sim-hold-seed.json"})

#: Summary keys that measure the machine, not the run.
WALL_CLOCK = ("wall_s", "rtf")
#: Largest difference allowed on another BLAS kernel than the golden files' (m, rad, N, 1):
#: kernels round differently in the last bits (about 1e-16 here), never by this much.
KERNEL_TOLERANCE = 1e-9


def blas_kernel() -> str:
    """The OpenBLAS core type numpy runs on (``OPENBLAS_CORETYPE`` picks it), or "unknown"."""
    folder = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
    for path in glob.glob(os.path.join(folder, "libscipy_openblas*.so")):
        corename = getattr(ctypes.CDLL(path), "scipy_openblas_get_corename64_", None)
        if corename is not None:
            corename.restype = ctypes.c_char_p
            return str(corename().decode())
    return "unknown"


def same_kernel() -> bool:
    """The golden files were written on the BLAS kernel this process runs on."""
    recorded = json.loads((DATA / "kernel.json").read_text())["blas_kernel"]
    return bool(recorded == blas_kernel() != "unknown")


def close(new: Any, old: Any, tol: float | None = KERNEL_TOLERANCE) -> bool:
    """``new`` equals ``old`` but for floats within ``tol`` (absolute, or relative to old);
    ``tol`` None: any float matches any number."""
    if isinstance(old, dict):
        return (
            isinstance(new, dict)
            and new.keys() == old.keys()
            and all(close(new[k], old[k], tol) for k in old)
        )
    if isinstance(old, list):
        return (
            isinstance(new, list)
            and len(new) == len(old)
            and all(close(a, b, tol) for a, b in zip(new, old, strict=True))
        )
    if isinstance(old, float) and isinstance(new, float | int):
        return tol is None or math.isclose(new, old, rel_tol=tol, abs_tol=tol)
    return bool(new == old)


def run_json(argv: list[str]) -> tuple[int, dict[str, Any]]:
    """Run ``asterisk ARGV --json --no-progress``; (exit code, the printed JSON)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main([*argv, "--json", "--no-progress"])
    return code, json.loads(out.getvalue())


def without_wall_clock(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary without the keys of :data:`WALL_CLOCK`."""
    return {k: v for k, v in summary.items() if k not in WALL_CLOCK}


def write_all() -> None:
    """Record every golden log and summary again."""
    DATA.mkdir(parents=True, exist_ok=True)
    (DATA / "kernel.json").write_text(json.dumps({"blas_kernel": blas_kernel()}) + "\n")
    for name, argv in RUNS.items():
        (DATA / name).unlink(missing_ok=True)
        code, result = run_json([*argv, "--out", str(DATA / name)])
        result.pop("out")
        (DATA / f"{name}.json").write_text(json.dumps({"exit": code, "record": result}, indent=1))
    for name, argv in SUMMARIES.items():
        code, summary = run_json(argv)
        body = {"exit": code, "summary": without_wall_clock(summary)}
        (DATA / name).write_text(json.dumps(body, indent=1) + "\n")


if __name__ == "__main__":
    write_all()
    sys.exit(0)
