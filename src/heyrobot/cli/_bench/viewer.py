"""``heyrobot bench viewer``: how fast the served Rerun web viewer loads a run and keeps up.

Two measurements, each in a fresh headless Chromium (:mod:`heyrobot.cli._bench.chromium`)
on 127.0.0.1, reading the viewer's own state (``window._handle.viewer_state()``: the loaded
range of every timeline) rather than screenshots:

- **load**: a recording served whole (``RerunRecorder(serve=True).log_episode``), the
  corridor demo's run of ``--max-time`` seconds, against the same viewer with only the
  first tick: the time from opening the page until the last tick is loaded, for both, and
  their difference (what the recording itself costs).
- **live**: the navigator on the wall clock with the served recorder and the browser open:
  twice a second, how old the newest tick the viewer holds is (wall time since it was
  planned). A viewer that keeps up stays within a fraction of a second; one that falls
  behind grows.

Software rendering (SwiftShader) on a machine shared with other jobs is slow to start (the
viewer's first frame takes seconds): compare the two load times, not one alone.
"""

from __future__ import annotations

import argparse
import json
import statistics
import threading
import time
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from heyrobot.cli._args import float_in, int_in, output_file, usage_errors

if TYPE_CHECKING:
    from heyrobot.navigator import Episode

CAUGHT_UP_S = 1.0
"""A viewer holding a tick this recent [s] has caught up with the live run."""

__all__ = ["LiveFigures", "LoadFigures", "add_arguments", "measure_live", "measure_load", "run"]


@dataclass(frozen=True, kw_only=True)
class LoadFigures:
    """One load measurement (seconds from opening the page)."""

    ticks: int
    """Ticks in the recording."""
    viewer_started_s: float
    """Until the viewer's handle exists (the page and the viewer's code loaded)."""
    loaded_s: float
    """Until the viewer holds the last tick."""


@dataclass(frozen=True, kw_only=True)
class LiveFigures:
    """The live measurement: how old the newest tick in the viewer is [s]."""

    caught_up_s: float
    """From opening the page until the viewer first held a tick less than
    :data:`CAUGHT_UP_S` old (its start-up, and working through the ticks that came
    meanwhile); NaN when it did not within the start-up allowance."""
    ticks: int
    """Ticks planned while the viewer watched."""
    samples: int
    """Polls of the viewer's state."""
    lag_median_s: float
    lag_p95_s: float
    lag_max_s: float
    catch_up_s: float
    """After the run's last tick, until the viewer holds it."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    parser.add_argument(
        "--max-time", type=float_in(1.0, 600.0), default=30.0, help="robot time of the run (30)"
    )
    parser.add_argument(
        "--live-time", type=float_in(0.0, 600.0), default=20.0, help="live run [s] (20; 0: skip)"
    )
    parser.add_argument("--width", type=int_in(320, 4096), default=1280, help="window width")
    parser.add_argument("--height", type=int_in(240, 4096), default=800, help="window height")
    parser.add_argument("--json", type=output_file, metavar="PATH", help="write the figures")


def _page(recorder: Any) -> str:
    """The served viewer's address, drawn with WebGL (SwiftShader in headless Chromium)."""
    if not recorder.viewer_url:
        raise RuntimeError("the recorder serves no web viewer")
    return f"{recorder.viewer_url}&renderer=webgl"


def _viewer_ticks(browser: Any) -> tuple[int, int] | None:
    from heyrobot.cli._bench.chromium import timeline_ranges

    state = browser.evaluate("window._handle ? Array.from(window._handle.viewer_state()) : null")
    if not state:
        return None
    return timeline_ranges(bytes(state)).get("tick")


def _wait_handle(browser: Any, deadline: float) -> float:
    while not browser.evaluate("!!window._handle"):
        if time.monotonic() > deadline:
            raise TimeoutError("the web viewer did not start")
        time.sleep(0.05)
    return float(time.monotonic() - browser.started)


def measure_load(
    episode: Episode, *, width: int = 1280, height: int = 800, timeout_s: float = 180.0
) -> LoadFigures:
    """Serve ``episode`` whole and time the viewer until it holds the last tick."""
    from heyrobot.cli._bench.chromium import HeadlessChromium
    from heyrobot.viz import RerunRecorder

    recorder = RerunRecorder(serve=True)
    try:
        recorder.log_episode(episode)
        recorder.close()
        last = len(episode.ticks) - 1
        with HeadlessChromium(_page(recorder), width=width, height=height) as b:
            deadline = time.monotonic() + timeout_s
            started = _wait_handle(b, deadline)
            while True:
                ticks = _viewer_ticks(b)
                if ticks is not None and ticks[1] >= last:
                    break
                if time.monotonic() > deadline:
                    raise TimeoutError(f"the viewer held ticks {ticks} of {last + 1} at the end")
                time.sleep(0.05)
            loaded = time.monotonic() - b.started
    finally:
        recorder.shutdown()
    return LoadFigures(ticks=last + 1, viewer_started_s=started, loaded_s=loaded)


def measure_live(
    seconds: float,
    *,
    width: int = 1280,
    height: int = 800,
    start_up_s: float = 120.0,
    timeout_s: float = 60.0,
) -> LiveFigures:
    """Drive the corridor on the wall clock while the viewer watches: first until the viewer
    has caught up with the run (it starts late on a slow machine and works through what came
    meanwhile; at most ``start_up_s``), then ``seconds`` more, polling twice a second."""
    from heyrobot import Navigator, scenarios
    from heyrobot.cli._bench.chromium import HeadlessChromium
    from heyrobot.navigator import NavigatorConfig
    from heyrobot.viz import RerunRecorder

    recorder = RerunRecorder(serve=True)
    planned: list[float] = []  # wall time of each tick, by index
    lags: list[float] = []
    caught_up: float | None = None
    try:
        # A corridor long enough for the measurement (the robot drives at about 2 m/s).
        length = 100.0 + 3.0 * (seconds + start_up_s)
        robot = scenarios.make(
            "corridor", seed=0, length=length, path_length=length - 5.0, max_time=3600.0
        )
        nav = Navigator(robot, seed=0, recorder=recorder, config=NavigatorConfig(clock="wall"))
        with nav, HeadlessChromium(_page(recorder), width=width, height=height) as b:
            _wait_handle(b, time.monotonic() + timeout_s)
            nav.schedule("Drive carefully.", at=2.0)
            runner = threading.Thread(
                target=nav.run,
                kwargs={"max_time": 3600.0, "on_tick": lambda _: planned.append(time.monotonic())},
                name="heyrobot-bench-live",
                daemon=True,
            )
            runner.start()
            give_up = time.monotonic() + start_up_s
            end = None
            while runner.is_alive():
                time.sleep(0.5)
                now = time.monotonic()
                ticks = _viewer_ticks(b)
                lag = None if ticks is None or ticks[1] >= len(planned) else now - planned[ticks[1]]
                if end is None:  # the window of `seconds` starts once, not at every poll
                    if lag is not None and lag < CAUGHT_UP_S:
                        caught_up, end = now - b.started, now + seconds
                    elif now > give_up:
                        end = now + seconds  # measure how far behind it stays
                if end is not None:
                    if lag is not None:
                        lags.append(lag)
                    if now >= end:
                        break
            nav.stop()
            runner.join(timeout=30.0)
            stopped = time.monotonic()
            catch_up = float("nan")
            while time.monotonic() < stopped + timeout_s:
                ticks = _viewer_ticks(b)
                if ticks is not None and ticks[1] >= len(planned) - 1:
                    catch_up = time.monotonic() - stopped
                    break
                time.sleep(0.05)
    finally:
        recorder.shutdown()
    ordered = sorted(lags) or [float("nan")]
    return LiveFigures(
        caught_up_s=float("nan") if caught_up is None else caught_up,
        ticks=len(planned),
        samples=len(lags),
        lag_median_s=statistics.median(ordered),
        lag_p95_s=ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))],
        lag_max_s=ordered[-1],
        catch_up_s=catch_up,
    )


def _demo_episode(max_time: float) -> Episode:
    from heyrobot import Navigator, scenarios

    with Navigator(scenarios.make("corridor", seed=0), seed=0) as nav:
        nav.schedule("Drive carefully.", at=min(2.0, max_time / 2))
        return nav.run(max_time=max_time)


def run(args: argparse.Namespace) -> int:
    """Measure and print the figures."""
    from heyrobot.cli._bench.chromium import find_chromium

    with usage_errors(args):
        from heyrobot.errors import ConfigError
        from heyrobot.viz import require_rerun

        require_rerun()
        if find_chromium() is None:
            raise ConfigError(
                "the viewer benchmark needs Chromium (Debian: apt-get install chromium)"
            )
    from heyrobot.navigator import Episode

    episode = _demo_episode(float(args.max_time))
    first = Episode(
        ticks=tuple(episode.ticks[:1]),
        queries=(),
        dt=episode.dt,
        path=episode.path,
        goal=episode.goal,
        robot_radius=episode.robot_radius,
        success=None,
        walls=episode.walls,
    )
    size = {"width": args.width, "height": args.height}
    base = measure_load(first, **size)
    full = measure_load(episode, **size)
    print(
        f"load: the viewer started {full.viewer_started_s:.1f} s after the page opened; a "
        f"{full.ticks}-tick recording ({episode.ticks[-1].time:.0f} s) was loaded "
        f"{full.loaded_s:.1f} s after, one tick {base.loaded_s:.1f} s: the recording itself "
        f"took {full.loaded_s - base.loaded_s:+.1f} s"
    )
    figures: dict[str, Any] = {"load_one_tick": asdict(base), "load": asdict(full)}
    if args.live_time > 0:
        live = measure_live(float(args.live_time), **size)
        start = (
            f"the viewer caught up with the run {live.caught_up_s:.1f} s after the page opened"
            if live.caught_up_s == live.caught_up_s  # not NaN
            else "the viewer did not catch up with the run within the start-up allowance"
        )
        print(
            f"live: {start}; then the newest tick it held was {live.lag_median_s:.2f} s old "
            f"(median), {live.lag_p95_s:.2f} s (p95), {live.lag_max_s:.2f} s (max) over "
            f"{live.samples} polls ({live.ticks} ticks on the wall clock in all); it held the "
            f"last tick {live.catch_up_s:.2f} s after the run ended"
        )
        figures["live"] = asdict(live)
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0
