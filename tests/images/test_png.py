"""The neutral PNG codec: exact round trips, every filter type, and bounded decoding."""

from __future__ import annotations

import io
import struct
import time
import tracemalloc
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from heyrobot.errors import ImageError
from heyrobot.images import MAX_IMAGE_PIXELS, decode_png, encode_png


@settings(max_examples=40, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(1, 24), st.integers(1, 24), st.just(3))))
def test_round_trip_is_exact(image: np.ndarray) -> None:
    assert np.array_equal(decode_png(encode_png(image)), image)


@pytest.mark.parametrize("mode", ["RGB", "RGBA", "L", "LA", "P"])
def test_decodes_what_pillow_writes_with_its_adaptive_filters(mode: str) -> None:
    from PIL import Image

    rng = np.random.default_rng(3)
    # Smooth gradients plus noise: Pillow picks sub/up/average/Paeth filters per row.
    y, x = np.mgrid[0:37, 0:53]
    rgb = np.stack([x * 4, y * 6, (x + y) * 2], axis=-1) + rng.integers(0, 9, (37, 53, 3))
    picture = Image.fromarray(np.asarray(rgb % 256, dtype=np.uint8), "RGB").convert(mode)
    buffer = io.BytesIO()
    picture.save(buffer, format="PNG", optimize=False)
    expected = np.asarray(picture.convert("RGB"))
    assert np.array_equal(decode_png(buffer.getvalue()), expected)


def _png(width: int, height: int, idat: bytes, color_type: int = 2) -> bytes:
    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", width, height, 8, color_type, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")
    )


def test_a_header_claiming_a_huge_image_is_refused_before_inflating() -> None:
    started = time.perf_counter()
    with pytest.raises(ImageError, match="pixels"):
        decode_png(_png(100_000, 100_000, zlib.compress(b"\0" * 1000)))
    assert time.perf_counter() - started < 2.0  # inflating 10^10 pixels would take minutes


def test_a_decompression_bomb_inflates_only_what_the_header_announces() -> None:
    bomb = zlib.compress(b"\0" * (300 * 1024 * 1024), 9)  # 300 MB of zeros, ~300 KB
    side = int(MAX_IMAGE_PIXELS**0.5)
    tracemalloc.start()
    try:
        image = decode_png(_png(side, side, bomb, color_type=0))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert image.shape == (side, side, 3)
    assert peak < 120 * 1024 * 1024  # the announced image, not the 300 MB


@pytest.mark.parametrize(
    "data",
    [b"", b"GIF89a", b"\x89PNG\r\n\x1a\n", b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR", b"x" * 100],
)
def test_garbage_is_one_image_error(data: bytes) -> None:
    with pytest.raises(ImageError):
        decode_png(data)


def test_corrupt_pixel_data_is_one_image_error() -> None:
    with pytest.raises(ImageError):
        decode_png(_png(4, 4, b"not zlib at all"))
    with pytest.raises(ImageError, match="truncated"):
        decode_png(_png(64, 64, zlib.compress(b"\0" * 10)))
