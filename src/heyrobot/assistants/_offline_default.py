"""The default offline model, for code that needs a model when the caller gives none."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from heyrobot.assistants.offline import StubClient

__all__ = ["offline_client"]


def offline_client() -> StubClient:
    """A new offline, deterministic model: the default of the navigator, the gym policy and
    the benchmarks when no ``llm`` is given.

    The offline package is imported on first use, so a module that only needs a default model
    does not load it at import time.

    Returns:
        A fresh :class:`~heyrobot.assistants.offline.StubClient` with no delay.

    Example:
        >>> from heyrobot.assistants import offline_client
        >>> offline_client().calls
        ()
    """
    from heyrobot.assistants.offline import StubClient

    return StubClient()
