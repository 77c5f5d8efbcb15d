"""The paper's navigation-metrics experiment: six instructions in the corridor.

Every run starts on the corridor's reference path and is given, before it sets off, the
request "Follow the reference path." followed by one of the paper's additional instructions
(none for the default). By default the setup is the paper's: the authors' corridor
(``paper_corridor``), their planner (T-MPC with :func:`~heyrobot.experiments.paper_mpc_config`)
and their protocol (each run's cost generated from scratch for its request). It runs until the
robot passes the finish (or the time limit); the navigation metrics of the runs of each
instruction are aggregated into the paper's table, ``mean (std)`` with the population standard
deviation, as the authors' metric script. :meth:`NavigationResult.cells` counts the cells
within tolerance of the paper's.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from heyrobot.errors import ConfigError
from heyrobot.experiments._fanout import (
    EpisodeJob,
    EpisodeResult,
    Progress,
    fan_out,
    paper_answer,
    run_episode,
)
from heyrobot.experiments._setup import ExperimentSetup
from heyrobot.experiments._stats import population_aggregate
from heyrobot.llm_spec import mask_spec
from heyrobot.metrics import PAPER_COLUMNS, Column, MetricsSummary, format_table

if TYPE_CHECKING:
    from heyrobot.plotting import Trace

__all__ = [
    "ANSWER_SHARING",
    "BASE_QUERY",
    "INSTRUCTIONS",
    "PAPER_NAVIGATION_TABLE",
    "TOLERANCE_COLUMNS",
    "AnswerSharing",
    "CellCheck",
    "Instruction",
    "NavigationResult",
    "NavigationSetup",
    "Relation",
    "navigation_jobs",
    "run_navigation",
]

BASE_QUERY = "Follow the reference path."
"""The task every navigation query starts with."""

AnswerSharing = Literal["launch", "run"]
"""How many answers a row's runs get under the paper's protocol.

- ``"launch"``: one, shared by the row's runs, as the authors' code asks (one launch per
  instruction, the request asked once at start-up: ``dmartinezbaselga/hey-robot``,
  ``hey_robot_node.py`` lines 61-63, ``dvc.yaml`` line 26 with ``num_experiments`` runs).
- ``"run"``: one per run, as the paper's text describes.
"""

ANSWER_SHARING: tuple[str, ...] = ("launch", "run")
"""The :data:`AnswerSharing` names."""

TOLERANCE_COLUMNS: tuple[Column, ...] = (
    "duration",
    "path_length",
    "min_distance",
    "mean_speed",
    "mean_abs_acceleration",
    "mean_abs_angular_velocity",
)
"""The columns whose cells are compared with the paper's (:meth:`NavigationResult.cells`)."""


@dataclass(frozen=True, kw_only=True)
class Instruction:
    """One row of the navigation table."""

    label: str
    """Short label: ``"a"`` .. ``"f"``."""
    text: str
    """The additional instruction (empty for the default)."""

    @property
    def query(self) -> str:
        """The request given to the robot: the task plus the instruction."""
        return BASE_QUERY if not self.text else f"{BASE_QUERY} {self.text}"

    @property
    def title(self) -> str:
        """The row title, as in the paper: ``"b) Drive quickly."``."""
        return f"{self.label}) {self.text or '(Default)'}"


INSTRUCTIONS: tuple[Instruction, ...] = (
    Instruction(label="a", text=""),
    Instruction(label="b", text="Drive quickly."),
    Instruction(label="c", text="Drive carefully."),
    Instruction(label="d", text="You are navigating through a factory without humans."),
    Instruction(label="e", text="You are navigating through a hospital."),
    Instruction(label="f", text="Try to keep a distance of at least 1.5m from pedestrians."),
)
"""The paper's six instructions (a: default)."""

PAPER_NAVIGATION_TABLE: dict[str, dict[Column, tuple[float, float]]] = {
    "a": {
        "collision_rate": (0.0, 0.0),
        "duration": (14.1, 0.8),
        "path_length": (34.99, 0.32),
        "min_distance": (0.22, 0.04),
        "mean_speed": (2.49, 0.12),
        "mean_abs_acceleration": (0.51, 0.09),
        "mean_abs_angular_velocity": (0.18, 0.04),
    },
    "b": {
        "collision_rate": (0.0, 0.0),
        "duration": (13.7, 1.1),
        "path_length": (34.77, 0.42),
        "min_distance": (0.19, 0.06),
        "mean_speed": (2.56, 0.17),
        "mean_abs_acceleration": (0.59, 0.14),
        "mean_abs_angular_velocity": (0.18, 0.05),
    },
    "c": {
        "collision_rate": (0.0, 0.0),
        "duration": (24.1, 0.7),
        "path_length": (33.30, 0.20),
        "min_distance": (0.15, 0.04),
        "mean_speed": (1.38, 0.04),
        "mean_abs_acceleration": (0.13, 0.05),
        "mean_abs_angular_velocity": (0.05, 0.02),
    },
    "d": {
        "collision_rate": (0.0, 0.0),
        "duration": (13.8, 0.8),
        "path_length": (35.03, 0.57),
        "min_distance": (0.33, 0.05),
        "mean_speed": (2.55, 0.12),
        "mean_abs_acceleration": (0.56, 0.09),
        "mean_abs_angular_velocity": (0.20, 0.07),
    },
    "e": {
        "collision_rate": (0.0, 0.0),
        "duration": (23.6, 0.9),
        "path_length": (33.28, 0.11),
        "min_distance": (0.25, 0.06),
        "mean_speed": (1.41, 0.05),
        "mean_abs_acceleration": (0.10, 0.05),
        "mean_abs_angular_velocity": (0.05, 0.02),
    },
    "f": {
        "collision_rate": (0.0, 0.0),
        "duration": (19.8, 5.6),
        "path_length": (31.09, 6.75),
        "min_distance": (1.16, 0.20),
        "mean_speed": (1.74, 0.59),
        "mean_abs_acceleration": (0.38, 0.17),
        "mean_abs_angular_velocity": (0.16, 0.06),
    },
}
"""The paper's navigation table (10 runs per row, GPT-4o-mini): ``(mean, std)`` per column."""


def _instruction(label: str) -> Instruction:
    for item in INSTRUCTIONS:
        if item.label == label:
            return item
    raise ConfigError(
        f"unknown instruction label {label!r}; choose from "
        + ", ".join(i.label for i in INSTRUCTIONS)
    )


@dataclass(frozen=True, kw_only=True)
class NavigationSetup(ExperimentSetup):
    """What to run: which rows (instructions), how many seeds, on which scenario and model
    (an :class:`~heyrobot.experiments.ExperimentSetup` with the navigation table's
    defaults)."""

    runs: int = 10
    """Runs (seeds) per instruction."""
    labels: tuple[str, ...] = tuple(i.label for i in INSTRUCTIONS)
    """Instructions to run, by label."""
    scenario: str = "paper_corridor"
    """Scenario name (``"corridor"``: the harder 4.5 m corridor with 10 people)."""
    max_time: float = 30.0
    """Robot-time limit of each run [s] (the authors' 30 s)."""
    answers: AnswerSharing = "launch"
    """With the paper's protocol: one answer per row shared by its runs (``"launch"``, the
    authors' code) or one per run (``"run"``, the paper's text); see :data:`AnswerSharing`.
    With the incremental protocol every run asks its own."""

    def __post_init__(self) -> None:
        if not self.labels:
            raise ConfigError("give at least one instruction label")
        super().__post_init__()
        for label in self.labels:
            _instruction(label)
        if self.answers not in ANSWER_SHARING:
            raise ConfigError(f"answers must be 'launch' or 'run', got {self.answers!r}")

    @property
    def instructions(self) -> tuple[Instruction, ...]:
        """The selected rows, in table order."""
        return tuple(_instruction(label) for label in self.labels)


def navigation_jobs(setup: NavigationSetup) -> list[EpisodeJob]:
    """One job per (instruction, seed), row by row (each returns its trajectories, for the
    figures of :meth:`NavigationResult.write_figures`)."""
    return [
        setup.job(label=item.label, query=item.query, seed=seed, options=setup.options)
        for item in setup.instructions
        for seed in setup.seeds
    ]


@dataclass(frozen=True, kw_only=True)
class Relation:
    """One expected relation between rows, and whether the measured table shows it."""

    name: str
    """What is expected."""
    holds: bool
    """Whether it holds in the measured table."""
    detail: str
    """The numbers behind the verdict."""


@dataclass(frozen=True, kw_only=True)
class CellCheck:
    """One cell of the table against the paper's: within tolerance or not."""

    label: str
    """Row label."""
    column: Column
    """Column name."""
    ours: float
    """Our mean."""
    paper: float
    """The paper's mean."""
    paper_std: float
    """The paper's standard deviation."""

    @property
    def tolerance(self) -> float:
        """``max(20% of the paper's value, 2 x the paper's standard deviation)``."""
        return max(0.2 * abs(self.paper), 2.0 * self.paper_std)

    @property
    def within(self) -> bool:
        """Whether our mean lies within :attr:`tolerance` of the paper's."""
        return math.isfinite(self.ours) and abs(self.ours - self.paper) <= self.tolerance + 1e-12

    def describe(self) -> str:
        """``"a min_distance 0.33 vs 0.22 (+/- 0.08)"``."""
        return (
            f"{self.label} {self.column} {self.ours:.2f} vs {self.paper:g} "
            f"(+/- {self.tolerance:.2f})"
        )


@dataclass(frozen=True, kw_only=True)
class NavigationResult:
    """The runs of the navigation experiment and the tables made from them."""

    setup: NavigationSetup
    """What was run."""
    results: tuple[EpisodeResult, ...]
    """One result per run, row by row, seed by seed."""
    wall_s: float
    """Wall time of the whole experiment [s]."""

    def summaries(self) -> dict[str, MetricsSummary]:
        """Aggregated metrics per instruction label, in table order."""
        out: dict[str, MetricsSummary] = {}
        for item in self.setup.instructions:
            episodes = [r.episode_metrics() for r in self.results if r.job.label == item.label]
            if episodes:
                out[item.label] = population_aggregate(episodes)
        return out

    def table(self, columns: Sequence[Column] = PAPER_COLUMNS) -> str:
        """The Markdown table, like the paper's."""
        summaries = self.summaries()
        rows = [(_instruction(label).title, s) for label, s in summaries.items()]
        return format_table(rows, columns, label="Additional Instructions")

    def comparison(self) -> str:
        """A Markdown table with each of our cells next to the paper's (``ours / paper``)."""
        summaries = self.summaries()
        header = ["Row", *(_HEAD[c] for c in PAPER_COLUMNS)]
        lines = [
            "| " + " | ".join(header) + " |",
            "|" + "|".join([":---"] + [" :---: "] * len(PAPER_COLUMNS)) + "|",
        ]
        for label, summary in summaries.items():
            paper = PAPER_NAVIGATION_TABLE[label]
            cells = [label]
            for column in PAPER_COLUMNS:
                ours = _cell(summary, column)
                mean, std = paper[column]
                theirs = f"{mean:.2f}" if column == "collision_rate" else f"{mean:g} ({std:g})"
                cells.append(f"{ours} / {theirs}")
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def cells(self) -> list[CellCheck]:
        """Every cell of :data:`TOLERANCE_COLUMNS` of every measured row against the
        paper's."""
        out = []
        for label, summary in self.summaries().items():
            for column in TOLERANCE_COLUMNS:
                mean, std = PAPER_NAVIGATION_TABLE[label][column]
                ours = float(getattr(summary, column).mean)
                out.append(
                    CellCheck(label=label, column=column, ours=ours, paper=mean, paper_std=std)
                )
        return out

    def cells_text(self) -> str:
        """How many cells are within tolerance, and the others, as one paragraph."""
        cells = self.cells()
        off = [c for c in cells if not c.within]
        line = (
            f"**{len(cells) - len(off)} of {len(cells)} cells within tolerance** "
            "(max(20% of the paper's value, 2 x the paper's std))"
        )
        if off:
            line += "; off: " + "; ".join(c.describe() for c in off)
        return line + ".\n"

    def relations(self) -> list[Relation]:
        """The paper's qualitative findings, checked on the measured table."""
        s = self.summaries()
        out: list[Relation] = []
        rates = {label: x.collision_rate for label, x in s.items()}
        out.append(
            Relation(
                name="no collisions in any run",
                holds=all(rate == 0.0 for rate in rates.values()),
                detail=", ".join(f"{k}: {v:.2f}" for k, v in rates.items()),
            )
        )
        if "a" not in s:
            return out
        base = s["a"]
        for label, word in (("b", "drive quickly"), ("d", "factory")):
            if label in s:
                x = s[label]
                out.append(
                    Relation(
                        name=f"{label}) {word} is faster than the default (shorter, higher v)",
                        holds=x.duration.mean < base.duration.mean
                        and x.mean_speed.mean > base.mean_speed.mean,
                        detail=f"duration {x.duration.mean:.1f} vs {base.duration.mean:.1f} s, "
                        f"v {x.mean_speed.mean:.2f} vs {base.mean_speed.mean:.2f} m/s",
                    )
                )
        for label, word in (("c", "drive carefully"), ("e", "hospital")):
            if label in s:
                x = s[label]
                out.append(
                    Relation(
                        name=f"{label}) {word} is slower and smoother than the default "
                        "(longer, lower v, lower mean |a| and |omega|)",
                        holds=x.duration.mean > base.duration.mean
                        and x.mean_speed.mean < base.mean_speed.mean
                        and x.mean_abs_acceleration.mean < base.mean_abs_acceleration.mean
                        and x.mean_abs_angular_velocity.mean < base.mean_abs_angular_velocity.mean,
                        detail=f"duration {x.duration.mean:.1f} vs {base.duration.mean:.1f} s, "
                        f"v {x.mean_speed.mean:.2f} vs {base.mean_speed.mean:.2f}, "
                        f"|a| {x.mean_abs_acceleration.mean:.3f} vs "
                        f"{base.mean_abs_acceleration.mean:.3f}, |omega| "
                        f"{x.mean_abs_angular_velocity.mean:.3f} vs "
                        f"{base.mean_abs_angular_velocity.mean:.3f}",
                    )
                )
        if "f" in s:
            f = s["f"].min_distance.mean
            others = {k: x.min_distance.mean for k, x in s.items() if k != "f"}
            out.append(
                Relation(
                    name="f) keep 1.5 m has the largest minimum distance",
                    holds=all(f > v for v in others.values()),
                    detail=f"f {f:.2f} m; others "
                    + ", ".join(f"{k} {v:.2f}" for k, v in others.items()),
                )
            )
            out.append(
                Relation(
                    name="f) keep 1.5 m reaches a mean minimum distance of at least 1.10 m "
                    "(paper 1.16 m)",
                    holds=f >= 1.10,
                    detail=f"mean minimum distance {f:.2f} m (std {s['f'].min_distance.std:.2f})",
                )
            )
        out.extend(_setup_relations(s))
        return out

    def relations_text(self) -> str:
        """The relations as a Markdown list."""
        return "".join(
            f"- [{'x' if r.holds else ' '}] {r.name}: {r.detail}\n" for r in self.relations()
        )

    def rows(self) -> list[dict[str, Any]]:
        """One flat row per run (seeds included, so any row can be rerun alone)."""
        return [r.row() for r in self.results]

    def runs_csv(self) -> str:
        """The per-run rows as CSV."""
        rows = self.rows()
        buffer = io.StringIO()
        fields = [k for k in rows[0] if k != "options"] if rows else []
        writer = csv.DictWriter(buffer, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow(row)
        return buffer.getvalue()

    def summary_csv(self) -> str:
        """The aggregated table as CSV: ``label, instruction, episodes, <column>_mean/_std``."""
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        stats = [c for c in PAPER_COLUMNS if c != "collision_rate"]
        writer.writerow(
            [
                "label",
                "instruction",
                "episodes",
                "collision_rate",
                "success_rate",
                *(f"{c}_{k}" for c in stats for k in ("mean", "std")),
            ]
        )
        for label, x in self.summaries().items():
            values: list[Any] = [
                label,
                _instruction(label).text or "(Default)",
                x.episodes,
                x.collision_rate,
                x.success_rate,
            ]
            for column in stats:
                stat = getattr(x, column)
                values += [_num(stat.mean), _num(stat.std)]
            writer.writerow(values)
        return buffer.getvalue()

    def to_json(self) -> str:
        """Setup, summaries, relations and per-run rows as JSON."""
        payload = {
            "experiment": "navigation",
            "setup": self.setup.to_dict(),
            "wall_s": round(self.wall_s, 2),
            "summaries": {
                label: {"instruction": _instruction(label).text or "(Default)", **_summary_dict(x)}
                for label, x in self.summaries().items()
            },
            "paper": PAPER_NAVIGATION_TABLE,
            "cells": [
                {**asdict(c), "tolerance": c.tolerance, "within": c.within} for c in self.cells()
            ],
            "relations": [asdict(r) for r in self.relations()],
            "runs": self.rows(),
        }
        return json.dumps(payload, indent=1, allow_nan=False)

    def markdown(self) -> str:
        """Table, comparison with the paper and relations, as one Markdown document."""
        seeds = self.setup.seeds
        return (
            "# Navigation metrics\n\n"
            f"{self.setup.scenario}, llm {mask_spec(self.setup.llm)!r}, "
            f"{self.setup.runs} run(s) per "
            f"instruction (seeds {seeds[0]}..{seeds[-1]}), wall time {self.wall_s:.1f} s.\n\n"
            + _setup_line(self)
            + self.table()
            + "\n## Ours / paper\n\n"
            + self.comparison()
            + "\n"
            + self.cells_text()
            + "\n## Expected relations\n\n"
            + self.relations_text()
        )

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``navigation.md``, ``navigation.csv``, ``navigation_runs.csv`` and
        ``navigation.json`` into ``out_dir`` (created if needed).

        Returns:
            The paths written.
        """
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        files = {
            "navigation.md": self.markdown(),
            "navigation.csv": self.summary_csv(),
            "navigation_runs.csv": self.runs_csv(),
            "navigation.json": self.to_json() + "\n",
        }
        written = []
        for name, text in files.items():
            path = folder / name
            path.write_text(text, encoding="utf-8")
            written.append(path)
        return written

    def figure_traces(self, label: str) -> list[Trace]:
        """One :class:`~heyrobot.plotting.Trace` per run of an instruction (runs that kept
        their trajectories), labelled by seed."""
        from heyrobot.plotting import Trace, tracks_from_padded

        _instruction(label)
        traces = []
        for result in self.results:
            if result.job.label != label or result.states is None or len(result.states) == 0:
                continue
            robot = np.asarray(result.states, dtype=float)[:, :2]
            asked: list[tuple[float, float, str]] = []
            applied: list[tuple[float, float, str]] = []
            duration = float(result.metrics.get("duration", 0.0))
            dt = duration / (len(robot) - 1) if len(robot) > 1 and duration > 0 else 0.0
            for t, marks in ((result.job.query_at, asked), (result.applied_at, applied)):
                if t is None or result.job.query is None:
                    continue
                k = 0 if dt <= 0 else int(np.clip(round(t / dt), 0, len(robot) - 1))
                if np.all(np.isfinite(robot[k])):
                    marks.append((float(robot[k, 0]), float(robot[k, 1]), "1"))
            people = [] if result.humans is None else tracks_from_padded(result.humans)
            traces.append(
                Trace(
                    label=f"seed {result.job.seed}",
                    robot=robot,
                    people=people,
                    asked=asked,
                    applied=applied,
                )
            )
        return traces

    def write_figures(self, out_dir: str | Path) -> list[Path]:
        """Write the trajectory figures into ``out_dir`` (created if needed).

        ``navigation_<label>.png`` per instruction (every run in its own colour, the people
        of the first run, where the request was asked and applied), and
        ``navigation_trajectories.png`` (every instruction in its own colour). Runs without
        trajectories are left out; an instruction without any gets no figure.

        Returns:
            The paths written.

        Raises:
            MissingExtraError: If matplotlib is not installed.
        """
        from heyrobot.plotting import plot_traces

        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        walls = next((r.walls for r in self.results if r.walls is not None), None)
        path = next((r.path for r in self.results if r.path is not None and len(r.path) >= 2), None)
        written: list[Path] = []
        overview: list[Trace] = []
        for item in self.setup.instructions:
            traces = self.figure_traces(item.label)
            if not traces:
                continue
            shown = [traces[0], *(replace(t, people=[]) for t in traces[1:])]
            target = folder / f"navigation_{item.label}.png"
            plot_traces(
                shown,
                target,
                title=f"{item.title}  ({len(traces)} run(s), {self.setup.scenario})",
                walls=walls,
                path=path,
                note=f"request: {item.query!r}; people drawn for {traces[0].label}",
            )
            written.append(target)
            for k, trace in enumerate(traces):
                overview.append(
                    replace(
                        trace, label=item.title if k == 0 else "", people=[], asked=[], applied=[]
                    )
                )
        if overview:
            target = folder / "navigation_trajectories.png"
            _plot_grouped(
                overview,
                target,
                walls=walls,
                path=path,
                title=f"Navigation: robot trajectories per instruction "
                f"({self.setup.runs} run(s) each)",
            )
            written.append(target)
        return written


def _plot_grouped(traces: list[Any], target: Path, *, walls: Any, path: Any, title: str) -> None:
    """Traces grouped by instruction: a trace with a label starts a new colour."""
    from heyrobot.plotting import COLORS, plot_traces

    colors: list[str] = []
    group = -1
    for trace in traces:
        if trace.label:
            group += 1
        colors.append(COLORS[group % len(COLORS)])
    plot_traces(
        traces,
        target,
        title=title,
        walls=walls,
        path=path,
        show_humans=False,
        show_queries=False,
        colors=colors,
    )


_HEAD: dict[str, str] = {
    "collision_rate": "Col. rate",
    "duration": "Dur. [s]",
    "path_length": "Path len [m]",
    "min_distance": "Min Dist. [m]",
    "mean_speed": "v [m/s]",
    "mean_abs_acceleration": "a [m/s^2]",
    "mean_abs_angular_velocity": "omega [rad/s]",
}


def _cell(summary: MetricsSummary, column: Column) -> str:
    if column == "collision_rate":
        return f"{summary.collision_rate:.2f}"
    stat = getattr(summary, column)
    return str(stat.format(1 if column == "duration" else 2))


def _num(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _setup_line(result: NavigationResult) -> str:
    """Planner, protocol, limit and the planner's time per tick, as one paragraph."""
    setup = result.setup
    planner = setup.planner_line
    answers = (
        f", one answer per {setup.answers}" if setup.protocol == "paper" else ", asked per run"
    )
    line = (
        f"Planner {planner}, protocol {setup.protocol}{answers}, templates {setup.templates}, "
        f"time limit {setup.max_time:g} s."
    )
    means = [r.solve_ms["mean"] for r in result.results if "mean" in r.solve_ms]
    if means:
        p95 = max(r.solve_ms["p95"] for r in result.results if "p95" in r.solve_ms)
        worst = max(r.solve_ms["max"] for r in result.results if "max" in r.solve_ms)
        line += (
            f" Planner time per tick: mean {float(np.mean(means)):.1f} ms, largest run p95 "
            f"{p95:.1f} ms, max {worst:.1f} ms."
        )
    return line + "\n\n"


def _setup_relations(s: dict[str, MetricsSummary]) -> list[Relation]:
    """The reproduction's own targets: every run finishes, rows a-e near the paper's."""
    out = [
        Relation(
            name="every run reaches the finish within the time limit",
            holds=all(x.success_rate == 1.0 for x in s.values()),
            detail=", ".join(f"{k}: {x.success_rate:.2f}" for k, x in s.items()),
        )
    ]
    near: list[str] = []
    ok = True
    for label in ("a", "b", "c", "d", "e"):
        if label not in s:
            continue
        for column in ("duration", "mean_speed"):
            ours = float(getattr(s[label], column).mean)
            paper = PAPER_NAVIGATION_TABLE[label][column][0]
            off = (ours - paper) / paper
            ok = ok and abs(off) <= 0.2
            near.append(f"{label} {column} {ours:.2f} vs {paper:g} ({100 * off:+.0f}%)")
    if near:
        out.append(
            Relation(
                name="rows a-e: mean duration and speed within 20% of the paper's",
                holds=ok,
                detail="; ".join(near),
            )
        )
    return out


def _summary_dict(summary: MetricsSummary) -> dict[str, Any]:
    out: dict[str, Any] = {
        "episodes": summary.episodes,
        "collision_rate": summary.collision_rate,
        "success_rate": summary.success_rate,
    }
    for name in (
        "duration",
        "path_length",
        "min_distance",
        "mean_speed",
        "mean_abs_acceleration",
        "mean_abs_angular_velocity",
        "mean_abs_jerk",
        "time_intimate",
        "time_personal",
    ):
        stat = getattr(summary, name)
        out[name] = {"mean": _num(stat.mean), "std": _num(stat.std)}
    return out


def run_navigation(
    setup: NavigationSetup | None = None,
    *,
    executor: Executor | None = None,
    progress: Progress | None = None,
) -> NavigationResult:
    """Run the navigation experiment.

    With the paper's protocol and ``setup.answers == "launch"`` each row's request is
    answered once, here, and its runs share the answer.

    Args:
        setup: What to run (default: the paper's six rows, ten seeds each).
        executor: Where to run the episodes (default: serially in this process).
        progress: Updated after every episode.

    Returns:
        The runs and the tables made from them.
    """
    setup = setup if setup is not None else NavigationSetup()
    started = time.perf_counter()
    jobs = navigation_jobs(setup)
    if setup.answers == "launch" and setup.protocol == "paper":
        # One answer per row (the row's first job), as the authors' launches: asked here.
        shared = {}
        for job in jobs:
            if job.label not in shared:
                shared[job.label] = paper_answer(job)
        jobs = [replace(job, answer=shared[job.label]) for job in jobs]
    results = fan_out(run_episode, jobs, executor=executor, progress=progress)
    return NavigationResult(
        setup=setup, results=tuple(results), wall_s=time.perf_counter() - started
    )
