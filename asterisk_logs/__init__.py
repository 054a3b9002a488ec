"""asterisk-logs: the shared core (robot model, kinematics, controllers, the paper's analysis)."""

from __future__ import annotations

from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import RobotModel, default_model, load_model
from asterisk_logs.kinematics import Kinematics, kinematics

__all__ = [
    "AsteriskError",
    "Kinematics",
    "RobotModel",
    "__version__",
    "default_model",
    "kinematics",
    "load_model",
]

__version__ = "0.1.0"
