"""``Navigator.hold`` brakes at once without a model; ``Navigator.cancel`` drops the requests
still waiting for their answer (a late answer is discarded, never the base of the next)."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from concurrent.futures import CancelledError
from typing import Any

import pytest

from heyrobot import Navigator, scenarios
from heyrobot.assistants.offline import StubClient
from heyrobot.llm import CallStats, Message
from heyrobot.navigator import NavigatorConfig


class GatedClient:
    """The stub, answering only once the test opens the gate (a model still thinking)."""

    def __init__(self) -> None:
        self.inner = StubClient()
        self.gate = threading.Event()
        self.asked = threading.Event()

    @property
    def calls(self) -> Sequence[CallStats]:
        return self.inner.calls

    def complete(self, messages: Sequence[Message], response_model: type[Any]) -> Any:
        self.asked.set()
        self.gate.wait(30.0)
        return self.inner.complete(messages, response_model)


def test_hold_brakes_now_and_keeps_the_behaviour_and_task() -> None:
    with Navigator(scenarios.make("corridor", seed=1), seed=1) as nav:
        nav.run(max_time=2.0)
        moving = nav.observation.robot.v
        assert moving > 0.5
        behavior, task, version = nav.behavior, nav.task, nav.version
        nav.hold()
        assert [nav.held] == [True]  # (a list: mypy would narrow the property for good)
        first = nav.step()
        assert first.status == "brake" and first.command.a < 0.0  # braking from this tick
        assert nav.last_plan is not None and "no task" in nav.last_plan.message
        for _ in range(15):
            record = nav.step()
        assert record.state.v == pytest.approx(0.0, abs=1e-6)
        assert record.faults == ()  # holding is not a fault
        assert (nav.behavior, nav.task, nav.version) == (behavior, task, version)
        nav.hold(False)
        assert [nav.held] == [False]
        for _ in range(10):
            record = nav.step()
        assert record.status == "optimal" and record.state.v > 0.2  # driving on


def test_cancel_drops_a_request_still_out_and_its_late_answer() -> None:
    client = GatedClient()
    config = NavigatorConfig(clock="wall")
    with Navigator(scenarios.make("corridor", seed=1), seed=1, llm=client, config=config) as nav:
        start = nav.behavior
        future = nav.ask("Drive carefully.")
        assert client.asked.wait(10.0)
        cancelled = nav.cancel()
        assert [record.text for record in cancelled] == ["Drive carefully."]
        assert cancelled[0].status == "cancelled" and cancelled[0].error
        assert future.cancelled()
        with pytest.raises(CancelledError):
            future.result(timeout=1.0)
        assert nav.cancel() == ()  # nothing left to cancel
        client.gate.set()  # the answer comes after all: discarded
        assert nav.wait_idle(10.0)
        for _ in range(3):
            nav.step()
        assert nav.version == 0 and nav.history[0].status == "cancelled"
        # The next request builds on the behaviour in effect, not on the cancelled one.
        quick = nav.ask("Drive quickly.")
        result = quick.result(timeout=30.0)
        assert result.previous.params == start.params  # not the slower, cancelled one
        for _ in range(3):
            nav.step()
        assert nav.history[-1].status == "applied" and nav.version == 1
