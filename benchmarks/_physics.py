"""What the simulation benchmarks compare the control loop with: MuJoCo alone, fed the same
actuator goals, period by period (a module of the benchmark scripts, not a benchmark)."""

from __future__ import annotations

import time
from collections.abc import Sequence

import mujoco
import numpy as np

from sim.backend import SimBackend


def bare_physics_s(backend: SimBackend, goals: Sequence[np.ndarray], substeps: int) -> float:
    """Seconds MuJoCo takes to step ``backend`` through ``goals`` (``substeps`` steps each)."""
    m, d = backend.model, backend.data
    t0 = time.perf_counter()
    for goal in goals:
        d.ctrl[:] = goal
        for _ in range(substeps):
            mujoco.mj_step(m, d)
    return time.perf_counter() - t0
