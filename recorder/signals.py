"""Stop a recording cleanly on SIGINT and SIGTERM, and finish its log even when the controller
is stalled in a step (a watchdog thread)."""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

from asterisk_logs.loop import TickEvent

__all__ = ["STALL_S", "stop_on_signals"]

#: Time a run has after SIGINT/SIGTERM to reach its next tick before the watchdog finishes the
#: log [s]: a tick is 17.6 ms, so this is a controller stalled in its step.
STALL_S = 2.0


@contextmanager
def stop_on_signals(
    finish: Callable[[str], None] | None = None, stall_s: float = STALL_S
) -> Iterator[Callable[[TickEvent], str | None]]:
    """An observer that stops the run at the next tick after SIGINT or SIGTERM.

    ``finish(reason)`` finishes the log from a watchdog thread when the run has not stopped
    ``stall_s`` after the signal (a stalled controller); the process then exits.

    Python installs signal handlers in the main thread only: a run in another thread (a Dask
    worker's task) gets an observer that never stops it, and whoever runs the thread ends it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield lambda event: None
        return
    received: list[str] = []
    running = threading.Event()
    running.set()

    def watchdog(signum: int) -> None:
        if not running.is_set() or finish is None:
            return
        name = signal.Signals(signum).name
        reason = f"stopped by {name}; the controller did not return from its step in {stall_s} s"
        finish(reason)
        print(f"error: {reason}; the log was finished", file=sys.stderr, flush=True)
        os._exit(128 + signum)  # the main thread is stuck in the controller: end the process

    def handler(signum: int, frame: FrameType | None) -> None:
        if not received:
            timer = threading.Timer(stall_s, watchdog, (signum,))
            timer.daemon = True
            timer.start()
        received.append(signal.Signals(signum).name)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}

    def observer(event: TickEvent) -> str | None:
        return f"stopped by {received[0]}" if received else None

    try:
        yield observer
    finally:
        running.clear()
        for s, h in old.items():
            signal.signal(s, h)
