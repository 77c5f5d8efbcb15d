"""A loaded episode's ticks as checked columns, and the records built from them on access.

:class:`SavedTicks` is what :meth:`Episode.load` puts in :attr:`Episode.ticks`: a sequence
that builds a :class:`TickRecord` when one is read, over the file's arrays (read-only). The
checks here are the ones both :meth:`Episode.save` and :meth:`Episode.load` apply, so a file
holds exactly what an episode can: per-tick counts bounded before anything is summed (no sum
can wrap), lengths that add up, and values an episode can hold.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
from numpy.typing import NDArray

from heyrobot.episodes._records import TickRecord
from heyrobot.errors import ConfigError
from heyrobot.robots import Command, RobotState

__all__ = [
    "FLAT_ARRAYS",
    "MAX_PEOPLE_PER_TICK",
    "MAX_PLAN_COLUMNS",
    "MAX_PLAN_ROWS",
    "PER_TICK_ARRAYS",
    "SavedTicks",
    "check_counts",
    "check_values",
    "columns_of",
    "saved_columns",
]

MAX_PEOPLE_PER_TICK = 1024
"""Most people one tick may record (the UDP tracker sends at most 256)."""
MAX_PLAN_ROWS = 4097
"""Most stages of one tick's plan (a horizon of 4096)."""
MAX_PLAN_COLUMNS = 16
"""Most values per stage of one tick's plan (the MPC's plans have 4)."""

Fail = Callable[[str], ConfigError]
"""Makes the error for a failed check (the message says whose file or episode it is)."""

# name -> (numpy dtype, size of each trailing dimension); per-tick columns have T rows.
PER_TICK_ARRAYS: dict[str, tuple[str, tuple[int, ...]]] = {
    "tick_index": ("<i8", ()),
    "time": ("<f8", ()),
    "state": ("<f8", (5,)),
    "command": ("<f8", (2,)),
    "solve_time_s": ("<f8", ()),
    "tick_time_s": ("<f8", ()),
    "cost": ("<f8", ()),
    "behavior_version": ("<i8", ()),
    "blending": ("|b1", ()),
    "collision": ("|b1", ()),
    "humans_count": ("<i8", ()),
    "human_ids_count": ("<i8", ()),
    "plan_shape": ("<i8", (2,)),
}
# name -> (numpy dtype, trailing dimensions); their lengths follow from the per-tick counts.
FLAT_ARRAYS: dict[str, tuple[str, tuple[int, ...]]] = {
    "path": ("<f8", (2,)),
    "walls": ("<f8", (2, 2)),
    "humans": ("<f8", (2,)),
    "human_radii": ("<f8", ()),
    "human_ids": ("<i8", ()),
    "plan_states": ("<f8", ()),
}


@dataclass(frozen=True)
class _Columns:
    """An episode's ticks as read-only columns (the file's arrays), checked."""

    arrays: dict[str, NDArray[Any]]
    statuses: Sequence[str]
    faults: Sequence[Sequence[str]]
    human_start: NDArray[np.int64]
    id_start: NDArray[np.int64]
    plan_start: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.statuses)

    def record(self, k: int) -> TickRecord:
        a = self.arrays
        x, y, theta, v, omega = (float(c) for c in a["state"][k])
        h0, i0, p0 = int(self.human_start[k]), int(self.id_start[k]), int(self.plan_start[k])
        h1 = h0 + int(a["humans_count"][k])
        i1 = i0 + int(a["human_ids_count"][k])
        rows, cols = (int(d) for d in a["plan_shape"][k])
        return TickRecord(
            index=int(a["tick_index"][k]),
            time=float(a["time"][k]),
            state=RobotState(x=x, y=y, theta=theta, v=v, omega=omega),
            command=Command(a=float(a["command"][k, 0]), omega=float(a["command"][k, 1])),
            status=self.statuses[k],
            solve_time_s=float(a["solve_time_s"][k]),
            tick_time_s=float(a["tick_time_s"][k]),
            cost=float(a["cost"][k]),
            behavior_version=int(a["behavior_version"][k]),
            blending=bool(a["blending"][k]),
            humans=a["humans"][h0:h1],
            human_radii=a["human_radii"][h0:h1],
            collision=bool(a["collision"][k]),
            plan_states=a["plan_states"][p0 : p0 + rows * cols].reshape(rows, cols),
            human_ids=tuple(int(i) for i in a["human_ids"][i0:i1]),
            faults=tuple(self.faults[k]),
        )


class SavedTicks(Sequence[TickRecord]):
    """The ticks of a loaded episode: each :class:`TickRecord` is built when it is read.

    A sequence like the tuple of a live episode (``len``, indexing, negative indices,
    slices, iteration); the arrays of a record are read-only views of the file's columns.
    """

    __slots__ = ("_columns",)

    def __init__(self, columns: _Columns) -> None:
        self._columns = columns

    @property
    def columns(self) -> _Columns:
        """The checked columns the records are built from."""
        return self._columns

    def __len__(self) -> int:
        return len(self._columns)

    @overload
    def __getitem__(self, index: int) -> TickRecord: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[TickRecord, ...]: ...

    def __getitem__(self, index: int | slice) -> TickRecord | tuple[TickRecord, ...]:
        n = len(self._columns)
        if isinstance(index, slice):
            return tuple(self._columns.record(k) for k in range(*index.indices(n)))
        k = operator.index(index)  # an int or a numpy integer; TypeError otherwise
        if k < 0:
            k += n
        if not 0 <= k < n:
            raise IndexError("tick index out of range")
        return self._columns.record(k)

    def __iter__(self) -> Iterator[TickRecord]:
        return (self._columns.record(k) for k in range(len(self._columns)))

    def __repr__(self) -> str:
        return f"SavedTicks({len(self)} ticks)"


def saved_columns(ticks: Sequence[TickRecord]) -> _Columns | None:
    """The columns behind a loaded episode's ticks, or ``None`` for a live tuple."""
    return ticks.columns if isinstance(ticks, SavedTicks) else None


def _offsets(counts: NDArray[np.int64]) -> NDArray[np.int64]:
    start = np.zeros(len(counts), dtype=np.int64)
    if len(counts) > 1:
        np.cumsum(counts[:-1], out=start[1:])
    return start


def check_counts(arrays: dict[str, NDArray[Any]], n: int, fail: Fail) -> dict[str, int]:
    """Check the per-tick counts and return the derived length of each flat array.

    Every count is bounded before anything is summed, so no sum can wrap; the totals are
    Python integers.
    """
    counts, id_counts, shapes = (
        arrays["humans_count"],
        arrays["human_ids_count"],
        arrays["plan_shape"],
    )
    if n and (counts.min() < 0 or counts.max() > MAX_PEOPLE_PER_TICK):
        raise fail(f"a tick records a people count outside 0..{MAX_PEOPLE_PER_TICK}")
    if n and np.any((id_counts != 0) & (id_counts != counts)):
        raise fail("a tick records a number of ids other than 0 or its number of people")
    if n and (
        shapes[:, 0].min() < 0
        or shapes[:, 0].max() > MAX_PLAN_ROWS
        or shapes[:, 1].min() < 0
        or shapes[:, 1].max() > MAX_PLAN_COLUMNS
    ):
        raise fail(f"a tick's plan shape is outside (0..{MAX_PLAN_ROWS}, 0..{MAX_PLAN_COLUMNS})")
    return {
        "humans": int(counts.sum()),
        "human_radii": int(counts.sum()),
        "human_ids": int(id_counts.sum()),
        "plan_states": int((shapes[:, 0] * shapes[:, 1]).sum()),
    }


def check_values(
    arrays: dict[str, NDArray[Any]], faults: Sequence[Sequence[str]], fail: Fail
) -> None:
    """What an episode can hold: the checks :meth:`Episode.save` and ``load`` share."""
    n = len(faults)
    faulty = np.fromiter(map(bool, faults), dtype=bool, count=n)
    for name in ("path", "walls"):
        if not np.all(np.isfinite(arrays[name])):
            raise fail(f"the scene's {name} must be finite")
    if not np.all(np.isfinite(arrays["time"])):
        raise fail("tick times must be finite")
    if not np.all(np.isfinite(arrays["command"])):
        raise fail("commands must be finite")
    for name in ("solve_time_s", "tick_time_s"):
        column = arrays[name]
        if not np.all(np.isfinite(column) & (column >= 0.0)):
            raise fail(f"{name} must be finite and non-negative")
    if n and arrays["behavior_version"].min() < 0:
        raise fail("behaviour versions must be non-negative")
    state_bad = ~np.all(np.isfinite(arrays["state"]), axis=1)
    if np.any(state_bad & ~faulty):
        k = int(np.flatnonzero(state_bad & ~faulty)[0])
        raise fail(f"tick {k} has a non-finite robot state but no fault")
    counts = arrays["humans_count"]
    if len(arrays["humans"]):
        people_bad = ~(
            np.all(np.isfinite(arrays["humans"]), axis=1)
            & np.isfinite(arrays["human_radii"])
            & (arrays["human_radii"] > 0.0)
        )
        if np.any(people_bad):
            owner = np.repeat(np.arange(n), counts)
            bad_ticks = np.unique(owner[people_bad])
            if np.any(~faulty[bad_ticks]):
                k = int(bad_ticks[~faulty[bad_ticks]][0])
                raise fail(f"tick {k} has a person with a non-finite state or radius but no fault")


def columns_of(
    arrays: dict[str, NDArray[Any]],
    statuses: Sequence[str],
    faults: Sequence[Sequence[str]],
    fail: Fail,
) -> _Columns:
    """Check an episode's arrays (all of them, scene included) and wrap them as columns."""
    n = len(statuses)
    for name, (_, tail) in PER_TICK_ARRAYS.items():
        if arrays[name].shape != (n, *tail):
            raise fail(f"{name}.npy has {len(arrays[name])} rows for {n} ticks")
    lengths = check_counts(arrays, n, fail)
    for name, length in lengths.items():
        if len(arrays[name]) != length:
            raise fail(
                f"{name}.npy has {len(arrays[name])} rows, the ticks' counts add to {length}"
            )
    check_values(arrays, faults, fail)
    for array in arrays.values():
        array.setflags(write=False)
    return _Columns(
        arrays=arrays,
        statuses=statuses,
        faults=faults,
        human_start=_offsets(arrays["humans_count"]),
        id_start=_offsets(arrays["human_ids_count"]),
        plan_start=_offsets(arrays["plan_shape"][:, 0] * arrays["plan_shape"][:, 1]),
    )
