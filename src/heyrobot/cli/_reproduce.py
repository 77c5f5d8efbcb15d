"""``heyrobot reproduce ...``: the paper's experiments (assistants, navigation, tasks)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

DEFAULT_OUT = Path("heyrobot-results")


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
    assistants.add_argument("--trials", type=int, default=10, help="trials per prompt (10)")
    _llm(assistants)
    assistants.add_argument("--only", action="append", metavar="CODE",
                            help="run only this prompt code, e.g. G5 (repeatable)")
    assistants.add_argument("--json", type=Path, metavar="PATH", help="also write JSON here")
    assistants.set_defaults(run=run_assistants)

    navigation = experiments.add_parser(
        "navigation",
        help="the corridor table: six instructions, --runs seeds each",
        description="Run 'Follow the reference path.' plus each of the paper's six "
        "instructions in the corridor, --runs seeds each, and print the navigation table, "
        "the paper's next to it and the expected relations. Writes navigation.md, "
        "navigation.csv, navigation_runs.csv and navigation.json into --out.",
    )
    navigation.add_argument("--runs", type=int, default=10, help="seeds per instruction (10)")
    navigation.add_argument("--first-seed", type=int, default=0, help="first seed (0)")
    navigation.add_argument("--seed", type=int, metavar="S",
                            help="run exactly this one seed (with --only: rerun one row)")
    navigation.add_argument("--only", action="append", metavar="LABEL",
                            help="run only this instruction label, a..f (repeatable)")
    navigation.add_argument("--max-time", type=float, default=60.0,
                            help="robot-time limit of each run [s] (60)")
    _llm(navigation)
    _fan_out(navigation)
    navigation.add_argument("--out", type=Path, default=DEFAULT_OUT,
                            help=f"output directory ({DEFAULT_OUT})")
    navigation.set_defaults(run=run_navigation)

    tasks = experiments.add_parser(
        "tasks",
        help="'follow the reference path' vs 'follow the closest human', with a figure",
        description="Run both tasks --runs times in the corridor, print where each run "
        "ended (distance to the closest person, distance to the path) and save the figure "
        "of the overlapping trajectories as tasks.png in --out (needs the plot extra).",
    )
    tasks.add_argument("--runs", type=int, default=5, help="runs per task (5)")
    tasks.add_argument("--first-seed", type=int, default=0, help="first seed (0)")
    tasks.add_argument("--seed", type=int, metavar="S", help="run exactly this one seed")
    tasks.add_argument("--only", action="append", metavar="LABEL",
                       help="run only this task: path or human (repeatable)")
    tasks.add_argument("--max-time", type=float, default=30.0,
                       help="robot-time limit of each run [s] (30)")
    _llm(tasks)
    _fan_out(tasks)
    tasks.add_argument("--out", type=Path, default=DEFAULT_OUT,
                       help=f"output directory ({DEFAULT_OUT})")
    tasks.set_defaults(run=run_tasks)


def _llm(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--llm", default="stub", metavar="SPEC",
                        help="language model: stub (offline), openai:MODEL[@BASE_URL]")


def _fan_out(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--workers", type=int, metavar="N",
                       help="run episodes in N local worker processes")
    group.add_argument("--scheduler", metavar="ADDRESS",
                       help="run episodes on a Dask cluster, e.g. tcp://10.0.0.5:8786 "
                       "(needs the cluster extra)")


def _seeds(args: argparse.Namespace) -> tuple[int, int]:
    if args.seed is not None:
        return 1, int(args.seed)
    return int(args.runs), int(args.first_seed)


def run_navigation(args: argparse.Namespace) -> int:
    """Run the navigation experiment from parsed arguments."""
    from heyrobot.experiments import (
        INSTRUCTIONS,
        NavigationSetup,
        Progress,
        navigation_jobs,
        open_executor,
        run_navigation,
    )

    runs, first = _seeds(args)
    labels = tuple(args.only) if args.only else tuple(i.label for i in INSTRUCTIONS)
    setup = NavigationSetup(runs=runs, first_seed=first, labels=labels,
                            max_time=args.max_time, llm=args.llm)
    total = len(navigation_jobs(setup))
    with open_executor(workers=args.workers, scheduler=args.scheduler) as executor:
        with Progress(total, label="navigation runs", stream=sys.stderr) as progress:
            result = run_navigation(setup, executor=executor, progress=progress)
    print(result.markdown(), end="")
    for path in result.write(args.out):
        print(f"wrote {path}")
    return 0


def run_tasks(args: argparse.Namespace) -> int:
    """Run the task experiment from parsed arguments."""
    from heyrobot.experiments import TASKS, Progress, TasksSetup, open_executor, run_tasks

    runs, first = _seeds(args)
    labels = tuple(args.only) if args.only else tuple(t.label for t in TASKS)
    setup = TasksSetup(runs=runs, first_seed=first, labels=labels, max_time=args.max_time,
                       llm=args.llm)
    with open_executor(workers=args.workers, scheduler=args.scheduler) as executor:
        with Progress(runs * len(labels), label="task runs", stream=sys.stderr) as progress:
            result = run_tasks(setup, executor=executor, progress=progress)
    print(result.markdown(), end="")
    for path in result.write(args.out):
        print(f"wrote {path}")
    return 0


def run_assistants(args: argparse.Namespace) -> int:
    """Run the assistants battery from parsed arguments."""
    from heyrobot.experiments import Progress, battery, run_assistants

    cases = battery(only=tuple(args.only) if args.only else None)
    with Progress(len(cases) * args.trials, label="assistant trials",
                  stream=sys.stderr) as progress:
        result = run_assistants(cases=cases, trials=args.trials, llm=args.llm,
                                progress=progress)
    print(result.markdown(), end="")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(result.to_json() + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0
