"""Animations of an episode: a top view per frame (matplotlib), written as GIF or MP4.

GIF frames are encoded with Pillow on one shared palette; MP4 needs ``ffmpeg`` on ``PATH``
(raw frames are piped to it). Both need matplotlib (extra ``plot``); GIF needs Pillow
(extra ``viz``).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError, MissingExtraError

if TYPE_CHECKING:
    from heyrobot.navigator import Episode

__all__ = ["animate_episode", "frame_indices", "render_frames"]


ROBOT = "#e6550d"
PLAN = "#3182bd"
PERSON_COLORS = (
    "#1f77b4",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#ffbb78",
)
MAX_FRAMES = 2000
"""Most frames one animation may have."""


def _pillow() -> Any:
    try:
        from PIL import Image
    except ImportError as exc:
        raise MissingExtraError('GIF export needs Pillow: pip install "heyrobot[viz]"') from exc
    return Image


def _matplotlib() -> Any:
    try:
        import matplotlib.collections
        import matplotlib.figure
        import matplotlib.patches
        from matplotlib.backends.backend_agg import FigureCanvasAgg
    except ImportError as exc:
        raise MissingExtraError('animations need matplotlib: pip install "heyrobot[plot]"') from exc
    return matplotlib, FigureCanvasAgg


def frame_indices(n_ticks: int, *, max_frames: int, every: int | None = None) -> list[int]:
    """The ticks an animation shows: every ``every``-th tick, or evenly at most ``max_frames``.

    The last tick is always included.
    """
    if n_ticks <= 0:
        return []
    stride = every if every is not None else max(1, math.ceil(n_ticks / max_frames))
    indices = list(range(0, n_ticks, stride))
    if indices[-1] != n_ticks - 1:
        indices.append(n_ticks - 1)
    return indices


def _caption(episode: Episode, t: float) -> str:
    lines = []
    for query in episode.queries:
        if query.issued_at > t + 1e-9:
            continue
        if query.applied_at is not None and query.applied_at <= t + 1e-9:
            lines.append(f'applied: "{query.text}"')
        elif query.status in ("failed", "cancelled") and (
            query.applied_at is None and query.ready_at is None
        ):
            lines.append(f'{query.status}: "{query.text}"')
        else:
            lines.append(f'asked: "{query.text}" (assistants at work)')
    return lines[-1] if lines else "no request yet"


def render_frames(
    episode: Episode,
    *,
    max_frames: int = 150,
    every: int | None = None,
    width_px: int = 800,
    trail_s: float = 2.0,
    title: str = "",
) -> Any:
    """Yield the animation's frames as ``(H, W, 3)`` ``uint8`` arrays (one per shown tick).

    Raises:
        MissingExtraError: If matplotlib is not installed.
        ConfigError: For an episode without ticks or a bad size.
    """
    if not episode.ticks:
        raise ConfigError("an animation needs an episode with at least one tick")
    if not (isinstance(width_px, int) and 160 <= width_px <= 4000):
        raise ConfigError(f"width_px must be an integer in 160..4000, got {width_px!r}")
    if not (isinstance(max_frames, int) and 1 <= max_frames <= MAX_FRAMES):
        raise ConfigError(f"max_frames must be an integer in 1..{MAX_FRAMES}, got {max_frames!r}")
    if every is not None and not (isinstance(every, int) and every >= 1):
        raise ConfigError(f"every must be a positive integer, got {every!r}")
    mpl, canvas_class = _matplotlib()
    from heyrobot.plotting import BREAK_DISTANCE, _split

    walls = np.asarray(episode.walls, dtype=float).reshape(-1, 2, 2)
    states = episode.states
    points = [walls.reshape(-1, 2), states[:, :2], np.asarray(episode.path).reshape(-1, 2)]
    cloud = np.concatenate([p for p in points if len(p)])
    cloud = cloud[np.all(np.isfinite(cloud), axis=1)]
    low, high = (
        (cloud.min(axis=0), cloud.max(axis=0))
        if len(cloud)
        else (np.array([-5.0, -5.0]), np.array([5.0, 5.0]))
    )
    low, high = low - 0.8, high + 0.8
    span = np.maximum(high - low, 1e-6)
    dpi = 100
    width_in = width_px / dpi
    height_in = float(np.clip(width_in * span[1] / span[0], 1.6, width_in)) + 0.9
    figure = mpl.figure.Figure(figsize=(width_in, height_in), dpi=dpi)
    canvas = canvas_class(figure)
    ax = figure.add_axes((0.05, 0.12, 0.93, 0.68))
    for segment in walls:
        ax.plot(segment[:, 0], segment[:, 1], color="0.2", lw=2.0, solid_capstyle="round")
    if len(episode.path) >= 2:
        ax.plot(episode.path[:, 0], episode.path[:, 1], "--", color="0.6", lw=0.9)
    if episode.goal is not None:
        ax.plot(*episode.goal, marker="*", ms=12, color="gold", mec="k", ls="none")
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=7)
    (trail_line,) = ax.plot([], [], color=ROBOT, lw=1.6)
    (plan_line,) = ax.plot([], [], color=PLAN, lw=1.2, alpha=0.9)
    (heading_line,) = ax.plot([], [], color="k", lw=1.5)
    robot_patch = mpl.patches.Circle(
        (0, 0), episode.robot_radius, facecolor=ROBOT, edgecolor="k", lw=0.8, zorder=5
    )
    ax.add_patch(robot_patch)
    figure.text(0.02, 0.95, title, fontsize=10, weight="bold", va="top")
    status = figure.text(0.02, 0.885, "", fontsize=8.5, va="top", family="monospace")
    request = figure.text(0.02, 0.03, "", fontsize=9, va="bottom", color="#08519c")
    moving = [trail_line, plan_line, heading_line, robot_patch]
    for artist in (*moving, status, request):
        artist.set_animated(True)
    # Blitting: the axes, ticks and walls are drawn once; each frame draws only what moves.
    canvas.draw()
    background = canvas.copy_from_bbox(figure.bbox)
    person_artists: list[Any] = []
    times = episode.times
    people = _person_series(episode)
    trail_ticks = max(1, int(round(trail_s / max(episode.dt, 1e-6))))
    for k in frame_indices(len(episode.ticks), max_frames=max_frames, every=every):
        tick = episode.ticks[k]
        for artist in person_artists:
            artist.remove()
        person_artists = []
        x, y, theta, v = states[k]
        if np.isfinite(x) and np.isfinite(y):
            robot_patch.center = (float(x), float(y))
            robot_patch.set_visible(True)
            length = episode.robot_radius + 0.4
            heading_line.set_data(
                [x, x + length * math.cos(theta)], [y, y + length * math.sin(theta)]
            )
        else:
            robot_patch.set_visible(False)
        trail_line.set_data(states[: k + 1, 0], states[: k + 1, 1])
        plan = np.asarray(tick.plan_states, dtype=float)
        if plan.ndim == 2 and len(plan):
            plan_line.set_data(plan[:, 0], plan[:, 1])
        start = max(0, k - trail_ticks)
        circles, colors, segments, segment_colors = [], [], [], []
        for row in range(people.rows[k], people.rows[k + 1]):
            key = int(people.keys[row])
            px, py = people.positions[row]
            color = PERSON_COLORS[abs(key) % len(PERSON_COLORS)]
            circles.append(mpl.patches.Circle((px, py), float(people.radii[row])))
            colors.append(color)
            for piece in _split(people.trail(key, start, k), BREAK_DISTANCE):
                segments.append(piece)
                segment_colors.append(color)
        if circles:
            patches = mpl.collections.PatchCollection(
                circles,
                facecolors=colors,
                edgecolors="none",
                alpha=0.9,
                zorder=4,
                animated=True,
            )
            ax.add_collection(patches, autolim=False)
            person_artists.append(patches)
        if segments:
            lines = mpl.collections.LineCollection(
                segments, colors=segment_colors, linewidths=0.7, alpha=0.5, animated=True
            )
            ax.add_collection(lines, autolim=False)
            person_artists.append(lines)
        status.set_text(
            f"t = {times[k]:5.1f} s   v = {v:4.2f} m/s   behaviour v{tick.behavior_version}"
            f"   plan {tick.status}"
        )
        request.set_text(_caption(episode, float(times[k])))
        canvas.restore_region(background)
        for artist in (*person_artists, *moving):
            ax.draw_artist(artist)
        figure.draw_artist(status)
        figure.draw_artist(request)
        rgba = np.asarray(canvas.buffer_rgba())
        yield np.array(rgba[:, :, :3])


class _People:
    """The people of an episode for the frames: rows per tick, a key per row (track id, or
    ``-1 - slot`` without ids) and, per key, the ticks and positions it was seen at.

    Proportional to the people recorded (not to ticks times tracks): an episode of a
    hundred thousand ticks, each with someone new, costs one row each.
    """

    def __init__(self, episode: Episode) -> None:
        tick, self.positions, self.radii, ids = episode.people()
        n = len(episode.ticks)
        self.rows = np.searchsorted(tick, np.arange(n + 1), side="left")
        slot = np.arange(len(tick)) - self.rows[tick] if len(tick) else np.zeros(0, np.int64)
        self.keys = np.where(ids >= 0, ids, -1 - slot)
        order = np.argsort(self.keys, kind="stable")
        keys, first = np.unique(self.keys[order], return_index=True)
        self._tracks: dict[int, tuple[Any, FloatArray]] = {}
        for key, rows in zip(keys.tolist(), np.split(order, first[1:]), strict=True):
            self._tracks[int(key)] = (tick[rows], self.positions[rows])

    def trail(self, key: int, start: int, end: int) -> FloatArray:
        """Where ``key`` was from tick ``start`` to ``end`` (NaN rows where it was absent)."""
        ticks, positions = self._tracks[key]
        i0 = int(np.searchsorted(ticks, start, side="left"))
        i1 = int(np.searchsorted(ticks, end, side="right"))
        seen, points = ticks[i0:i1], positions[i0:i1]
        gaps = np.flatnonzero(np.diff(seen) > 1) + 1
        if len(gaps):
            points = np.insert(points, gaps, np.nan, axis=0)
        return np.asarray(points, dtype=float)


def _person_series(episode: Episode) -> _People:
    """The episode's people, indexed for drawing frames (see :class:`_People`)."""
    return _People(episode)


def animate_episode(
    episode: Episode,
    out: str | os.PathLike[str],
    *,
    fps: float = 10.0,
    max_frames: int = 150,
    every: int | None = None,
    width_px: int = 800,
    title: str = "",
) -> Path:
    """Write an animation of the episode: GIF (``.gif``) or MP4 (``.mp4``) by the suffix.

    Args:
        episode: The episode (for example :meth:`Episode.load` of a saved run).
        out: The file to write; its suffix chooses the format.
        fps: Frames per second of the animation.
        max_frames: At most this many frames (ticks are skipped evenly), unless ``every``.
        every: Show every ``every``-th tick instead.
        width_px: Width of the frames in pixels (the height follows the scene).
        title: Text at the top of every frame.

    Returns:
        The path written.

    Raises:
        MissingExtraError: Without matplotlib, without Pillow (GIF), or without ``ffmpeg``
            on ``PATH`` (MP4).
        ConfigError: For an unknown suffix, a bad option or an empty episode.
    """
    target = Path(out)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ConfigError(f"the animation's file must end in .gif or .mp4, got {target.name!r}")
    if not (isinstance(fps, (int, float)) and 0.5 <= fps <= 60):
        raise ConfigError(f"fps must be in 0.5..60, got {fps!r}")
    if not target.parent.is_dir():
        raise ConfigError(f"the folder of {target} does not exist")
    frames = render_frames(
        episode, max_frames=max_frames, every=every, width_px=width_px, title=title
    )
    if suffix == ".gif":
        _write_gif(frames, target, fps)
    else:
        _write_mp4(frames, target, fps)
    return target


def _write_gif(frames: Any, target: Path, fps: float) -> None:
    image = _pillow()
    images = []
    palette = None
    for frame in frames:
        picture = image.fromarray(frame, mode="RGB")
        if palette is None:
            palette = picture.quantize(colors=96, method=image.Quantize.MEDIANCUT)
            images.append(palette)
        else:
            images.append(picture.quantize(palette=palette, dither=image.Dither.NONE))
    if not images:
        raise ConfigError("the animation has no frames")
    images[0].save(
        os.fspath(target),
        save_all=True,
        append_images=images[1:],
        duration=int(round(1000.0 / fps)),
        loop=0,
        disposal=1,
    )


def ffmpeg_path() -> str:
    """The ``ffmpeg`` executable on ``PATH``.

    Raises:
        MissingExtraError: If there is none.
    """
    found = shutil.which("ffmpeg")
    if found is None:
        raise MissingExtraError(
            "MP4 export needs ffmpeg on PATH (e.g. apt-get install ffmpeg); "
            "write a .gif instead, which needs only Pillow"
        )
    return found


def _write_mp4(frames: Any, target: Path, fps: float) -> None:
    executable = ffmpeg_path()
    process = None
    try:
        for frame in frames:
            height, width = frame.shape[:2]
            if process is None:
                command = [
                    executable,
                    "-y",
                    "-loglevel",
                    "error",
                    "-f",
                    "rawvideo",
                    "-pix_fmt",
                    "rgb24",
                    "-s",
                    f"{width}x{height}",
                    "-r",
                    f"{fps:g}",
                    "-i",
                    "-",
                    "-vf",
                    "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                    "-pix_fmt",
                    "yuv420p",
                    "-c:v",
                    "libx264",
                    "-movflags",
                    "+faststart",
                    os.fspath(target),
                ]
                process = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
            if process.stdin is None:  # pragma: no cover - Popen(stdin=PIPE) sets it
                raise ConfigError("ffmpeg gave no input pipe")
            process.stdin.write(np.ascontiguousarray(frame).tobytes())
        if process is None:
            raise ConfigError("the animation has no frames")
        _, err = process.communicate(timeout=300)
        if process.returncode != 0:
            raise ConfigError(
                f"ffmpeg failed ({process.returncode}): {err.decode(errors='replace')[-500:]}"
            )
    except BrokenPipeError as exc:
        message = b""
        if process is not None and process.stderr is not None:
            message = process.stderr.read()[-500:]
        raise ConfigError(f"ffmpeg stopped: {message.decode(errors='replace')}") from exc
    finally:
        if process is not None and process.poll() is None:
            process.kill()
            process.wait()
