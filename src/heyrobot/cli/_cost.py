"""``heyrobot cost``: compile a cost and print it with its evaluation at a sample state."""

from __future__ import annotations

import argparse
import time
from typing import Any

from heyrobot.cli._args import non_negative_int, reference_task, spec_file, usage_errors

MAX_HUMANS = 64
"""Most human slots a cost layout has."""

# Spelled out so that ``heyrobot --help`` does not import CasADi; the tests check that these
# are exactly what the command accepts (``reference_spec``, ``TEMPLATE_NAMES``, ``FUNCTIONS``).
REFERENCE_COSTS: dict[str, str] = {
    "path": "follow the path",
    "goal": "drive to the goal",
    "hf": "follow the closest human",
    "hmax": "keep away from the closest human",
    "sd": "safe distance and goal",
}
"""The names ``--task`` accepts, with what each reference cost does."""
TEMPLATES = (
    "contour",
    "lag",
    "goal",
    "velocity",
    "acceleration",
    "angular_velocity",
    "closest_human_distance",
    "inverse_human_distance",
    "safe_distance",
    "follow_standoff",
)
"""The library templates a term of a ``--spec`` file may name."""
FUNCTIONS = (
    "sqrt",
    "exp",
    "log",
    "tanh",
    "sin",
    "cos",
    "atan2",
    "fabs",
    "fmin",
    "fmax",
    "if_else",
    "sum_humans",
)
"""The functions an expression of a ``--spec`` file may call."""


def register(commands: Any) -> None:
    """Add the ``cost`` subcommand."""
    parser: argparse.ArgumentParser = commands.add_parser(
        "cost",
        help="compile one of the reference costs (or a CostSpec JSON file) and print it",
        description=(
            "Compile a cost through the allowlisted DSL compiler, validate it and print its "
            "source, ratings, weights and value at a sample state."
        ),
        epilog=(
            f"A --spec file's terms may use the templates {', '.join(TEMPLATES)}; its "
            f"expressions may call the functions {', '.join(FUNCTIONS)} (docs/costs.md)."
        ),
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--task",
        type=reference_task,
        default="path",
        help="reference cost: "
        + ", ".join(f"{name} ({what})" for name, what in REFERENCE_COSTS.items())
        + " (default path)",
    )
    source.add_argument(
        "--spec",
        type=spec_file,
        metavar="FILE",
        help="a CostSpec as a JSON file (at most 1 MiB)",
    )
    parser.add_argument(
        "--humans",
        type=non_negative_int(MAX_HUMANS),
        default=6,
        help=f"number of human slots K, 0..{MAX_HUMANS} (default 6)",
    )
    parser.set_defaults(run=run, parser=parser)


def run(args: argparse.Namespace) -> int:
    """Compile and print the cost."""
    import numpy as np

    from heyrobot.costs import Behavior, compile_cost, reference_spec

    # The spec file was read and checked when parsed; compiling it is still checking the
    # argument, so a rejection is a usage error.
    with usage_errors(args):
        spec = args.spec if args.spec is not None else reference_spec(args.task)
        start = time.perf_counter()
        behavior = Behavior.from_spec(spec)
        compiled = compile_cost(behavior.spec, n_humans=args.humans)
        elapsed_ms = (time.perf_counter() - start) * 1e3
    x = np.array([1.0, 0.5, 0.1, 1.0])
    u = np.array([0.2, 0.1])
    humans = np.array([[3.0, 1.0]])[: args.humans]  # no slot for the person when K = 0
    ctx = compiled.layout.pack(path_point=(1.0, 0.0, 0.0), goal=(10.0, 0.0), humans=humans)
    w = compiled.weight_vector(behavior.weights)
    p = compiled.param_vector(behavior.params)
    value = float(compiled.stage_cost(x, u, ctx, w, p))
    print(behavior.to_source(), end="")
    print(f"# compiled and validated in {elapsed_ms:.1f} ms ({len(compiled.term_names)} terms)")
    print(
        "# stage cost at x=(1, 0.5, 0.1, 1), u=(0.2, 0.1), path point (1, 0), "
        f"goal (10, 0), {'one human at (3, 1)' if len(humans) else 'no human'}: {value:.6g}"
    )
    return 0
