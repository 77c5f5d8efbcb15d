"""``heyrobot bench assistants``: wall time and sequential round trips of the pipeline.

Queries from the paper's experiments are run through :class:`~heyrobot.assistants.Pipeline`
per route (update, new cost, perceive), with and without speculative execution. For each
route and mode the report gives the median and 90th-percentile wall time of
``Pipeline.process`` end to end, the median number of sequential LLM round trips, the LLM
calls made (speculation makes more calls than it uses) and how many queries took the
expected route. ``--delay`` adds a fixed latency to every LLM call, like a remote server, so
the effect of the round trips shows.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TypeVar

import numpy as np
from pydantic import BaseModel

from heyrobot.assistants import Pipeline, Route
from heyrobot.costs import Behavior
from heyrobot.errors import ConfigError
from heyrobot.llm import CallStats, LLMClient, Message
from heyrobot.llm_spec import from_spec, mask_spec

__all__ = [
    "QUERIES",
    "RouteResult",
    "add_arguments",
    "format_report",
    "run",
    "run_benchmark",
]

T = TypeVar("T", bound=BaseModel)

QUERIES: dict[Route, tuple[str, ...]] = {
    "update": (
        "Be faster.",
        "Drive carefully.",
        "Be smoother.",
        "Stick to the path.",
        "You can rotate more.",
        "You are navigating through a hospital.",
        "You are navigating through a factory without humans.",
    ),
    "new_cost": (
        "Reach the goal.",
        "Follow the closest human.",
        "Maximize the distance to the closest human.",
        "Go to the goal while keeping a safe distance from humans.",
        "Try to keep a distance of at least 1.5m from pedestrians.",
    ),
    "perceive": ("Adapt to the environment.", "Perceive the scenario."),
}
"""The benchmark queries, by the route they should take from J_path."""


@dataclass(frozen=True, kw_only=True)
class RouteResult:
    """Figures of one route in one mode."""

    route: str
    """The expected route."""
    speculative: bool
    """Whether speculative execution was on."""
    queries: int
    """Number of ``process`` calls measured."""
    correct_route: int
    """How many took the expected route."""
    wall_ms_median: float
    """Median wall time of ``Pipeline.process`` [ms]."""
    wall_ms_p90: float
    """90th percentile of the wall time [ms]."""
    round_trips_median: float
    """Median sequential LLM round trips."""
    llm_calls_mean: float
    """Mean LLM calls per query (including discarded speculative ones)."""


class _Delayed:
    """Adds a fixed latency to every call of another client."""

    def __init__(self, inner: LLMClient, delay_s: float) -> None:
        self._inner = inner
        self._delay_s = delay_s

    @property
    def calls(self) -> Sequence[CallStats]:
        return self._inner.calls

    def complete(self, messages: Sequence[Message], response_model: type[T]) -> T:
        time.sleep(self._delay_s)
        return self._inner.complete(messages, response_model)


def _camera_image() -> bytes:
    """A forward view down a 3 m corridor with five pedestrians, from the simulator."""
    from heyrobot.robots.sim import CameraConfig, encode_png, render_view

    walls = np.array([[[-5.0, -1.5], [40.0, -1.5]], [[-5.0, 1.5], [40.0, 1.5]]])
    people = np.array([[3.0, 0.6], [5.0, -0.7], [7.5, 0.2], [9.0, -0.9], [11.0, 0.8]])
    image = render_view(
        CameraConfig(),
        (0.0, 0.0, 0.0),
        walls,
        np.full(2, 2.5),
        np.tile([205.0, 195.0, 175.0], (2, 1)),
        people,
        np.full(len(people), 0.3),
        np.arange(len(people), dtype=np.int64),
    )
    return encode_png(image)


def run_benchmark(
    *, llm: str = "stub", repeats: int = 5, delay_s: float = 0.0
) -> list[RouteResult]:
    """Run every route's queries ``repeats`` times in both modes.

    Raises:
        ConfigError: For a bad ``repeats`` or ``delay_s``, or an unknown ``llm`` spec.
    """
    if repeats < 1:
        raise ConfigError(f"repeats must be at least 1, got {repeats}")
    if not delay_s >= 0.0:
        raise ConfigError(f"delay must be >= 0, got {delay_s}")
    image = _camera_image()
    start = Behavior.default()
    results: list[RouteResult] = []
    for speculative in (True, False):
        for route, queries in QUERIES.items():
            base = from_spec(llm)
            client: LLMClient = _Delayed(base, delay_s) if delay_s else base
            pipeline = Pipeline(client, speculative=speculative, image_source=lambda: image)
            pipeline.process(queries[0], start)  # warm up (imports, first compilations)
            walls: list[float] = []
            trips: list[int] = []
            calls: list[int] = []
            correct = 0
            try:
                for _ in range(repeats):
                    for query in queries:
                        pipeline.clear_history()
                        began = time.perf_counter()
                        result = pipeline.process(query, start)
                        walls.append(1000.0 * (time.perf_counter() - began))
                        trips.append(result.round_trips)
                        calls.append(result.llm_calls)
                        correct += result.route == route
            finally:
                pipeline.close()
            walls.sort()
            results.append(
                RouteResult(
                    route=route,
                    speculative=speculative,
                    queries=len(walls),
                    correct_route=correct,
                    wall_ms_median=statistics.median(walls),
                    wall_ms_p90=walls[min(len(walls) - 1, int(0.9 * len(walls)))],
                    round_trips_median=statistics.median(trips),
                    llm_calls_mean=statistics.fmean(calls),
                )
            )
    return results


def format_report(results: Sequence[RouteResult], *, llm: str, delay_s: float) -> str:
    """The figures as a small table."""
    lines = [
        f"Assistant pipeline benchmark: llm={llm}, added delay {1000 * delay_s:.0f} ms per call",
        f"  {'route':9} {'mode':11} {'n':>4} {'route ok':>9} {'median ms':>10} "
        f"{'p90 ms':>9} {'round trips':>12} {'calls':>6}",
    ]
    for r in results:
        mode = "speculative" if r.speculative else "sequential"
        lines.append(
            f"  {r.route:9} {mode:11} {r.queries:4d} {r.correct_route:4d}/{r.queries:<4d} "
            f"{r.wall_ms_median:10.1f} {r.wall_ms_p90:9.1f} {r.round_trips_median:12.1f} "
            f"{r.llm_calls_mean:6.2f}"
        )
    return "\n".join(lines) + "\n"


MAX_REPEATS = 1000
"""Most runs of each query ``--repeats`` accepts."""
MAX_DELAY_S = 60.0
"""Longest added latency ``--delay`` accepts [s]."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the benchmark's options to ``parser``."""
    from heyrobot.cli._args import llm_spec, non_negative_float, output_file, positive_int
    from heyrobot.cli._llm import default_llm

    parser.add_argument(
        "--llm",
        type=llm_spec,
        default=default_llm(),
        metavar="SPEC",
        help="language model: stub, openai:MODEL[@BASE_URL] (default $HEYROBOT_LLM, else stub)",
    )
    parser.add_argument(
        "--repeats",
        type=positive_int(MAX_REPEATS),
        default=5,
        help=f"runs of each query, 1..{MAX_REPEATS} (default 5)",
    )
    parser.add_argument(
        "--delay",
        type=non_negative_float(MAX_DELAY_S),
        default=0.0,
        metavar="S",
        help=f"fixed latency added to every LLM call, 0..{MAX_DELAY_S:g} s (default 0)",
    )
    parser.add_argument(
        "--json",
        type=output_file,
        default=None,
        metavar="PATH",
        help="also write the figures as JSON (checked before the run)",
    )


def run(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments, write the report to stdout; exit code 0."""
    from heyrobot.cli._llm import check_llm

    check_llm(args.llm)  # a wrong key or address shows before the first query
    results = run_benchmark(llm=args.llm, repeats=args.repeats, delay_s=args.delay)
    shown = mask_spec(args.llm)  # the credentials of a base URL never show
    sys.stdout.write(format_report(results, llm=shown, delay_s=args.delay))
    if args.json is not None:
        payload = {
            "llm": shown,
            "delay_s": args.delay,
            "routes": [asdict(r) for r in results],
        }
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
    return 0
