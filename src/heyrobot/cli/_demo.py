"""``heyrobot demo``: drive a simulated (or emulated) robot by talking, with requests at given
times. The shared parts (the options both ``demo`` and ``chat`` take, the navigator, the status
line) are here too; ``heyrobot chat`` is in :mod:`heyrobot.cli._chat`."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from heyrobot.cli._args import (
    MAX_ROBOT_TIME_S,
    MAX_SEED,
    MAX_SPEC_BYTES,
    PLANNER_CHOICES,
    NamedSpec,
    episode_file,
    named_spec_file,
    non_negative_float,
    output_file,
    planner_factory,
    plot_file,
    request_text,
    robot_time,
    scenario_name,
    seed,
    usage_errors,
)
from heyrobot.cli._llm import add_llm_options, open_llm, shown_spec, waiting_notice
from heyrobot.cli._outcome import changed_nothing, failure_reason, reports_query_failures
from heyrobot.cli._ros2 import add_mcap_option, check_mcap_option, write_mcap
from heyrobot.cli._viz import (
    add_recorder_options,
    finish_recording,
    recorder_from,
    serve_until_interrupted,
)
from heyrobot.errors import ConfigError, HeyRobotError

if TYPE_CHECKING:
    from heyrobot.navigator import Episode, Navigator, TickRecord

DEFAULT_QUERIES = ("Drive carefully.", "Now drive quickly.")
DEFAULT_TIMES = (2.0, 9.0)
KOBUKI_MAX_TIME_S = 20.0
"""Robot-time limit of the demo on the emulated Kobuki base [s]."""

Request = str | NamedSpec
"""One request of the demo: a query for the assistants, or a cost spec file set by hand."""


class _InOrder(argparse.Action):
    """Append the value to its option's list and to ``requests`` (``--query`` and ``--spec``
    in the order given, so the n-th ``--at`` belongs to the n-th request)."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        setattr(namespace, self.dest, [*(getattr(namespace, self.dest, None) or []), values])
        namespace.requests = [*(getattr(namespace, "requests", None) or []), values]


def register(commands: Any) -> None:
    """Add the ``demo`` subcommand."""
    demo: argparse.ArgumentParser = commands.add_parser(
        "demo",
        help="run a scenario and change the robot's behaviour with queries (offline by default)",
        description=(
            "Run a simulated scenario, issue the queries at the given times, print what each "
            "query changed and the episode's navigation metrics. Without arguments: the "
            "corridor with two queries, on the offline stub backend. With --spec FILE the "
            "robot drives with that cost from the start (or from --at)."
        ),
    )
    add_common_options(demo)
    demo.add_argument(
        "--query",
        action=_InOrder,
        type=request_text,
        metavar="TEXT",
        help="a request (repeat for several)",
    )
    demo.add_argument(
        "--spec",
        action=_InOrder,
        type=named_spec_file,
        metavar="FILE",
        help=(
            "drive with this cost, set by hand (no model asked): a CostSpec JSON file as "
            f"`heyrobot cost --spec` reads, at most {MAX_SPEC_BYTES >> 20} MiB; every rating 5, "
            "the file's parameter values (repeat for several)"
        ),
    )
    demo.add_argument(
        "--at",
        action="append",
        type=non_negative_float(MAX_ROBOT_TIME_S),
        metavar="SECONDS",
        help=(
            "robot time of each --query and --spec, in the order given (default: a --spec "
            "at the start, the queries at 2 s, then every 6 s)"
        ),
    )
    demo.add_argument(
        "--max-time",
        type=robot_time,
        default=60.0,
        metavar="SECONDS",
        help=f"robot-time limit, at most {MAX_ROBOT_TIME_S:g} s (default 60; 20 on the emulator)",
    )
    demo.add_argument(
        "--plot",
        type=plot_file,
        metavar="PATH",
        help="save a trajectory plot, e.g. run.png (needs [plot]; checked before the run)",
    )
    demo.add_argument(
        "--json",
        type=output_file,
        metavar="PATH",
        help="write the episode as JSON (the folder must exist; checked before the run)",
    )
    demo.add_argument(
        "--robot",
        choices=("sim", "kobuki-emulator"),
        default="sim",
        help="the simulator, or a Turtlebot driver talking to an emulated Kobuki base",
    )
    demo.add_argument(
        "--episode",
        type=episode_file,
        metavar="FILE.npz",
        help="save the episode for `heyrobot replay`, a name ending in .npz (checked first)",
    )
    add_recorder_options(demo)
    add_mcap_option(demo, "the episode")
    demo.set_defaults(run=run_demo, parser=demo)


def add_common_options(parser: argparse.ArgumentParser) -> None:
    """Add the options ``demo`` and ``chat`` share: scenario, seed, model, planner."""
    parser.add_argument(
        "--scenario",
        type=scenario_name,
        default="corridor",
        metavar="NAME",
        help="scenario name (default corridor)",
    )
    parser.add_argument(
        "--seed", type=seed, default=0, help=f"random seed of the scenario, 0..{MAX_SEED}"
    )
    add_llm_options(parser)
    parser.add_argument(
        "--planner",
        choices=PLANNER_CHOICES,
        default="single",
        help="one MPC, or the topology-guided MPC (several homotopy classes in parallel)",
    )


def _make_navigator(args: argparse.Namespace, *, clock: str, recorder: Any = None) -> Navigator:
    from heyrobot import scenarios
    from heyrobot.mpc import MPCConfig
    from heyrobot.navigator import Navigator, NavigatorConfig

    robot = scenarios.make(args.scenario, seed=args.seed)
    config = NavigatorConfig(clock="wall" if clock == "wall" else "simulated")
    # The simulated robot's own radii: the gap and the contacts the reports show are then
    # the ones the simulator's collision check sees.
    sim = robot.config
    mpc = MPCConfig(
        limits=robot.model.limits, robot_radius=sim.robot_radius, human_radius=sim.human_radius
    )
    return Navigator(
        robot,
        llm=open_llm(args),
        mpc=mpc,
        planner=planner_factory(args.planner),
        config=config,
        seed=args.seed,
        recorder=recorder,
    )


def _status(nav: Navigator) -> str:
    import numpy as np

    from heyrobot.metrics import free_space

    obs = nav.observation
    robot = obs.robot
    nearest = float("inf")
    if obs.humans:
        people = np.array([(h.x, h.y) for h in obs.humans], dtype=float)
        radii = np.array([h.radius for h in obs.humans], dtype=float)
        gaps = free_space((robot.x, robot.y), people, radii, nav.mpc_config.robot_radius)
        nearest = float(np.nanmin(gaps)) if np.any(np.isfinite(gaps)) else nearest
    if nearest == float("inf"):
        near = "nobody near"
    elif nearest < 0.0:
        near = f"nearest person {nearest:4.1f} m (in contact)"
    else:
        near = f"nearest person {nearest:4.1f} m"
    line = f"t={obs.time:5.1f} s  v={robot.v:4.2f} m/s  {near}  (behaviour v{nav.version})"
    unmet = nav.unmet
    return line if unmet is None else f"{line}  note: {unmet}"


def _safety_line(episode: Any) -> str:
    """One line: contacts the robot caused, contacts it suffered standing, intimate time."""
    if len(episode.ticks) < 2:
        return "safety: too short to tell"
    m = episode.metrics()
    return (
        f"safety: {m.at_fault_contacts} at-fault contact(s) (the robot moving or closing in), "
        f"{m.passive_contacts} passive (walked into while standing); closest "
        f"{m.min_distance:.2f} m of free space; {m.intimate_s:.1f} s inside 0.45 m of someone"
    )


def run_demo(args: argparse.Namespace) -> int:
    """Run the demo and print the summaries and the metrics."""
    from heyrobot.metrics import aggregate, format_table

    with usage_errors(args):
        plan = _plan(args)
    check_mcap_option(args)

    if args.robot == "kobuki-emulator":
        return _demo_kobuki(args, plan)

    recorder = recorder_from(args)
    started = time.perf_counter()
    with (
        serve_until_interrupted(recorder),
        _make_navigator(args, clock="simulated", recorder=recorder) as nav,
    ):
        _check_specs(args, nav, [request for request, _ in plan])
        print(
            f"heyrobot demo: scenario {args.scenario!r}, llm {shown_spec(args.llm)!r}, "
            f"seed {args.seed}"
        )
        if recorder is not None and recorder.viewer_url:
            print(f"live view: {recorder.viewer_url}")
        _schedule(nav, plan)
        printed: set[int] = set()
        noted: list[str | None] = [None]

        def on_tick(record: TickRecord) -> None:
            unmet = nav.unmet
            if unmet is not None and noted[0] is None:
                print(f"[t={record.time:5.1f} s] note: {unmet}")
            noted[0] = unmet
            for index, query in enumerate(nav.history):
                if index in printed or query.status not in ("applied", "failed"):
                    continue
                printed.add(index)
                if query.status == "applied" and query.reconfiguration is not None:
                    rec = query.reconfiguration
                    what = "changed nothing" if changed_nothing(rec) else f"-> {rec.route}"
                    print(
                        f"[t={query.applied_at:5.1f} s] {query.text!r} {what} "
                        f"({rec.round_trips} round trip(s), asked at t={query.issued_at:.1f} s)"
                    )
                    print(f"    {rec.summary}")
                else:
                    reason = failure_reason(query.text, query.error)
                    print(
                        f"[t={record.time:5.1f} s] {query.text!r} failed; the behaviour is "
                        f"unchanged: {reason}"
                    )
            if record.index % 50 == 0:
                print(f"  {_status(nav)}", file=sys.stderr)

        with waiting_notice(_pending_wait(nav)), reports_query_failures():
            episode = nav.run(max_time=args.max_time, on_tick=on_tick)
        wall = time.perf_counter() - started
        metrics = episode.metrics()
        print()
        print(format_table([(args.scenario, aggregate([metrics]))], label="Scenario"), end="")
        solve_ms = 1e3 * episode.solve_times_s
        counts = ", ".join(f"{k} {v}" for k, v in sorted(episode.status_counts().items()))
        print(
            f"\n{len(episode.ticks)} ticks, success: {episode.success}, plans: {counts}; "
            f"MPC solve median {float(_median(solve_ms)):.2f} ms, max {float(solve_ms.max()):.2f} "
            f"ms; wall time {wall:.1f} s"
        )
        print(_safety_line(episode))
        _write_outputs(args, episode, title=f"heyrobot demo: {args.scenario}")
        finish_recording(recorder)
        return _queries_status(nav, reported=printed)


def _pending_wait(nav: Navigator) -> Callable[[], float | None]:
    """How long (wall time) the oldest unfinished query has been waiting, for the notice."""
    first_seen: dict[int, float] = {}

    def waited() -> float | None:
        now = time.monotonic()
        waiting = [id(q) for q in nav.history if q.status == "pending"]
        for key in list(first_seen):
            if key not in waiting:
                del first_seen[key]
        for key in waiting:
            first_seen.setdefault(key, now)
        return None if not first_seen else now - min(first_seen.values())

    return waited


def _queries_status(nav: Navigator, *, reported: set[int] | None = None) -> int:
    """0 when every query asked was applied, else 1; a line for each query that was not
    and whose end was not printed during the run (``reported``: indices in the history)."""
    missed = [(i, q) for i, q in enumerate(nav.history) if q.status != "applied"]
    for index, query in missed:
        if reported is not None and index in reported:
            continue  # its failure was printed when it happened
        reason = failure_reason(query.text, query.error) if query.error else None
        reason = reason or f"still {query.status} when the run ended"
        print(f"heyrobot: the query {query.text!r} was not applied: {reason}", file=sys.stderr)
    return 1 if missed else 0


def _max_time(args: argparse.Namespace) -> float:
    """The episode's robot-time limit: ``--max-time``, at most 20 s on the emulated base."""
    limit = float(args.max_time)
    return min(limit, KOBUKI_MAX_TIME_S) if args.robot == "kobuki-emulator" else limit


def _plan(args: argparse.Namespace) -> list[tuple[Request, float]]:
    """The requests (``--query`` and ``--spec`` in the order given) and their robot times.

    The n-th ``--at`` is the time of the n-th request. Without one, a spec is set at the
    start (0 s) and a query is asked 6 s after the previous query (the first at 2 s).
    Without any ``--query`` or ``--spec``, the two default queries.

    Raises:
        ConfigError: For more ``--at`` than requests, or an ``--at`` after the time limit.
    """
    given: list[Request] = list(getattr(args, "requests", None) or [])
    requests = given if given else list(DEFAULT_QUERIES)
    times = list(args.at) if args.at else []
    if len(times) > len(requests):
        what = "--query" if not any(isinstance(r, NamedSpec) for r in requests) else "request"
        raise ConfigError(
            f"{len(times)} --at for {len(requests)} {what}: give at most one --at per --query "
            "or --spec"
        )
    limit = _max_time(args)
    late = [at for at in times if at >= limit]
    if late:
        raise ConfigError(
            f"--at {late[0]:g} is not before the {limit:g} s time limit (--max-time): "
            "that request would never be asked"
        )
    if not given and not times:
        times = list(DEFAULT_TIMES)
    plan: list[tuple[Request, float]] = []
    last_query: float | None = None
    for index, request in enumerate(requests):
        if index < len(times):
            at = times[index]
        elif isinstance(request, NamedSpec):
            at = 0.0
        else:
            at = 2.0 if last_query is None else last_query + 6.0
        if not isinstance(request, NamedSpec):
            last_query = at
        plan.append((request, at))
    return plan


def _check_specs(args: argparse.Namespace, nav: Navigator, requests: list[Any]) -> None:
    """Compile every ``--spec`` with the navigator's limits (its robot and scene) now.

    A cost the file's own check let through but that is not defined over this scene (or
    cannot be compiled for this MPC) is a usage error, reported before the robot starts.
    """
    from heyrobot.costs import compile_cost

    with usage_errors(args):
        for request in requests:
            if not isinstance(request, NamedSpec):
                continue
            try:
                compile_cost(request.spec, n_humans=nav.mpc_config.n_humans, limits=nav.cost_limits)
            except HeyRobotError as exc:
                raise ConfigError(f"--spec {request.path!r}: {exc}") from None


def _schedule(nav: Navigator, plan: list[tuple[Request, float]]) -> None:
    """Schedule each query, and set each spec by hand, at its robot time."""
    for request, at in plan:
        if isinstance(request, NamedSpec):
            nav.set_behavior(request.spec, at=at, label=request.path)
        else:
            nav.schedule(request, at=at)


def _write_outputs(args: argparse.Namespace, episode: Episode, *, title: str) -> None:
    """Write the ``--json``, ``--plot`` and ``--episode`` files (paths checked when parsed)."""
    if args.json:
        args.json.write_text(episode.to_json(), encoding="utf-8")
        print(f"episode written to {args.json}")
    if args.plot:
        from heyrobot.plotting import plot_episode

        plot_episode(episode, args.plot, title=title)
        print(f"plot written to {args.plot}")
    write_mcap(args, episode)
    if getattr(args, "episode", None):
        episode.save(args.episode)
        print(f"episode saved to {args.episode} (heyrobot replay {args.episode} --gif OUT.gif)")


def _median(values: Any) -> float:
    import numpy as np

    return float(np.median(values)) if len(values) else float("nan")


def _demo_kobuki(args: argparse.Namespace, plan: list[tuple[Request, float]]) -> int:
    """Drive the Turtlebot driver against an emulated Kobuki base, in real time."""
    from heyrobot.mpc import MPCConfig
    from heyrobot.navigator import Navigator, NavigatorConfig
    from heyrobot.robots import HumanState
    from heyrobot.robots.turtlebot import KobukiEmulator, emulated_turtlebot
    from heyrobot.task import Task

    max_time = _max_time(args)
    people = [
        HumanState(id=1, x=6.0, y=0.4, vx=-0.4, vy=0.0),
        HumanState(id=2, x=3.0, y=-1.5, vx=0.0, vy=0.2),
    ]
    task = Task(goal=(6.0, 0.0))
    llm = open_llm(args)  # checked (and --llm-timeout applied) before the robot starts
    emulator = KobukiEmulator()
    with emulated_turtlebot(humans=people, emulator=emulator) as robot:
        nav = Navigator(
            robot,
            task=task,
            llm=llm,
            mpc=MPCConfig(limits=robot.limits),
            planner=planner_factory(args.planner),
            config=NavigatorConfig(clock="wall"),
        )
        with nav:
            _check_specs(args, nav, [request for request, _ in plan])
            print(
                "heyrobot demo: Turtlebot driver on an emulated Kobuki base over a "
                "pseudo-terminal, real time, goal 6 m ahead, two people"
            )
            _schedule(nav, plan)
            episode = nav.run(
                max_time=max_time,
                until=lambda obs: math.hypot(obs.robot.x - 6.0, obs.robot.y) < 0.3,
                on_tick=lambda r: print(f"  {_status(nav)}") if r.index % 20 == 0 else None,
            )
            for query in nav.history:
                print(f"{query.text!r}: {query.status} {query.error or ''}")
                if query.reconfiguration is not None:
                    print(f"    {query.reconfiguration.summary}")
            final = episode.states[-1]
            print(
                f"{len(episode.ticks)} ticks; final pose x={final[0]:.2f} y={final[1]:.2f} "
                f"theta={final[2]:.2f}; base-control packets the base received: "
                f"{len(emulator.base_controls)}"
            )
            print(_safety_line(episode))
            _write_outputs(args, episode, title="heyrobot demo: emulated Kobuki base")
    return 0
