"""A dependency-free PNG encoder (``zlib`` + ``struct``) for camera images."""

from __future__ import annotations

import struct
import zlib

import numpy as np
from numpy.typing import NDArray

from heyrobot.errors import ConfigError

__all__ = ["encode_png"]

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_COLOR_TYPES = {1: 0, 3: 2, 4: 6}  # channels -> PNG colour type (grey, RGB, RGBA)


def _chunk(kind: bytes, data: bytes) -> bytes:
    crc = zlib.crc32(kind + data) & 0xFFFFFFFF
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def encode_png(image: NDArray[np.uint8], *, level: int = 6) -> bytes:
    """Encode an 8-bit image as PNG bytes.

    Args:
        image: ``uint8`` array of shape ``(H, W)`` (grey), ``(H, W, 3)`` (RGB) or
            ``(H, W, 4)`` (RGBA).
        level: zlib compression level, 0 (none) to 9 (smallest).

    Returns:
        The PNG file content.

    Raises:
        ConfigError: If the array is not ``uint8`` or has an unsupported shape.
    """
    array = np.asarray(image)
    if array.dtype != np.uint8:
        raise ConfigError(
            f"encode_png needs a uint8 image, got dtype {array.dtype}; "
            "convert with .astype(np.uint8)"
        )
    if array.ndim == 2:
        array = array[:, :, None]
    if (
        array.ndim != 3
        or array.shape[2] not in _COLOR_TYPES
        or array.shape[0] == 0
        or array.shape[1] == 0
    ):
        raise ConfigError(
            f"encode_png needs shape (H, W), (H, W, 3) or (H, W, 4), got {np.shape(image)}"
        )
    if not 0 <= level <= 9:
        raise ConfigError(f"compression level must be in 0..9, got {level}")
    height, width, channels = array.shape
    rows = np.ascontiguousarray(array).reshape(height, width * channels)
    # Filter type 0 (none) in front of every scanline.
    raw = np.concatenate([np.zeros((height, 1), dtype=np.uint8), rows], axis=1).tobytes()
    header = struct.pack(">IIBBBBB", width, height, 8, _COLOR_TYPES[channels], 0, 0, 0)
    return b"".join(
        [
            _SIGNATURE,
            _chunk(b"IHDR", header),
            _chunk(b"IDAT", zlib.compress(raw, level)),
            _chunk(b"IEND", b""),
        ]
    )
