"""``heyrobot reproduce ...``: the paper's experiments (assistants, navigation, tasks)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from heyrobot.cli._args import (
    MAX_ROBOT_TIME_S,
    MAX_SEED,
    check_output_dir,
    dask_address,
    llm_spec,
    max_workers,
    output_dir,
    output_parent,
    positive_int,
    robot_time,
    seed,
    usage_errors,
    workers,
)
from heyrobot.cli._llm import check_llm, default_llm

DEFAULT_OUT = Path("heyrobot-results")
MAX_TRIALS = 1000
"""Most trials per prompt of the assistants battery."""
MAX_RUNS = 10_000
"""Most runs (seeds) per instruction or task."""
NAVIGATION_FILES = (
    "navigation.md",
    "navigation.csv",
    "navigation_runs.csv",
    "navigation.json",
    "navigation_bars.png",
)
"""What ``reproduce navigation`` writes into ``--out`` (besides the trajectory figures)."""
TASKS_FILES = ("tasks.md", "tasks.json", "tasks.png", "tasks_crowded.png")
"""What ``reproduce tasks`` writes into ``--out``."""
ASSISTANTS_FIGURE = "assistants_bars.png"
"""The success-rate figure ``reproduce assistants`` writes next to ``--json`` (or into
``--out``)."""


def register(commands: Any) -> None:
    """Add the ``reproduce`` subcommand with ``assistants``, ``navigation`` and ``tasks``."""
    parser: argparse.ArgumentParser = commands.add_parser(
        "reproduce",
        help="rerun the paper's experiments and print their tables",
        description="Rerun the paper's experiments: assistants battery, navigation table, "
        "task figure. Seeds are recorded in every output row; rerun one row with "
        "--only LABEL --seed S.",
    )
    experiments = parser.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)

    assistants = experiments.add_parser(
        "assistants",
        help="the prompt battery C1-C5, G1-G6, W1-W6 and the camera images",
        description="Run every prompt of the paper's assistants battery --trials times and "
        "print the success rates and the processing times per assistant.",
    )
    assistants.add_argument(
        "--trials",
        type=positive_int(MAX_TRIALS),
        default=10,
        help=f"trials per prompt, 1..{MAX_TRIALS} (10)",
    )
    _llm(assistants)
    _templates(assistants)
    assistants.add_argument(
        "--only",
        action="append",
        metavar="CODE",
        help="run only this prompt code, e.g. G5 (repeatable)",
    )
    assistants.add_argument(
        "--json",
        type=output_parent,
        metavar="PATH",
        help="also write JSON here (missing folders are created; checked before the run)",
    )
    assistants.add_argument(
        "--out",
        type=output_dir,
        default=None,
        metavar="DIR",
        help="where the success-rate figure goes (default: the folder of --json, else "
        f"{DEFAULT_OUT})",
    )
    assistants.set_defaults(run=run_assistants, parser=assistants)

    navigation = experiments.add_parser(
        "navigation",
        help="the corridor table: six instructions, --runs seeds each",
        description="Run 'Follow the reference path.' plus each of the paper's six "
        "instructions, --runs seeds each, on the paper's setup by default (the authors' "
        "corridor paper_corridor with libpedsim's pedestrians, T-MPC with the authors' planner "
        "settings, each row's cost generated from scratch once and shared by its runs, 30 s "
        "limit), and print the navigation table, the paper's next to it, how many cells are "
        "within tolerance and the expected relations. Writes navigation.md, navigation.csv, "
        "navigation_runs.csv, navigation.json and the figures into --out.",
    )
    _seed_options(
        navigation,
        runs=10,
        what="seeds per instruction",
        seed_help="run exactly this one seed (with --only: rerun one row)",
    )
    navigation.add_argument(
        "--only",
        action="append",
        metavar="LABEL",
        help="run only this instruction label, a..f (repeatable)",
    )
    navigation.add_argument(
        "--scenario",
        default="paper_corridor",
        metavar="NAME",
        help="scenario: paper_corridor (the authors' 6 m corridor, default) or corridor "
        "(the harder 4.5 m corridor with 10 people; give --max-time 60)",
    )
    _planner(navigation)
    navigation.add_argument(
        "--setup",
        choices=("paper", "heyrobot"),
        default="paper",
        help="paper: the authors' planner settings (N=30, dt=0.2 s, a fixed clearance from "
        "people, the cheapest candidate; default); heyrobot: heyrobot's own planner and "
        "safety on the authors' robot (its default horizon, speed-dependent clearance, "
        "getting out of people's way)",
    )
    _protocol(navigation)
    navigation.add_argument(
        "--answers",
        choices=("launch", "run"),
        default="launch",
        help="with --protocol paper: launch: each row's request is answered once and its runs "
        "share the answer, as the authors' code (default); run: every run asks for its own, as "
        "the paper's text describes",
    )
    _templates(navigation)
    _max_time(navigation, 30.0)
    _llm(navigation)
    _fan_out(navigation)
    _out(navigation)
    navigation.set_defaults(run=run_navigation, parser=navigation)

    tasks = experiments.add_parser(
        "tasks",
        help="'follow the reference path' vs 'follow the closest human', with a figure",
        description="Run both tasks --runs times in the authors' follow scenario "
        "(paper_follow: one person walking into a side hallway) and in its crowded variant "
        "(8 more people), print where each run ended (distance to the closest person, "
        "distance to the path) and save the figures of the overlapping trajectories "
        "(tasks.png, tasks_crowded.png) in --out (needs the plot extra).",
    )
    _seed_options(tasks, runs=5, what="runs per task", seed_help="run exactly this one seed")
    tasks.add_argument(
        "--only",
        action="append",
        metavar="LABEL",
        help="run only this task: path or human (repeatable)",
    )
    tasks.add_argument(
        "--variant",
        action="append",
        choices=("paper", "crowded"),
        help="run only this variant of paper_follow (repeatable; default both)",
    )
    _planner(tasks)
    _protocol(tasks)
    _templates(tasks)
    _max_time(tasks, 20.0)
    _llm(tasks)
    _fan_out(tasks)
    _out(tasks)
    tasks.set_defaults(run=run_tasks, parser=tasks)


def _seed_options(parser: argparse.ArgumentParser, *, runs: int, what: str, seed_help: str) -> None:
    parser.add_argument(
        "--runs", type=positive_int(MAX_RUNS), default=runs, help=f"{what}, 1..{MAX_RUNS} ({runs})"
    )
    parser.add_argument("--first-seed", type=seed, default=0, help=f"first seed, 0..{MAX_SEED} (0)")
    parser.add_argument("--seed", type=seed, metavar="S", help=seed_help)


def _max_time(parser: argparse.ArgumentParser, default: float) -> None:
    parser.add_argument(
        "--max-time",
        type=robot_time,
        default=default,
        metavar="SECONDS",
        help=f"robot-time limit of each run, at most {MAX_ROBOT_TIME_S:g} s ({default:g})",
    )


def _out(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out",
        type=output_dir,
        default=str(DEFAULT_OUT),
        metavar="DIR",
        help=f"output directory, created if needed; checked before the run ({DEFAULT_OUT})",
    )


def _paper_planner(name: str, faithful: bool = False) -> Any:
    """``--planner``: the authors' T-MPC (``tmpc``) or the single MPC, both on the authors'
    problem (:func:`~heyrobot.experiments.paper_mpc_config`)."""
    from heyrobot.experiments import paper_planner
    from heyrobot.mpc import MPCSolver

    return paper_planner(faithful=faithful) if name == "tmpc" else MPCSolver


def _heyrobot_planner(name: str) -> Any:
    """``--planner`` with ``--setup heyrobot``: heyrobot's T-MPC (default settings) or its
    single MPC."""
    from heyrobot.experiments import heyrobot_planner
    from heyrobot.mpc import MPCSolver

    return heyrobot_planner() if name == "tmpc" else MPCSolver


def _planner(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--planner",
        choices=("tmpc", "single"),
        default="tmpc",
        help="tmpc: topology-guided MPC, as in the paper (default); single: one MPC. Both "
        "with the authors' settings (N=30, dt=0.2 s, their bounds and radii)",
    )
    parser.add_argument(
        "--faithful",
        action="store_true",
        help="the authors' planner settings where the paper preset keeps heyrobot's (no "
        "walls in the MPCs, a class constraint for every person, straight braking, up to 10 "
        "RTI steps, the clearance at the nodes only); see docs/reproducing.md",
    )


def _protocol(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--protocol",
        choices=("paper", "incremental"),
        default="paper",
        help="paper: each run's cost is generated from scratch for its request, as the "
        "authors did (default); incremental: the request is asked to the running robot, "
        "whose capability assistant may only update the default cost",
    )


def _templates(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--templates",
        choices=("full", "paper"),
        default="full",
        help="full: cost generation may name every library term (default); paper: only the "
        "paper's base terms (contour, lag, goal, velocity, acceleration, angular velocity), "
        "so terms about people must be written as expressions",
    )


def _llm(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--llm",
        type=llm_spec,
        default=default_llm(),
        metavar="SPEC",
        help="language model: stub, openai:MODEL[@BASE_URL] (default $HEYROBOT_LLM, else stub)",
    )


def _fan_out(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--workers",
        type=workers,
        metavar="N",
        help="run episodes in N local worker processes (0: in this process; "
        f"at most {max_workers()}, four per CPU core)",
    )
    group.add_argument(
        "--scheduler",
        type=dask_address,
        metavar="ADDRESS",
        help=(
            "run episodes on a Dask cluster, e.g. tcp://10.0.0.5:8786 (needs the cluster extra); "
            "only a scheduler you trust: Dask unpickles what it sends, so it can run code here"
        ),
    )


def _seeds(args: argparse.Namespace) -> tuple[int, int]:
    if args.seed is not None:
        return 1, int(args.seed)
    return int(args.runs), int(args.first_seed)


def run_navigation(args: argparse.Namespace) -> int:
    """Run the navigation experiment from parsed arguments."""
    from heyrobot import scenarios
    from heyrobot.errors import ConfigError
    from heyrobot.experiments import (
        INSTRUCTIONS,
        NavigationSetup,
        Progress,
        heyrobot_mpc_config,
        navigation_jobs,
        open_executor,
        paper_mpc_config,
        run_navigation,
        write_navigation_bars,
    )

    with usage_errors(args):
        runs, first = _seeds(args)
        labels = tuple(args.only) if args.only else tuple(i.label for i in INSTRUCTIONS)
        scenarios.options_of(args.scenario)  # an unknown scenario is a usage error
        paper = args.setup == "paper"
        if args.faithful and not paper:
            raise ConfigError("--faithful is a variant of the paper setup, not of --setup heyrobot")
        setup = NavigationSetup(
            runs=runs,
            first_seed=first,
            labels=labels,
            scenario=args.scenario,
            max_time=args.max_time,
            llm=args.llm,
            mpc=(paper_mpc_config(faithful=args.faithful) if paper else heyrobot_mpc_config()),
            planner=(
                _paper_planner(args.planner, args.faithful)
                if paper
                else _heyrobot_planner(args.planner)
            ),
            protocol=args.protocol,
            templates=args.templates,
            answers=args.answers,
        )
        total = len(navigation_jobs(setup))
        check_output_dir(Path(args.out), NAVIGATION_FILES)
    check_llm(args.llm)  # a wrong key or address shows now, not in every episode
    figures = _figures_available()
    with open_executor(workers=args.workers, scheduler=args.scheduler) as executor:
        with Progress(total, label="navigation runs", stream=sys.stderr) as progress:
            result = run_navigation(setup, executor=executor, progress=progress)
    print(result.markdown(), end="")
    for path in result.write(args.out):
        print(f"wrote {path}")
    if figures:
        for path in write_navigation_bars(result, Path(args.out) / "navigation_bars.png"):
            print(f"wrote {path}")
        write_figures = getattr(result, "write_figures", None)
        if callable(write_figures):
            for path in write_figures(args.out):
                print(f"wrote {path}")
    return 0


def run_tasks(args: argparse.Namespace) -> int:
    """Run the task experiment from parsed arguments."""
    from heyrobot.experiments import (
        TASK_VARIANTS,
        TASKS,
        Progress,
        TasksSetup,
        open_executor,
        paper_mpc_config,
        run_tasks,
        task_jobs,
    )
    from heyrobot.plotting import require_matplotlib

    with usage_errors(args):
        runs, first = _seeds(args)
        labels = tuple(args.only) if args.only else tuple(t.label for t in TASKS)
        variants = tuple(args.variant) if args.variant else tuple(TASK_VARIANTS)
        setup = TasksSetup(
            runs=runs,
            first_seed=first,
            labels=labels,
            variants=variants,
            max_time=args.max_time,
            llm=args.llm,
            mpc=paper_mpc_config(faithful=args.faithful),
            planner=_paper_planner(args.planner, args.faithful),
            protocol=args.protocol,
            templates=args.templates,
        )
        total = len(task_jobs(setup))
        check_output_dir(Path(args.out), TASKS_FILES)
    check_llm(args.llm)
    require_matplotlib()  # the figure is drawn at the end: fail now if it cannot be
    with open_executor(workers=args.workers, scheduler=args.scheduler) as executor:
        with Progress(total, label="task runs", stream=sys.stderr) as progress:
            result = run_tasks(setup, executor=executor, progress=progress)
    print(result.markdown(), end="")
    for path in result.write(args.out):
        print(f"wrote {path}")
    return 0


def run_assistants(args: argparse.Namespace) -> int:
    """Run the assistants battery from parsed arguments."""
    from heyrobot.experiments import Progress, battery, run_assistants, write_assistant_bars

    with usage_errors(args):
        cases = battery(only=tuple(args.only) if args.only else None)
        if args.out is not None:
            folder = Path(args.out)
        elif args.json is not None:
            folder = Path(args.json).parent
        else:
            folder = DEFAULT_OUT
        check_output_dir(folder, (ASSISTANTS_FIGURE,))
    check_llm(args.llm)
    figures = _figures_available()
    with Progress(
        len(cases) * args.trials, label="assistant trials", stream=sys.stderr
    ) as progress:
        result = run_assistants(
            cases=cases,
            trials=args.trials,
            llm=args.llm,
            progress=progress,
            templates=args.templates,
        )
    print(result.markdown(), end="")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)  # checked when parsed
        args.json.write_text(result.to_json() + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    if figures:
        folder.mkdir(parents=True, exist_ok=True)
        for path in write_assistant_bars(result, folder / ASSISTANTS_FIGURE):
            print(f"wrote {path}")
    return 0


def _figures_available() -> bool:
    """Whether matplotlib can draw the figures; if not, say so once on standard error."""
    from heyrobot.errors import MissingExtraError
    from heyrobot.plotting import require_matplotlib

    try:
        require_matplotlib()
    except MissingExtraError as exc:
        print(f"heyrobot: no figures ({exc})", file=sys.stderr)
        return False
    return True
