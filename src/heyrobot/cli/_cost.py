"""``heyrobot cost``: compile a cost and print it with its evaluation at a sample state."""

from __future__ import annotations

import argparse
import json
import time
from typing import Any


def register(commands: Any) -> None:
    """Add the ``cost`` subcommand."""
    parser: argparse.ArgumentParser = commands.add_parser(
        "cost",
        help="compile one of the reference costs (or a CostSpec JSON file) and print it",
        description=(
            "Compile a cost through the allowlisted DSL compiler, validate it and print its "
            "source, ratings, weights and value at a sample state."
        ),
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--task",
        default="path",
        help="reference cost: path, goal, follow_human, maximize_distance, safe_distance",
    )
    source.add_argument("--spec", metavar="FILE", help="a CostSpec as JSON")
    parser.add_argument("--humans", type=int, default=6, help="number of human slots K")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Compile and print the cost."""
    import numpy as np

    from heyrobot.costs import Behavior, CostSpec, compile_cost, reference_spec
    from heyrobot.errors import CostSpecError

    if args.spec:
        try:
            with open(args.spec, encoding="utf-8") as handle:
                spec = CostSpec.model_validate(json.load(handle))
        except (OSError, ValueError) as exc:
            raise CostSpecError(f"cannot read a CostSpec from {args.spec}: {exc}") from exc
    else:
        spec = reference_spec(args.task)
    start = time.perf_counter()
    behavior = Behavior.from_spec(spec)
    compiled = compile_cost(behavior.spec, n_humans=args.humans)
    elapsed_ms = (time.perf_counter() - start) * 1e3
    x = np.array([1.0, 0.5, 0.1, 1.0])
    u = np.array([0.2, 0.1])
    ctx = compiled.layout.pack(
        path_point=(1.0, 0.0, 0.0), goal=(10.0, 0.0), humans=np.array([[3.0, 1.0]])
    )
    w = compiled.weight_vector(behavior.weights)
    p = compiled.param_vector(behavior.params)
    value = float(compiled.stage_cost(x, u, ctx, w, p))
    print(behavior.to_source(), end="")
    print(f"# compiled and validated in {elapsed_ms:.1f} ms ({len(compiled.term_names)} terms)")
    print(
        "# stage cost at x=(1, 0.5, 0.1, 1), u=(0.2, 0.1), path point (1, 0), "
        f"goal (10, 0), one human at (3, 1): {value:.6g}"
    )
    return 0
