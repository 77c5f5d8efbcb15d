"""Replay a saved episode: to Rerun, to a GIF, to an MP4."""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import TYPE_CHECKING

from heyrobot.errors import ConfigError

if TYPE_CHECKING:
    from heyrobot.navigator import Episode
    from heyrobot.viz._rerun import RerunRecorder

__all__ = ["replay"]


def replay(
    path: str | os.PathLike[str],
    *,
    rerun: bool | RerunRecorder = False,
    gif: str | os.PathLike[str] | None = None,
    mp4: str | os.PathLike[str] | None = None,
    plot: str | os.PathLike[str] | None = None,
    fps: float = 10.0,
    max_frames: int = 150,
    width_px: int = 800,
    title: str | None = None,
) -> Episode:
    """Load an episode file (:meth:`Episode.save`) and show or export it.

    Args:
        path: The episode file.
        rerun: ``True`` opens the native Rerun viewer on it; a :class:`RerunRecorder` (for
            example ``RerunRecorder(save="run.rrd")`` or ``RerunRecorder(serve=True)``)
            receives it instead and is closed here (a serving one keeps serving until its
            :meth:`~RerunRecorder.shutdown`).
        gif: Write an animated GIF here.
        mp4: Write an MP4 here (needs ``ffmpeg`` on ``PATH``).
        plot: Draw the trajectories into this image
            (:func:`heyrobot.plotting.plot_episode`; needs matplotlib, extra ``plot``).
        fps: Frames per second of the animations.
        max_frames: At most this many frames per animation.
        width_px: Width of the animation frames [px].
        title: Text on every frame (default: the file's name).

    Returns:
        The loaded episode.

    Raises:
        ConfigError: If no output is asked for, or the file cannot be loaded (also if it is
            not a regular file: a FIFO would block the load, a device never end it).
        MissingExtraError: If an output's optional dependency is missing.
    """
    from heyrobot.navigator import Episode
    from heyrobot.viz._animate import animate_episode

    if rerun is False and gif is None and mp4 is None and plot is None:
        raise ConfigError(
            "replay needs an output: rerun=True (or a RerunRecorder), gif, mp4 or plot"
        )
    _check_regular_file(path)
    episode = Episode.load(path)
    caption = Path(path).name if title is None else title
    if gif is not None:
        animate_episode(
            episode, gif, fps=fps, max_frames=max_frames, width_px=width_px, title=caption
        )
    if mp4 is not None:
        animate_episode(
            episode, mp4, fps=fps, max_frames=max_frames, width_px=width_px, title=caption
        )
    if plot is not None:
        from heyrobot.plotting import plot_episode

        plot_episode(episode, plot, title=caption)
    if rerun is not False:
        from heyrobot.viz._rerun import RerunRecorder

        recorder = RerunRecorder(spawn=True) if rerun is True else rerun
        if not isinstance(recorder, RerunRecorder):
            raise ConfigError(f"rerun must be True or a RerunRecorder, got {rerun!r}")
        recorder.log_episode(episode)
        recorder.close()
    return episode


def _check_regular_file(path: str | os.PathLike[str]) -> None:
    try:
        info = os.stat(path)
    except OSError as exc:
        raise ConfigError(
            f"cannot read the episode file {os.fspath(path)!r}: {exc.strerror or exc}"
        ) from exc
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(
            f"the episode file {os.fspath(path)!r} is not a regular file (a FIFO, a device "
            "or a folder cannot be loaded)"
        )
