"""Plots of episodes (optional extra ``plot``: ``pip install "heyrobot[plot]"``)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from heyrobot.errors import MissingExtraError

if TYPE_CHECKING:
    from heyrobot.navigator import Episode

__all__ = ["plot_episode", "plot_episodes", "require_matplotlib"]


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
        raise MissingExtraError(
            'plotting needs matplotlib: pip install "heyrobot[plot]"'
        ) from exc
    return plt


def plot_episodes(
    episodes: Sequence[Episode],
    path: str | os.PathLike[str],
    *,
    title: str = "",
    labels: Sequence[str] | None = None,
    walls: np.ndarray | None = None,
    show_humans: bool = True,
) -> None:
    """Overlay the robot (blue) and human (green) trajectories of episodes with the path.

    Args:
        episodes: The episodes to draw.
        path: Where to save the PNG.
        title: Figure title.
        labels: One legend label per episode.
        walls: Wall segments ``(M, 2, 2)`` to draw in grey.
        show_humans: Draw the people's tracks.

    Raises:
        MissingExtraError: If matplotlib is not installed.
    """
    plt = require_matplotlib()
    fig, ax = plt.subplots(figsize=(10, 4.5), dpi=110)
    if walls is not None:
        for seg in np.asarray(walls, dtype=float):
            ax.plot(seg[:, 0], seg[:, 1], color="0.4", lw=2)
    drawn_path = False
    for index, episode in enumerate(episodes):
        if len(episode.path) >= 2 and not drawn_path:
            ax.plot(episode.path[:, 0], episode.path[:, 1], "k--", lw=1, label="reference path")
            drawn_path = True
        if episode.goal is not None:
            ax.plot(*episode.goal, marker="*", color="gold", ms=14, mec="k")
        if show_humans and episode.ticks:
            humans, _ = episode.humans_padded()
            for j in range(humans.shape[1]):
                ax.plot(humans[:, j, 0], humans[:, j, 1], color="tab:green", lw=0.6, alpha=0.5)
        states = episode.states
        label = labels[index] if labels is not None else ("robot" if index == 0 else None)
        ax.plot(states[:, 0], states[:, 1], color="tab:blue", lw=1.8, label=label)
    if show_humans:
        ax.plot([], [], color="tab:green", lw=0.8, label="people")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.fspath(path))
    plt.close(fig)


def plot_episode(episode: Episode, path: str | os.PathLike[str], *, title: str = "") -> None:
    """Draw one episode (see :func:`plot_episodes`)."""
    plot_episodes([episode], path, title=title)
