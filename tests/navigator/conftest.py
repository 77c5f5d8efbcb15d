"""Fixtures for the navigator tests: small scenarios and wrapping LLM clients."""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Any

import pytest

from heyrobot.assistants.offline import StubClient
from heyrobot.errors import LLMConnectionError
from heyrobot.llm import CallStats, Message


class DelayedClient:
    """The stub, answering after a fixed wall-time delay (a slow remote model)."""

    def __init__(self, delay_s: float) -> None:
        self.inner = StubClient()
        self.delay_s = delay_s
        self.threads: list[str] = []
        self._lock = threading.Lock()

    @property
    def calls(self) -> Sequence[CallStats]:
        return self.inner.calls

    def complete(self, messages: Sequence[Message], response_model: type[Any]) -> Any:
        with self._lock:
            self.threads.append(threading.current_thread().name)
        time.sleep(self.delay_s)
        return self.inner.complete(messages, response_model)


class FailingClient:
    """A model whose server is unreachable."""

    def __init__(self) -> None:
        self.attempts = 0

    @property
    def calls(self) -> Sequence[CallStats]:
        return ()

    def complete(self, messages: Sequence[Message], response_model: type[Any]) -> Any:
        self.attempts += 1
        raise LLMConnectionError("connection refused (test)")


@pytest.fixture
def delayed_client() -> type[DelayedClient]:
    return DelayedClient


@pytest.fixture
def failing_client() -> FailingClient:
    return FailingClient()
