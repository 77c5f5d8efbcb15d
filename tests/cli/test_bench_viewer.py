"""``heyrobot bench viewer``'s live measurement ends on time when the viewer never catches up.

A unit test of the measuring loop: the browser is a stand-in whose viewer never holds a tick
(a viewer far behind the run); the navigator and the served recorder are the real ones. The
real browser runs in ``heyrobot bench viewer`` itself and in ``tests/viz/test_web_viewer.py``.
"""

from __future__ import annotations

import math
import time
from types import TracebackType
from typing import Any

import pytest

pytest.importorskip("rerun", reason="the served recorder needs rerun-sdk (extra viz)")

from heyrobot.cli._bench import chromium, viewer

GIVE_UP_S = 20.0
"""A measurement still going this long after it started has not ended on time [s]."""


class _Browser:
    """A page whose viewer has started but holds no tick."""

    def __init__(self, url: str, **_: Any) -> None:
        self.url = url
        self.started = time.monotonic()

    def evaluate(self, expression: str) -> Any:
        return True  # the viewer's handle exists

    def __enter__(self) -> _Browser:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        return None


@pytest.mark.slow  # a real navigator on the wall clock for a few seconds
def test_live_measurement_ends_after_the_start_up_allowance(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    started = time.monotonic()

    def nothing_held(browser: Any) -> tuple[int, int] | None:
        if time.monotonic() - started > GIVE_UP_S:
            raise RuntimeError(f"the live measurement still polls after {GIVE_UP_S:.0f} s")
        return None

    monkeypatch.setattr(chromium, "HeadlessChromium", _Browser)
    monkeypatch.setattr(viewer, "_viewer_ticks", nothing_held)
    figures = viewer.measure_live(1.0, start_up_s=1.0, timeout_s=1.0)
    elapsed = time.monotonic() - started
    # Start-up allowance (1 s), the window (1 s), the catch-up wait (1 s), polls of 0.5 s and
    # the navigator's start: well under GIVE_UP_S, which the old loop reached by moving the
    # window's end at every poll while the viewer was behind.
    assert elapsed < GIVE_UP_S
    assert math.isnan(figures.caught_up_s)
    assert figures.samples == 0  # the viewer never held a tick
    assert figures.ticks > 0
    assert math.isnan(figures.catch_up_s)
