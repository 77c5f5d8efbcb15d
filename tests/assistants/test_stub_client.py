"""The stub backend as an LLMClient: protocol, statistics, errors, parser and PNG decoding."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest
from pydantic import BaseModel

from heyrobot.assistants import CapabilityAnswer, WeightAnswer
from heyrobot.assistants.offline import StubClient, analyse_image, decode_png, interpret_query
from heyrobot.errors import ConfigError, LLMRefusal
from heyrobot.llm import LLMClient, Message
from heyrobot.llm_spec import from_spec


def context_message(context: dict[str, object]) -> Message:
    return Message(role="user", text="Prompt.\n```context\n" + json.dumps(context) + "\n```\n")


def test_stub_is_an_llm_client_and_records_calls() -> None:
    client = from_spec("stub")
    assert isinstance(client, StubClient) and isinstance(client, LLMClient)
    message = context_message({"query": "Be faster.", "cost": {"terms": [], "params": []}})
    answer = client.complete([message], CapabilityAnswer)
    assert answer.route == "update"
    (stats,) = client.calls
    assert stats.model == "stub" and stats.response_model == "CapabilityAnswer"
    assert stats.attempts == 1 and stats.error is None and stats.latency_s < 0.05


def test_stub_reads_the_last_context_block() -> None:
    old = context_message({"query": "Be faster.", "cost": {}})
    new = context_message({"query": "Adapt to the environment.", "cost": {}})
    assert StubClient().complete([old, new], CapabilityAnswer).route == "perceive"


def test_stub_without_context_block_refuses_and_records_the_error() -> None:
    client = StubClient()
    with pytest.raises(LLMRefusal, match="context"):
        client.complete([Message(role="user", text="Hello")], CapabilityAnswer)
    assert client.calls[0].error == "LLMRefusal"


def test_stub_refuses_unknown_response_models() -> None:
    class Poem(BaseModel):
        verse: str

    with pytest.raises(LLMRefusal, match="Poem"):
        StubClient().complete([context_message({"query": "x"})], Poem)


def test_stub_rejects_negative_delay() -> None:
    with pytest.raises(ConfigError):
        StubClient(delay_s=-1.0)


def test_stub_weight_answer_rates_every_term() -> None:
    terms = [
        {"name": n, "template": n, "expr": None, "description": "", "rating": 5}
        for n in ("goal", "velocity", "acceleration", "angular_velocity")
    ]
    params = [{"name": "v_ref", "value": 2.0, "min": 0.0, "max": 3.0, "unit": "m/s"}]
    message = context_message(
        {"query": "Don't go so fast.", "cost": {"terms": terms, "params": params}}
    )
    answer = StubClient().complete([message], WeightAnswer)
    assert [r.term for r in answer.ratings] == [t["name"] for t in terms]
    assert answer.params[0].name == "v_ref" and answer.params[0].value < 2.0


@pytest.mark.parametrize(
    ("query", "field", "sign"),
    [
        ("Be faster.", "speed", 1),
        ("Don't go so fast.", "speed", -1),
        ("You're too slow.", "speed", 1),
        ("Not so fast!", "speed", -1),
        ("Avoid sudden movements.", "smooth", 1),
        ("Don't deviate from the path.", "path", 1),
        ("You may leave the path.", "path", -1),
        ("Rotate less.", "rotation", -1),
        ("You can rotate more.", "rotation", 1),
        ("Give people more space.", "distance", 1),
    ],
)
def test_polarity_and_negation(query: str, field: str, sign: int) -> None:
    assert getattr(interpret_query(query), field) * sign > 0


def test_intensity() -> None:
    mild = interpret_query("Go a bit faster.").speed
    plain = interpret_query("Go faster.").speed
    strong = interpret_query("Go much faster.").speed
    assert 0 < mild < plain < strong


@pytest.mark.parametrize(
    ("query", "speed", "distance"),
    [
        ("Keep 1.5m from people.", None, 1.5),
        ("Stay 80 cm away from pedestrians.", None, 0.8),
        ("Keep 2 meters from humans.", None, 2.0),
        ("Keep two metres from humans.", None, 2.0),
        ("Keep one and a half meters from people.", None, 1.5),
        ("Drive at 0.5 m/s.", 0.5, None),
        ("Drive at 3.6 km/h.", 1.0, None),
    ],
)
def test_quantities_with_units(query: str, speed: float | None, distance: float | None) -> None:
    features = interpret_query(query)
    assert features.speed_value == (None if speed is None else pytest.approx(speed))
    assert features.distance_value == (None if distance is None else pytest.approx(distance))


@pytest.mark.parametrize(
    ("query", "tasks"),
    [
        ("Follow the path.", {"path"}),
        ("Reach the goal.", {"goal"}),
        ("Follow the closest human.", {"follow"}),
        ("Maximize the distance to the closest human.", {"maximize"}),
        ("Minimize the distance to the closest human.", {"minimize"}),
        ("Go to the goal while keeping a safe distance from humans.", {"goal", "safe"}),
        ("Be faster.", set()),
    ],
)
def test_tasks(query: str, tasks: set[str]) -> None:
    assert interpret_query(query).tasks == tasks


def test_places_and_crowding() -> None:
    assert interpret_query("You are in a hospital.").speed < 0
    assert interpret_query("The warehouse is empty.").speed > 0
    assert interpret_query("A factory without humans.").crowd < 0
    assert interpret_query("A crowded mall.").crowd > 0
    assert interpret_query("Adapt to the environment.").perceive
    assert interpret_query("Adapt your speed: you are in a hospital.").concrete is not False


def _png(pixels: np.ndarray, filter_type: int) -> bytes:
    """A PNG whose every row uses ``filter_type`` (0-4), written by hand for the test."""
    h, w, c = pixels.shape
    raw = bytearray()
    prev = np.zeros(w * c, dtype=np.int32)
    for row in pixels.reshape(h, w * c).astype(np.int32):
        left = np.concatenate([np.zeros(c, dtype=np.int32), row[:-c]])
        up_left = np.concatenate([np.zeros(c, dtype=np.int32), prev[:-c]])
        if filter_type == 0:
            out = row
        elif filter_type == 1:
            out = row - left
        elif filter_type == 2:
            out = row - prev
        elif filter_type == 3:
            out = row - (left + prev) // 2
        else:
            p = left + prev - up_left
            pa, pb, pc = abs(p - left), abs(p - prev), abs(p - up_left)
            pred = np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, prev, up_left))
            out = row - pred
        raw += bytes([filter_type]) + bytes((out & 0xFF).astype(np.uint8))
        prev = row

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    color = {3: 2, 4: 6}[c]
    header = struct.pack(">IIBBBBB", w, h, 8, color, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(bytes(raw)))
        + chunk(b"IEND", b"")
    )


@pytest.mark.parametrize("filter_type", [0, 1, 2, 3, 4])
@pytest.mark.parametrize("channels", [3, 4])
def test_png_decoder_handles_every_filter(filter_type: int, channels: int) -> None:
    rng = np.random.default_rng(filter_type)
    pixels = rng.integers(0, 256, size=(7, 9, channels), dtype=np.uint8)
    decoded = decode_png(_png(pixels, filter_type))
    np.testing.assert_array_equal(decoded, pixels[:, :, :3])


def test_png_decoder_rejects_other_formats() -> None:
    with pytest.raises(LLMRefusal):
        decode_png(b"\xff\xd8\xff\xe0 not a png")


def test_camera_heuristic_counts_people_and_walls(camera_images: dict[str, bytes]) -> None:
    confined = analyse_image(decode_png(camera_images["confined_empty"]))
    crowded = analyse_image(decode_png(camera_images["open_crowded"]))
    assert confined.wall_sides > 0.5 and confined.pedestrians == 0
    assert crowded.wall_sides < 0.2 and crowded.pedestrians >= 4


def test_camera_heuristic_ignores_wide_furniture() -> None:
    from heyrobot.robots.sim import CameraConfig, encode_png, render_view

    crate = np.array([[[3.0, -1.0], [3.0, 1.0]]])  # a 2 m wide brown crate 3 m ahead
    image = render_view(
        CameraConfig(),
        (0.0, 0.0, 0.0),
        crate,
        np.array([0.8]),
        np.array([[150.0, 95.0, 55.0]]),
        np.zeros((0, 2)),
        np.zeros(0),
        np.zeros(0, dtype=np.int64),
    )
    stats = analyse_image(decode_png(encode_png(image)))
    assert stats.pedestrians == 0
