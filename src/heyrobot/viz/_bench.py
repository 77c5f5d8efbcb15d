"""What recording with :class:`~heyrobot.viz.RerunRecorder` costs the control loop.

:func:`bench_recorder` drives the corridor twice on the simulated clock, once without and once
with a recorder writing an ``.rrd`` file, and measures (a) the time each ``Recorder.tick`` call
takes on the control thread and (b) the navigator's whole tick with and without recording.
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from heyrobot.errors import ConfigError

if TYPE_CHECKING:
    from heyrobot.mpc import Planner, PlannerFactory
    from heyrobot.navigator import QueryEvent, QueryRecord, SceneInfo, TickFrame

__all__ = ["RecorderBench", "bench_recorder"]


@dataclass(frozen=True, kw_only=True)
class RecorderBench:
    """The figures of :func:`bench_recorder` (times in milliseconds)."""

    ticks: int
    """Ticks of the recorded run."""
    tick_call_median_ms: float
    """Median time of one ``Recorder.tick`` call on the control thread."""
    tick_call_p95_ms: float
    """95th percentile of the same."""
    tick_call_max_ms: float
    """Slowest call."""
    step_median_ms: float
    """Median navigator tick (``TickRecord.tick_time_s``) without a recorder."""
    step_median_recorded_ms: float
    """Median navigator tick with the recorder (its logging thread running alongside)."""
    step_p95_ms: float
    """95th percentile of the tick without a recorder."""
    step_p95_recorded_ms: float
    """95th percentile of the tick with the recorder."""
    close_s: float
    """Time to drain the queue and finish the file after the run [s]."""
    dropped: int
    """Entries the recorder dropped (queue full)."""
    rrd_bytes: int
    """Size of the written recording."""

    def format(self) -> str:
        """The figures as a few lines of text."""
        return (
            f"recorder tick() on the control thread over {self.ticks} ticks: median "
            f"{self.tick_call_median_ms:.3f} ms, p95 {self.tick_call_p95_ms:.3f} ms, max "
            f"{self.tick_call_max_ms:.3f} ms\n"
            f"navigator tick without / with recording: median {self.step_median_ms:.2f} / "
            f"{self.step_median_recorded_ms:.2f} ms, p95 {self.step_p95_ms:.2f} / "
            f"{self.step_p95_recorded_ms:.2f} ms\n"
            f"after the run: {self.close_s:.2f} s to drain and close, {self.dropped} dropped, "
            f".rrd {self.rrd_bytes / 1e6:.2f} MB"
        )


class _Timed:
    """Forwards to a recorder and times its ``tick`` calls."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.times: list[float] = []

    def start(self, scene: SceneInfo) -> None:
        self.inner.start(scene)

    def tick(self, frame: TickFrame) -> None:
        started = time.perf_counter()
        self.inner.tick(frame)
        self.times.append(time.perf_counter() - started)

    def query(self, time_s: float, record: QueryRecord, event: QueryEvent) -> None:
        self.inner.query(time_s, record, event)

    def image(self, time_s: float, png: bytes) -> None:
        self.inner.image(time_s, png)

    def close(self) -> None:
        """Closing is measured by the caller."""


def bench_recorder(
    *,
    scenario: str = "corridor",
    seed: int = 0,
    max_time: float = 20.0,
    planner: Planner | PlannerFactory | None = None,
    clock: Literal["simulated", "wall"] = "simulated",
) -> RecorderBench:
    """Measure the recorder's cost on the control thread (see the module docs).

    Args:
        scenario: Scenario name.
        seed: Scenario seed.
        max_time: Robot time of each of the two runs [s].
        planner: The planner (as for the Navigator; T-MPC logs every candidate too);
            ``None``: the single MPC.
        clock: ``"simulated"`` runs as fast as the machine allows (the logging thread competes
            with the control loop all the time: the worst case); ``"wall"`` paces the loop at
            the robot's period, as on a real robot.

    Raises:
        MissingExtraError: If ``rerun-sdk`` is not installed.
        ConfigError: For a non-positive ``max_time``.
    """
    from heyrobot import scenarios
    from heyrobot.mpc import MPCConfig
    from heyrobot.navigator import Navigator, NavigatorConfig
    from heyrobot.viz._rerun import RerunRecorder

    if not (isinstance(max_time, (int, float)) and 0 < max_time < 3600):
        raise ConfigError(f"max_time must be in (0, 3600) s, got {max_time!r}")

    def run(recorder: Any) -> Any:
        robot = scenarios.make(scenario, seed=seed)
        mpc = MPCConfig(limits=robot.model.limits)
        with Navigator(
            robot,
            mpc=mpc,
            planner=planner,
            config=NavigatorConfig(clock=clock),
            seed=seed,
            recorder=recorder,
        ) as nav:
            nav.schedule("Drive carefully.", at=min(2.0, max_time / 2))
            return nav.run(max_time=max_time)

    baseline = run(None)
    with tempfile.TemporaryDirectory() as folder:
        target = os.path.join(folder, "bench.rrd")
        recorder = RerunRecorder(save=target)
        timed = _Timed(recorder)
        recorded = run(timed)
        started = time.perf_counter()
        recorder.close()
        close_s = time.perf_counter() - started
        size = os.path.getsize(target)
    calls = 1e3 * np.array(timed.times)
    base = 1e3 * np.array([t.tick_time_s for t in baseline.ticks])
    rec = 1e3 * np.array([t.tick_time_s for t in recorded.ticks])
    return RecorderBench(
        ticks=len(calls),
        tick_call_median_ms=float(np.median(calls)),
        tick_call_p95_ms=float(np.percentile(calls, 95)),
        tick_call_max_ms=float(calls.max()),
        step_median_ms=float(np.median(base)),
        step_median_recorded_ms=float(np.median(rec)),
        step_p95_ms=float(np.percentile(base, 95)),
        step_p95_recorded_ms=float(np.percentile(rec, 95)),
        close_s=close_s,
        dropped=recorder.dropped,
        rrd_bytes=size,
    )
