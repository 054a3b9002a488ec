"""Controllers: the paper's force-distribution method, the previous three-leg method, a registry."""

from __future__ import annotations

from asterisk_logs.controllers.base import (
    Controller,
    ControllerParams,
    ControllerState,
    param,
    parse_overrides,
)
from asterisk_logs.controllers.footspace import FootSpaceController, Measurement, Update
from asterisk_logs.controllers.previous import (
    PreviousParams,
    PreviousTextParams,
    TextReadingController,
    ThreeLegController,
)
from asterisk_logs.controllers.proposed import ForceDistributionController, ProposedParams
from asterisk_logs.controllers.registry import (
    REGISTRY,
    NotBuiltinError,
    make_controller,
    resolve,
)

__all__ = [
    "REGISTRY",
    "Controller",
    "ControllerParams",
    "ControllerState",
    "FootSpaceController",
    "ForceDistributionController",
    "Measurement",
    "NotBuiltinError",
    "PreviousParams",
    "PreviousTextParams",
    "ProposedParams",
    "TextReadingController",
    "ThreeLegController",
    "Update",
    "make_controller",
    "param",
    "parse_overrides",
    "resolve",
]
