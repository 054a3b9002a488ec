"""Child process of the crash tests: record a long hold and report every tick on stdout.

    python crash_child.py OUT.mcap FLUSH_INTERVAL_S [STALL_AT_TICK [sim|dynamixel]]

Prints ``tick <n> <time.monotonic()>`` after the tick's messages were handed to the writer.
With STALL_AT_TICK, the run stalls forever in that tick (as a controller stuck in its step:
the main thread never reaches the next tick). ``dynamixel``: on the Dynamixel backend, over
the bus emulator (run in this process).
"""

from __future__ import annotations

import sys
import time

from asterisk_logs.controllers import make_controller
from asterisk_logs.geometry import default_model
from asterisk_logs.loop import TickEvent
from asterisk_logs.scenarios import hold
from recorder.simulated import record_sim


def main() -> None:
    out, interval = sys.argv[1], float(sys.argv[2])
    stall_at = int(sys.argv[3]) if len(sys.argv) > 3 else -1
    model = default_model()

    def report(event: TickEvent) -> None:
        print(f"tick {event.tick} {time.monotonic():.6f}", flush=True)
        time.sleep(0.002)  # slow the run to a few hundred ticks per second
        while event.tick == stall_at:
            time.sleep(1.0)

    print("start", flush=True)
    ctl = make_controller("proposed", model)
    if len(sys.argv) > 4 and sys.argv[4] == "dynamixel":
        from asterisk_logs.dynamixel.backend import DynamixelConfig  # noqa: PLC0415
        from asterisk_logs.dynamixel.emulator import BusEmulator  # noqa: PLC0415
        from recorder.hardware import record_dynamixel  # noqa: PLC0415

        with BusEmulator() as bus:
            config = DynamixelConfig(bus.path)
            record_dynamixel(
                model,
                ctl,
                "proposed",
                hold(60.0),
                config,
                out,
                flush_interval_s=interval,
                progress=report,
            )
    else:
        record_sim(
            model, ctl, "proposed", hold(60.0), out, flush_interval_s=interval, progress=report
        )
    print("done", flush=True)


if __name__ == "__main__":
    main()
