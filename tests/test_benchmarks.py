"""The benchmark scripts run (tiny sizes) and report what they promise; no timing asserted."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("script", "args", "keys"),
    [
        (
            "controller.py",
            ["--steps", "300", "--ticks", "500", "--repeats", "1"],
            {"proposed_step_us", "step_over_vectorised", "numpy_over_fused"},
        ),
        ("sim.py", ["--repeats", "1"], {"rtf", "loop_over_replayed", "loop_over_bare"}),
        ("climb.py", ["--rungs", "1", "--repeats", "1"], {"rtf", "loop_over_replayed"}),
        (
            "bus.py",
            ["--cycles", "40", "--default-cycles", "10", "--floor-cycles", "40"],
            {"runs", "host_floor"},
        ),
        (
            "replay.py",
            ["--minutes", "0.05", "--rrlog-ticks", "20"],
            {"free_rtf", "free_identical", "forced_rtf", "view_ratio"},
        ),
        (
            "log_io.py",
            ["--minutes", "0.05", "--ros2-ticks", "20"],
            {"write_ratio", "load_ratio_vs_mcap_ros2", "load_ratio_vs_rosbags", "bytes_per_minute"},
        ),
        (
            "campaign.py",
            ["--lifts", "2", "--climbs", "1", "--rows", "1000"],
            {"speedup", "overhead", "scheduling_overhead", "query_s", "one_by_one_s", "campaign_s"},
        ),
    ],
)
def test_benchmark_runs(script: str, args: list[str], keys: set[str]) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args, "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        check=True,
    )
    result = json.loads(out.stdout)
    assert keys <= set(result)
