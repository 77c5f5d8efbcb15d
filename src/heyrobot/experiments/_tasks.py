"""The paper's task experiment: "follow the reference path" vs "follow the closest human".

Both tasks run in the corridor (people walking both ways, a reference path through the
centre); the request is given at ``t = 0``. A run of "follow the closest human" should end
next to a person, away from the path when that person is; a run of "follow the reference
path" should stay on the path. The figure overlays the runs of each task: the robot in blue,
the person closest to the robot at the end of the run in green, the path dashed.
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
from numpy.typing import NDArray

from heyrobot.errors import ConfigError
from heyrobot.experiments._fanout import (
    EpisodeJob,
    EpisodeResult,
    OptionValue,
    Progress,
    fan_out,
    run_episode,
    seed_range,
)

__all__ = [
    "TASKS",
    "Task",
    "TaskRun",
    "TasksResult",
    "TasksSetup",
    "path_deviation",
    "run_tasks",
    "task_jobs",
]

FloatArray = NDArray[np.float64]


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


def _task(label: str) -> Task:
    for task in TASKS:
        if task.label == label:
            return task
    raise ConfigError(f"unknown task {label!r}; choose from {', '.join(t.label for t in TASKS)}")


@dataclass(frozen=True, kw_only=True)
class TasksSetup:
    """What to run."""

    runs: int = 5
    """Runs (seeds) per task."""
    first_seed: int = 0
    """Seeds are ``first_seed, first_seed + 1, ...``."""
    labels: tuple[str, ...] = tuple(t.label for t in TASKS)
    """Tasks to run, by label."""
    scenario: str = "corridor"
    """Scenario name (it needs a reference path and people)."""
    options: tuple[tuple[str, OptionValue], ...] = ()
    """Scenario options as ``(name, value)`` pairs."""
    max_time: float = 30.0
    """Robot-time limit of each run [s]; following a person never reaches the path's end."""
    llm: str = "stub"
    """Language-model spec."""

    def __post_init__(self) -> None:
        seed_range(self.runs, self.first_seed)
        if not self.labels:
            raise ConfigError("give at least one task label")
        for label in self.labels:
            _task(label)

    @property
    def seeds(self) -> tuple[int, ...]:
        """The seeds of every task."""
        return seed_range(self.runs, self.first_seed)


def task_jobs(setup: TasksSetup) -> list[EpisodeJob]:
    """One job (with trajectories) per (task, seed)."""
    return [
        EpisodeJob(
            label=label,
            scenario=setup.scenario,
            seed=seed,
            query=_task(label).query,
            options=setup.options,
            max_time=setup.max_time,
            llm=setup.llm,
            trajectory=True,
        )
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
        label=result.job.label,
        seed=result.job.seed,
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
        opts = dict(self.setup.options)
        robot_radius = float(opts.get("robot_radius", 0.3))
        human_radius = float(opts.get("human_radius", 0.3))
        return [_task_run(r, robot_radius=robot_radius, human_radius=human_radius)
                for r in self.results]

    def table(self) -> str:
        """One Markdown row per run."""
        lines = [
            "| Task | Seed | Route | Dur. [s] | Collisions | Final dist. to person [m] | "
            "Mean dist. to person, last 5 s [m] | Final dist. to path [m] | "
            "Max dist. to path [m] |",
            "|:---|---:|:---|---:|---:|---:|---:|---:|---:|",
        ]
        for run in self.runs():
            lines.append(
                f"| {_task(run.label).query} | {run.seed} | {run.route} | {run.duration:.1f} | "
                f"{run.collisions} | {run.final_human_distance:.2f} | "
                f"{run.mean_human_distance_last_5s:.2f} | {run.final_path_distance:.2f} | "
                f"{run.max_path_distance:.2f} |"
            )
        return "\n".join(lines) + "\n"

    def summary(self) -> str:
        """Means per task, and whether the two behaviours are distinct as expected."""
        runs = self.runs()
        lines = []
        means: dict[str, dict[str, float]] = {}
        for label in self.setup.labels:
            mine = [r for r in runs if r.label == label]
            means[label] = {
                "final_human": float(np.mean([r.final_human_distance for r in mine])),
                "final_path": float(np.mean([r.final_path_distance for r in mine])),
                "max_path": float(np.mean([r.max_path_distance for r in mine])),
            }
            m = means[label]
            lines.append(
                f"- {_task(label).query} ({len(mine)} runs): final distance to the closest "
                f"person {m['final_human']:.2f} m, final distance to the path "
                f"{m['final_path']:.2f} m, max distance to the path {m['max_path']:.2f} m"
            )
        if "path" in means and "human" in means:
            ok = (means["human"]["final_human"] < means["path"]["final_human"]
                  and means["path"]["max_path"] < means["human"]["max_path"])
            lines.append(
                f"- [{'x' if ok else ' '}] distinct behaviours: following the person ends "
                "nearer a person, following the path stays nearer the path"
            )
        return "\n".join(lines) + "\n"

    def markdown(self) -> str:
        """Summary and per-run table."""
        seeds = self.setup.seeds
        return (
            "# Tasks: follow the reference path vs follow the closest human\n\n"
            f"{self.setup.scenario}, llm {self.setup.llm!r}, {self.setup.runs} run(s) per task "
            f"(seeds {seeds[0]}..{seeds[-1]}), time limit {self.setup.max_time:g} s, wall time "
            f"{self.wall_s:.1f} s.\n\n" + self.summary() + "\n" + self.table()
        )

    def to_json(self) -> str:
        """Setup, per-run end figures and rows as JSON."""
        payload = {
            "experiment": "tasks",
            "setup": {**asdict(self.setup), "options": dict(self.setup.options)},
            "wall_s": round(self.wall_s, 2),
            "runs": [_finite(asdict(r)) for r in self.runs()],
            "rows": [r.row() for r in self.results],
        }
        return json.dumps(payload, indent=1, allow_nan=False)

    def plot(self, path: str | os.PathLike[str]) -> None:
        """Save the figure: one panel per task, its runs overlapping (like the paper's).

        Raises:
            MissingExtraError: If matplotlib is not installed.
        """
        from heyrobot.plotting import require_matplotlib

        plt = require_matplotlib()
        labels = list(self.setup.labels)
        fig, axes = plt.subplots(len(labels), 1, figsize=(10, 2.9 * len(labels)), dpi=110,
                                 squeeze=False)
        titles = {"human": "(a) Follow the closest human.", "path": "(b) Follow the path."}
        for ax, label in zip(axes[:, 0], sorted(labels, key=lambda x: x != "human"),
                             strict=True):
            mine = [r for r in self.results if r.job.label == label]
            _draw_runs(ax, mine)
            ax.set_title(titles.get(label, _task(label).query), fontsize=10)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.legend(loc="upper right", fontsize=7)
        fig.suptitle(
            f"{self.setup.runs} overlapping runs per task: robot (blue), closest person at the "
            "end (green), reference path (dashed)", fontsize=9,
        )
        fig.tight_layout()
        fig.savefig(os.fspath(path))
        plt.close(fig)

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``tasks.md``, ``tasks.json`` and the figure ``tasks.png`` into ``out_dir``.

        Raises:
            MissingExtraError: If matplotlib is not installed (for the figure).
        """
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        md, js, png = folder / "tasks.md", folder / "tasks.json", folder / "tasks.png"
        md.write_text(self.markdown(), encoding="utf-8")
        js.write_text(self.to_json() + "\n", encoding="utf-8")
        self.plot(png)
        return [md, js, png]


def _finite(data: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in data.items()}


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
            ax.plot(result.path[:, 0], result.path[:, 1], "k--", lw=1.0,
                    label="reference path")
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
            ax.plot(track[:, 0], track[:, 1], color="tab:green", lw=1.2, alpha=0.8,
                    label="closest person" if first else None)
            ax.plot(track[-1, 0], track[-1, 1], "o", color="tab:green", ms=4)
        ax.plot(states[:, 0], states[:, 1], color="tab:blue", lw=1.6,
                label="robot" if first else None)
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
