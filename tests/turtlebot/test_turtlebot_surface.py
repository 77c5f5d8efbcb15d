"""Public surface of the Turtlebot backend and the tracking module."""

from __future__ import annotations

import inspect

import heyrobot.robots.tracking as tracking
import heyrobot.robots.turtlebot as turtlebot


def test_public_callables_are_documented() -> None:
    for module in (turtlebot, tracking):
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isclass(obj) or inspect.isfunction(obj):
                assert inspect.getdoc(obj), f"{module.__name__}.{name} has no docstring"


def test_protocol_and_emulator_import_without_pyserial() -> None:
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['serial'] = None\n"
        "from heyrobot.robots.turtlebot import KobukiEmulator\n"
        "from heyrobot.robots.turtlebot._protocol import encode_velocity\n"
        "with KobukiEmulator() as emu:\n"
        "    assert emu.port.startswith('/dev/')\n"
        "assert encode_velocity(0.1, 0.0).hex() == 'aa5506010464000000' + '67'\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
