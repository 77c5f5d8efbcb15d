"""Speculative execution: round trips and wall time against a client that delays calls."""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence

import pytest

from heyrobot.assistants import Pipeline, Reconfiguration
from heyrobot.assistants.offline import StubClient
from heyrobot.costs import Behavior
from heyrobot.llm import CallStats, Message
from heyrobot.llm._types import T

# Every model call sleeps this long. Each upper time bound is the least time one more
# sequential round trip would take: it proves the concurrency and leaves a loaded machine
# almost a whole DELAY of overhead.
DELAY = 0.3


class CountingClient:
    """Answers with the stub after a fixed delay; counts calls and the peak concurrency."""

    def __init__(self, delay_s: float) -> None:
        self._inner = StubClient(delay_s=delay_s)
        self._lock = threading.Lock()
        self.active = 0
        self.peak = 0
        self.models: list[str] = []

    @property
    def calls(self) -> Sequence[CallStats]:
        return self._inner.calls

    def complete(self, messages: Sequence[Message], response_model: type[T]) -> T:
        with self._lock:
            self.active += 1
            self.peak = max(self.peak, self.active)
            self.models.append(response_model.__name__)
        try:
            return self._inner.complete(messages, response_model)
        finally:
            with self._lock:
                self.active -= 1


def run(
    query: str, *, speculative: bool, image: bytes | None = None
) -> tuple[Reconfiguration, CountingClient]:
    client = CountingClient(DELAY)
    source = (lambda: image) if image is not None else None
    with Pipeline(client, speculative=speculative, image_source=source) as pipeline:
        result = pipeline.process(query, Behavior.default())
    return result, client


def test_update_costs_one_round_trip_when_speculative() -> None:
    result, client = run("Be faster.", speculative=True)
    assert result.route == "update"
    assert result.round_trips == 1
    assert result.speculated == ("weight_retrieval",)
    assert client.peak == 2
    assert DELAY <= result.elapsed_s < 2 * DELAY


def test_update_costs_two_round_trips_without_speculation() -> None:
    result, client = run("Be faster.", speculative=False)
    assert result.round_trips == 2
    assert client.peak == 1
    assert result.elapsed_s >= 2 * DELAY
    assert client.models == ["CapabilityAnswer", "WeightAnswer"]


def test_new_cost_costs_one_round_trip_when_speculative() -> None:
    result, client = run("Follow the closest human.", speculative=True)
    assert result.route == "new_cost"
    assert result.round_trips == 1
    assert "cost_generation+weight_retrieval" in result.speculated
    assert client.peak == 3
    assert "CostAndWeightsAnswer" in client.models
    assert DELAY <= result.elapsed_s < 2 * DELAY


def test_new_cost_costs_three_round_trips_without_speculation() -> None:
    result, client = run("Follow the closest human.", speculative=False)
    assert result.round_trips == 3
    assert result.elapsed_s >= 3 * DELAY
    assert client.models == ["CapabilityAnswer", "CostGenerationAnswer", "WeightAnswer"]


def test_perception_costs_one_round_trip_when_speculative(
    camera_images: dict[str, bytes],
) -> None:
    image = camera_images["narrow_crowded"]
    result, client = run("Adapt to the environment.", speculative=True, image=image)
    assert result.route == "perceive"
    assert result.round_trips == 1
    assert "camera+weight_retrieval" in result.speculated
    assert "SceneAndWeightsAnswer" in client.models
    assert DELAY <= result.elapsed_s < 2 * DELAY


def test_perception_costs_three_round_trips_without_speculation(
    camera_images: dict[str, bytes],
) -> None:
    image = camera_images["narrow_crowded"]
    result, client = run("Adapt to the environment.", speculative=False, image=image)
    assert result.round_trips == 3
    assert result.elapsed_s >= 3 * DELAY
    assert client.models == ["CapabilityAnswer", "CameraAnswer", "WeightAnswer"]


def test_discarded_speculation_does_not_change_the_result() -> None:
    fast, _ = run("Be faster.", speculative=True)
    slow, _ = run("Be faster.", speculative=False)
    assert fast.behavior == slow.behavior
    assert fast.summary == slow.summary


def test_history_is_kept_and_shown_to_the_assistants() -> None:
    client = StubClient()
    pipeline = Pipeline(client)
    first = pipeline.process("Drive carefully.", Behavior.default())
    second = pipeline.process("Go to the goal.", first.behavior)
    assert pipeline.history == ("Drive carefully.", "Go to the goal.")
    # the earlier request still counts: the slow speed carries over to the new cost
    assert second.route == "new_cost"
    assert second.behavior.params["v_ref"] == pytest.approx(first.behavior.params["v_ref"])
    third = pipeline.process("Be faster.", second.behavior)
    assert third.behavior.params["v_ref"] > second.behavior.params["v_ref"]
    assert third.behavior.ratings["goal"] == second.behavior.ratings["goal"]


def test_stub_per_query_latency_is_small() -> None:
    pipeline = Pipeline(StubClient())
    pipeline.process("Be faster.", Behavior.default())  # warm up
    began = time.perf_counter()
    for _ in range(5):
        pipeline.process("Drive carefully.", Behavior.default())
    assert (time.perf_counter() - began) / 5 < 0.5  # generous; the benchmark reports ~ms
