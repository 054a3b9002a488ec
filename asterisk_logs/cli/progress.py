"""Progress bars on stderr for the verbs that run for more than a few seconds.

A bar's total is the real work: the ticks of a fixed schedule; for a climb, whose schedule is
only a budget of ticks (the gait ends it), a bar without a total that counts ticks and shows
the rungs climbed; for the calibration fit, the evaluations of the residuals so far.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from asterisk_logs.controllers.capabilities import gait_of
from asterisk_logs.loop import TickEvent

__all__ = ["Progress", "counter", "wanted"]


def wanted(no_progress: bool) -> bool:
    """Show a bar: stderr is a terminal and ``--no-progress`` was not given."""
    return not no_progress and sys.stderr.isatty()


class Progress:
    """A tick observer drawing a bar on stderr (module docstring); ``close()`` ends it."""

    def __init__(
        self, desc: str, ticks: int | None, controller: Any = None, rungs: int | None = None
    ) -> None:
        from tqdm import tqdm  # noqa: PLC0415

        self._climb = rungs is not None
        self._controller = controller
        self._rungs = rungs
        self._climbed = -1
        self.bar = tqdm(
            total=None if self._climb else ticks, unit="tick", desc=desc, file=sys.stderr
        )

    @classmethod
    def for_scenario(cls, desc: str, scenario: Any, controller: Any) -> Progress:
        """The bar of a run of ``scenario``: its ticks, or for a climb the rungs climbed."""
        rungs = scenario.rungs if scenario.name == "climb" else None
        return cls(desc, scenario.ticks, controller, rungs)

    def __call__(self, event: TickEvent) -> None:
        self.bar.update(1)
        if self._climb:
            gait = gait_of(self._controller)
            climbed = 0 if gait is None else gait.rungs_climbed
            if climbed != self._climbed:
                self._climbed = climbed
                self.bar.set_postfix_str(f"{climbed} of {self._rungs} rungs", refresh=False)

    def close(self) -> None:
        """End the bar (a bar without a total shows what was done)."""
        self.bar.close()


def counter(desc: str, unit: str) -> tuple[Callable[[], None], Callable[[], None]]:
    """(tick, close) of a bar without a total counting ``unit`` (work of unknown length)."""
    from tqdm import tqdm  # noqa: PLC0415

    bar = tqdm(total=None, unit=unit, desc=desc, file=sys.stderr)

    def tick() -> None:
        bar.update(1)

    return tick, bar.close
