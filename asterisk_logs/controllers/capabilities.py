"""What a controller may offer beyond :class:`~asterisk_logs.controllers.base.Controller`,
declared as protocols: the loop, the recorder and replay test for one with ``isinstance`` and
then use it typed, never by probing attributes.

* :class:`Restorable`: ``restore(state)``, continue from a logged record (forced replay).
* :class:`GaitController`: a controller that runs a program of its own around another (the
  climbing gait): it counts the rungs climbed, reports events for ``/events``, ends the run by
  setting ``stop_reason`` ("done" when finished), and reports its phase and the legs' roles in
  each state record. A plain controller has none of it: the loop then runs the scenario's ticks.

A controller's capability is what it declares: a class that has ``restore`` only to refuse it
should not have it (then forced replay refuses the controller with a message saying why).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from asterisk_logs.controllers.base import Controller, ControllerParams
from asterisk_logs.controllers.state import ControllerState

__all__ = ["GaitController", "GaitParamsLike", "Restorable", "gait_of", "restorable"]


@runtime_checkable
class Restorable(Protocol):
    """A controller that continues as if a logged record had been its last step."""

    def restore(self, state: ControllerState) -> None:
        """Continue as if ``state`` had been the last step (forced replay)."""
        ...


class GaitParamsLike(Protocol):
    """The parameters of a gait as the recorder and replay need them."""

    @property
    def rungs(self) -> float:
        """Body lifts to make."""
        ...

    def describe(self) -> list[dict[str, object]]:
        """Every parameter with its value, unit and source (for the log's metadata)."""
        ...


@runtime_checkable
class GaitController(Protocol):
    """A controller that runs a gait of its own (module docstring)."""

    name: str
    #: Why the gait ended ("done": it finished), or None while it runs.
    stop_reason: str | None
    #: The per-leg role names, indexed by the codes of a state record's ``role``.
    roles: tuple[str, ...]

    @property
    def gait(self) -> GaitParamsLike:
        """The gait's own parameters (the wrapped controller's are ``params``)."""
        ...

    @property
    def params(self) -> ControllerParams:
        """The wrapped controller's parameters."""
        ...

    @property
    def rungs_climbed(self) -> int:
        """Body lifts completed."""
        ...

    def drain_events(self) -> list[str]:
        """Events since the last call (releases, seatings, faults), oldest first."""
        ...


def gait_of(controller: Controller | object) -> GaitController | None:
    """``controller`` as a :class:`GaitController`, or None for a plain controller."""
    return controller if isinstance(controller, GaitController) else None


def restorable(controller: Controller | object) -> Restorable | None:
    """``controller`` as a :class:`Restorable` controller that is not a gait (a gait's memory
    is more than one logged record), or None."""
    if isinstance(controller, GaitController) or not isinstance(controller, Restorable):
        return None
    return controller
