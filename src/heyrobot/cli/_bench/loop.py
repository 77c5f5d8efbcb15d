"""``heyrobot bench loop``: wall-clock tick gaps while the worker is busy.

The control loop must keep its period whatever the reconfiguration worker does. This
benchmark drives a :class:`~heyrobot.navigator.Navigator` on the wall clock (period 0.1 s)
and times the gap between consecutive tick starts in three phases:

* ``idle``: nothing asked (the reference);
* ``hostile_answers``: queries answered by a model server on loopback whose every answer is
  the worst text the answer parser can be given: a Markdown fence followed by spaces up to
  the answer size limit (this once made the parser backtrack for seconds while holding the
  GIL); each query fails after its retries and the robot keeps its behaviour;
* ``rebuilds``: queries that change the cost structure, so the worker builds a new solver
  (or, with ``--planner tmpc``, several) while the loop runs.

It prints the median, 99th percentile and maximum gap per phase; the target is a maximum
below 0.2 s on a 2-core machine, 0.12 s at the paper's settings (``--preset paper``:
``paper_corridor``, N = 30 and dt = 0.2 s, the authors' T-MPC).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any, Literal

import numpy as np

from heyrobot.errors import ConfigError, HeyRobotError

__all__ = ["add_arguments", "hostile_answer_server", "measure", "run", "worst_answer_text"]

PHASES = ("idle", "hostile_answers", "rebuilds")
_REBUILD_QUERIES = (
    "Follow the closest human.",
    "Follow the path again.",
    "Keep at least 1.5 m from pedestrians.",
    "Follow the path again.",
)


def worst_answer_text() -> str:
    """The worst answer text for the parser: a fence and spaces, up to the size limit."""
    from heyrobot.llm import MAX_ANSWER_CHARS

    limit = int(MAX_ANSWER_CHARS)
    return "```" + " " * (limit - 3)


class _HostileHandler(BaseHTTPRequestHandler):
    """Answers every chat-completions request with :func:`worst_answer_text`."""

    body: bytes = b""

    def do_POST(self) -> None:
        length = int(self.headers.get("Content-Length") or 0)
        remaining = length
        while remaining > 0:  # drain the request
            chunk = self.rfile.read(min(remaining, 65536))
            if not chunk:
                break
            remaining -= len(chunk)
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(self.body)))
        self.end_headers()
        self.wfile.write(self.body)

    def log_message(self, format: str, *args: Any) -> None:
        return


@contextmanager
def hostile_answer_server() -> Iterator[str]:
    """A chat-completions server on 127.0.0.1 that always sends the worst answer.

    Yields:
        Its base URL (``http://127.0.0.1:PORT/v1``).
    """
    envelope = {
        "id": "bench",
        "object": "chat.completion",
        "model": "hostile",
        "choices": [
            {
                "index": 0,
                "finish_reason": "stop",
                "message": {"role": "assistant", "content": worst_answer_text()},
            }
        ],
    }
    handler = type("Handler", (_HostileHandler,), {"body": json.dumps(envelope).encode()})
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, name="hostile-llm", daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/v1"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


def _gaps(starts: list[float]) -> dict[str, float]:
    gaps = np.diff(np.asarray(starts, dtype=float))
    if gaps.size == 0:
        return {"ticks": float(len(starts)), "median_s": 0.0, "p99_s": 0.0, "max_s": 0.0}
    return {
        "ticks": float(len(starts)),
        "median_s": float(np.median(gaps)),
        "p99_s": float(np.percentile(gaps, 99)),
        "max_s": float(gaps.max()),
    }


def _phase(
    phase: str,
    *,
    planner: Literal["single", "tmpc"],
    seconds: float,
    seed: int,
    base_url: str | None,
    preset: Literal["default", "paper"] = "default",
) -> dict[str, Any]:
    from heyrobot import scenarios
    from heyrobot.llm import LLMClient, OpenAIClient
    from heyrobot.navigator import Navigator, NavigatorConfig

    llm: LLMClient | None = None
    if phase == "hostile_answers":
        llm = OpenAIClient(
            model="hostile",
            base_url=base_url,
            api_key="",
            timeout=5.0,
            max_retries=0,
            response_format="json_object",
        )
    queries: tuple[str, ...] = ()
    if phase == "hostile_answers":
        queries = ("Drive carefully.",) * 1000
    elif phase == "rebuilds":
        queries = _REBUILD_QUERIES * 100
    starts: list[float] = []
    outcomes = {"applied": 0, "failed": 0}
    config = NavigatorConfig(clock="wall", max_retries=2)
    from heyrobot.cli._args import planner_factory

    factory: Any = planner_factory(planner)
    mpc = None
    if preset == "paper":
        # The paper's setup: its corridor, N = 30 and dt = 0.2 s, the authors' T-MPC++.
        from heyrobot.experiments import paper_mpc_config, paper_planner

        robot = scenarios.make("paper_corridor", seed=seed)
        mpc = paper_mpc_config()
        factory = paper_planner() if planner == "tmpc" else factory
    else:
        robot = scenarios.make("corridor", seed=seed)
    with Navigator(robot, llm=llm, mpc=mpc, planner=factory, config=config, seed=seed) as nav:
        done = threading.Event()

        def ask_in_turn() -> None:
            for text in queries:
                if done.is_set():
                    return
                try:
                    nav.ask(text).result(timeout=60)
                    outcomes["applied"] += 1
                except HeyRobotError:
                    outcomes["failed"] += 1
                except Exception:  # a future cancelled when the navigator closes
                    return

        asker = threading.Thread(target=ask_in_turn, name="bench-asker", daemon=True)
        asker.start()
        try:
            nav.run(max_time=seconds, on_tick=lambda _record: starts.append(time.monotonic()))
        finally:
            done.set()
        calls = len(llm.calls) if llm is not None else 0
    asker.join(timeout=60)
    result: dict[str, Any] = {"phase": phase, **_gaps(starts), "model_calls": calls}
    result.update(outcomes)
    return result


def measure(
    *,
    planner: Literal["single", "tmpc"] = "single",
    seconds: float = 8.0,
    seed: int = 1,
    preset: Literal["default", "paper"] = "default",
) -> dict[str, Any]:
    """Time the tick gaps of a wall-clock navigator in each phase.

    Args:
        planner: ``"single"`` or ``"tmpc"``.
        seconds: Wall time per phase [s].
        seed: Scenario seed.
        preset: ``"default"`` (the ``corridor`` scenario, the navigator's default MPC) or
            ``"paper"`` (``paper_corridor``, :func:`~heyrobot.experiments.paper_mpc_config`
            and, for ``tmpc``, :func:`~heyrobot.experiments.paper_planner`).

    Returns:
        ``{"planner", "preset", "seconds", "period_s", "phases": [{"phase", "ticks",
        "median_s", "p99_s", "max_s", "model_calls", "applied", "failed"}, ...]}``.

    Raises:
        ConfigError: For a bad planner, preset or duration.
    """
    if planner != "single" and planner != "tmpc":
        raise ConfigError(f"planner must be 'single' or 'tmpc', got {planner!r}")
    if preset != "default" and preset != "paper":
        raise ConfigError(f"preset must be 'default' or 'paper', got {preset!r}")
    if not (isinstance(seconds, (int, float)) and 0.5 <= seconds <= 3600):
        raise ConfigError(f"seconds must be between 0.5 and 3600, got {seconds!r}")
    phases = []
    with hostile_answer_server() as base_url:
        for phase in PHASES:
            phases.append(
                _phase(
                    phase,
                    planner=planner,
                    seconds=seconds,
                    seed=seed,
                    base_url=base_url,
                    preset=preset,
                )
            )
    return {
        "planner": planner,
        "preset": preset,
        "seconds": seconds,
        "period_s": 0.1,
        "phases": phases,
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``heyrobot bench loop`` to ``parser``."""
    from heyrobot.cli._args import add_json_option, float_in, seed

    parser.add_argument(
        "--planner", choices=("single", "tmpc"), default="single", help="planner (single)"
    )
    parser.add_argument(
        "--seconds",
        type=float_in(0.5, 3600.0),
        default=8.0,
        help="wall time per phase in seconds, 0.5..3600 (8)",
    )
    parser.add_argument("--seed", type=seed, default=1, help="scenario seed (1)")
    parser.add_argument(
        "--preset",
        choices=("default", "paper"),
        default="default",
        help="default: the corridor scenario and the navigator's MPC; paper: paper_corridor, "
        "N=30, dt=0.2 s and the authors' T-MPC (default: default)",
    )
    add_json_option(parser)


def run(args: argparse.Namespace, write: Callable[[str], Any] | None = None) -> int:
    """Run the benchmark described by ``args`` and report it.

    Args:
        args: Parsed options (see :func:`add_arguments`).
        write: Where the text report goes (default: standard output).

    Returns:
        The exit status, 0.
    """
    out = write if write is not None else sys.stdout.write
    result = measure(planner=args.planner, seconds=args.seconds, seed=args.seed, preset=args.preset)
    target = 0.12 if args.preset == "paper" else 0.2
    lines = [
        f"wall-clock tick gaps, planner {result['planner']} ({result['preset']} preset), "
        f"period 0.100 s, {result['seconds']:.0f} s per phase (target: max <= {target:.3f} s)"
    ]
    for row in result["phases"]:
        lines.append(
            f"  {row['phase']:<16} ticks {row['ticks']:4.0f}   median {row['median_s']:.3f} s"
            f"   p99 {row['p99_s']:.3f} s   max {row['max_s']:.3f} s"
            f"   (model calls {row['model_calls']}, queries applied {row['applied']},"
            f" failed {row['failed']})"
        )
    out("\n".join(lines) + "\n")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        out(f"wrote {args.json}\n")
    return 0
