"""Domain errors: one root, each carrying the offending value and a fix hint."""

from __future__ import annotations

__all__ = [
    "AsteriskError",
    "ControllerError",
    "GeometryError",
    "MeasurementError",
    "ParameterError",
    "RegistryError",
    "UnreachableError",
]


class AsteriskError(Exception):
    """Root of every error this package raises for a user mistake.

    The CLI prints ``error: <message>`` and exits with code 2 for these.
    """

    def __init__(self, problem: str, fix: str = "") -> None:
        self.problem = problem
        self.fix = fix
        super().__init__(f"{problem}; {fix}" if fix else problem)


class ControllerError(AsteriskError):
    """A controller raised, or returned commands or a state record the loop cannot use."""


class GeometryError(AsteriskError):
    """A geometry file or value is missing, malformed or physically impossible."""


class ParameterError(AsteriskError):
    """A controller parameter or override is unknown or out of range."""


class RegistryError(AsteriskError):
    """A controller name or ``module:Class`` reference cannot be resolved."""


class UnreachableError(AsteriskError):
    """A foot target lies outside the leg's workspace or joint ranges."""


class MeasurementError(AsteriskError):
    """A controller was given, or computed, a value it cannot use (NaN, inf)."""
