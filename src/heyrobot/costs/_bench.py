"""Timing of cost compilation (the MPC rebuild budget includes it)."""

from __future__ import annotations

import statistics
import time

from heyrobot.costs._compile import compile_cost
from heyrobot.costs._spec import CostSpec, TermSpec
from heyrobot.costs._templates import reference_spec

__all__ = ["benchmark_compile_cost"]


def _six_term_spec() -> CostSpec:
    base = reference_spec("sd")
    extra = TermSpec(
        name="slow_near_humans",
        template=None,
        expr="v**2 * if_else(closest_human_dist < 2 * d_safe, 1, 0) + 0.1 * contour_error**2",
        description="Drive slowly near people.",
    )
    return base.model_copy(update={"terms": (*base.terms, extra)})


def benchmark_compile_cost(*, n_humans: int = 6, repeats: int = 20) -> str:
    """Time :func:`compile_cost` on the paper's costs and a 6-term custom cost.

    Args:
        n_humans: Number of human slots K.
        repeats: Compilations per spec (the median and maximum are reported).

    Returns:
        A small table, one line per spec, in milliseconds.
    """
    specs = {
        **{f"J_{name}": reference_spec(name) for name in ("path", "goal", "hf", "hmax", "sd")},
        "J_sd + custom (6 terms)": _six_term_spec(),
    }
    lines = [
        f"compile_cost, K={n_humans} human slots, {repeats} runs each (ms; wall clock and "
        "CPU time of this process)",
        f"{'spec':<26}{'median':>8}{'max':>8}{'cpu med':>9}",
    ]
    for name, spec in specs.items():
        wall, cpu = [], []
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            compile_cost(spec, n_humans=n_humans)
            wall.append((time.perf_counter() - start) * 1000.0)
            cpu.append((time.process_time() - start_cpu) * 1000.0)
        lines.append(
            f"{name:<26}{statistics.median(wall):>8.1f}{max(wall):>8.1f}"
            f"{statistics.median(cpu):>9.1f}"
        )
    return "\n".join(lines)
