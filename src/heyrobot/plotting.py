"""Plots of episodes (optional extra ``plot``: ``pip install "heyrobot[plot]"``).

Every episode (or run) gets its own colour and legend entry; the scene's walls are drawn by
default; people are drawn as tracks per track id, broken where a person leaves and comes back
(a new id, a tick without them, or a jump of more than ``break_distance`` metres between two
ticks); markers show where each query was asked (hollow circle) and where it took effect
(filled diamond), numbered in the order asked.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import MissingExtraError

if TYPE_CHECKING:
    from heyrobot.navigator import Episode

__all__ = [
    "BREAK_DISTANCE",
    "COLORS",
    "Trace",
    "draw_traces",
    "person_tracks",
    "plot_episode",
    "plot_episodes",
    "plot_traces",
    "require_matplotlib",
    "trace_of_episode",
    "tracks_from_padded",
]


BREAK_DISTANCE = 2.0
"""A person moving more than this between two ticks [m] starts a new track segment."""

COLORS = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#17becf",
    "#8c564b",
    "#e377c2",
    "#bcbd22",
    "#7f7f7f",
)
"""One colour per episode or instruction, in order."""


def require_matplotlib() -> Any:
    """Import matplotlib with the non-interactive Agg backend.

    Raises:
        MissingExtraError: If matplotlib is not installed.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise MissingExtraError('plotting needs matplotlib: pip install "heyrobot[plot]"') from exc
    return plt


def _split(points: FloatArray, break_distance: float) -> list[FloatArray]:
    """Split a track at non-finite points and at jumps longer than ``break_distance``."""
    out: list[FloatArray] = []
    current: list[FloatArray] = []
    last: FloatArray | None = None
    for p in points:
        if not np.all(np.isfinite(p)):
            if len(current) >= 2:
                out.append(np.array(current))
            current, last = [], None
            continue
        if last is not None and float(np.hypot(*(p - last))) > break_distance:
            if len(current) >= 2:
                out.append(np.array(current))
            current = []
        current.append(p)
        last = p
    if len(current) >= 2:
        out.append(np.array(current))
    return out


def person_tracks(
    episode: Episode, *, break_distance: float = BREAK_DISTANCE
) -> list[tuple[int, FloatArray]]:
    """The people's tracks of an episode as ``(track id, (k, 2) positions)`` segments.

    A person's track is broken where they are missing for a tick (left and came back) or
    jump more than ``break_distance`` metres between ticks. People recorded without ids
    (older records) are followed by their slot in the tick (id ``-1 - slot``), broken the
    same way. Segments of a single point are left out.
    """
    tick, positions, _, ids = episode.people()
    rows = np.searchsorted(tick, np.arange(len(episode.ticks) + 1), side="left")
    slot = np.arange(len(tick)) - rows[tick] if len(tick) else np.zeros(0, np.int64)
    keys = np.where(ids >= 0, ids, -1 - slot)
    tracks: list[tuple[int, FloatArray]] = []
    seen_order = dict.fromkeys(keys.tolist())  # first appearance order, as before
    order = np.argsort(keys, kind="stable")
    unique, first = np.unique(keys[order], return_index=True)
    by_key = dict(zip(unique.tolist(), np.split(order, first[1:]), strict=True))
    for pid in seen_order:
        picked = by_key[pid]
        points = positions[picked]
        gaps = np.flatnonzero(np.diff(tick[picked]) > 1) + 1  # absent in between: break
        if len(gaps):
            points = np.insert(points, gaps, np.nan, axis=0)
        for segment in _split(np.asarray(points, dtype=float), break_distance):
            tracks.append((int(pid), segment))
    return tracks


def tracks_from_padded(
    humans: FloatArray, *, break_distance: float = BREAK_DISTANCE
) -> list[FloatArray]:
    """Track segments from NaN-padded positions ``(T, n, 2)`` (slot order, no ids).

    Used for results that keep no ids (``EpisodeResult.humans``): a slot that changes person
    shows as a jump, and jumps longer than ``break_distance`` break the track.
    """
    array = np.asarray(humans, dtype=float)
    if array.ndim != 3 or array.shape[0] == 0:
        return []
    out: list[FloatArray] = []
    for j in range(array.shape[1]):
        out.extend(_split(array[:, j, :], break_distance))
    return out


@dataclass(frozen=True, kw_only=True)
class Trace:
    """One run to draw: the robot's path, the people's tracks and the query markers."""

    label: str
    """Legend label."""
    robot: FloatArray
    """Robot positions ``(T, 2)`` [m]."""
    people: list[FloatArray] = field(default_factory=list)
    """Track segments ``(k, 2)`` of the people."""
    asked: list[tuple[float, float, str]] = field(default_factory=list)
    """Where each query was asked: ``(x, y, mark)`` (the mark is written next to it, e.g.
    the query's number)."""
    applied: list[tuple[float, float, str]] = field(default_factory=list)
    """Where each query took effect: ``(x, y, mark)`` (the same mark as when asked)."""


def _position_at(times: FloatArray, robot: FloatArray, t: float) -> tuple[float, float] | None:
    if not len(times):
        return None
    k = int(np.clip(np.searchsorted(times, t - 1e-9), 0, len(times) - 1))
    x, y = robot[k]
    if not (np.isfinite(x) and np.isfinite(y)):
        return None
    return float(x), float(y)


def trace_of_episode(
    episode: Episode, label: str, *, break_distance: float = BREAK_DISTANCE
) -> Trace:
    """The :class:`Trace` of an episode (people tracks by id, query markers from its history)."""
    robot = episode.states[:, :2] if episode.ticks else np.zeros((0, 2))
    times = episode.times
    asked, applied = [], []
    for number, query in enumerate(episode.queries, start=1):
        where = _position_at(times, robot, query.issued_at)
        if where is not None:
            asked.append((*where, str(number)))
        if query.applied_at is not None:
            where = _position_at(times, robot, query.applied_at)
            if where is not None:
                applied.append((*where, str(number)))
    return Trace(
        label=label,
        robot=robot,
        people=[t for _, t in person_tracks(episode, break_distance=break_distance)],
        asked=asked,
        applied=applied,
    )


def draw_traces(
    ax: Any,
    traces: Sequence[Trace],
    *,
    walls: FloatArray | None = None,
    path: FloatArray | None = None,
    goal: tuple[float, float] | None = None,
    show_humans: bool = True,
    show_queries: bool = True,
    colors: Sequence[str] | None = None,
) -> None:
    """Draw traces on matplotlib axes: walls, reference path, goal, people, robots, queries.

    Each trace gets the next colour of ``colors`` (default :data:`COLORS`) and a legend
    entry; its people are drawn thin in the same colour.
    """
    palette = list(colors) if colors else list(COLORS)
    if walls is not None:
        for segment in np.asarray(walls, dtype=float).reshape(-1, 2, 2):
            ax.plot(segment[:, 0], segment[:, 1], color="0.25", lw=2.0, solid_capstyle="round")
    if path is not None and len(path) >= 2:
        ax.plot(path[:, 0], path[:, 1], "--", color="0.45", lw=1.0, label="reference path")
    if goal is not None:
        ax.plot(*goal, marker="*", color="gold", ms=14, mec="k", ls="none", label="goal")
    drew_people = drew_asked = drew_applied = False
    for index, trace in enumerate(traces):
        color = palette[index % len(palette)]
        if show_humans:
            for segment in trace.people:
                ax.plot(segment[:, 0], segment[:, 1], color=color, lw=0.6, alpha=0.35)
                drew_people = True
        ax.plot(trace.robot[:, 0], trace.robot[:, 1], color=color, lw=1.8, label=trace.label)
        if show_queries:
            for x, y, mark in trace.asked:
                ax.plot(x, y, "o", ms=8, mfc="none", mec=color, mew=1.5, zorder=5)
                ax.annotate(
                    mark,
                    (x, y),
                    textcoords="offset points",
                    xytext=(0, 7),
                    ha="center",
                    fontsize=7,
                    color=color,
                )
                drew_asked = True
            for x, y, mark in trace.applied:
                ax.plot(x, y, "D", ms=6, color=color, mec="k", mew=0.6, zorder=6)
                ax.annotate(
                    mark,
                    (x, y),
                    textcoords="offset points",
                    xytext=(0, -11),
                    ha="center",
                    fontsize=7,
                    color=color,
                )
                drew_applied = True
    if drew_people:
        ax.plot([], [], color="0.5", lw=0.8, alpha=0.6, label="people (by track)")
    if drew_asked:
        ax.plot([], [], "o", ms=7, mfc="none", mec="0.2", ls="none", label="query asked")
    if drew_applied:
        ax.plot([], [], "D", ms=6, color="0.4", mec="k", ls="none", label="query applied")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_traces(
    traces: Sequence[Trace],
    out: str | os.PathLike[str],
    *,
    title: str = "",
    walls: FloatArray | None = None,
    path: FloatArray | None = None,
    goal: tuple[float, float] | None = None,
    show_humans: bool = True,
    show_queries: bool = True,
    note: str = "",
    colors: Sequence[str] | None = None,
) -> None:
    """Save a figure of :func:`draw_traces` as an image (PNG, SVG, PDF by suffix).

    A trace with an empty label gets no legend entry; ``note`` is printed under the axes.

    Raises:
        MissingExtraError: If matplotlib is not installed.
    """
    plt = require_matplotlib()
    clouds = [t.robot for t in traces if len(t.robot)]
    if walls is not None and len(walls):
        clouds.append(np.asarray(walls, dtype=float).reshape(-1, 2))
    if path is not None and len(path):
        clouds.append(np.asarray(path, dtype=float).reshape(-1, 2))
    cloud = np.concatenate(clouds) if clouds else np.zeros((0, 2))
    cloud = cloud[np.all(np.isfinite(cloud), axis=1)]
    if len(cloud):
        low, high = cloud.min(axis=0), cloud.max(axis=0)
    else:
        low, high = np.array([-5.0, -5.0]), np.array([5.0, 5.0])
    margin = 0.04 * float(max(high - low)) + 0.5
    low, high = low - margin, high + margin
    span = np.maximum(high - low, 1e-6)
    height = float(np.clip(8.0 * span[1] / span[0], 1.8, 7.5)) + 1.6
    fig, ax = plt.subplots(figsize=(11, height), dpi=110)
    draw_traces(
        ax,
        traces,
        walls=walls,
        path=path,
        goal=goal,
        show_humans=show_humans,
        show_queries=show_queries,
        colors=colors,
    )
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal", adjustable="box")
    if title:
        ax.set_title(title, fontsize=10)
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    if note:
        fig.text(0.01, 0.01, note, fontsize=7, color="0.3", ha="left", va="bottom")
    fig.tight_layout()
    fig.savefig(os.fspath(out), bbox_inches="tight")
    plt.close(fig)


def plot_episodes(
    episodes: Sequence[Episode],
    path: str | os.PathLike[str],
    *,
    title: str = "",
    labels: Sequence[str] | None = None,
    walls: np.ndarray | None = None,
    show_humans: bool = True,
    show_queries: bool = True,
    draw_walls: bool = True,
    break_distance: float = BREAK_DISTANCE,
) -> None:
    """Overlay episodes, one colour and legend entry each, with the scene and the queries.

    Args:
        episodes: The episodes to draw.
        path: Where to save the image.
        title: Figure title.
        labels: One legend label per episode (default ``"episode 1"``, ... ; ``"robot"`` for
            a single episode).
        walls: Wall segments ``(M, 2, 2)`` to draw instead of the episodes' own.
        show_humans: Draw the people's tracks.
        show_queries: Mark where each query was asked and applied.
        draw_walls: Draw the walls (the first episode's that has any, or ``walls``).
        break_distance: A person's jump longer than this between ticks breaks the track [m].

    Raises:
        MissingExtraError: If matplotlib is not installed.
    """
    from heyrobot.errors import ConfigError

    if labels is not None and len(labels) != len(episodes):
        raise ConfigError(f"{len(labels)} labels for {len(episodes)} episodes")
    names = (
        list(labels)
        if labels is not None
        else (
            ["robot"] if len(episodes) == 1 else [f"episode {i + 1}" for i in range(len(episodes))]
        )
    )
    traces = [
        trace_of_episode(episode, name, break_distance=break_distance)
        for episode, name in zip(episodes, names, strict=True)
    ]
    scene_walls = None
    if draw_walls:
        if walls is not None:
            scene_walls = np.asarray(walls, dtype=float)
        else:
            scene_walls = next((e.walls for e in episodes if len(e.walls)), None)
    reference = next((e.path for e in episodes if len(e.path) >= 2), None)
    goal = next((e.goal for e in episodes if e.goal is not None), None)
    plot_traces(
        traces,
        path,
        title=title,
        walls=scene_walls,
        path=reference,
        goal=goal,
        show_humans=show_humans,
        show_queries=show_queries,
    )


def plot_episode(episode: Episode, path: str | os.PathLike[str], *, title: str = "") -> None:
    """Draw one episode (see :func:`plot_episodes`)."""
    plot_episodes([episode], path, title=title)
