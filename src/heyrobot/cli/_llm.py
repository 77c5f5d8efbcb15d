"""The language model on the command line: ``--llm``, ``--llm-timeout``, ``HEYROBOT_LLM``,
a check at start-up, a visible wait, and warnings shown once."""

from __future__ import annotations

import argparse
import logging
import os
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from heyrobot.cli._args import float_in, llm_spec
from heyrobot.errors import HeyRobotError

__all__ = [
    "LLM_ENV",
    "WarnOnce",
    "add_llm_options",
    "check_llm",
    "open_llm",
    "shown_spec",
    "waiting_notice",
]

LLM_ENV = "HEYROBOT_LLM"
"""Environment variable with the default ``--llm`` spec of every command."""
DEFAULT_TIMEOUT_S = 60.0
"""Default ``--llm-timeout``: total seconds per model call, retries included."""
CHECK_TIMEOUT_S = 10.0
"""At most this long for the start-up check."""


def default_llm() -> str:
    """``$HEYROBOT_LLM`` if set (and not blank), else ``"stub"``."""
    value = os.environ.get(LLM_ENV, "").strip()
    return value or "stub"


def add_llm_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--llm SPEC`` (default ``$HEYROBOT_LLM`` or ``stub``) and ``--llm-timeout``."""
    parser.add_argument(
        "--llm",
        type=llm_spec,
        default=default_llm(),
        metavar="SPEC",
        help=(
            "language model: stub (offline), openai:MODEL or openai:MODEL@BASE_URL "
            f"(default ${LLM_ENV}, else stub); checked with one cheap request at start-up"
        ),
    )
    parser.add_argument(
        "--llm-timeout",
        type=float_in(0.1, 3600.0),
        default=DEFAULT_TIMEOUT_S,
        metavar="SECONDS",
        help=f"total seconds per model call, retries included (default {DEFAULT_TIMEOUT_S:g})",
    )


def open_llm(args: argparse.Namespace, *, check: bool = True) -> Any:
    """The client ``--llm`` names, with ``--llm-timeout``, checked before the robot starts.

    Raises:
        HeyRobotError: One line saying what is wrong (missing key, refused connection,
            refused key, a model the server does not serve).
    """
    from heyrobot.llm_spec import from_spec

    spec = args.llm.strip()
    if spec == "stub":
        return from_spec(spec)
    timeout = float(args.llm_timeout)
    client = from_spec(spec, timeout=timeout)
    if check:
        _check(client, spec, min(CHECK_TIMEOUT_S, timeout))
    return client


def check_llm(spec: str) -> None:
    """Check the model a spec names (as :func:`open_llm` does) and close it again.

    For commands that build their own clients later, in worker processes (``reproduce``,
    ``bench assistants``): a wrong key or address shows before the run, not in every job.

    Raises:
        HeyRobotError: One line saying what is wrong.
    """
    from heyrobot.llm_spec import from_spec

    if spec.strip() == "stub":
        return
    client = from_spec(spec.strip())
    _check(client, spec.strip(), CHECK_TIMEOUT_S)
    close = getattr(client, "close", None)
    if callable(close):
        close()


def _check(client: Any, spec: str, timeout: float) -> None:
    """Run the client's start-up check, if it has one; on failure close it and re-raise."""
    probe: Callable[..., Any] | None = getattr(client, "check", None)
    if not callable(probe):
        return
    try:
        probe(timeout=timeout)
    except HeyRobotError as exc:
        close = getattr(client, "close", None)
        if callable(close):
            close()
        # The same error, its message prefixed: an error class may need more than a
        # message to be built again (LLMHTTPError's status_code).
        exc.args = (f"the language model {shown_spec(spec)!r} is not usable: {exc}",)
        raise exc from None


def shown_spec(spec: str) -> str:
    """``spec`` as it may be shown: the credentials of its base URL masked."""
    from heyrobot.llm_spec import mask_spec

    return mask_spec(spec)


@contextmanager
def waiting_notice(
    pending: Callable[[], float | None], *, after_s: float = 2.0, every_s: float = 5.0
) -> Iterator[None]:
    """Print ``waiting for the model (N s)`` on stderr while ``pending()`` says a request has
    been waiting that many seconds (``None``: nothing pending)."""
    stop = threading.Event()

    def watch() -> None:
        shown = 0.0
        while not stop.wait(0.5):
            waited = pending()
            if waited is None or waited < after_s:
                shown = 0.0
                continue
            if waited - shown >= every_s or shown == 0.0:
                shown = waited
                print(f"  waiting for the model ({waited:.0f} s)", file=sys.stderr, flush=True)

    thread = threading.Thread(target=watch, name="heyrobot-waiting", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=2.0)


class WarnOnce(logging.Filter):
    """Let each distinct warning through once per run (the rest are counted)."""

    def __init__(self) -> None:
        super().__init__()
        self._seen: set[tuple[str, str]] = set()
        self.suppressed = 0
        self._lock = threading.Lock()

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING or record.levelno >= logging.ERROR:
            return True
        key = (record.name, record.getMessage())
        with self._lock:
            if key in self._seen:
                self.suppressed += 1
                return False
            if len(self._seen) < 10_000:
                self._seen.add(key)
        return True
