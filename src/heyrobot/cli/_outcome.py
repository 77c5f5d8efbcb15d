"""What became of a request, in one line each: shared by ``heyrobot demo`` and ``chat``.

A request that failed is printed once, when it fails: the command line reports every
request's end itself, so the navigator's own warning about it is held back (unless ``-v``),
and the reason is shown without the navigator's sentence around it.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from heyrobot.assistants import Reconfiguration

__all__ = [
    "NO_CHANGE",
    "changed_nothing",
    "failure_reason",
    "reports_query_failures",
    "result_line",
]

NO_CHANGE = "Changed nothing"
"""How the summary of a request that changed nothing starts (``docs/navigator.md``)."""
_WORKER_LOGGER = "heyrobot.navigator._worker"
_CLIENT_LOGGER = "heyrobot.llm"


def changed_nothing(result: Reconfiguration) -> bool:
    """Whether the request asked for the behaviour already in effect."""
    return result.summary.startswith(NO_CHANGE)


def failure_reason(text: str, error: str | None) -> str:
    """The reason a request failed, without the navigator's sentence that repeats the
    request (``"the query 'X' could not be applied; the behaviour is unchanged: ..."``)."""
    if not error:
        return "no reason given"
    prefix = f"the query {text!r} could not be applied; the behaviour is unchanged: "
    if error.startswith(prefix):
        return error[len(prefix) :]
    named = f"the query {text!r} "
    if error.startswith(named):
        return "it " + error[len(named) :]
    return error


def result_line(text: str, result: Reconfiguration) -> str:
    """One line for a request whose answer came: what it changed, or that it changed
    nothing."""
    took = f"{result.elapsed_s:.2f} s"
    if changed_nothing(result):
        rest = result.summary[len(NO_CHANGE) :].lstrip(" :.")
        note = rest.split(". ", 1)[1] if rest.startswith("the requested behaviour") else rest
        return f"{text!r} changed nothing ({result.route}, {took}): {note}".rstrip(": ")
    return f"{text!r} -> {result.route} in {took}: {result.summary}"


class _HoldBack(logging.Filter):
    """Holds back the navigator's warning about a failed request and the model client's
    notes about a retry (the command shows the wait and prints the request's end)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno != logging.WARNING:
            return True
        if record.name == _WORKER_LOGGER:
            return False
        retry = isinstance(record.msg, str) and record.msg.startswith("attempt ")
        return not (record.name.startswith(_CLIENT_LOGGER) and retry)


@contextlib.contextmanager
def reports_query_failures() -> Iterator[None]:
    """While inside, the command prints every request's end: the navigator's warning about a
    failed request and the client's retry notes are held back (at the default verbosity),
    so a failure shows once."""
    root = logging.getLogger()
    if root.getEffectiveLevel() < logging.WARNING:  # -v: every log line is wanted
        yield
        return
    hold = _HoldBack()
    handlers = list(root.handlers)
    for handler in handlers:
        handler.addFilter(hold)
    try:
        yield
    finally:
        for handler in handlers:
            handler.removeFilter(hold)
