"""Bar charts of the reproduced tables against the paper's values.

- :func:`write_navigation_bars`: one panel per column of the navigation table (duration,
  path length, minimum distance, speed, |a|, |omega|), our mean next to the paper's for
  every instruction, with the standard deviations as error bars.
- :func:`write_assistant_bars`: the cost generation and weight retrieval success rates,
  ours next to the paper's.

Both need the ``plot`` extra (matplotlib).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from heyrobot.experiments._assistants import PAPER_SUCCESS_RATES
from heyrobot.experiments._navigation import PAPER_NAVIGATION_TABLE

if TYPE_CHECKING:
    from heyrobot.experiments._assistants import AssistantsResult
    from heyrobot.experiments._navigation import NavigationResult

__all__ = ["BAR_COLUMNS", "write_assistant_bars", "write_navigation_bars"]

BAR_COLUMNS: tuple[tuple[str, str], ...] = (
    ("duration", "Duration [s]"),
    ("path_length", "Path length [m]"),
    ("min_distance", "Min. distance [m]"),
    ("mean_speed", "v [m/s]"),
    ("mean_abs_acceleration", "|a| [m/s^2]"),
    ("mean_abs_angular_velocity", "|omega| [rad/s]"),
)
"""The columns drawn (metric name, axis label)."""

_OURS = "tab:blue"
_PAPER = "0.6"


def _finite(value: float) -> float:
    return value if math.isfinite(value) else 0.0


def write_navigation_bars(result: NavigationResult, path: str | Path) -> list[Path]:
    """Draw the navigation table as bars, ours next to the paper's, and save it.

    Args:
        result: The measured navigation experiment.
        path: The image file (``.png``, ``.pdf``, ``.svg``...); its folder is created.

    Returns:
        The path written (empty when there is no row to draw).

    Raises:
        MissingExtraError: If matplotlib is not installed.
    """
    from heyrobot.plotting import require_matplotlib

    summaries = result.summaries()
    labels = [label for label in summaries if label in PAPER_NAVIGATION_TABLE]
    if not labels:
        return []
    plt = require_matplotlib()
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.2), dpi=110)
    width = 0.38
    xs = list(range(len(labels)))
    for ax, (column, title) in zip(axes.ravel(), BAR_COLUMNS, strict=True):
        ours = [getattr(summaries[k], column) for k in labels]
        paper = [PAPER_NAVIGATION_TABLE[k][column] for k in labels]  # type: ignore[index]
        ax.bar(
            [x - width / 2 for x in xs],
            [_finite(s.mean) for s in ours],
            width,
            yerr=[_finite(s.std) for s in ours],
            capsize=3,
            color=_OURS,
            label="ours",
        )
        ax.bar(
            [x + width / 2 for x in xs],
            [m for m, _ in paper],
            width,
            yerr=[s for _, s in paper],
            capsize=3,
            color=_PAPER,
            label="paper",
        )
        ax.set_xticks(xs)
        ax.set_xticklabels([f"{k})" for k in labels])
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper left")
    setup = result.setup
    planner = setup.planner_line
    fig.suptitle(
        f"Navigation metrics, mean (std as error bars): {setup.scenario}, {planner}, protocol "
        f"{setup.protocol}, {setup.runs} run(s) per row; paper: 10 runs, GPT-4o-mini",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(target)
    plt.close(fig)
    return [target]


def write_assistant_bars(result: AssistantsResult, path: str | Path) -> list[Path]:
    """Draw the cost generation and weight retrieval success rates, ours next to the paper's.

    Args:
        result: The measured assistants battery.
        path: The image file; its folder is created.

    Returns:
        The path written (empty when no case with a success rate ran).

    Raises:
        MissingExtraError: If matplotlib is not installed.
    """
    from heyrobot.plotting import require_matplotlib

    rates = {
        c.case.code: c.success_rate
        for c in result.cases
        if c.case.code in PAPER_SUCCESS_RATES and c.success_rate is not None
    }
    codes = [code for code in PAPER_SUCCESS_RATES if code in rates]
    if not codes:
        return []
    plt = require_matplotlib()
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(10, 3.4), dpi=110)
    width = 0.38
    xs = list(range(len(codes)))
    ax.bar(
        [x - width / 2 for x in xs],
        [rates[c] or 0.0 for c in codes],
        width,
        color=_OURS,
        label=f"ours ({result.llm}, {result.trials} trial(s), templates {result.templates})",
    )
    ax.bar(
        [x + width / 2 for x in xs],
        [PAPER_SUCCESS_RATES[c] for c in codes],
        width,
        color=_PAPER,
        label="paper (GPT-4o-mini, 10 trials)",
    )
    ax.set_xticks(xs)
    ax.set_xticklabels(codes)
    ax.set_ylim(0.0, 1.15)
    ax.set_ylabel("success rate")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Cost generation (G) and weight retrieval (W) success rates", fontsize=10)
    fig.tight_layout()
    fig.savefig(target)
    plt.close(fig)
    return [target]
