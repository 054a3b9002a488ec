"""The packages stay ruff-clean, ruff-formatted and mypy --strict clean."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["asterisk_logs", "recorder", "replay", "sim"]


@pytest.mark.parametrize(
    "cmd",
    [
        ["ruff", "check", *PACKAGES, "tests", "benchmarks", "notebooks"],
        ["ruff", "format", "--check", *PACKAGES, "tests", "benchmarks", "notebooks"],
        [sys.executable, "-m", "mypy", "--strict", *(f"-p{p}" for p in PACKAGES)],
    ],
    ids=["ruff-check", "ruff-format", "mypy-strict"],
)
def test_tool_is_clean(cmd: list[str]) -> None:
    if cmd[0] == "ruff":
        exe = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
        cmd = [exe, *cmd[1:]]
    result = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
