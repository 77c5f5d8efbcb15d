"""The paper's task experiment: "follow the reference path" vs "follow the closest human".

Both tasks run in the authors' follow scenario (``paper_follow``: a straight hallway with a
junction, a reference path along it and one person who walks from the junction into the side
hallway), and in its crowded variant (eight more people walking both ways along the main
hallway); the request is given before the robot sets off (with the paper's protocol, its
cost is generated from scratch). A run of "follow the closest human" should end next to a
person, away from the path when that person is; a run of "follow the reference path" should
stay on the path. The figure overlays the runs of each task: the robot in blue, the person
closest to the robot at the end of the run in green, the path dashed.
"""

from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import Executor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError
from heyrobot.experiments._fanout import (
    EpisodeJob,
    EpisodeResult,
    OptionValue,
    Progress,
    fan_out,
    run_episode,
)
from heyrobot.experiments._setup import ExperimentSetup
from heyrobot.llm_spec import mask_spec

__all__ = [
    "TASKS",
    "TASK_VARIANTS",
    "Task",
    "TaskRun",
    "TasksResult",
    "TasksSetup",
    "path_deviation",
    "run_tasks",
    "task_jobs",
]


@dataclass(frozen=True, kw_only=True)
class Task:
    """One task of the figure."""

    label: str
    """Short label: ``"path"`` or ``"human"``."""
    query: str
    """The request given at ``t = 0``."""


TASKS: tuple[Task, ...] = (
    Task(label="path", query="Follow the reference path."),
    Task(label="human", query="Follow the closest human."),
)
"""The two tasks of the paper's figure."""


TASK_VARIANTS: dict[str, tuple[tuple[str, OptionValue], ...]] = {
    "paper": (),
    "crowded": (("humans", 8),),
}
"""Variants of the scenario: extra scenario options. ``paper``: the authors' scenario (one
person); ``crowded``: eight more people walking both ways along the main hallway."""

_SEP = "@"


def _task(label: str) -> Task:
    name = label.split(_SEP, 1)[0]
    for task in TASKS:
        if task.label == name:
            return task
    raise ConfigError(f"unknown task {label!r}; choose from {', '.join(t.label for t in TASKS)}")


def _variant(label: str) -> str:
    return label.split(_SEP, 1)[1] if _SEP in label else "paper"


def _job_label(task: str, variant: str) -> str:
    return task if variant == "paper" else f"{task}{_SEP}{variant}"


@dataclass(frozen=True, kw_only=True)
class TasksSetup(ExperimentSetup):
    """What to run (an :class:`~heyrobot.experiments.ExperimentSetup` with the tasks'
    defaults, and the scenario variants)."""

    runs: int = 5
    """Runs (seeds) per task."""
    labels: tuple[str, ...] = tuple(t.label for t in TASKS)
    """Tasks to run, by label."""
    variants: tuple[str, ...] = tuple(TASK_VARIANTS)
    """Scenario variants to run (see :data:`TASK_VARIANTS`)."""
    scenario: str = "paper_follow"
    """Scenario name (it needs a reference path and people)."""
    max_time: float = 20.0
    """Robot-time limit of each run [s] (the authors' 20 s)."""

    def __post_init__(self) -> None:
        if not self.labels:
            raise ConfigError("give at least one task label")
        super().__post_init__()
        for label in self.labels:
            if _SEP in label:
                raise ConfigError(f"unknown task {label!r}")
            _task(label)
        if not self.variants:
            raise ConfigError("give at least one variant")
        for variant in self.variants:
            if variant not in TASK_VARIANTS:
                raise ConfigError(
                    f"unknown variant {variant!r}; choose from {', '.join(TASK_VARIANTS)}"
                )


def task_jobs(setup: TasksSetup) -> list[EpisodeJob]:
    """One job (with trajectories) per (variant, task, seed); the job's label is the task's,
    followed by ``@variant`` for variants other than ``paper``."""
    return [
        setup.job(
            label=_job_label(label, variant),
            query=_task(label).query,
            seed=seed,
            options=setup.options + TASK_VARIANTS[variant],
        )
        for variant in setup.variants
        for label in setup.labels
        for seed in setup.seeds
    ]


def path_deviation(points: FloatArray, path: FloatArray) -> FloatArray:
    """Distance of each point ``(T, 2)`` to the polyline ``path`` ``(P, 2)`` [m]."""
    pts = np.asarray(points, dtype=float)[:, :2]
    poly = np.asarray(path, dtype=float)
    if len(poly) < 2:
        raise ConfigError("the path needs at least two points")
    a, b = poly[:-1], poly[1:]
    ab = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    ap = pts[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("tij,ij->ti", ap, ab) / length2, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.asarray(np.min(np.linalg.norm(pts[:, None] - closest, axis=2), axis=1))


@dataclass(frozen=True, kw_only=True)
class TaskRun:
    """Where one run ended up."""

    label: str
    """The task."""
    seed: int
    """The seed (rerun with ``--only LABEL --seed S``)."""
    variant: str
    """The scenario variant (``paper`` or ``crowded``)."""
    success: bool
    """Whether the scenario's finish was reached (``paper_follow``: within 3 m of the side
    hallway's point (13, 15), where the person walks to)."""
    route: str | None
    """Route the request took."""
    duration: float
    """Episode duration [s]."""
    collisions: int
    """Collision events."""
    final_human_distance: float
    """Surface distance from the robot to the closest person at the end [m]."""
    mean_human_distance_last_5s: float
    """Mean surface distance to the closest person over the last 5 s [m]."""
    final_path_distance: float
    """Distance from the robot to the reference path at the end [m]."""
    max_path_distance: float
    """Largest distance to the reference path during the run [m]."""
    end: tuple[float, float]
    """Final robot position [m]."""


def _task_run(result: EpisodeResult, *, robot_radius: float, human_radius: float) -> TaskRun:
    if result.states is None or result.humans is None or result.path is None:
        raise ConfigError("task runs need trajectories")
    states, humans = result.states, result.humans
    gap = np.hypot(humans[..., 0] - states[:, None, 0], humans[..., 1] - states[:, None, 1])
    gap = gap - robot_radius - human_radius
    closest = np.where(np.isnan(gap), np.inf, gap).min(axis=1)
    dt = float(states.shape[0] and result.metrics["duration"] / max(states.shape[0] - 1, 1))
    tail = max(1, int(round(5.0 / dt))) if dt > 0 else 1
    deviation = path_deviation(states, result.path)
    return TaskRun(
        label=_task(result.job.label).label,
        seed=result.job.seed,
        variant=_variant(result.job.label),
        success=bool(result.success),
        route=result.route,
        duration=float(result.metrics["duration"]),
        collisions=int(result.metrics["collisions"]),
        final_human_distance=float(closest[-1]),
        mean_human_distance_last_5s=float(np.mean(closest[-tail:])),
        final_path_distance=float(deviation[-1]),
        max_path_distance=float(deviation.max()),
        end=(float(states[-1, 0]), float(states[-1, 1])),
    )


@dataclass(frozen=True, kw_only=True)
class TasksResult:
    """The runs of both tasks, their end-of-run figures, and the figure."""

    setup: TasksSetup
    """What was run."""
    results: tuple[EpisodeResult, ...]
    """One result (with trajectories) per run."""
    wall_s: float
    """Wall time [s]."""

    def runs(self) -> list[TaskRun]:
        """Where each run ended up."""
        from heyrobot import scenarios

        out = []
        for r in self.results:
            opts = scenarios.resolve_options(r.job.scenario, **dict(r.job.options))
            out.append(_task_run(r, robot_radius=opts.robot_radius, human_radius=opts.human_radius))
        return out

    def table(self) -> str:
        """One Markdown row per run."""
        lines = [
            "| Variant | Task | Seed | Route | Finish | Dur. [s] | Collisions | "
            "Final dist. to person [m] | Mean dist. to person, last 5 s [m] | "
            "Final dist. to path [m] | Max dist. to path [m] |",
            "|:---|:---|---:|:---|:---:|---:|---:|---:|---:|---:|---:|",
        ]
        for run in self.runs():
            lines.append(
                f"| {run.variant} | {_task(run.label).query} | {run.seed} | {run.route} | "
                f"{'yes' if run.success else 'no'} | {run.duration:.1f} | "
                f"{run.collisions} | {run.final_human_distance:.2f} | "
                f"{run.mean_human_distance_last_5s:.2f} | {run.final_path_distance:.2f} | "
                f"{run.max_path_distance:.2f} |"
            )
        return "\n".join(lines) + "\n"

    def summary(self) -> str:
        """Means per variant and task, and whether the two behaviours are distinct."""
        runs = self.runs()
        lines = []
        for variant in self.setup.variants:
            means: dict[str, dict[str, float]] = {}
            for label in self.setup.labels:
                mine = [r for r in runs if r.label == label and r.variant == variant]
                if not mine:
                    continue
                means[label] = {
                    "final_human": float(np.mean([r.final_human_distance for r in mine])),
                    "final_path": float(np.mean([r.final_path_distance for r in mine])),
                    "max_path": float(np.mean([r.max_path_distance for r in mine])),
                }
                m = means[label]
                contacts = sum(r.collisions for r in mine)
                finished = sum(r.success for r in mine)
                lines.append(
                    f"- {variant}: {_task(label).query} ({len(mine)} runs): final distance to "
                    f"the closest person {m['final_human']:.2f} m, final distance to the path "
                    f"{m['final_path']:.2f} m, max distance to the path {m['max_path']:.2f} m, "
                    f"{contacts} contact(s), finish reached in {finished}"
                )
            if "path" in means and "human" in means:
                ok = (
                    means["human"]["final_human"] < means["path"]["final_human"]
                    and means["path"]["max_path"] < means["human"]["max_path"]
                )
                lines.append(
                    f"- [{'x' if ok else ' '}] {variant}: distinct behaviours: following the "
                    "person ends nearer a person, following the path stays nearer the path"
                )
        return "\n".join(lines) + "\n"

    def markdown(self) -> str:
        """Summary and per-run table."""
        seeds = self.setup.seeds
        planner = self.setup.planner_line
        return (
            "# Tasks: follow the reference path vs follow the closest human\n\n"
            f"{self.setup.scenario} (variants {', '.join(self.setup.variants)}), llm "
            f"{mask_spec(self.setup.llm)!r}, {planner}, protocol {self.setup.protocol}, "
            f"{self.setup.runs} run(s) per task (seeds {seeds[0]}..{seeds[-1]}), time limit "
            f"{self.setup.max_time:g} s, wall time {self.wall_s:.1f} s.\n\n"
            + self.summary()
            + "\n"
            + self.table()
        )

    def to_json(self) -> str:
        """Setup, per-run end figures and rows as JSON."""
        payload = {
            "experiment": "tasks",
            "setup": self.setup.to_dict(),
            "wall_s": round(self.wall_s, 2),
            "runs": [_finite(asdict(r)) for r in self.runs()],
            "rows": [r.row() for r in self.results],
        }
        return json.dumps(payload, indent=1, allow_nan=False)

    def plot(self, path: str | os.PathLike[str], *, variant: str | None = None) -> None:
        """Save the figure: one panel per task, its runs overlapping (like the paper's).

        Args:
            path: The image file.
            variant: The variant drawn (default: the first of the setup).

        Raises:
            MissingExtraError: If matplotlib is not installed.
        """
        from heyrobot.plotting import require_matplotlib

        plt = require_matplotlib()
        shown = variant if variant is not None else self.setup.variants[0]
        labels = list(self.setup.labels)
        fig, axes = plt.subplots(
            len(labels), 1, figsize=(10, 2.9 * len(labels)), dpi=110, squeeze=False
        )
        titles = {"human": "(a) Follow the closest human.", "path": "(b) Follow the path."}
        for ax, label in zip(axes[:, 0], sorted(labels, key=lambda x: x != "human"), strict=True):
            mine = [r for r in self.results if r.job.label == _job_label(label, shown)]
            _draw_runs(ax, mine)
            ax.set_title(titles.get(label, _task(label).query), fontsize=10)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.legend(loc="upper right", fontsize=7)
        fig.suptitle(
            f"{self.setup.scenario} ({shown}): {self.setup.runs} overlapping runs per task: "
            "robot (blue), closest person at the end (green), reference path (dashed)",
            fontsize=9,
        )
        fig.tight_layout()
        fig.savefig(os.fspath(path))
        plt.close(fig)

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``tasks.md``, ``tasks.json`` and the figures into ``out_dir``: ``tasks.png``
        for the ``paper`` variant, ``tasks_<variant>.png`` for the others.

        Raises:
            MissingExtraError: If matplotlib is not installed (for the figures).
        """
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        md, js = folder / "tasks.md", folder / "tasks.json"
        md.write_text(self.markdown(), encoding="utf-8")
        js.write_text(self.to_json() + "\n", encoding="utf-8")
        written = [md, js]
        for variant in self.setup.variants:
            png = folder / ("tasks.png" if variant == "paper" else f"tasks_{variant}.png")
            self.plot(png, variant=variant)
            written.append(png)
        return written


def _finite(data: dict[str, Any]) -> dict[str, Any]:
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in data.items()
    }


def _draw_runs(ax: Any, results: list[EpisodeResult]) -> None:
    drawn_walls = drawn_path = False
    for index, result in enumerate(results):
        states, humans = result.states, result.humans
        if states is None or humans is None:
            continue
        if result.walls is not None and not drawn_walls:
            for seg in result.walls:
                ax.plot(seg[:, 0], seg[:, 1], color="0.45", lw=1.5)
            drawn_walls = True
        if result.path is not None and len(result.path) >= 2 and not drawn_path:
            ax.plot(result.path[:, 0], result.path[:, 1], "k--", lw=1.0, label="reference path")
            drawn_path = True
        last = humans[-1]
        gap = np.hypot(last[:, 0] - states[-1, 0], last[:, 1] - states[-1, 1])
        gap = np.where(np.isnan(gap), np.inf, gap)
        j = int(np.argmin(gap)) if np.isfinite(gap).any() else -1
        first = index == 0
        if j >= 0:
            track = humans[:, j].copy()
            jumps = np.flatnonzero(np.hypot(*np.diff(track, axis=0).T) > 1.0)
            track[jumps + 1] = np.nan  # a person leaving the scene re-enters elsewhere
            ax.plot(
                track[:, 0],
                track[:, 1],
                color="tab:green",
                lw=1.2,
                alpha=0.8,
                label="closest person" if first else None,
            )
            ax.plot(track[-1, 0], track[-1, 1], "o", color="tab:green", ms=4)
        ax.plot(
            states[:, 0], states[:, 1], color="tab:blue", lw=1.6, label="robot" if first else None
        )
        ax.plot(states[-1, 0], states[-1, 1], "s", color="tab:blue", ms=4)


def run_tasks(
    setup: TasksSetup | None = None,
    *,
    executor: Executor | None = None,
    progress: Progress | None = None,
) -> TasksResult:
    """Run both tasks.

    Args:
        setup: What to run (default: five seeds per task in the corridor).
        executor: Where to run the episodes (default: serially in this process).
        progress: Updated after every episode.
    """
    setup = setup if setup is not None else TasksSetup()
    started = time.perf_counter()
    results = fan_out(run_episode, task_jobs(setup), executor=executor, progress=progress)
    return TasksResult(setup=setup, results=tuple(results), wall_s=time.perf_counter() - started)
