"""What a run leaves behind: one :class:`TickRecord` per tick, one :class:`QueryRecord` per
query, and the :class:`Episode` that metrics, plots, replays and files are made from.

:meth:`Episode.save` writes an episode file (a versioned ``.npz`` with a JSON header, see
``docs/viz.md``); :meth:`Episode.load` reads one back with bounded, checked parsing, into a
:class:`SavedTicks` sequence that builds each tick record when it is read. The file's limits
(``MAX_EPISODE_TICKS``, ``MAX_PEOPLE_PER_TICK``, ...) are importable from here.
"""

from heyrobot.episodes._columns import MAX_PEOPLE_PER_TICK as MAX_PEOPLE_PER_TICK
from heyrobot.episodes._columns import MAX_PLAN_COLUMNS as MAX_PLAN_COLUMNS
from heyrobot.episodes._columns import MAX_PLAN_ROWS as MAX_PLAN_ROWS
from heyrobot.episodes._columns import SavedTicks as SavedTicks
from heyrobot.episodes._file import EPISODE_FORMAT as EPISODE_FORMAT
from heyrobot.episodes._file import EPISODE_FORMAT_VERSION
from heyrobot.episodes._file import MAX_EPISODE_QUERIES as MAX_EPISODE_QUERIES
from heyrobot.episodes._file import MAX_EPISODE_TICKS as MAX_EPISODE_TICKS
from heyrobot.episodes._file import MAX_PATH_POINTS as MAX_PATH_POINTS
from heyrobot.episodes._file import MAX_WALLS as MAX_WALLS
from heyrobot.episodes._records import (
    Episode,
    QueryOutcome,
    QueryRecord,
    QueryStatus,
    TickRecord,
    saved_metrics,
)

__all__ = [
    "EPISODE_FORMAT_VERSION",
    "Episode",
    "QueryOutcome",
    "QueryRecord",
    "QueryStatus",
    "TickRecord",
    "saved_metrics",
]
