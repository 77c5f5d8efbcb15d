"""The Kobuki emulator on its own, driven with raw packets through pyserial."""

from __future__ import annotations

import math
import time

import pytest
import serial

from heyrobot.robots.turtlebot import KobukiEmulator, frame
from heyrobot.robots.turtlebot import _protocol as p
from heyrobot.robots.turtlebot._protocol import TICKS_PER_METER, PacketFinder


def read_feedback(port: serial.Serial, seconds: float) -> tuple[list[bytes], PacketFinder]:
    finder = PacketFinder()
    payloads: list[bytes] = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        payloads += finder.feed(port.read(max(1, port.in_waiting)))
    return payloads, finder


def test_emulator_drives_the_commanded_arc_and_reports_it() -> None:
    with KobukiEmulator() as emu, serial.Serial(emu.port, p.BAUDRATE, timeout=0.01) as port:
        # (v, omega) = (0.3, 0.5): radius 600 mm, outer wheel 357 mm/s.
        port.write(frame(p.encode_base_control(357, 600)))
        port.flush()
        payloads, finder = read_feedback(port, 1.0)
        state = emu.state
    omega = 357 / (600 + 115)
    v = omega * 0.6
    assert state.v == pytest.approx(v)
    assert state.omega == pytest.approx(omega)
    # The pose lies on the circle of radius 0.6 m around (0, 0.6).
    assert math.hypot(state.x, state.y - 0.6) == pytest.approx(0.6, abs=1e-6)
    assert 40 <= len(payloads) <= 60  # 50 Hz
    assert finder.checksum_errors == 0
    decoded = [p.decode_feedback(payload) for payload in payloads]
    first = [d for d in decoded[0] if isinstance(d, p.BasicSensorData)][0]
    last = [d for d in decoded[-1] if isinstance(d, p.BasicSensorData)][0]
    inertia = [d for d in decoded[-1] if isinstance(d, p.InertialSensorData)][0]
    left = ((last.left_encoder - first.left_encoder) & 0xFFFF) / TICKS_PER_METER
    right = ((last.right_encoder - first.right_encoder) & 0xFFFF) / TICKS_PER_METER
    assert right > left > 0.0  # turning left
    # The gyro heading (offset 0, start heading 0) agrees with the wheels' turn.
    assert (right - left) / 0.23 == pytest.approx(inertia.heading, abs=0.05)
    assert inertia.rate == pytest.approx(omega, abs=0.01)


def kinds(payloads: list[bytes]) -> list[str]:
    return [type(d).__name__ for payload in payloads for d in p.decode_feedback(payload)]


def test_versions_only_on_request() -> None:
    with KobukiEmulator() as emu, serial.Serial(emu.port, p.BAUDRATE, timeout=0.01) as port:
        before, _ = read_feedback(port, 0.2)
        port.write(frame(p.encode_request_extra(p.ExtraRequest.FIRMWARE_VERSION)))
        port.flush()
        after, _ = read_feedback(port, 0.2)
    assert "FirmwareVersion" not in kinds(before)
    assert kinds(after).count("FirmwareVersion") == 1
    assert "HardwareVersion" not in kinds(after)


def test_stall_corruption_and_garbage_faults() -> None:
    with KobukiEmulator() as emu, serial.Serial(emu.port, p.BAUDRATE, timeout=0.01) as port:
        read_feedback(port, 0.1)
        emu.stall(0.3)
        quiet, _ = read_feedback(port, 0.2)
        assert quiet == []
        time.sleep(0.15)
        emu.corrupt_next_packets(3)
        emu.inject_bytes(b"\x00\xaa\x55\xff")
        payloads, finder = read_feedback(port, 0.3)
        assert finder.checksum_errors >= 3
        assert len(payloads) >= 8  # the stream resumed and valid packets still decode
