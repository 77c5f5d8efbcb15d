"""What a run leaves behind: one :class:`TickRecord` per tick, one :class:`QueryRecord` per
query, and the :class:`Episode` that metrics, plots, replays and files are made from.

:meth:`Episode.save` writes an episode file (a versioned ``.npz`` with a JSON header, see
``docs/viz.md``); :meth:`Episode.load` reads one back with bounded, checked parsing.
"""

from heyrobot.episodes._records import EPISODE_FORMAT as EPISODE_FORMAT
from heyrobot.episodes._records import (
    EPISODE_FORMAT_VERSION,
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
    "Episode",
    "QueryOutcome",
    "QueryRecord",
    "QueryStatus",
    "TickRecord",
    "saved_metrics",
]
