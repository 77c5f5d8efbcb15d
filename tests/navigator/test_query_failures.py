"""Whatever a client raises, every query ends and the queue keeps going; callbacks run apart.

Regression tests: a ``BaseException`` from a client used to leave its query pending forever
(wall clock: every later query computed but never applied; simulated clock: the loop stalled
for ``wait_timeout_s``), done-callbacks ran on the single worker thread, and closing the
assistants during a query logged an "unexpected failure" traceback.
"""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Sequence
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from heyrobot import scenarios
from heyrobot.assistants import Pipeline
from heyrobot.assistants.offline import StubClient
from heyrobot.control import initial_behavior
from heyrobot.costs import CostLimits
from heyrobot.errors import HeyRobotError, ReconfigurationError
from heyrobot.llm import CallStats, Message
from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig
from heyrobot.task import Task


class _Custom(BaseException):
    """Not an Exception: what a careless client library might raise."""


class _RaisesOn:
    """The stub, but every call about a query containing ``word`` raises ``exc``."""

    def __init__(self, word: str, exc: BaseException) -> None:
        self.inner = StubClient()
        self.word = word
        self.exc = exc

    @property
    def calls(self) -> Sequence[CallStats]:
        return self.inner.calls

    def complete(self, messages: Sequence[Message], response_model: type[Any]) -> Any:
        if any(self.word in m.text for m in messages[-1:]):
            raise self.exc
        return self.inner.complete(messages, response_model)


def _heyrobot_threads() -> list[str]:
    return [t.name for t in threading.enumerate() if t.name.startswith("heyrobot-")]


@pytest.mark.parametrize(
    "exc",
    [asyncio.CancelledError(), SystemExit(3), KeyboardInterrupt(), _Custom("custom")],
    ids=["CancelledError", "SystemExit", "KeyboardInterrupt", "custom"],
)
def test_a_base_exception_fails_its_query_at_once_on_the_simulated_clock(
    exc: BaseException, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.ERROR, logger="heyrobot.navigator")
    config = NavigatorConfig(latency=FixedLatency(seconds=0.1), wait_timeout_s=30.0)
    llm = _RaisesOn("Faster", exc)
    with Navigator(scenarios.make("corridor", seed=1), llm=llm, config=config, seed=1) as nav:
        failing = nav.ask("Faster please.")
        later = nav.ask("Drive carefully.")
        started = time.monotonic()
        nav.run(max_time=1.0)
        # Not a stall of wait_timeout_s (30 s): the failure is known as soon as it happens.
        assert time.monotonic() - started < 15.0
        with pytest.raises(ReconfigurationError, match=type(exc).__name__) as info:
            failing.result(timeout=5)
        assert info.value.__cause__ is exc
        later.result(timeout=5)
        assert [q.status for q in nav.history] == ["failed", "applied"]
        assert type(exc).__name__ in (nav.history[0].error or "")
    # Said once, with the traceback, as an error (it is a bug in the client).
    assert any(type(exc).__name__ in r.getMessage() for r in caplog.records)


def test_a_base_exception_on_the_wall_clock_never_blocks_the_queries_behind_it() -> None:
    llm = _RaisesOn("Faster", asyncio.CancelledError())
    config = NavigatorConfig(clock="wall")
    with Navigator(scenarios.make("corridor", seed=1), llm=llm, config=config, seed=1) as nav:
        failing = nav.ask("Faster please.")
        later = nav.ask("Drive carefully.")
        with pytest.raises(ReconfigurationError):
            failing.result(timeout=20)
        later.result(timeout=20)
        nav.run(max_time=0.5)  # the next tick applies what is ready
        assert [q.status for q in nav.history] == ["failed", "applied"]
        assert nav.version == 1
    # No worker thread outlives close().
    deadline = time.monotonic() + 5.0
    while _heyrobot_threads() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert _heyrobot_threads() == []


_SLOW_CLIENT_RUN = """
import time
from heyrobot import scenarios
from heyrobot.assistants.offline import StubClient
from heyrobot.navigator import Navigator, NavigatorConfig

class Slow:
    def __init__(self):
        self.inner = StubClient()

    @property
    def calls(self):
        return self.inner.calls

    def complete(self, messages, response_model):
        time.sleep(120)  # a remote model that does not answer
        return self.inner.complete(messages, response_model)

config = NavigatorConfig(clock="wall")
with Navigator(scenarios.make("corridor", seed=1), llm=Slow(), config=config, seed=1) as nav:
    nav.ask("Drive faster.")
    print("running", flush=True)
    nav.run(max_time=600.0)
"""


def test_ctrl_c_stops_the_program_while_a_model_call_is_in_flight(tmp_path: Path) -> None:
    # Python delivers SIGINT to the main thread (here the control loop); neither the
    # worker nor the speculative pool may keep the interpreter alive until the call returns.
    script = tmp_path / "slow_chat.py"
    script.write_text(textwrap.dedent(_SLOW_CLIENT_RUN))
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with subprocess.Popen(
        [sys.executable, str(script)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    ) as child:
        try:
            assert child.stdout is not None
            assert child.stdout.readline().strip() == "running"
            time.sleep(0.5)  # the worker and the pool are inside the model's calls
            child.send_signal(signal.SIGINT)
            interrupted = time.monotonic()
            _, err = child.communicate(timeout=30)
            took = time.monotonic() - interrupted
        finally:
            if child.poll() is None:
                child.kill()
                child.communicate()
    assert "KeyboardInterrupt" in err
    assert child.returncode != 0
    assert took < 15.0  # not the 120 s of the model call


def test_a_callback_may_wait_for_a_follow_up_query() -> None:
    # A user chaining requests from a callback: the callback runs on the callback thread,
    # so the worker is free to process the follow-up the callback waits for.
    with Navigator(scenarios.make("corridor", seed=1), seed=1) as nav:
        seen: dict[str, Any] = {}
        chained = threading.Event()

        def then_slower(future: Future[Any]) -> None:
            seen["thread"] = threading.current_thread().name
            follow_up = nav.ask("Drive slower.")
            seen["follow_up"] = follow_up.result(timeout=20)
            chained.set()

        def raises(future: Future[Any]) -> None:
            raise RuntimeError("a broken callback (test)")

        first = nav.ask("Drive faster.")
        first.add_done_callback(raises)  # logged; the next callback still runs
        first.add_done_callback(then_slower)
        assert chained.wait(30)
        assert seen["thread"].startswith("heyrobot-callbacks")
        assert seen["follow_up"].query == "Drive slower."
        # A callback added to a future that is done already runs too (on the same thread).
        late = threading.Event()
        first.add_done_callback(lambda f: late.set())
        assert late.wait(10)


def test_callbacks_of_queries_cancelled_by_close_still_run() -> None:
    nav = Navigator(scenarios.make("corridor", seed=1), seed=1)
    called = threading.Event()
    future = nav.schedule("Drive slower.", at=100.0)
    future.add_done_callback(lambda f: called.set() if f.cancelled() else None)
    nav.close()
    assert called.wait(10)
    assert [q.status for q in nav.history] == []


def test_closing_the_assistants_during_a_query_is_never_an_unexpected_failure(
    caplog: pytest.LogCaptureFixture,
) -> None:
    # close() cancels the speculative calls that have not started; a query whose speculative
    # answer was cancelled used to die of CancelledError with an "unexpected failure"
    # traceback (about 4 trials in 10 hit the window here before the fix).
    caplog.set_level(logging.ERROR, logger="heyrobot")
    limits = CostLimits()
    behavior = initial_behavior(Task(path=np.array([[0.0, 0.0], [10.0, 0.0]])), limits)
    llm = StubClient()
    unexpected: list[BaseException] = []
    for trial in range(40):
        pipeline = Pipeline(llm, limits=limits)
        first_done, stop = threading.Event(), threading.Event()

        def work(
            pipeline: Pipeline = pipeline,
            first_done: threading.Event = first_done,
            stop: threading.Event = stop,
        ) -> None:
            while not stop.is_set():
                try:
                    pipeline.process("Drive carefully.", behavior)
                except HeyRobotError:
                    return
                except BaseException as exc:  # the test records anything else
                    unexpected.append(exc)
                    return
                first_done.set()

        thread = threading.Thread(target=work)
        thread.start()
        assert first_done.wait(10)
        time.sleep((trial % 7) * 3e-4)  # close at various points of the next query
        pipeline.close()
        stop.set()
        thread.join(10)
        assert not thread.is_alive()
    assert unexpected == []
    assert [r.getMessage() for r in caplog.records] == []


def test_the_daemon_pool_survives_whatever_a_call_raises_and_stops_cleanly() -> None:
    from heyrobot._threads import DaemonPool

    pool = DaemonPool(1, "heyrobot-test-pool")
    gate = threading.Event()
    failed = pool.submit(lambda: (_ for _ in ()).throw(_Custom("boom")))
    blocked = pool.submit(gate.wait, 10)
    queued = pool.submit(lambda: "never")
    with pytest.raises(_Custom):
        failed.result(timeout=10)
    assert all(t.daemon for t in threading.enumerate() if t.name.startswith("heyrobot-test-pool"))
    deadline = time.monotonic() + 10
    while not blocked.running() and time.monotonic() < deadline:
        time.sleep(0.01)
    pool.shutdown()  # does not wait for the call in flight; cancels what is queued
    assert queued.cancelled()
    with pytest.raises(RuntimeError):
        pool.submit(lambda: None)
    gate.set()
    assert blocked.result(timeout=10) is True


def test_a_pool_nobody_shut_down_ends_its_threads_when_it_is_dropped() -> None:
    # An owner that is never closed (a Pipeline left to the garbage collector) must not
    # leave its idle threads behind for the life of the process.
    import gc

    from heyrobot._threads import DaemonPool

    def use_and_drop() -> None:
        pool = DaemonPool(3, "heyrobot-dropped")
        assert [f.result(timeout=5) for f in [pool.submit(abs, -i) for i in range(6)]] == list(
            range(6)
        )

    use_and_drop()
    gc.collect()
    deadline = time.monotonic() + 5.0
    alive = ["x"]
    while alive and time.monotonic() < deadline:
        alive = [t.name for t in threading.enumerate() if t.name.startswith("heyrobot-dropped")]
        time.sleep(0.02)
    assert alive == []
