"""What the navigator records: one :class:`TickRecord` per tick, one :class:`QueryRecord` per
query, and an :class:`Episode` that plots, logs and metrics consume.

An episode can be kept on disk with :meth:`Episode.save` and read back with
:meth:`Episode.load`; the file format is described in ``docs/viz.md`` and read and written
by :mod:`heyrobot.episodes._file`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot.robots import Command, RobotState

if TYPE_CHECKING:
    from heyrobot.assistants import Reconfiguration
    from heyrobot.episodes._columns import _Columns
    from heyrobot.metrics import EpisodeMetrics

__all__ = [
    "Episode",
    "QueryOutcome",
    "QueryRecord",
    "QueryStatus",
    "TickRecord",
    "saved_metrics",
]


QueryStatus = Literal["pending", "ready", "applied", "failed", "cancelled"]
"""Life of a query: being processed, processed but not yet in effect, in effect, failed
(including abandoned after ``wait_timeout_s``), or cancelled (the navigator was closed before
it took effect)."""


@dataclass(frozen=True, kw_only=True)
class TickRecord:
    """What happened in one control tick."""

    index: int
    """Tick number since the episode started."""
    time: float
    """Robot time at the start of the tick [s]."""
    state: RobotState
    """Robot state the plan started from."""
    command: Command
    """Command sent to the robot."""
    status: str
    """Plan status: ``"optimal"``, ``"fallback"`` or ``"brake"``."""
    solve_time_s: float
    """Time the MPC took [s]."""
    tick_time_s: float
    """Wall time of the whole tick: prediction, corridor, solve and robot step [s]."""
    cost: float
    """Optimal cost of the plan (NaN when the solver failed)."""
    behavior_version: int
    """Version of the behaviour in effect (0 is the initial one; +1 per applied query)."""
    blending: bool
    """Whether the weights were being blended towards a new behaviour."""
    humans: FloatArray
    """Positions of the observed people, shape ``(n, 2)``."""
    human_radii: FloatArray
    """Radii of the observed people, shape ``(n,)``."""
    collision: bool
    """Whether the robot touched a person or a wall during this tick's step."""
    plan_states: FloatArray = field(repr=False)
    """The predicted state trajectory of the plan, shape ``(N + 1, nx)``."""
    human_ids: tuple[int, ...] = ()
    """Track id of each observed person, in the order of :attr:`humans` (a person who leaves
    and comes back may get a new id)."""
    faults: tuple[str, ...] = ()
    """Faults of the observation this tick started from; non-empty means the navigator
    braked instead of planning (see :meth:`Navigator.step`)."""


@dataclass(frozen=True, kw_only=True)
class QueryOutcome:
    """What a processed query did, in plain data (kept by :meth:`Episode.save`)."""

    route: str
    """``"update"``, ``"new_cost"`` or ``"perceive"``."""
    round_trips: int
    """Sequential language-model round trips on the critical path."""
    llm_calls: int
    """Language-model calls made (speculative ones included)."""
    elapsed_s: float
    """Wall time the assistants took [s]."""
    summary: str
    """One paragraph saying what changed."""
    structure_changed: bool
    """Whether the cost's structure changed (the MPC was rebuilt)."""
    clamped: tuple[str, ...]
    """Parameters whose answered value was clamped to its bounds."""
    cost_source: str
    """The new behaviour's source text (:meth:`~heyrobot.costs.Behavior.to_source`)."""

    @classmethod
    def of(cls, rec: Reconfiguration) -> QueryOutcome:
        """The plain-data outcome of an assistants' result."""
        return cls(
            route=str(rec.route),
            round_trips=int(rec.round_trips),
            llm_calls=int(rec.llm_calls),
            elapsed_s=float(rec.elapsed_s),
            summary=str(rec.summary),
            structure_changed=bool(rec.structure_changed),
            clamped=tuple(str(c) for c in rec.clamped),
            cost_source=rec.behavior.to_source(),
        )


@dataclass(kw_only=True)
class QueryRecord:
    """One query and what became of it (updated by the navigator as it progresses)."""

    text: str
    """The user's request."""
    issued_at: float
    """Robot time when the query was asked [s]."""
    status: QueryStatus = "pending"
    """Where the query is in its life."""
    ready_at: float | None = None
    """Robot time when it is due to take effect (simulated clock) or became ready [s]."""
    applied_at: float | None = None
    """Robot time of the tick at which it took effect [s]."""
    version: int | None = None
    """The behaviour version it created."""
    reconfiguration: Reconfiguration | None = None
    """The assistants' result (``None`` until ready, or on failure)."""
    error: str | None = None
    """Why it failed."""
    saved_outcome: QueryOutcome | None = None
    """The outcome read from a saved episode (:meth:`Episode.load`), where the full
    :attr:`reconfiguration` is not kept."""

    @property
    def outcome(self) -> QueryOutcome | None:
        """What the query did: from :attr:`reconfiguration` when present, else the saved one."""
        rec = self.reconfiguration
        if rec is not None:
            return QueryOutcome.of(rec)
        return self.saved_outcome

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly summary."""
        rec = self.reconfiguration
        saved = self.saved_outcome
        return {
            "text": self.text,
            "issued_at": self.issued_at,
            "status": self.status,
            "ready_at": self.ready_at,
            "applied_at": self.applied_at,
            "version": self.version,
            "route": rec.route if rec is not None else (saved.route if saved else None),
            "round_trips": (
                rec.round_trips if rec is not None else (saved.round_trips if saved else None)
            ),
            "elapsed_s": (
                rec.elapsed_s if rec is not None else (saved.elapsed_s if saved else None)
            ),
            "summary": rec.summary if rec is not None else (saved.summary if saved else None),
            "error": self.error,
        }


@dataclass(frozen=True, kw_only=True)
class Episode:
    """The records of one run, with helpers to turn them into arrays and metrics."""

    ticks: Sequence[TickRecord]
    """One record per control tick, in order: a tuple for a live episode; for a loaded one a
    read-only sequence that builds each record when it is read (the file's columns stay
    arrays, and the array properties below read them directly)."""
    queries: tuple[QueryRecord, ...]
    """Every query asked during the run, in order."""
    dt: float
    """Control period [s]."""
    path: FloatArray
    """The reference path of the task, shape ``(P, 2)`` (may be empty)."""
    goal: tuple[float, float] | None
    """The goal of the task, if any."""
    robot_radius: float
    """Radius of the robot's disc [m]."""
    success: bool | None = None
    """Whether the task was reached (``None`` when the robot cannot tell)."""
    walls: FloatArray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    """Static wall segments of the scene, shape ``(M, 2, 2)`` (start, end) [m]."""

    def _columns(self) -> _Columns | None:
        from heyrobot.episodes._columns import saved_columns

        return saved_columns(self.ticks)

    @property
    def times(self) -> FloatArray:
        """Tick times, shape ``(T,)``."""
        columns = self._columns()
        if columns is not None:
            return np.array(columns.arrays["time"], dtype=float)
        return np.array([t.time for t in self.ticks], dtype=float)

    @property
    def states(self) -> FloatArray:
        """Robot states ``(x, y, theta, v)``, shape ``(T, 4)``."""
        columns = self._columns()
        if columns is not None:
            return np.array(columns.arrays["state"][:, :4], dtype=float)
        if not self.ticks:
            return np.zeros((0, 4))
        return np.array([t.state.as_array() for t in self.ticks], dtype=float)

    @property
    def commands(self) -> FloatArray:
        """Commands ``(a, omega)``, shape ``(T, 2)``."""
        columns = self._columns()
        if columns is not None:
            return np.array(columns.arrays["command"], dtype=float)
        if not self.ticks:
            return np.zeros((0, 2))
        return np.array([(t.command.a, t.command.omega) for t in self.ticks], dtype=float)

    @property
    def solve_times_s(self) -> FloatArray:
        """MPC solve time per tick [s], shape ``(T,)``."""
        columns = self._columns()
        if columns is not None:
            return np.array(columns.arrays["solve_time_s"], dtype=float)
        return np.array([t.solve_time_s for t in self.ticks], dtype=float)

    @property
    def collisions(self) -> int:
        """Number of ticks during which the robot touched a person or a wall."""
        columns = self._columns()
        if columns is not None:
            return int(np.count_nonzero(columns.arrays["collision"]))
        return sum(1 for t in self.ticks if t.collision)

    def humans_padded(self) -> tuple[FloatArray, FloatArray]:
        """Observed people per tick padded with NaN: positions ``(T, n, 2)``, radii ``(T, n)``."""
        columns = self._columns()
        if columns is not None:
            counts = columns.arrays["humans_count"]
            width = int(counts.max()) if len(counts) else 0
            positions = np.full((len(counts), width, 2), np.nan)
            radii = np.full((len(counts), width), 0.3)
            rows = np.repeat(np.arange(len(counts)), counts)
            slots = np.arange(len(rows)) - np.repeat(columns.human_start, counts)
            positions[rows, slots] = columns.arrays["humans"]
            radii[rows, slots] = columns.arrays["human_radii"]
            return positions, radii
        width = max((len(t.humans) for t in self.ticks), default=0)
        positions = np.full((len(self.ticks), width, 2), np.nan)
        radii = np.full((len(self.ticks), width), 0.3)
        for k, tick in enumerate(self.ticks):
            positions[k, : len(tick.humans)] = tick.humans
            radii[k, : len(tick.humans)] = tick.human_radii
        return positions, radii

    def people(self) -> tuple[NDArray[np.int64], FloatArray, FloatArray, NDArray[np.int64]]:
        """Every observed person of every tick, one row each, tick after tick.

        Returns:
            ``(tick, positions, radii, ids)``: the tick index of each row ``(H,)``, the
            positions ``(H, 2)``, the radii ``(H,)`` and the track ids ``(H,)`` (``-1``
            where a tick recorded none). A loaded episode answers from its columns, at the
            cost of a copy.
        """
        columns = self._columns()
        if columns is not None:
            a = columns.arrays
            counts = a["humans_count"]
            tick = np.repeat(np.arange(len(counts), dtype=np.int64), counts)
            ids = np.full(len(tick), -1, dtype=np.int64)
            with_ids = np.repeat(a["human_ids_count"] > 0, counts)
            ids[with_ids] = a["human_ids"]
            return tick, np.array(a["humans"]), np.array(a["human_radii"]), ids
        ticks, positions, radii, ids_out = [], [], [], []
        for k, t in enumerate(self.ticks):
            humans = np.asarray(t.humans, dtype=float).reshape(-1, 2)
            n = len(humans)
            ticks.append(np.full(n, k, dtype=np.int64))
            positions.append(humans)
            radii.append(np.resize(np.asarray(t.human_radii, dtype=float).reshape(-1), n))
            known = [int(i) for i in t.human_ids][:n]
            ids_out.append(np.array(known + [-1] * (n - len(known)), dtype=np.int64))
        if not ticks:
            return np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0), np.zeros(0, np.int64)
        return (
            np.concatenate(ticks),
            np.concatenate(positions),
            np.concatenate(radii),
            np.concatenate(ids_out),
        )

    def metrics(self) -> EpisodeMetrics:
        """The navigation metrics of this episode (see :mod:`heyrobot.metrics`).

        Raises:
            ConfigError: If the episode has fewer than two ticks.
        """
        from heyrobot.errors import ConfigError
        from heyrobot.metrics import episode_metrics

        if len(self.ticks) < 2:
            raise ConfigError("an episode needs at least two ticks for metrics")
        positions, radii = self.humans_padded()
        return episode_metrics(
            self.times,
            self.states,
            self.commands,
            positions,
            human_radii=radii,
            robot_radius=self.robot_radius,
            collisions=np.array([t.collision for t in self.ticks], dtype=float),
            success=bool(self.success),
            path=self.path,
        )

    def status_counts(self) -> dict[str, int]:
        """How many ticks ended with each plan status."""
        counts: dict[str, int] = {}
        for tick in self.ticks:
            counts[tick.status] = counts.get(tick.status, 0) + 1
        return counts

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly dump of the run (trajectory, commands, queries)."""
        return {
            "dt": self.dt,
            "success": self.success,
            "robot_radius": self.robot_radius,
            "goal": self.goal,
            "path": self.path.tolist(),
            "queries": [q.to_dict() for q in self.queries],
            "ticks": [
                {
                    "time": t.time,
                    "state": t.state.as_array().tolist(),
                    "command": [t.command.a, t.command.omega],
                    "status": t.status,
                    "solve_ms": 1e3 * t.solve_time_s,
                    "behavior_version": t.behavior_version,
                    "collision": t.collision,
                    "humans": t.humans.tolist(),
                    "faults": list(t.faults),
                }
                for t in self.ticks
            ],
        }

    def to_json(self) -> str:
        """:meth:`to_dict` as a JSON string."""
        return json.dumps(self.to_dict())

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the episode to one file (format :data:`EPISODE_FORMAT_VERSION`).

        The file is a zip archive (an ``.npz``: ``numpy.load`` opens it) of one
        ``header.json`` member (scene scalars, per-tick statuses and faults, the queries with
        their outcomes, the metrics) and one ``.npy`` member per array (the scene's walls and
        path, and the ticks as columns). See ``docs/viz.md`` for the table of members.

        Args:
            path: The file to write (conventionally ``*.episode.npz``); replaced if it exists.

        Raises:
            ConfigError: If the episode cannot be written: a tick's arrays have inconsistent
                shapes, it holds what a file may not (more ticks, people per tick or plan
                stages than the limits in ``docs/viz.md``; a non-finite robot state or
                person on a tick without a fault, a non-finite command or time), or the file
                cannot be created.
        """
        from heyrobot.episodes._file import write_episode

        write_episode(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Episode:
        """Read an episode written by :meth:`save`.

        The file is checked before anything is decoded: its size, its zip directory, the
        number of members and every member's declared uncompressed size (and their total)
        are bounded; the header's tick count is bounded and every array's length is derived
        from it and the per-tick counts and checked before its data are read; arrays must
        have the expected dtype, and nothing is unpickled. Reading costs about what the
        arrays weigh, once: the ticks come back as a sequence that builds each record when
        it is read. Queries come back with :attr:`QueryRecord.saved_outcome` (the full
        assistants' result is not kept).

        Raises:
            ConfigError: If the file is missing, too large, not an episode file, of an
                unknown or newer format version, or inconsistent.
        """
        from heyrobot.episodes._file import read_episode

        return read_episode(path)


def saved_metrics(path: str | os.PathLike[str]) -> dict[str, float | int | bool] | None:
    """The metrics stored in an episode file's header (``None`` for fewer than two ticks).

    The file is checked as by :meth:`Episode.load`, and so are the metrics: each a number,
    ``true``/``false`` or one of ``"inf"``, ``"-inf"``, ``"nan"``.

    Raises:
        ConfigError: As :meth:`Episode.load`, or if the stored metrics are malformed.
    """
    from heyrobot.episodes._file import read_saved_metrics

    return read_saved_metrics(path)
