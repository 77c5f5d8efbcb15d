"""``heyrobot bench assistants``: wall time and sequential round trips of the pipeline.

Queries from the paper's experiments are run through :class:`~heyrobot.assistants.Pipeline`
per route (update, new cost, perceive), with speculative execution (every route in one round
trip) and without (the paper's chain of assistants). For each route and mode the report gives
the median and 90th-percentile wall time of ``Pipeline.process`` end to end (the time until
the new behaviour is ready), the median number of sequential LLM round trips, how many
queries needed more than one, the LLM calls started per query (speculation starts calls whose
answer is discarded) with their tokens, and how many queries took the expected route.
``--delay`` adds a fixed latency to every LLM call, like a remote server, so the effect of the
round trips shows. Progress goes to stderr.

Tokens are the server's counts when it reports them (``usage``); otherwise (the offline
model) they are estimated as characters / 4 of the prompt text and of the answer's JSON,
images not counted, and the report says so.

The report ends with the speculation's coverage of the paper's battery: for every battery
prompt, whether the work of its expected route starts beside the Capability call. A
Capability answer outside what was started costs a second round trip.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import TypeVar

import numpy as np
from pydantic import BaseModel

from heyrobot.assistants import Pipeline, Route
from heyrobot.costs import Behavior, reference_spec
from heyrobot.errors import ConfigError
from heyrobot.llm import CallStats, LLMClient, Message
from heyrobot.llm_spec import from_spec, mask_spec

__all__ = [
    "QUERIES",
    "Coverage",
    "RouteResult",
    "add_arguments",
    "format_report",
    "run",
    "run_benchmark",
    "speculation_coverage",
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

CHARS_PER_TOKEN = 4.0
"""Characters per token of the estimate used when a backend reports no token counts."""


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
    """Median wall time of ``Pipeline.process`` [ms]: until the new behaviour is ready."""
    wall_ms_p90: float
    """90th percentile of the wall time [ms]."""
    round_trips_median: float
    """Median sequential LLM round trips."""
    over_one_trip: int
    """How many queries needed more than one sequential round trip."""
    llm_calls_mean: float
    """Mean LLM calls started per query (including discarded speculative ones)."""
    prompt_tokens_mean: float
    """Mean prompt tokens per query, over every call started."""
    completion_tokens_mean: float
    """Mean completion tokens per query, over every call started."""
    tokens_estimated: bool
    """Whether the tokens are estimated from characters (the backend reports none)."""


@dataclass(frozen=True, kw_only=True)
class Coverage:
    """How often the speculation starts the work of the route a battery prompt expects."""

    covered: int
    """Battery prompts whose expected route is started beside the Capability call."""
    total: int
    """Battery prompts checked."""
    missed: tuple[str, ...]
    """The others: ``"<case> (<route>)"``, each a second round trip when the Capability
    answer is the expected route."""


class _Metered:
    """Adds a fixed latency to every call of another client and measures every call."""

    def __init__(self, inner: LLMClient, delay_s: float) -> None:
        self._inner = inner
        self._delay_s = delay_s
        self._lock = threading.Condition()
        self._active = 0
        self.started = 0
        self.prompt_chars = 0
        self.answer_chars = 0

    @property
    def calls(self) -> Sequence[CallStats]:
        return self._inner.calls

    def complete(self, messages: Sequence[Message], response_model: type[T]) -> T:
        with self._lock:
            self._active += 1
            self.started += 1
            self.prompt_chars += sum(len(m.text) for m in messages)
        try:
            if self._delay_s:
                time.sleep(self._delay_s)
            answer = self._inner.complete(messages, response_model)
            with self._lock:
                self.answer_chars += len(answer.model_dump_json())
            return answer
        finally:
            with self._lock:
                self._active -= 1
                self._lock.notify_all()

    def wait_idle(self, timeout_s: float = 600.0) -> None:
        """Wait until no call is running (discarded speculative calls included)."""
        with self._lock:
            self._lock.wait_for(lambda: self._active == 0, timeout=timeout_s)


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


def _tokens(stats: Sequence[CallStats], chars: int, attr: str) -> tuple[float, bool]:
    """Tokens of ``stats`` (the backend's counts) or, if any is missing, ``chars`` / 4."""
    counts = [getattr(c, attr) for c in stats]
    if counts and all(isinstance(n, int) for n in counts):
        return float(sum(counts)), False
    return chars / CHARS_PER_TOKEN, True


def run_benchmark(
    *,
    llm: str = "stub",
    repeats: int = 5,
    delay_s: float = 0.0,
    progress: Callable[[str], object] | None = None,
) -> list[RouteResult]:
    """Run every route's queries ``repeats`` times in both modes.

    Args:
        llm: The backend spec.
        repeats: Runs of each query.
        delay_s: Latency added to every LLM call [s].
        progress: Called with a line of text after each pass over a route's queries.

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
    began_all = time.perf_counter()
    for speculative in (True, False):
        mode = "speculative" if speculative else "sequential"
        for route, queries in QUERIES.items():
            client = _Metered(from_spec(llm), delay_s)
            pipeline = Pipeline(client, speculative=speculative, image_source=lambda: image)
            pipeline.process(queries[0], start)  # warm up (imports, first compilations)
            client.wait_idle()
            walls: list[float] = []
            trips: list[int] = []
            calls: list[int] = []
            prompt_tokens: list[float] = []
            answer_tokens: list[float] = []
            estimated = False
            correct = 0
            try:
                for _ in range(repeats):
                    for query in queries:
                        pipeline.clear_history()
                        before = (client.started, client.prompt_chars, client.answer_chars)
                        stats_before = len(client.calls)
                        began = time.perf_counter()
                        result = pipeline.process(query, start)
                        walls.append(1000.0 * (time.perf_counter() - began))
                        client.wait_idle()  # discarded speculation ends before the next
                        trips.append(result.round_trips)
                        calls.append(client.started - before[0])
                        stats = client.calls[stats_before:]
                        tin, est_in = _tokens(
                            stats, client.prompt_chars - before[1], "prompt_tokens"
                        )
                        tout, est_out = _tokens(
                            stats, client.answer_chars - before[2], "completion_tokens"
                        )
                        prompt_tokens.append(tin)
                        answer_tokens.append(tout)
                        estimated = estimated or est_in or est_out
                        correct += result.route == route
                    if progress is not None:
                        progress(
                            f"  {mode} {route}: {len(walls)}/{repeats * len(queries)} queries, "
                            f"median {statistics.median(walls):.0f} ms "
                            f"({time.perf_counter() - began_all:.0f} s so far)\n"
                        )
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
                    over_one_trip=sum(t > 1 for t in trips),
                    llm_calls_mean=statistics.fmean(calls),
                    prompt_tokens_mean=statistics.fmean(prompt_tokens),
                    completion_tokens_mean=statistics.fmean(answer_tokens),
                    tokens_estimated=estimated,
                )
            )
    return results


def _battery_start(name: str) -> Behavior:
    if name in ("path", "goal"):
        return Behavior.default(name)  # type: ignore[arg-type]
    return Behavior.from_spec(reference_spec(name))


def speculation_coverage() -> Coverage:
    """Check the speculation against the paper's battery (no model is asked).

    The expected route of a Capability case is its criterion; the cost generation prompts
    expect a new cost, the weight retrieval prompts an update and the camera cases
    perception, each from the cost the battery starts them from.
    """
    from heyrobot.assistants import offline_client
    from heyrobot.experiments import battery

    expected_route: dict[str, Route] = {
        "cost_generation": "new_cost",
        "weight_retrieval": "update",
        "camera": "perceive",
    }
    pipeline = Pipeline(offline_client(), image_source=_camera_image)
    missed: list[str] = []
    cases = battery()
    for case in cases:
        route: Route = (
            case.expected  # type: ignore[assignment]
            if case.assistant == "capability"
            else expected_route[case.assistant]
        )
        if route not in pipeline.speculation(case.prompt, _battery_start(case.start)):
            missed.append(f"{case.key} ({route})")
    return Coverage(covered=len(cases) - len(missed), total=len(cases), missed=tuple(missed))


def format_report(
    results: Sequence[RouteResult],
    *,
    llm: str,
    delay_s: float,
    coverage: Coverage | None = None,
) -> str:
    """The figures as a small table."""
    estimated = any(r.tokens_estimated for r in results)
    lines = [
        f"Assistant pipeline benchmark: llm={llm}, added delay {1000 * delay_s:.0f} ms per call",
        f"  {'route':9} {'mode':11} {'n':>4} {'route ok':>9} {'median ms':>10} "
        f"{'p90 ms':>9} {'round trips':>12} {'>1 trip':>8} {'calls':>6} "
        f"{'tok in':>7} {'tok out':>8}",
    ]
    for r in results:
        mode = "speculative" if r.speculative else "sequential"
        lines.append(
            f"  {r.route:9} {mode:11} {r.queries:4d} {r.correct_route:4d}/{r.queries:<4d} "
            f"{r.wall_ms_median:10.1f} {r.wall_ms_p90:9.1f} {r.round_trips_median:12.1f} "
            f"{r.over_one_trip:8d} {r.llm_calls_mean:6.2f} {r.prompt_tokens_mean:7.0f} "
            f"{r.completion_tokens_mean:8.0f}"
        )
    lines.append(
        "  calls and tokens per query, over every call started (discarded speculation "
        "included)"
        + ("; tokens estimated as characters / 4, images not counted" if estimated else "")
    )
    if coverage is not None:
        head = (
            f"Speculation starts the expected route's work for {coverage.covered}/"
            f"{coverage.total} battery prompts"
        )
        lines.append(
            head
            + (
                "; a capability answer of the expected route costs a second round trip for "
                + ", ".join(coverage.missed)
                if coverage.missed
                else ": with capability answers of the expected routes, none needs a second "
                "round trip"
            )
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
    """Run the benchmark from parsed arguments, write the report to stdout (progress to
    stderr); exit code 0."""
    from heyrobot.cli._llm import check_llm

    check_llm(args.llm)  # a wrong key or address shows before the first query
    shown = mask_spec(args.llm)  # the credentials of a base URL never show
    sys.stderr.write(
        f"bench assistants: {sum(map(len, QUERIES.values()))} queries x {args.repeats} in "
        "two modes\n"
    )
    results = run_benchmark(
        llm=args.llm, repeats=args.repeats, delay_s=args.delay, progress=sys.stderr.write
    )
    coverage = speculation_coverage()
    sys.stdout.write(format_report(results, llm=shown, delay_s=args.delay, coverage=coverage))
    if args.json is not None:
        payload = {
            "llm": shown,
            "delay_s": args.delay,
            "routes": [asdict(r) for r in results],
            "coverage": asdict(coverage),
        }
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
    return 0
