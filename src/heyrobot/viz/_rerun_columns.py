"""Rows of Rerun entities gathered tick after tick and sent in columns.

A :class:`ColumnBatch` holds, per entity path, the rows of one archetype (each row: a robot
time, a tick number and a batch of instances) and sends each entity's rows with one
``send_columns`` call, so a replay is a handful of chunks per entity and a live view one
chunk per entity every few hundred milliseconds, not one per entity and tick. Nothing here
imports Rerun: the archetypes are handed in.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["ColumnBatch"]


@dataclass
class _Rows:
    archetype: Any
    times: list[float] = field(default_factory=list)
    ticks: list[int] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    values: dict[str, list[Any]] = field(default_factory=dict)


class ColumnBatch:
    """Rows waiting to be sent, per entity and archetype (see the module docs).

    An entity may hold several archetypes (the robot's disc and its heading arrow): rows
    added for each of them at the same times are sent in one ``send_columns`` call, as one
    chunk.
    """

    def __init__(self) -> None:
        self._rows: dict[tuple[str, str], _Rows] = {}
        self.rows = 0
        """Rows added since the last :meth:`send`."""

    def add(self, path: str, archetype: Any, t: float, tick: int, **values: Any) -> None:
        """One row of ``path``: each keyword is a component field of ``archetype`` with one
        value per instance (every field the same number of instances; none: an empty row,
        which clears the entity at ``t``). An entity keeps the fields of its first row."""
        key = (path, archetype.__name__)
        rows = self._rows.get(key)
        if rows is None:
            rows = self._rows[key] = _Rows(archetype, values={name: [] for name in values})
        count = None
        for name, items in rows.values.items():
            given = values.get(name, ())
            n = len(given)
            if count is None:
                count = n
            elif n != count:
                raise ValueError(f"{path}: {name} has {n} instances, not {count}")
            items.extend(given)
        rows.times.append(float(t))
        rows.ticks.append(int(tick))
        rows.lengths.append(count or 0)
        self.rows += 1

    def send(self, rr: Any, stream: Any, *, max_rows: int = 2048) -> int:
        """Send every entity's rows (at most ``max_rows`` rows per call) and forget them.

        Returns the number of ``send_columns`` calls.
        """
        by_path: dict[str, list[_Rows]] = {}
        for (path, _), rows in self._rows.items():
            by_path.setdefault(path, []).append(rows)
        calls = 0
        for path, groups in by_path.items():
            first = groups[0]
            together = all(g.times == first.times and g.ticks == first.ticks for g in groups)
            for batch in [groups] if together else [[g] for g in groups]:
                calls += self._send_path(rr, stream, path, batch, max_rows)
        self._rows.clear()
        self.rows = 0
        return calls

    @staticmethod
    def _send_path(rr: Any, stream: Any, path: str, groups: list[_Rows], max_rows: int) -> int:
        """Send the rows of ``groups`` (sharing their times) of one entity, in slices."""
        calls = 0
        times, ticks = groups[0].times, groups[0].ticks
        instance = [0] * len(groups)
        start = 0
        while start < len(times):
            stop = min(start + max_rows, len(times))
            columns: list[Any] = []
            for k, rows in enumerate(groups):
                lengths = rows.lengths[start:stop]
                count = int(sum(lengths))
                fields = {
                    name: _column(items[instance[k] : instance[k] + count])
                    for name, items in rows.values.items()
                }
                columns.extend(rows.archetype.columns(**fields).partition(lengths))
                instance[k] += count
            rr.send_columns(
                path,
                indexes=[
                    rr.TimeColumn("sim_time", duration=np.asarray(times[start:stop])),
                    rr.TimeColumn("tick", sequence=np.asarray(ticks[start:stop])),
                ],
                columns=columns,
                recording=stream,
            )
            calls += 1
            # Hand the interpreter lock over between entities: the control thread never
            # waits for more than one entity's columns.
            time.sleep(0)
            start = stop
        return calls


def _column(items: list[Any]) -> Any:
    """The values of one field as ``send_columns`` takes them: strings and line strips (a
    ragged list of point arrays) as lists, everything else as one array."""
    if not items:
        return []
    first = items[0]
    if isinstance(first, str) or (isinstance(first, np.ndarray) and first.ndim == 2):
        return items
    return np.asarray(items)
