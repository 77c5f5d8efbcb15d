"""The default offline client, for code that needs a model when the caller gives none."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from heyrobot.llm.stub import StubClient

__all__ = ["offline_client"]


def offline_client() -> StubClient:
    """A new offline, deterministic client: the default model of the navigator, the gym
    policy and the benchmarks when no ``llm`` is given.

    The stub is imported on first use, so a module that only needs a default model does not
    depend on the offline backend (or, through it, on the assistants) at import time.

    Returns:
        A fresh :class:`~heyrobot.llm.stub.StubClient` with no delay.

    Example:
        >>> from heyrobot.llm import offline_client
        >>> offline_client().calls
        ()
    """
    from heyrobot.llm.stub import StubClient

    return StubClient()
