"""The recorder's signal handling: the main thread stops a run on SIGINT; a run in another
thread (a campaign worker's task) is left to whoever runs that thread."""

from __future__ import annotations

import signal
import threading

from recorder.signals import stop_on_signals


def test_a_run_outside_the_main_thread_installs_no_handler() -> None:
    before = signal.getsignal(signal.SIGINT)
    seen: list[object] = []
    errors: list[BaseException] = []

    def run() -> None:
        try:
            with stop_on_signals() as observer:
                seen.append(observer(None))  # type: ignore[arg-type]
        except BaseException as err:
            errors.append(err)

    t = threading.Thread(target=run)
    t.start()
    t.join()
    assert errors == [] and seen == [None]
    assert signal.getsignal(signal.SIGINT) is before


def test_the_main_thread_stops_at_the_next_tick_after_sigint() -> None:
    before = signal.getsignal(signal.SIGINT)
    with stop_on_signals() as observer:
        assert signal.getsignal(signal.SIGINT) is not before
        assert observer(None) is None  # type: ignore[arg-type]
        signal.raise_signal(signal.SIGINT)
        assert observer(None) == "stopped by SIGINT"  # type: ignore[arg-type]
    assert signal.getsignal(signal.SIGINT) is before
