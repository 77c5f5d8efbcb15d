"""Byte-exact Kobuki protocol: command frames, feedback decoding, packet finder."""

from __future__ import annotations

import functools
import math
import operator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heyrobot.errors import ConfigError
from heyrobot.robots.turtlebot import _protocol as p


def xor(data: bytes) -> int:
    return functools.reduce(operator.xor, data, 0)


def packet(payload: bytes) -> bytes:
    """A packet built by hand, independent of ``p.frame``."""
    body = bytes([len(payload)]) + payload
    return b"\xaa\x55" + body + bytes([xor(body)])


# --- command frames, computed by hand from the reference driver's formula -------------------
# speed/radius in mm/s and mm, little-endian int16; checksum = XOR of length and payload.
VELOCITY_VECTORS = [
    # (v, omega) -> frame
    ((0.1, 0.0), "aa 55 06 01 04 64 00 00 00 67"),  # straight: 100 mm/s, radius 0
    ((0.0, 0.0), "aa 55 06 01 04 00 00 00 00 03"),  # stop
    ((-0.1, 0.0), "aa 55 06 01 04 9c ff 00 00 60"),  # reverse: -100 = 0xff9c
    ((0.0, 1.0), "aa 55 06 01 04 73 00 01 00 71"),  # rotation: 230 * 1 / 2 = 115, radius 1
    ((0.0, -1.0), "aa 55 06 01 04 8d ff 01 00 70"),  # rotation: -115 = 0xff8d, radius 1
    ((0.0005, 1.0), "aa 55 06 01 04 73 00 01 00 71"),  # |R| = 0.5 mm <= 1: rotation
    ((0.3, 0.5), "aa 55 06 01 04 65 01 58 02 3d"),  # R 600, (600 + 115) * 0.5 = 357.5 -> 357
    ((0.2, -0.4), "aa 55 06 01 04 f6 00 0c fe 07"),  # R -500, (-500 - 115) * -0.4 = 246
    ((0.25, 0.3), "aa 55 06 01 04 1c 01 41 03 5c"),  # R 833.3 -> 833, 284.5 -> 284
    ((40.0, 0.0), "aa 55 06 01 04 ff 7f 00 00 83"),  # saturates at int16 max
]


@pytest.mark.parametrize(("command", "expected"), VELOCITY_VECTORS)
def test_velocity_frames_match_hand_computed_bytes(
    command: tuple[float, float], expected: str
) -> None:
    assert p.encode_velocity(*command).hex(" ") == expected


def test_radius_saturates_like_the_driver() -> None:
    # R = 500 / 0.001 = 500000 mm -> 32767; speed = (500000 + 115) * 0.001 = 500.1 -> 500
    assert p.base_control_speed_radius(0.5, 0.001) == (500, 32767)


def test_truncation_is_towards_zero_for_negative_speeds() -> None:
    # R = -200, speed = (-200 - 115) * 0.5 = -157.5 -> -157 (static_cast<short>)
    assert p.base_control_speed_radius(-0.1, 0.5) == (-157, -200)


def reference_encoder(v: float, w: float) -> tuple[int, int]:
    """Second, literal transcription of DiffDrive::velocityCommands + bound()."""

    def bound(value: float) -> int:
        return (
            max(-32768, min(32767, math.trunc(value)))
            if abs(value) < 1e9
            else (32767 if value > 0 else -32768)
        )

    if abs(w) < 0.0001:
        return bound(1000.0 * v), 0
    radius = v * 1000.0 / w
    if abs(v) < 0.0001 or abs(radius) <= 1.0:
        return bound(1000.0 * 0.23 * w / 2.0), 1
    speed = (radius + 1000.0 * 0.23 / 2.0) * w if radius > 0 else (radius - 115.0) * w
    return bound(speed), bound(radius)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(min_value=-1.0, max_value=1.0, allow_nan=False),
    st.floats(min_value=-3.0, max_value=3.0, allow_nan=False),
)
def test_encoder_agrees_with_reference_transcription(v: float, w: float) -> None:
    assert p.base_control_speed_radius(v, w) == reference_encoder(v, w)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(min_value=0.05, max_value=0.7, allow_nan=False),
    st.floats(min_value=-1.9, max_value=1.9, allow_nan=False),
)
def test_base_control_round_trip_is_close(v: float, w: float) -> None:
    v2, w2 = p.velocity_from_base_control(*p.base_control_speed_radius(v, w))
    # Truncation to whole mm/s and mm costs at most a few mm/s. The radius saturates at
    # 32767 mm like the driver's, so gentler turns come out at v / 32.767 m.
    saturated = abs(w) >= 1e-4 and abs(1000.0 * v / w) > 32767
    assert abs(v2 - v) < 0.01
    assert abs(w2 - w) < 0.02 + 0.01 * abs(w) + (1000.0 * v / 32767 if saturated else 0.0)


def test_other_commands_match_hand_computed_bytes() -> None:
    error_sound = p.frame(p.encode_sound_sequence(p.SoundSequence.ERROR))
    assert error_sound.hex(" ") == "aa 55 03 04 01 04 02"
    flags = p.ExtraRequest.HARDWARE_VERSION | p.ExtraRequest.FIRMWARE_VERSION
    flags |= p.ExtraRequest.UNIQUE_DEVICE_ID
    assert p.frame(p.encode_request_extra(flags)).hex(" ") == "aa 55 04 09 02 0b 00 04"
    assert p.frame(p.encode_general_purpose_output(0x00F0)).hex(" ") == "aa 55 04 0c 02 f0 00 fa"
    # 440 Hz: note = 1 / (440 * 2.75e-6) = 826.4 -> 826 = 0x033a, 100 ms
    assert p.frame(p.encode_sound(440.0, 100)).hex(" ") == "aa 55 05 03 03 3a 03 64 58"
    two = p.frame(p.encode_base_control(0, 0) + p.encode_sound_sequence(p.SoundSequence.ON))
    assert two.hex(" ") == "aa 55 09 01 04 00 00 00 00 04 01 00 09"


def test_invalid_commands_raise() -> None:
    with pytest.raises(ConfigError):
        p.encode_base_control(40000, 0)
    with pytest.raises(ConfigError):
        p.encode_velocity(math.nan, 0.0)
    with pytest.raises(ConfigError):
        p.frame(b"")
    with pytest.raises(ConfigError):
        p.frame(bytes(256))
    with pytest.raises(ConfigError):
        p.encode_general_purpose_output(0x10000)


def test_commands_decode_back() -> None:
    payload = (
        p.encode_base_control(-157, -200)
        + p.encode_sound_sequence(p.SoundSequence.BUTTON)
        + p.encode_request_extra(p.ExtraRequest.FIRMWARE_VERSION)
        + p.encode_general_purpose_output(0x0100)
        + p.encode_sound(1000.0, 20)
        + bytes([0x63, 1, 7])
    )
    assert p.decode_commands(payload) == [
        p.BaseControl(speed=-157, radius=-200),
        p.SoundSequenceCommand(sequence=3),
        p.ExtraRequestCommand(flags=2),
        p.GeneralPurposeOutput(flags=0x0100),
        p.Sound(note=363, duration_ms=20),
        p.UnknownSubPayload(identifier=0x63, data=b"\x07"),
    ]


# --- feedback frames, recorded byte by byte -------------------------------------------------
BASIC = bytes.fromhex(
    "01 0f"  # Basic Sensor Data, 15 bytes
    "34 12"  # timestamp 0x1234 ms
    "02"  # bumper: central
    "00"  # wheel drop
    "04"  # cliff: left
    "fe ff"  # left encoder 65534
    "02 01"  # right encoder 258
    "fb"  # left pwm -5
    "07"  # right pwm 7
    "01"  # buttons
    "06"  # charger: docking charging
    "a0"  # battery 16.0 V
    "00"  # overcurrent
)
DOCK = bytes.fromhex("03 03 01 02 04")
INERTIA = bytes.fromhex("04 07 d8 dc dc 05 00 00 00")  # angle -90.00 deg, rate 15.00 deg/s
CLIFF = bytes.fromhex("05 06 10 00 20 00 30 00")
CURRENT = bytes.fromhex("06 02 05 07")
RAW_GYRO = bytes.fromhex("0d 08 05 03 01 00 02 00 03 00")  # not decoded: skipped
GP_INPUT = bytes.fromhex("10 10") + bytes(16)  # not decoded: skipped
UNKNOWN = bytes.fromhex("63 02 aa 55")  # unknown id whose data looks like a header
HARDWARE = bytes.fromhex("0a 04 04 00 01 00")  # 1.0.4
FIRMWARE = bytes.fromhex("0b 04 03 02 01 00")  # 1.2.3
UDID = bytes.fromhex("13 0c 01 00 00 00 02 00 00 00 ff ff ff ff")

STREAM = BASIC + DOCK + INERTIA + CLIFF + CURRENT + RAW_GYRO + GP_INPUT + UNKNOWN


def test_decode_streamed_feedback_frame() -> None:
    decoded = p.decode_feedback(STREAM)
    known = [d for d in decoded if not isinstance(d, p.UnknownSubPayload)]
    assert known == [
        p.BasicSensorData(
            timestamp_ms=0x1234,
            bumper=p.Bumper.CENTRAL,
            wheel_drop=0,
            cliff=p.Cliff.LEFT,
            left_encoder=65534,
            right_encoder=258,
            left_pwm=-5,
            right_pwm=7,
            buttons=1,
            charger=6,
            battery_dv=160,
            overcurrent=0,
        ),
        p.DockingIR(right=1, central=2, left=4),
        p.InertialSensorData(angle_cdeg=-9000, angle_rate_cdeg_s=1500, unused=b"\x00\x00\x00"),
        p.CliffSensorData(right=16, central=32, left=48),
        p.CurrentData(left=5, right=7),
    ]
    unknown = [d.identifier for d in decoded if isinstance(d, p.UnknownSubPayload)]
    assert unknown == [13, 16, 0x63]
    inertia = known[2]
    assert isinstance(inertia, p.InertialSensorData)
    assert inertia.heading == pytest.approx(-math.pi / 2)
    assert inertia.rate == pytest.approx(math.radians(15.0))


def test_decode_version_payloads() -> None:
    decoded = p.decode_feedback(HARDWARE + FIRMWARE + UDID)
    assert decoded == [
        p.HardwareVersion(major=1, minor=0, patch=4),
        p.FirmwareVersion(major=1, minor=2, patch=3),
        p.UniqueDeviceId(udid0=1, udid1=2, udid2=0xFFFFFFFF),
    ]


def test_known_id_with_wrong_size_is_skipped_and_truncated_tail_dropped() -> None:
    wrong = bytes.fromhex("04 02 01 02")  # inertia must be 7 bytes
    truncated = bytes.fromhex("01 0f 00 01")  # announces 15 bytes, has 2
    decoded = p.decode_feedback(wrong + CURRENT + truncated)
    assert decoded == [
        p.UnknownSubPayload(identifier=4, data=b"\x01\x02"),
        p.CurrentData(left=5, right=7),
    ]


def test_feedback_encoders_reproduce_recorded_bytes() -> None:
    decoded = p.decode_feedback(BASIC + DOCK + INERTIA + CLIFF + CURRENT)
    basic, dock, inertia, cliff, current = decoded
    assert isinstance(basic, p.BasicSensorData)
    assert isinstance(dock, p.DockingIR)
    assert isinstance(inertia, p.InertialSensorData)
    assert isinstance(cliff, p.CliffSensorData)
    assert isinstance(current, p.CurrentData)
    assert p.encode_basic_sensor_data(basic) == BASIC
    assert p.encode_docking_ir(dock) == DOCK
    assert p.encode_inertia(inertia) == INERTIA
    assert p.encode_cliff(cliff) == CLIFF
    assert p.encode_current(current) == CURRENT
    assert p.encode_hardware_version(p.HardwareVersion(major=1, minor=0, patch=4)) == HARDWARE
    assert p.encode_firmware_version(p.FirmwareVersion(major=1, minor=2, patch=3)) == FIRMWARE
    udid = p.UniqueDeviceId(udid0=1, udid1=2, udid2=0xFFFFFFFF)
    assert p.encode_unique_device_id(udid) == UDID


def test_frame_matches_hand_built_packet() -> None:
    assert p.frame(STREAM) == packet(STREAM)
    assert xor(packet(STREAM)[2:]) == 0


# --- packet finder --------------------------------------------------------------------------
def test_finder_returns_payload_of_clean_packets() -> None:
    finder = p.PacketFinder()
    assert finder.feed(packet(STREAM) + packet(HARDWARE)) == [STREAM, HARDWARE]
    assert (finder.packets, finder.checksum_errors, finder.discarded_bytes) == (2, 0, 0)


def test_finder_handles_byte_by_byte_delivery() -> None:
    finder = p.PacketFinder()
    data = packet(STREAM) * 3
    found = [payload for byte in data for payload in finder.feed(bytes([byte]))]
    assert found == [STREAM] * 3


def test_finder_resyncs_after_garbage() -> None:
    finder = p.PacketFinder()
    garbage = bytes.fromhex("00 ff aa 13 55 aa aa 01")
    found = finder.feed(garbage + packet(STREAM) + b"\x55\xaa" + packet(CURRENT))
    assert found == [STREAM, CURRENT]
    assert finder.discarded_bytes >= len(garbage)


def test_finder_skips_bad_checksum_and_finds_next_packet() -> None:
    finder = p.PacketFinder()
    bad = bytearray(packet(STREAM))
    bad[10] ^= 0x40  # flip a payload bit
    found = finder.feed(bytes(bad) + packet(HARDWARE))
    # STREAM's last sub-payload holds the bytes aa 55: the finder may wait on that false
    # header until enough bytes arrive to reject it, but it never loses the packets after it.
    for _ in range(4):
        found += finder.feed(packet(STREAM))
    assert found == [HARDWARE] + [STREAM] * 4
    assert finder.checksum_errors >= 1


def test_finder_recovers_packet_hidden_behind_corrupted_length() -> None:
    # A corrupted length byte claims a long payload that swallows the next packet; the
    # finder must rescan from the byte after the bad header and recover it.
    finder = p.PacketFinder()
    bad = bytearray(packet(CURRENT))
    bad[2] = 40
    stream = bytes(bad) + packet(STREAM) + packet(HARDWARE)
    found = finder.feed(stream)
    assert found == [STREAM, HARDWARE]


def test_finder_rejects_too_short_length() -> None:
    finder = p.PacketFinder()
    assert finder.feed(b"\xaa\x55\x01\x01\x00" + packet(CURRENT)) == [CURRENT]


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=64), st.binary(max_size=64))
def test_finder_finds_packet_between_random_noise(before: bytes, after: bytes) -> None:
    finder = p.PacketFinder()
    found = finder.feed(before + b"\x00" * 300 + packet(STREAM) + after)
    assert STREAM in found
