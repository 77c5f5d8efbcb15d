"""A Kobuki emulator in its own process, steered over stdin/stdout (JSON lines).

The safety-path tests run the emulated base here so that a thread holding the GIL in the
test process cannot freeze the emulated base itself: the base keeps streaming feedback and
recording commands, as a real one would.

Protocol: the process prints ``{"port": ...}`` once it runs, then answers one line per
request:

* ``{"op": "press_bumper_in", "delay": s}``: press the central bumper ``s`` seconds from
  now (timed here, not by the test process); answers at once.
* ``{"op": "mark"}``: the emulator time now.
* ``{"op": "report"}``: the emulator time of the press, the commands received since, and
  the true state.
* ``{"op": "quit"}``.
"""

from __future__ import annotations

import json
import sys
import threading

from heyrobot.robots.turtlebot import KobukiEmulator
from heyrobot.robots.turtlebot._protocol import BaseControl


def main() -> None:
    # A pressed bumper does not block the wheels here: the base keeps pushing, so the
    # distance it drives after the press shows how long the stop took.
    emulator = KobukiEmulator(block_when_bumped=False)
    emulator.start()
    pressed: dict[str, float] = {}

    def press() -> None:
        emulator.press_bumper(0x02)
        state = emulator.state
        pressed.update(time=state.time, x=state.x, y=state.y)

    def answer(obj: object) -> None:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()

    answer({"port": emulator.port})
    try:
        for line in sys.stdin:
            request = json.loads(line)
            op = request.get("op")
            if op == "press_bumper_in":
                threading.Timer(float(request["delay"]), press).start()
                answer({"ok": True})
            elif op == "mark":
                answer({"time": emulator.state.time})
            elif op == "report":
                state = emulator.state
                controls = [
                    {"time": r.time, "speed": r.command.speed, "radius": r.command.radius}
                    for r in emulator.commands
                    if isinstance(r.command, BaseControl)
                ]
                answer(
                    {
                        "pressed": pressed or None,
                        "controls": controls,
                        "state": {"time": state.time, "x": state.x, "y": state.y, "v": state.v},
                    }
                )
            elif op == "quit":
                break
    finally:
        emulator.close()


if __name__ == "__main__":
    main()
