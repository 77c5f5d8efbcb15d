"""The Kobuki serial protocol: framing, command encoders, feedback decoders, packet finder.

Every packet on the wire, in both directions, is::

    AA 55 | length | sub-payload ... sub-payload | checksum

``length`` counts the payload bytes only; ``checksum`` is the XOR of the length byte and
every payload byte. A sub-payload is ``id | size | data`` with ``size`` data bytes. All
multi-byte fields are little-endian. The serial line runs at 115200 baud, 8N1.

Command ids (host to base) and feedback ids (base to host) are separate name spaces: id 1
is *Base Control* in a command and *Basic Sensor Data* in feedback.

This module is pure Python (no pyserial); the emulator and the robot backend share it.
"""

from __future__ import annotations

import logging
import math
import struct
from dataclasses import dataclass
from enum import IntEnum, IntFlag

from heyrobot.errors import ConfigError

__all__ = [
    "BAUDRATE",
    "HEADER",
    "TICKS_PER_METER",
    "WHEEL_BASE_M",
    "BaseControl",
    "BasicSensorData",
    "Bumper",
    "Cliff",
    "CliffSensorData",
    "CommandId",
    "CommandSubPayload",
    "CurrentData",
    "DockingIR",
    "ExtraRequest",
    "ExtraRequestCommand",
    "FeedbackId",
    "FeedbackSubPayload",
    "FirmwareVersion",
    "GeneralPurposeOutput",
    "HardwareVersion",
    "InertialSensorData",
    "PacketFinder",
    "Sound",
    "SoundSequence",
    "SoundSequenceCommand",
    "UniqueDeviceId",
    "UnknownSubPayload",
    "WheelDrop",
    "base_control_speed_radius",
    "checksum",
    "decode_commands",
    "decode_feedback",
    "encode_base_control",
    "encode_basic_sensor_data",
    "encode_cliff",
    "encode_current",
    "encode_docking_ir",
    "encode_firmware_version",
    "encode_general_purpose_output",
    "encode_hardware_version",
    "encode_inertia",
    "encode_request_extra",
    "encode_sound",
    "encode_sound_sequence",
    "encode_unique_device_id",
    "encode_velocity",
    "frame",
    "sub_payload",
    "velocity_from_base_control",
]

_log = logging.getLogger(__name__)

HEADER = b"\xaa\x55"
"""The two start bytes of every packet."""
BAUDRATE = 115200
"""Serial line speed of the Kobuki base (8 data bits, no parity, 1 stop bit)."""
WHEEL_BASE_M = 0.23
"""Distance between the wheels [m] (the reference driver's ``bias``)."""
_TICK_TO_RAD = 0.002436916871363930187454
_WHEEL_RADIUS_M = 0.035
TICKS_PER_METER = 1.0 / (_TICK_TO_RAD * _WHEEL_RADIUS_M)
"""Encoder ticks per metre of wheel travel (about 11724.4)."""

_SOUND_NOTE_SCALE = 0.00000275
_MAX_PAYLOAD = 255
_MIN_PAYLOAD = 3  # one sub-payload with one data byte


class CommandId(IntEnum):
    """Sub-payload ids of commands (host to base)."""

    BASE_CONTROL = 1
    SOUND = 3
    SOUND_SEQUENCE = 4
    REQUEST_EXTRA = 9
    CHANGE_FRAME = 10
    REQUEST_EEPROM = 11
    GENERAL_PURPOSE_OUTPUT = 12
    SET_CONTROLLER_GAIN = 13
    GET_CONTROLLER_GAIN = 14


class FeedbackId(IntEnum):
    """Sub-payload ids of feedback (base to host)."""

    BASIC_SENSOR_DATA = 1
    DOCKING_IR = 3
    INERTIAL_SENSOR = 4
    CLIFF = 5
    CURRENT = 6
    HARDWARE_VERSION = 10
    FIRMWARE_VERSION = 11
    RAW_GYRO = 13
    GENERAL_PURPOSE_INPUT = 16
    UNIQUE_DEVICE_ID = 19
    CONTROLLER_INFO = 21


class SoundSequence(IntEnum):
    """The base's predefined sound sequences."""

    ON = 0
    OFF = 1
    RECHARGE = 2
    BUTTON = 3
    ERROR = 4
    CLEANING_START = 5
    CLEANING_END = 6


class ExtraRequest(IntFlag):
    """Flags of the *Request Extra* command."""

    HARDWARE_VERSION = 0x01
    FIRMWARE_VERSION = 0x02
    UNIQUE_DEVICE_ID = 0x08


class Bumper(IntFlag):
    """Bumper bits of *Basic Sensor Data*."""

    RIGHT = 0x01
    CENTRAL = 0x02
    LEFT = 0x04


class WheelDrop(IntFlag):
    """Wheel-drop bits of *Basic Sensor Data*."""

    RIGHT = 0x01
    LEFT = 0x02


class Cliff(IntFlag):
    """Cliff bits of *Basic Sensor Data*."""

    RIGHT = 0x01
    CENTRAL = 0x02
    LEFT = 0x04


# --------------------------------------------------------------------------------------
# Framing
# --------------------------------------------------------------------------------------
def checksum(body: bytes | bytearray) -> int:
    """XOR of ``body`` (the length byte followed by the payload)."""
    value = 0
    for byte in body:
        value ^= byte
    return value


def frame(payload: bytes) -> bytes:
    """Wrap a payload (concatenated sub-payloads) into a complete packet.

    Raises:
        ConfigError: If the payload is empty or longer than 255 bytes.
    """
    if not 0 < len(payload) <= _MAX_PAYLOAD:
        raise ConfigError(
            f"a Kobuki payload must hold 1 to {_MAX_PAYLOAD} bytes, got {len(payload)}; "
            "send fewer sub-payloads per packet"
        )
    body = bytes([len(payload)]) + payload
    return HEADER + body + bytes([checksum(body)])


def sub_payload(identifier: int, data: bytes) -> bytes:
    """One sub-payload ``id | size | data``."""
    if not 0 <= identifier <= 255 or len(data) > 253:
        raise ConfigError(f"invalid sub-payload: id {identifier}, {len(data)} data bytes")
    return bytes([identifier, len(data)]) + data


# --------------------------------------------------------------------------------------
# Commands (host to base)
# --------------------------------------------------------------------------------------
def _bound_short(value: float) -> int:
    # DiffDrive::bound: saturate to the int16 range, then static_cast<short> (truncation).
    if value > 32767.0:
        return 32767
    if value < -32768.0:
        return -32768
    return int(value)


def base_control_speed_radius(v: float, omega: float) -> tuple[int, int]:
    """Convert a body velocity to the Base Control fields, exactly as the reference driver.

    The reference driver (``DiffDrive::velocityCommands``) computes in double precision and
    truncates towards zero:

    * straight run, ``|omega| < 1e-4``: speed ``1000 v``, radius 0;
    * pure rotation, ``|v| < 1e-4`` or ``|1000 v / omega| <= 1`` mm: speed
      ``1000 * 0.23 * omega / 2`` (the wheel speed), radius 1;
    * otherwise radius ``R = 1000 v / omega`` and the outer wheel's speed
      ``(R + 115) * omega`` for ``R > 0``, ``(R - 115) * omega`` for ``R < 0``.

    Both fields saturate at the int16 range; in particular a turn gentler than a 32.767 m
    radius is sent as that radius (the base then turns at ``v / 32.767`` rad/s).

    Args:
        v: Forward speed [m/s].
        omega: Angular speed [rad/s], counter-clockwise positive.

    Returns:
        ``(speed_mm_s, radius_mm)`` as int16 values.
    """
    if not (math.isfinite(v) and math.isfinite(omega)):
        raise ConfigError(f"velocity must be finite, got v={v!r}, omega={omega!r}")
    epsilon = 0.0001
    if abs(omega) < epsilon:
        return _bound_short(1000.0 * v), 0
    radius = v * 1000.0 / omega
    if abs(v) < epsilon or abs(radius) <= 1.0:
        return _bound_short(1000.0 * WHEEL_BASE_M * omega / 2.0), 1
    if radius > 0.0:
        speed = (radius + 1000.0 * WHEEL_BASE_M / 2.0) * omega
    else:
        speed = (radius - 1000.0 * WHEEL_BASE_M / 2.0) * omega
    return _bound_short(speed), _bound_short(radius)


def velocity_from_base_control(speed: int, radius: int) -> tuple[float, float]:
    """Body velocity ``(v [m/s], omega [rad/s])`` the base drives for a Base Control command.

    The inverse of :func:`base_control_speed_radius` up to its truncation: radius 0 is a
    straight run, radius +1/-1 a rotation on the spot (``speed`` is the wheel speed, the
    sign of the radius the direction), any other radius an arc whose outer wheel runs at
    ``speed``.
    """
    half_base_mm = 1000.0 * WHEEL_BASE_M / 2.0
    if radius == 0:
        return speed / 1000.0, 0.0
    if radius in (1, -1):
        return 0.0, radius * speed / half_base_mm
    if radius > 0:
        omega = speed / (radius + half_base_mm)
    else:
        omega = speed / (radius - half_base_mm)
    return omega * radius / 1000.0, omega


def encode_base_control(speed: int, radius: int) -> bytes:
    """The Base Control sub-payload (id 1, 4 bytes): speed [mm/s] and radius [mm], int16."""
    for name, value in (("speed", speed), ("radius", radius)):
        if not -32768 <= value <= 32767:
            raise ConfigError(f"Base Control {name} must fit in int16, got {value}")
    return sub_payload(CommandId.BASE_CONTROL, struct.pack("<hh", speed, radius))


def encode_velocity(v: float, omega: float) -> bytes:
    """A complete packet commanding body velocity ``(v, omega)`` (one Base Control)."""
    return frame(encode_base_control(*base_control_speed_radius(v, omega)))


def encode_sound(frequency_hz: float, duration_ms: int) -> bytes:
    """The Sound sub-payload (id 3, 3 bytes): note ``1 / (f * 2.75e-6)`` and duration [ms]."""
    if not (math.isfinite(frequency_hz) and frequency_hz > 0.0) or not 0 <= duration_ms <= 255:
        raise ConfigError(
            f"a sound needs a positive frequency and 0..255 ms, got {frequency_hz}, {duration_ms}"
        )
    note = min(int(1.0 / (frequency_hz * _SOUND_NOTE_SCALE)), 0xFFFF)
    return sub_payload(CommandId.SOUND, struct.pack("<HB", note, duration_ms))


def encode_sound_sequence(sequence: SoundSequence) -> bytes:
    """The Sound Sequence sub-payload (id 4, 1 byte)."""
    return sub_payload(CommandId.SOUND_SEQUENCE, bytes([SoundSequence(sequence)]))


def encode_request_extra(flags: ExtraRequest) -> bytes:
    """The Request Extra sub-payload (id 9, uint16 flags)."""
    return sub_payload(CommandId.REQUEST_EXTRA, struct.pack("<H", int(flags) & 0xFFFF))


def encode_general_purpose_output(flags: int) -> bytes:
    """The General Purpose Output sub-payload (id 12, uint16 flags).

    Bits 0-3 are the digital outputs, bits 4-7 the external power rails (3.3 V, 5 V,
    12 V/5 A, 12 V/1.5 A), bits 8-11 the LEDs (red 1, green 1, red 2, green 2). The
    reference driver starts from ``0x00F0`` (all power rails on).
    """
    if not 0 <= flags <= 0xFFFF:
        raise ConfigError(f"general purpose output flags must fit in uint16, got {flags}")
    return sub_payload(CommandId.GENERAL_PURPOSE_OUTPUT, struct.pack("<H", flags))


# --------------------------------------------------------------------------------------
# Decoded sub-payloads
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class BaseControl:
    """A decoded Base Control command."""

    speed: int
    """Speed [mm/s] (the outer wheel's, for an arc)."""
    radius: int
    """Radius [mm]; 0 straight, 1 rotation on the spot."""


@dataclass(frozen=True, kw_only=True)
class Sound:
    """A decoded Sound command."""

    note: int
    """``1 / (f * 2.75e-6)`` for frequency ``f``."""
    duration_ms: int
    """Duration [ms]."""


@dataclass(frozen=True, kw_only=True)
class SoundSequenceCommand:
    """A decoded Sound Sequence command."""

    sequence: int
    """Sequence number (see :class:`SoundSequence`)."""


@dataclass(frozen=True, kw_only=True)
class ExtraRequestCommand:
    """A decoded Request Extra command."""

    flags: int
    """Requested data (see :class:`ExtraRequest`)."""


@dataclass(frozen=True, kw_only=True)
class GeneralPurposeOutput:
    """A decoded General Purpose Output command."""

    flags: int
    """Digital outputs, power rails and LEDs as one uint16."""


@dataclass(frozen=True, kw_only=True)
class UnknownSubPayload:
    """A sub-payload this module does not decode (unknown id or unexpected size)."""

    identifier: int
    """The sub-payload id."""
    data: bytes
    """Its data bytes."""


@dataclass(frozen=True, kw_only=True)
class BasicSensorData:
    """Basic Sensor Data (feedback id 1, 15 bytes)."""

    timestamp_ms: int
    """Firmware clock [ms], wraps at 65536."""
    bumper: int = 0
    """Pressed bumpers (see :class:`Bumper`)."""
    wheel_drop: int = 0
    """Dropped wheels (see :class:`WheelDrop`)."""
    cliff: int = 0
    """Cliff sensors that see no floor (see :class:`Cliff`)."""
    left_encoder: int = 0
    """Left wheel ticks, uint16, wraps."""
    right_encoder: int = 0
    """Right wheel ticks, uint16, wraps."""
    left_pwm: int = 0
    """Left motor PWM, int8."""
    right_pwm: int = 0
    """Right motor PWM, int8."""
    buttons: int = 0
    """Pressed buttons (bits 0-2)."""
    charger: int = 0
    """Charger state (0 discharging, 2/6 docking charged/charging, 18/22 adapter)."""
    battery_dv: int = 0
    """Battery voltage [0.1 V]."""
    overcurrent: int = 0
    """Over-current flags (bit 0 left wheel, bit 1 right wheel)."""


@dataclass(frozen=True, kw_only=True)
class DockingIR:
    """Docking IR (feedback id 3, 3 bytes)."""

    right: int
    """Right receiver flags."""
    central: int
    """Central receiver flags."""
    left: int
    """Left receiver flags."""


@dataclass(frozen=True, kw_only=True)
class InertialSensorData:
    """Inertial Sensor Data (feedback id 4, 7 bytes)."""

    angle_cdeg: int
    """Gyro heading [0.01 deg], int16."""
    angle_rate_cdeg_s: int
    """Gyro rate [0.01 deg/s], int16."""
    unused: bytes = b"\x00\x00\x00"
    """Three unused bytes."""

    @property
    def heading(self) -> float:
        """Gyro heading [rad]."""
        return math.radians(self.angle_cdeg / 100.0)

    @property
    def rate(self) -> float:
        """Gyro rate [rad/s]."""
        return math.radians(self.angle_rate_cdeg_s / 100.0)


@dataclass(frozen=True, kw_only=True)
class CliffSensorData:
    """Cliff PSD readings (feedback id 5, 6 bytes)."""

    right: int
    """Right sensor ADC (0-4095)."""
    central: int
    """Central sensor ADC (0-4095)."""
    left: int
    """Left sensor ADC (0-4095)."""


@dataclass(frozen=True, kw_only=True)
class CurrentData:
    """Wheel motor currents (feedback id 6, 2 bytes)."""

    left: int
    """Left motor current [10 mA]."""
    right: int
    """Right motor current [10 mA]."""


@dataclass(frozen=True, kw_only=True)
class HardwareVersion:
    """Hardware version (feedback id 10, 4 bytes: patch, minor, major, 0)."""

    major: int
    """Major version."""
    minor: int
    """Minor version."""
    patch: int
    """Patch version."""


@dataclass(frozen=True, kw_only=True)
class FirmwareVersion:
    """Firmware version (feedback id 11, 4 bytes: patch, minor, major, 0)."""

    major: int
    """Major version."""
    minor: int
    """Minor version."""
    patch: int
    """Patch version."""


@dataclass(frozen=True, kw_only=True)
class UniqueDeviceId:
    """Unique device id (feedback id 19, three uint32)."""

    udid0: int
    """First word."""
    udid1: int
    """Second word."""
    udid2: int
    """Third word."""


CommandSubPayload = (
    BaseControl
    | Sound
    | SoundSequenceCommand
    | ExtraRequestCommand
    | GeneralPurposeOutput
    | UnknownSubPayload
)
"""What :func:`decode_commands` yields."""

FeedbackSubPayload = (
    BasicSensorData
    | DockingIR
    | InertialSensorData
    | CliffSensorData
    | CurrentData
    | HardwareVersion
    | FirmwareVersion
    | UniqueDeviceId
    | UnknownSubPayload
)
"""What :func:`decode_feedback` yields."""


def _split(payload: bytes) -> list[tuple[int, bytes]]:
    parts: list[tuple[int, bytes]] = []
    i = 0
    while i < len(payload):
        if i + 2 > len(payload):
            _log.debug("truncated sub-payload header at byte %d of %d", i, len(payload))
            break
        identifier, size = payload[i], payload[i + 1]
        data = payload[i + 2 : i + 2 + size]
        if len(data) < size:
            _log.debug("malformed sub-payload %d: %d of %d bytes", identifier, len(data), size)
            break
        parts.append((identifier, data))
        i += 2 + size
    return parts


def _version(data: bytes) -> tuple[int, int, int]:
    # uint32 little-endian 0x00MMmmpp -> bytes patch, minor, major, 0.
    return data[2], data[1], data[0]


def decode_feedback(payload: bytes) -> list[FeedbackSubPayload]:
    """Decode the sub-payloads of a feedback packet's payload (without header and checksum).

    Known ids with the expected size are decoded; anything else becomes an
    :class:`UnknownSubPayload` that callers skip. A truncated last sub-payload is dropped.
    """
    out: list[FeedbackSubPayload] = []
    for identifier, data in _split(payload):
        n = len(data)
        if identifier == FeedbackId.BASIC_SENSOR_DATA and n == 15:
            f = struct.unpack("<HBBBHHbbBBBB", data)
            out.append(
                BasicSensorData(
                    timestamp_ms=f[0],
                    bumper=f[1],
                    wheel_drop=f[2],
                    cliff=f[3],
                    left_encoder=f[4],
                    right_encoder=f[5],
                    left_pwm=f[6],
                    right_pwm=f[7],
                    buttons=f[8],
                    charger=f[9],
                    battery_dv=f[10],
                    overcurrent=f[11],
                )
            )
        elif identifier == FeedbackId.DOCKING_IR and n == 3:
            out.append(DockingIR(right=data[0], central=data[1], left=data[2]))
        elif identifier == FeedbackId.INERTIAL_SENSOR and n == 7:
            angle, rate = struct.unpack("<hh", data[:4])
            out.append(
                InertialSensorData(angle_cdeg=angle, angle_rate_cdeg_s=rate, unused=data[4:])
            )
        elif identifier == FeedbackId.CLIFF and n == 6:
            r, c, le = struct.unpack("<HHH", data)
            out.append(CliffSensorData(right=r, central=c, left=le))
        elif identifier == FeedbackId.CURRENT and n == 2:
            out.append(CurrentData(left=data[0], right=data[1]))
        elif identifier == FeedbackId.HARDWARE_VERSION and n == 4:
            major, minor, patch = _version(data)
            out.append(HardwareVersion(major=major, minor=minor, patch=patch))
        elif identifier == FeedbackId.FIRMWARE_VERSION and n == 4:
            major, minor, patch = _version(data)
            out.append(FirmwareVersion(major=major, minor=minor, patch=patch))
        elif identifier == FeedbackId.UNIQUE_DEVICE_ID and n == 12:
            u0, u1, u2 = struct.unpack("<III", data)
            out.append(UniqueDeviceId(udid0=u0, udid1=u1, udid2=u2))
        else:
            out.append(UnknownSubPayload(identifier=identifier, data=bytes(data)))
    return out


def decode_commands(payload: bytes) -> list[CommandSubPayload]:
    """Decode the sub-payloads of a command packet's payload (the base's side of the link).

    Known commands with the expected size are decoded; anything else becomes an
    :class:`UnknownSubPayload`.
    """
    out: list[CommandSubPayload] = []
    for identifier, data in _split(payload):
        n = len(data)
        if identifier == CommandId.BASE_CONTROL and n == 4:
            speed, radius = struct.unpack("<hh", data)
            out.append(BaseControl(speed=speed, radius=radius))
        elif identifier == CommandId.SOUND and n == 3:
            note, duration = struct.unpack("<HB", data)
            out.append(Sound(note=note, duration_ms=duration))
        elif identifier == CommandId.SOUND_SEQUENCE and n == 1:
            out.append(SoundSequenceCommand(sequence=data[0]))
        elif identifier == CommandId.REQUEST_EXTRA and n == 2:
            out.append(ExtraRequestCommand(flags=struct.unpack("<H", data)[0]))
        elif identifier == CommandId.GENERAL_PURPOSE_OUTPUT and n == 2:
            out.append(GeneralPurposeOutput(flags=struct.unpack("<H", data)[0]))
        else:
            out.append(UnknownSubPayload(identifier=identifier, data=bytes(data)))
    return out


# --------------------------------------------------------------------------------------
# Feedback encoders (the emulator's side of the link)
# --------------------------------------------------------------------------------------
def encode_basic_sensor_data(data: BasicSensorData) -> bytes:
    """The Basic Sensor Data sub-payload (id 1, 15 bytes)."""
    return sub_payload(
        FeedbackId.BASIC_SENSOR_DATA,
        struct.pack(
            "<HBBBHHbbBBBB",
            data.timestamp_ms & 0xFFFF,
            data.bumper,
            data.wheel_drop,
            data.cliff,
            data.left_encoder & 0xFFFF,
            data.right_encoder & 0xFFFF,
            data.left_pwm,
            data.right_pwm,
            data.buttons,
            data.charger,
            data.battery_dv,
            data.overcurrent,
        ),
    )


def encode_docking_ir(data: DockingIR) -> bytes:
    """The Docking IR sub-payload (id 3, 3 bytes)."""
    return sub_payload(FeedbackId.DOCKING_IR, bytes([data.right, data.central, data.left]))


def encode_inertia(data: InertialSensorData) -> bytes:
    """The Inertial Sensor sub-payload (id 4, 7 bytes)."""
    raw = struct.pack("<hh", data.angle_cdeg, data.angle_rate_cdeg_s) + bytes(data.unused[:3])
    return sub_payload(FeedbackId.INERTIAL_SENSOR, raw.ljust(7, b"\x00"))


def encode_cliff(data: CliffSensorData) -> bytes:
    """The Cliff sub-payload (id 5, 6 bytes)."""
    return sub_payload(FeedbackId.CLIFF, struct.pack("<HHH", data.right, data.central, data.left))


def encode_current(data: CurrentData) -> bytes:
    """The Current sub-payload (id 6, 2 bytes)."""
    return sub_payload(FeedbackId.CURRENT, bytes([data.left, data.right]))


def encode_hardware_version(version: HardwareVersion) -> bytes:
    """The Hardware Version sub-payload (id 10, 4 bytes)."""
    raw = bytes([version.patch, version.minor, version.major, 0])
    return sub_payload(FeedbackId.HARDWARE_VERSION, raw)


def encode_firmware_version(version: FirmwareVersion) -> bytes:
    """The Firmware Version sub-payload (id 11, 4 bytes)."""
    raw = bytes([version.patch, version.minor, version.major, 0])
    return sub_payload(FeedbackId.FIRMWARE_VERSION, raw)


def encode_unique_device_id(udid: UniqueDeviceId) -> bytes:
    """The Unique Device ID sub-payload (id 19, 12 bytes)."""
    raw = struct.pack("<III", udid.udid0, udid.udid1, udid.udid2)
    return sub_payload(FeedbackId.UNIQUE_DEVICE_ID, raw)


# --------------------------------------------------------------------------------------
# Packet finder
# --------------------------------------------------------------------------------------
class PacketFinder:
    """Find valid packets in a byte stream and resynchronise after errors.

    Feed it whatever the serial port returns; it yields the payload of each packet whose
    checksum verifies. Bytes before a header are discarded. When a candidate packet fails
    its checksum (or announces a payload shorter than one sub-payload), only its first
    header byte is dropped and the search restarts right after it, so a packet hiding in a
    corrupted one is still found.

    Attributes:
        packets: Number of valid packets found.
        checksum_errors: Number of candidate packets rejected for a bad checksum.
        discarded_bytes: Number of bytes skipped while searching for a header.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.packets = 0
        self.checksum_errors = 0
        self.discarded_bytes = 0

    def reset(self) -> None:
        """Forget buffered bytes (counters are kept)."""
        self._buffer.clear()

    def feed(self, data: bytes) -> list[bytes]:
        """Add received bytes; return the payloads of the packets completed by them."""
        buf = self._buffer
        buf.extend(data)
        found: list[bytes] = []
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # Keep a trailing 0xAA: it may be the first half of a header.
                keep = 1 if buf.endswith(HEADER[:1]) else 0
                self.discarded_bytes += len(buf) - keep
                del buf[: len(buf) - keep]
                break
            if start:
                self.discarded_bytes += start
                del buf[:start]
            if len(buf) < 3:
                break
            length = buf[2]
            if length < _MIN_PAYLOAD:
                self.checksum_errors += 1
                self.discarded_bytes += 1
                del buf[:1]
                continue
            total = 3 + length + 1
            if len(buf) < total:
                break
            if checksum(buf[2:total]) != 0:
                self.checksum_errors += 1
                self.discarded_bytes += 1
                del buf[:1]
                continue
            found.append(bytes(buf[3 : 3 + length]))
            self.packets += 1
            del buf[:total]
        return found
