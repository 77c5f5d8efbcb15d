"""See a run: a live view and recordings in Rerun, replays and animations of saved episodes.

- :class:`RerunRecorder`: a :class:`~heyrobot.navigator.Recorder` that logs every tick to
  Rerun (native viewer, ``.rrd`` file, or a web viewer served on localhost). Needs the
  optional extra ``viz`` (``pip install "heyrobot[viz]"``).
- :func:`replay`: a saved episode (:meth:`~heyrobot.navigator.Episode.save`) to Rerun, a GIF
  (Pillow) or an MP4 (ffmpeg).
- :func:`animate_episode`: the animation itself (matplotlib frames).
- :func:`bench_recorder`: what recording costs the control thread per tick.
- :func:`make_recorder`: the recorder command-line options ask for (or ``None``).

Importing this package does not import Rerun; the first use of a Rerun feature does.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from heyrobot.episodes import saved_metrics
    from heyrobot.viz._animate import animate_episode
    from heyrobot.viz._bench import RecorderBench, bench_recorder
    from heyrobot.viz._replay import replay
    from heyrobot.viz._rerun import RerunRecorder, make_recorder, require_rerun

__all__ = [
    "RecorderBench",
    "RerunRecorder",
    "animate_episode",
    "bench_recorder",
    "make_recorder",
    "replay",
    "require_rerun",
    "saved_metrics",
]

_LAZY = {
    "RerunRecorder": "heyrobot.viz._rerun",
    "require_rerun": "heyrobot.viz._rerun",
    "make_recorder": "heyrobot.viz._rerun",
    "replay": "heyrobot.viz._replay",
    "animate_episode": "heyrobot.viz._animate",
    "bench_recorder": "heyrobot.viz._bench",
    "RecorderBench": "heyrobot.viz._bench",
    "saved_metrics": "heyrobot.episodes",
}


def __getattr__(name: str) -> Any:
    """Load each part on first use (Rerun and matplotlib stay unimported until needed)."""
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module 'heyrobot.viz' has no attribute {name!r}")
    module = importlib.import_module(where)  # safe: fixed table of our own submodules
    return getattr(module, name)
