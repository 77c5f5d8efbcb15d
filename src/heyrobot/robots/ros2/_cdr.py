"""CDR (XCDR1, as ROS 2 sends it) for the messages of :mod:`heyrobot.robots.ros2._msgs`.

A small pure-Python codec, so MCAP recordings need nothing but ``mcap`` and the DDS side
controls every byte it parses. :func:`encode` writes little-endian CDR with the 4-byte
encapsulation header (``00 01 00 00``); :func:`decode` reads little- or big-endian CDR and
is bounded: the payload size is checked before parsing, every sequence and string length
against :class:`DecodeLimits` and against the bytes left, strings must be NUL-terminated
UTF-8. Anything wrong raises :class:`~heyrobot.errors.CdrError` (one error, never a hang
or a huge allocation). Alignment is relative to the start of the payload, as in ROS 2.

:func:`schema_text` is the ``ros2msg`` definition of a message with its dependencies, the
way rosbag2 stores it in MCAP files.
"""

from __future__ import annotations

import struct
import typing
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, TypeVar

import numpy as np

from heyrobot.errors import CdrError
from heyrobot.robots.ros2._msgs import STRING, Arr, Message, Prim, Seq

__all__ = [
    "CDR_LE_HEADER",
    "DecodeLimits",
    "FieldSpec",
    "decode",
    "encode",
    "field_specs",
    "schema_text",
]

CDR_LE_HEADER = b"\x00\x01\x00\x00"
"""The encapsulation header of little-endian plain CDR (what ROS 2 writes)."""
_CDR_BE = b"\x00\x00"
_CDR_LE = b"\x00\x01"

M = TypeVar("M", bound=Message)
_T = TypeVar("_T")


def _per_class(fn: Callable[[type[Message]], _T]) -> Callable[[type[Message]], _T]:
    """Compute once per message class (the classes are few and live forever)."""
    memo: dict[type[Message], _T] = {}

    def cached(cls: type[Message]) -> _T:
        try:
            return memo[cls]
        except KeyError:
            value = memo[cls] = fn(cls)
            return value

    cached.__doc__ = fn.__doc__
    cached.__name__ = fn.__name__
    return cached


@dataclass(frozen=True, kw_only=True)
class DecodeLimits:
    """Bounds on what :func:`decode` accepts from a peer."""

    max_bytes: int = 1 << 20
    """Largest serialized message accepted [bytes]."""
    max_sequence: int = 100_000
    """Longest sequence accepted (elements)."""
    max_string: int = 1 << 16
    """Longest string accepted [bytes]."""


@dataclass(frozen=True)
class FieldSpec:
    """One field of a message: its name and wire type."""

    name: str
    """The field name, as in the ``.msg`` file."""
    kind: Prim | type[Message] | Seq | Arr
    """A primitive, a nested message class, a sequence or a fixed-size array."""


@_per_class
def field_specs(cls: type[Message]) -> tuple[FieldSpec, ...]:
    """The fields of a message class, in wire order, read from its annotations."""
    hints = typing.get_type_hints(cls, include_extras=True)
    specs: list[FieldSpec] = []
    for f in fields(cls):  # type: ignore[arg-type]
        hint = hints[f.name]
        kind: Any = None
        if typing.get_origin(hint) is typing.Annotated:
            kind = typing.get_args(hint)[1]
        elif isinstance(hint, type) and issubclass(hint, Message):
            kind = hint
        if not isinstance(kind, Prim | Seq | Arr) and not (
            isinstance(kind, type) and issubclass(kind, Message)
        ):
            raise TypeError(f"{cls.__name__}.{f.name}: no wire type")  # a bug, not input
        specs.append(FieldSpec(f.name, kind))
    return tuple(specs)


def _short(ros_type: str) -> str:
    package, _, name = ros_type.split("/")
    return f"{package}/{name}"


def _type_text(kind: Prim | type[Message] | Seq | Arr) -> str:
    if isinstance(kind, Prim):
        return kind.name
    if isinstance(kind, Seq):
        return _type_text(kind.of) + "[]"
    if isinstance(kind, Arr):
        return f"{kind.of.name}[{kind.length}]"
    return _short(kind.ROS_TYPE)


def _nested(kind: Prim | type[Message] | Seq | Arr) -> type[Message] | None:
    inner = kind.of if isinstance(kind, Seq | Arr) else kind
    return inner if isinstance(inner, type) else None


@_per_class
def schema_text(cls: type[Message]) -> str:
    """The ``ros2msg`` text of ``cls``: its fields, then each nested type once after a
    line of ``=`` and ``MSG: pkg/Name``, as rosbag2 writes MCAP schemas."""
    order: list[type[Message]] = []

    def visit(c: type[Message]) -> None:
        for spec in field_specs(c):
            nested = _nested(spec.kind)
            if nested is not None and nested not in order:
                order.append(nested)
                visit(nested)

    visit(cls)

    def body(c: type[Message]) -> str:
        return "".join(f"{_type_text(s.kind)} {s.name}\n" for s in field_specs(c))

    parts = [body(cls)]
    for c in order:
        parts.append("=" * 80 + f"\nMSG: {_short(c.ROS_TYPE)}\n" + body(c))
    return "\n".join(parts)


# ---- plain structs: all fields (recursively) numbers of one size ------------------------------
@_per_class
def _plain(cls: type[Message]) -> tuple[str, int, int] | None:
    """``(struct codes, size, alignment)`` when every field, recursively, is a number of one
    size (then the struct packs in one call); else ``None``."""
    codes: list[str] = []
    sizes: set[int] = set()
    for spec in field_specs(cls):
        kind = spec.kind
        if isinstance(kind, Prim) and kind is not STRING:
            codes.append(kind.code)
            sizes.add(kind.size)
        elif isinstance(kind, Arr):
            codes.append(kind.of.code * kind.length)
            sizes.add(kind.of.size)
        elif isinstance(kind, type):
            inner = _plain(kind)
            if inner is None:
                return None
            codes.append(inner[0])
            sizes.add(inner[2])
        else:
            return None
    if len(sizes) != 1:
        return None
    size = sizes.pop()
    text = "".join(codes)
    return text, struct.calcsize("<" + text), size


def _flatten(msg: Message, out: list[Any]) -> None:
    for spec in field_specs(type(msg)):
        value = getattr(msg, spec.name)
        if isinstance(spec.kind, Prim):
            out.append(value)
        elif isinstance(spec.kind, Arr):
            out.extend(np.asarray(value, dtype=spec.kind.of.dtype).reshape(-1).tolist())
        else:
            _flatten(value, out)


def _build(cls: type[M], values: list[Any], start: int) -> tuple[M, int]:
    args: dict[str, Any] = {}
    i = start
    for spec in field_specs(cls):
        kind = spec.kind
        if isinstance(kind, Prim):
            args[spec.name] = values[i]
            i += 1
        elif isinstance(kind, Arr):
            args[spec.name] = np.array(values[i : i + kind.length], dtype=kind.of.dtype)
            i += kind.length
        else:
            args[spec.name], i = _build(kind, values, i)  # type: ignore[arg-type]
    return cls(**args), i


# ---- encoding ---------------------------------------------------------------------------------
_U32 = struct.Struct("<I")


def _align(buf: bytearray, n: int) -> None:
    pad = -len(buf) % n
    if pad:
        buf.extend(b"\x00" * pad)


def _put_string(buf: bytearray, text: str) -> None:
    raw = text.encode("utf-8")
    _align(buf, 4)
    buf.extend(_U32.pack(len(raw) + 1))
    buf.extend(raw)
    buf.append(0)


def _put_message(buf: bytearray, msg: Message) -> None:
    cls = type(msg)
    plain = _plain(cls)
    if plain is not None:
        values: list[Any] = []
        _flatten(msg, values)
        _align(buf, plain[2])
        buf.extend(struct.pack("<" + plain[0], *values))
        return
    for spec in field_specs(cls):
        _put_field(buf, spec.kind, getattr(msg, spec.name))


def _put_field(buf: bytearray, kind: Prim | type[Message] | Seq | Arr, value: Any) -> None:
    if isinstance(kind, Prim):
        if kind is STRING:
            _put_string(buf, value)
        else:
            _align(buf, kind.size)
            buf.extend(struct.pack("<" + kind.code, value))
    elif isinstance(kind, Arr):
        array = np.asarray(value, dtype="<" + kind.of.dtype).reshape(-1)
        if array.size != kind.length:
            raise CdrError(f"{kind.of.name}[{kind.length}] got {array.size} elements")
        _align(buf, kind.of.size)
        buf.extend(array.tobytes())
    elif isinstance(kind, Seq):
        items = value
        _align(buf, 4)
        buf.extend(_U32.pack(len(items)))
        inner = kind.of
        if isinstance(inner, Prim):
            if inner is STRING:
                for text in items:
                    _put_string(buf, text)
            else:
                array = np.asarray(items, dtype="<" + inner.dtype).reshape(-1)
                if len(array):
                    _align(buf, inner.size)
                    buf.extend(array.tobytes())
        else:
            plain = _plain(inner)
            if plain is not None and len(items):
                values: list[Any] = []
                for item in items:
                    _flatten(item, values)
                _align(buf, plain[2])
                buf.extend(struct.pack(f"<{plain[0] * len(items)}", *values))
            else:
                for item in items:
                    _put_message(buf, item)
    else:
        _put_message(buf, value)


def encode(msg: Message) -> bytes:
    """``msg`` as little-endian CDR with its encapsulation header (no trailing padding)."""
    buf = bytearray()
    try:
        _put_message(buf, msg)
    except (struct.error, TypeError, ValueError, OverflowError, AttributeError) as exc:
        raise CdrError(f"cannot encode {type(msg).__name__}: {exc}") from exc
    return CDR_LE_HEADER + bytes(buf)


# ---- decoding ---------------------------------------------------------------------------------
class _Reader:
    __slots__ = ("data", "end", "endian", "limits", "pos")

    def __init__(self, data: memoryview, endian: str, limits: DecodeLimits) -> None:
        self.data = data
        self.pos = 0
        self.end = len(data)
        self.endian = endian
        self.limits = limits

    def align(self, n: int) -> None:
        self.pos += -self.pos % n

    def take(self, n: int) -> memoryview:
        if n < 0 or self.pos + n > self.end:
            raise CdrError(f"message truncated: {n} bytes needed at offset {self.pos}")
        chunk = self.data[self.pos : self.pos + n]
        self.pos += n
        return chunk

    def count(self, min_size: int) -> int:
        self.align(4)
        (n,) = struct.unpack(self.endian + "I", self.take(4))
        if n > self.limits.max_sequence:
            raise CdrError(f"sequence of {n} elements (at most {self.limits.max_sequence})")
        if n * max(min_size, 1) > self.end - self.pos + 8:
            raise CdrError(f"sequence of {n} elements does not fit in the message")
        return int(n)

    def string(self) -> str:
        self.align(4)
        (n,) = struct.unpack(self.endian + "I", self.take(4))
        if n < 1 or n > self.limits.max_string:
            raise CdrError(f"string of {n} bytes (1 to {self.limits.max_string} allowed)")
        raw = self.take(n)
        if raw[-1] != 0:
            raise CdrError("string is not NUL-terminated")
        try:
            return bytes(raw[:-1]).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise CdrError(f"string is not UTF-8: {exc}") from exc


def _min_size(kind: Prim | type[Message] | Seq | Arr) -> int:
    """The fewest bytes one value of ``kind`` takes (a string: its 4-byte length + NUL)."""
    if isinstance(kind, Prim):
        return 5 if kind is STRING else kind.size
    if isinstance(kind, Arr):
        return kind.of.size * kind.length
    if isinstance(kind, Seq):
        return 4
    return _message_min_size(kind)


@_per_class
def _message_min_size(cls: type[Message]) -> int:
    """The fewest bytes a ``cls`` message takes."""
    return sum(_min_size(s.kind) for s in field_specs(cls))


def _get_message(reader: _Reader, cls: type[M]) -> M:
    plain = _plain(cls)
    if plain is not None:
        reader.align(plain[2])
        values = list(struct.unpack(reader.endian + plain[0], reader.take(plain[1])))
        return _build(cls, values, 0)[0]
    args = {spec.name: _get_field(reader, spec.kind) for spec in field_specs(cls)}
    return cls(**args)


def _get_field(reader: _Reader, kind: Prim | type[Message] | Seq | Arr) -> Any:
    if isinstance(kind, Prim):
        if kind is STRING:
            return reader.string()
        reader.align(kind.size)
        return struct.unpack(reader.endian + kind.code, reader.take(kind.size))[0]
    if isinstance(kind, Arr):
        reader.align(kind.of.size)
        raw = reader.take(kind.of.size * kind.length)
        return np.frombuffer(raw, dtype=reader.endian + kind.of.dtype).astype(kind.of.dtype)
    if isinstance(kind, Seq):
        inner = kind.of
        n = reader.count(_min_size(inner))
        if isinstance(inner, Prim):
            if inner is STRING:
                return tuple(reader.string() for _ in range(n))
            if n:
                reader.align(inner.size)
            raw = reader.take(inner.size * n)
            return np.frombuffer(raw, dtype=reader.endian + inner.dtype).astype(inner.dtype)
        plain = _plain(inner)
        if plain is not None and n:
            reader.align(plain[2])
            values = struct.unpack(f"{reader.endian}{plain[0] * n}", reader.take(plain[1] * n))
            flat = list(values)
            per = len(values) // n
            return tuple(_build(inner, flat, k * per)[0] for k in range(n))
        return tuple(_get_message(reader, inner) for _ in range(n))
    return _get_message(reader, kind)


def decode(cls: type[M], data: bytes | memoryview, limits: DecodeLimits | None = None) -> M:
    """Parse CDR ``data`` (with its encapsulation header) as a ``cls`` message.

    Raises:
        CdrError: If the data is too large, not plain CDR, truncated, or holds a sequence or
            string beyond ``limits`` (or longer than the bytes left).
    """
    bounds = limits if limits is not None else DecodeLimits()
    view = memoryview(data)
    if len(view) > bounds.max_bytes:
        raise CdrError(f"message of {len(view)} bytes (at most {bounds.max_bytes})")
    if len(view) < 4:
        raise CdrError("message shorter than its encapsulation header")
    kind = bytes(view[:2])
    if kind == _CDR_LE:
        endian = "<"
    elif kind == _CDR_BE:
        endian = ">"
    else:
        raise CdrError(f"unsupported encapsulation {kind.hex()} (plain CDR only, as ROS 2 sends)")
    reader = _Reader(view[4:], endian, bounds)
    try:
        return _get_message(reader, cls)
    except CdrError:
        raise
    except (struct.error, ValueError, TypeError) as exc:
        raise CdrError(f"malformed {cls.__name__}: {exc}") from exc
