"""What the controller tests share: the model, the lift's start posture, noisy runs and random
measurements."""

from __future__ import annotations

import numpy as np

from asterisk_logs import default_model, kinematics
from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import REGISTRY, Controller, ControllerState, Measurement

MODEL = default_model()
K = kinematics(MODEL)
#: The posture at the start of the lift (hooked on two rungs).
Q0 = lift_postures(MODEL, 2).q[0]
NAMES = sorted(REGISTRY)


def noisy_run(ctl: Controller, steps: int, seed: int = 0) -> list[ControllerState]:
    rng = np.random.default_rng(seed)
    ctl.reset(Q0)
    states = []
    for i in range(steps):
        q = Q0 + rng.normal(0.0, 0.003, Q0.shape)
        ctl.step(q, 0.0 if i < 10 else -0.001)
        states.append(ctl.state)
    return states


def random_measurement(rng: np.random.Generator) -> Measurement:
    p = K.forward(Q0)
    e = rng.normal(0.0, 0.004, (6, 3))
    s_d = rng.normal(size=(6, 2))
    s_d /= np.linalg.norm(s_d, axis=1, keepdims=True)
    return Measurement(
        p_x=p[:, 0],
        p_y=p[:, 1],
        p_z=p[:, 2],
        e_x=e[:, 0],
        e_z=e[:, 2],
        s_d=s_d,
        p_dx=p[:, 0] + e[:, 0],
        p_dz=p[:, 2] + e[:, 2],
    )
