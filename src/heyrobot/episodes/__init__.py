"""What a run leaves behind: one :class:`TickRecord` per tick, one :class:`QueryRecord` per
query, and the :class:`Episode` that metrics, plots, replays and files are made from.

:meth:`Episode.save` writes an episode file (a versioned ``.npz`` with a JSON header, see
``docs/viz.md``); :meth:`Episode.load` reads one back with bounded, checked parsing, into a
:class:`SavedTicks` sequence that builds each tick record when it is read; a file holds at
most :data:`MAX_EPISODE_TICKS` ticks (the other limits are in ``docs/viz.md``).
"""

from heyrobot.episodes._columns import SavedTicks
from heyrobot.episodes._file import EPISODE_FORMAT, EPISODE_FORMAT_VERSION, MAX_EPISODE_TICKS
from heyrobot.episodes._records import (
    Episode,
    QueryOutcome,
    QueryRecord,
    QueryStatus,
    TickRecord,
    saved_metrics,
)

__all__ = [
    "EPISODE_FORMAT",
    "EPISODE_FORMAT_VERSION",
    "MAX_EPISODE_TICKS",
    "Episode",
    "QueryOutcome",
    "QueryRecord",
    "QueryStatus",
    "SavedTicks",
    "TickRecord",
    "saved_metrics",
]
