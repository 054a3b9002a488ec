"""Live views while recording (``asterisk record --view``): the same entities as ``asterisk view``,
sent in batches so the control loop never waits for Rerun.

:class:`LiveView` is a loop observer: it only appends the tick's numbers to lists (a few µs);
every ``batch_ticks`` ticks it sends them with ``send_columns`` (one call per entity).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import kinematics
from asterisk_logs.loop import TickEvent
from replay.views import LEG_COLORS, MM, blueprint

__all__ = ["LiveView"]

#: Ticks per batch: about half a second of the 17.6 ms loop.
BATCH_TICKS = 28
_FIGURES = (("fig8", "f_m"), ("fig9", "E"), ("support/s_z", "s_z"), ("support/s_x", "s_x"))


class LiveView:
    """Stream a run to a Rerun recording while it is recorded (module docstring)."""

    def __init__(
        self,
        rec: rr.RecordingStream,
        model: RobotModel,
        run: str = "live",
        batch_ticks: int = BATCH_TICKS,
    ) -> None:
        self.rec = rec
        self.run = run
        self.batch = batch_ticks
        self._k = kinematics(model)
        self._rows: list[tuple[int, int, Any, Any]] = []
        rec.send_blueprint(blueprint([run]))
        for i in range(6):
            for fig, _ in (*_FIGURES, ("fig10", "e_z")):
                rec.log(
                    f"/{fig}/{run}/leg{i}",
                    rr.SeriesLines(names=f"{run} leg {i}", colors=[LEG_COLORS[i]]),
                    static=True,
                )

    def __call__(self, event: TickEvent) -> None:
        if event.state is not None:
            self._rows.append((event.tick, event.reading.t_ns, event.state, event.reading.q))
        if len(self._rows) >= self.batch:
            self.flush()

    def flush(self) -> None:
        """Send the ticks collected so far."""
        if not self._rows:
            return
        ticks = np.array([r[0] for r in self._rows], dtype=np.int64)
        times = np.array([r[1] for r in self._rows], dtype=np.int64) * 1e-9
        states = [r[2] for r in self._rows]
        idx = [rr.TimeColumn("time", duration=times), rr.TimeColumn("tick", sequence=ticks)]
        arrays = {name: np.array([getattr(s, name) for s in states]) for _, name in _FIGURES}
        arrays["e_z"] = np.array([s.e[:, 2] for s in states])
        for name in ("f_m", "E", "e_z"):  # lengths on screen in mm, as the saved views
            arrays[name] = arrays[name] * MM
        for fig, name in (*_FIGURES, ("fig10", "e_z")):
            for i in range(6):
                rr.send_columns(
                    f"/{fig}/{self.run}/leg{i}",
                    indexes=idx,
                    columns=rr.Scalars.columns(scalars=arrays[name][:, i]),
                    recording=self.rec,
                )
        q = np.array([r[3] for r in self._rows])
        chain = self._k.joint_positions(q)  # body frame
        n = len(q)
        rr.send_columns(
            f"/world/{self.run}/legs",
            indexes=idx,
            columns=rr.LineStrips3D.columns(
                strips=chain.reshape(-1, 4, 3).astype(np.float32),
                colors=np.tile(LEG_COLORS, (n, 1)),
            ).partition([6] * n),
            recording=self.rec,
        )
        self._rows.clear()
