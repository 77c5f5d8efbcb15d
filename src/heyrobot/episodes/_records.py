"""What the navigator records: one :class:`TickRecord` per tick, one :class:`QueryRecord` per
query, and an :class:`Episode` that plots, logs and metrics consume.

An episode can be kept on disk with :meth:`Episode.save` and read back with
:meth:`Episode.load`; the file format is described in ``docs/viz.md`` and in
:data:`EPISODE_FORMAT_VERSION`.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import zipfile
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot._validate import is_int, is_number
from heyrobot.robots import Command, RobotState

if TYPE_CHECKING:
    from heyrobot.assistants import Reconfiguration
    from heyrobot.metrics import EpisodeMetrics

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

    ticks: tuple[TickRecord, ...]
    """One record per control tick, in order."""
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

    @property
    def times(self) -> FloatArray:
        """Tick times, shape ``(T,)``."""
        return np.array([t.time for t in self.ticks], dtype=float)

    @property
    def states(self) -> FloatArray:
        """Robot states ``(x, y, theta, v)``, shape ``(T, 4)``."""
        if not self.ticks:
            return np.zeros((0, 4))
        return np.array([t.state.as_array() for t in self.ticks], dtype=float)

    @property
    def commands(self) -> FloatArray:
        """Commands ``(a, omega)``, shape ``(T, 2)``."""
        if not self.ticks:
            return np.zeros((0, 2))
        return np.array([(t.command.a, t.command.omega) for t in self.ticks], dtype=float)

    @property
    def solve_times_s(self) -> FloatArray:
        """MPC solve time per tick [s], shape ``(T,)``."""
        return np.array([t.solve_time_s for t in self.ticks], dtype=float)

    @property
    def collisions(self) -> int:
        """Number of ticks during which the robot touched a person or a wall."""
        return sum(1 for t in self.ticks if t.collision)

    def humans_padded(self) -> tuple[FloatArray, FloatArray]:
        """Observed people per tick padded with NaN: positions ``(T, n, 2)``, radii ``(T, n)``."""
        width = max((len(t.humans) for t in self.ticks), default=0)
        positions = np.full((len(self.ticks), width, 2), np.nan)
        radii = np.full((len(self.ticks), width), 0.3)
        for k, tick in enumerate(self.ticks):
            positions[k, : len(tick.humans)] = tick.humans
            radii[k, : len(tick.humans)] = tick.human_radii
        return positions, radii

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
            ConfigError: If the episode cannot be written (a tick's arrays have inconsistent
                shapes) or the file cannot be created.
        """
        header, arrays = _encode_episode(self)
        target = os.fspath(path)
        try:
            with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as archive:
                _write_member(archive, _HEADER, json.dumps(header, allow_nan=False).encode())
                for name, array in arrays.items():
                    buffer = io.BytesIO()
                    np.lib.format.write_array(buffer, array, allow_pickle=False)
                    _write_member(archive, name + ".npy", buffer.getvalue())
        except OSError as exc:
            from heyrobot.errors import ConfigError

            raise ConfigError(f"cannot write the episode to {target}: {exc}") from exc

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Episode:
        """Read an episode written by :meth:`save`.

        The file is checked before anything is decoded: its size, the number of members and
        every member's declared uncompressed size (and their total) are bounded, arrays must
        have the expected dtype and a shape that agrees with the header, and nothing is
        unpickled. Queries come back with :attr:`QueryRecord.saved_outcome` (the full
        assistants' result is not kept).

        Raises:
            ConfigError: If the file is missing, too large, not an episode file, of an
                unknown or newer format version, or inconsistent.
        """
        return _decode_episode(os.fspath(path))


# ---- the episode file -----------------------------------------------------------------------

EPISODE_FORMAT = "heyrobot.episode"
"""The ``format`` field of an episode file's header."""
EPISODE_FORMAT_VERSION = 1
"""Version of the episode file format written by :meth:`Episode.save` (read: 1)."""

MAX_EPISODE_FILE_BYTES = 256 * 1024 * 1024
"""Largest episode file :meth:`Episode.load` opens [bytes]."""
MAX_EPISODE_MEMBER_BYTES = 512 * 1024 * 1024
"""Largest declared uncompressed size of one member [bytes]."""
MAX_EPISODE_TOTAL_BYTES = 1024 * 1024 * 1024
"""Largest declared uncompressed size of all members together [bytes]."""
MAX_EPISODE_HEADER_BYTES = 16 * 1024 * 1024
"""Largest ``header.json`` [bytes]."""
MAX_EPISODE_MEMBERS = 64
"""Most members an episode file may have."""

_HEADER = "header.json"
_STATUSES = ("pending", "ready", "applied", "failed", "cancelled")
_NON_FINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}

# name -> (numpy dtype, number of dimensions, size of each trailing dimension or None)
_ARRAYS: dict[str, tuple[str, int, tuple[int | None, ...]]] = {
    "path": ("<f8", 2, (2,)),
    "walls": ("<f8", 3, (2, 2)),
    "tick_index": ("<i8", 1, ()),
    "time": ("<f8", 1, ()),
    "state": ("<f8", 2, (5,)),
    "command": ("<f8", 2, (2,)),
    "solve_time_s": ("<f8", 1, ()),
    "tick_time_s": ("<f8", 1, ()),
    "cost": ("<f8", 1, ()),
    "behavior_version": ("<i8", 1, ()),
    "blending": ("|b1", 1, ()),
    "collision": ("|b1", 1, ()),
    "humans_count": ("<i8", 1, ()),
    "humans": ("<f8", 2, (2,)),
    "human_radii": ("<f8", 1, ()),
    "human_ids_count": ("<i8", 1, ()),
    "human_ids": ("<i8", 1, ()),
    "plan_shape": ("<i8", 2, (2,)),
    "plan_states": ("<f8", 1, ()),
}


def _write_member(archive: zipfile.ZipFile, name: str, data: bytes) -> None:
    # A fixed timestamp keeps the file a function of the episode alone.
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    archive.writestr(info, data)


def _json_float(value: float) -> float | str:
    if math.isfinite(value):
        return value
    return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")


def _encode_episode(episode: Episode) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    from heyrobot.errors import ConfigError, HeyRobotError

    ticks = episode.ticks
    n = len(ticks)
    humans = [np.asarray(t.humans, dtype=float).reshape(-1, 2) for t in ticks]
    radii = [np.asarray(t.human_radii, dtype=float).reshape(-1) for t in ticks]
    for k, (h, r) in enumerate(zip(humans, radii, strict=True)):
        if len(h) != len(r):
            raise ConfigError(f"tick {k}: {len(h)} people but {len(r)} radii")
    plans = [np.asarray(t.plan_states, dtype=float) for t in ticks]
    plans = [p.reshape(p.shape[0], -1) if p.ndim != 2 else p for p in plans]
    arrays: dict[str, NDArray[Any]] = {
        "path": np.asarray(episode.path, dtype="<f8").reshape(-1, 2),
        "walls": np.asarray(episode.walls, dtype="<f8").reshape(-1, 2, 2),
        "tick_index": np.array([t.index for t in ticks], dtype="<i8"),
        "time": np.array([t.time for t in ticks], dtype="<f8"),
        "state": np.array(
            [(t.state.x, t.state.y, t.state.theta, t.state.v, t.state.omega) for t in ticks],
            dtype="<f8",
        ).reshape(n, 5),
        "command": np.array([(t.command.a, t.command.omega) for t in ticks], dtype="<f8").reshape(
            n, 2
        ),
        "solve_time_s": np.array([t.solve_time_s for t in ticks], dtype="<f8"),
        "tick_time_s": np.array([t.tick_time_s for t in ticks], dtype="<f8"),
        "cost": np.array([t.cost for t in ticks], dtype="<f8"),
        "behavior_version": np.array([t.behavior_version for t in ticks], dtype="<i8"),
        "blending": np.array([bool(t.blending) for t in ticks], dtype="|b1"),
        "collision": np.array([bool(t.collision) for t in ticks], dtype="|b1"),
        "humans_count": np.array([len(h) for h in humans], dtype="<i8"),
        "humans": np.concatenate(humans).astype("<f8") if n else np.zeros((0, 2)),
        "human_radii": np.concatenate(radii).astype("<f8") if n else np.zeros(0),
        "human_ids_count": np.array([len(t.human_ids) for t in ticks], dtype="<i8"),
        "human_ids": np.array([int(i) for t in ticks for i in t.human_ids], dtype="<i8"),
        "plan_shape": np.array([p.shape for p in plans], dtype="<i8").reshape(n, 2),
        "plan_states": (
            np.concatenate([p.reshape(-1) for p in plans]).astype("<f8") if n else np.zeros(0)
        ),
    }
    metrics: dict[str, Any] | None = None
    if n >= 2:
        try:
            with np.errstate(all="ignore"):
                values = dataclasses.asdict(episode.metrics())
            metrics = {
                k: (_json_float(float(v)) if isinstance(v, float) else v) for k, v in values.items()
            }
        except (HeyRobotError, ValueError, FloatingPointError):
            metrics = None
    queries = []
    for q in episode.queries:
        outcome = q.outcome
        queries.append(
            {
                "text": q.text,
                "issued_at": q.issued_at,
                "status": q.status,
                "ready_at": q.ready_at,
                "applied_at": q.applied_at,
                "version": q.version,
                "error": q.error,
                "outcome": None
                if outcome is None
                else {
                    "route": outcome.route,
                    "round_trips": outcome.round_trips,
                    "llm_calls": outcome.llm_calls,
                    "elapsed_s": outcome.elapsed_s,
                    "summary": outcome.summary,
                    "structure_changed": outcome.structure_changed,
                    "clamped": list(outcome.clamped),
                    "cost_source": outcome.cost_source,
                },
            }
        )
    from heyrobot import __version__

    header = {
        "format": EPISODE_FORMAT,
        "version": EPISODE_FORMAT_VERSION,
        "written_by": f"heyrobot {__version__}",
        "dt": episode.dt,
        "robot_radius": episode.robot_radius,
        "success": episode.success,
        "goal": None if episode.goal is None else [episode.goal[0], episode.goal[1]],
        "n_ticks": n,
        "tick_status": [t.status for t in ticks],
        "tick_faults": [list(t.faults) for t in ticks],
        "queries": queries,
        "metrics": metrics,
    }
    try:
        json.dumps(header, allow_nan=False)
    except ValueError as exc:
        raise ConfigError(
            f"the episode has a non-finite scalar (dt, radius, goal or a query time): {exc}"
        ) from exc
    return header, arrays


def _bad(path: str, why: str) -> Exception:
    from heyrobot.errors import ConfigError

    return ConfigError(f"{path} is not a readable heyrobot episode file: {why}")


def _decode_episode(path: str) -> Episode:
    from heyrobot.errors import ConfigError

    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise ConfigError(f"cannot read the episode file {path}: {exc}") from exc
    if size > MAX_EPISODE_FILE_BYTES:
        raise _bad(path, f"{size} bytes, more than the {MAX_EPISODE_FILE_BYTES} allowed")
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
            if len(infos) > MAX_EPISODE_MEMBERS:
                raise _bad(path, f"{len(infos)} members (at most {MAX_EPISODE_MEMBERS})")
            total = 0
            members: dict[str, zipfile.ZipInfo] = {}
            for info in infos:
                if info.file_size > MAX_EPISODE_MEMBER_BYTES:
                    raise _bad(path, f"member {info.filename!r} declares {info.file_size} bytes")
                total += info.file_size
                members[info.filename] = info
            if total > MAX_EPISODE_TOTAL_BYTES:
                raise _bad(path, f"members declare {total} bytes in total")
            head = members.get(_HEADER)
            if head is None:
                raise _bad(path, "no header.json member")
            if head.file_size > MAX_EPISODE_HEADER_BYTES:
                raise _bad(path, f"header.json declares {head.file_size} bytes")
            header = _read_header(path, archive.read(head))
            arrays = {
                name: _read_array(path, archive, members, name, spec)
                for name, spec in _ARRAYS.items()
            }
    except zipfile.BadZipFile as exc:
        raise _bad(path, f"not a valid zip/npz archive ({exc})") from exc
    except (OSError, EOFError, RuntimeError) as exc:
        raise _bad(path, f"{type(exc).__name__}: {exc}") from exc
    return _build_episode(path, header, arrays)


def _read_header(path: str, raw: bytes) -> dict[str, Any]:
    try:
        header = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise _bad(path, f"header.json is not valid JSON ({type(exc).__name__})") from exc
    if not isinstance(header, dict) or header.get("format") != EPISODE_FORMAT:
        raise _bad(path, f"header.json does not declare format {EPISODE_FORMAT!r}")
    version = header.get("version")
    if not is_int(version) or version < 1:
        raise _bad(path, f"unknown format version {version!r}")
    if version > EPISODE_FORMAT_VERSION:
        from heyrobot.errors import ConfigError

        raise ConfigError(
            f"{path} is an episode file of format version {version}; this heyrobot reads "
            f"versions up to {EPISODE_FORMAT_VERSION}: upgrade heyrobot to read it"
        )
    return cast("dict[str, Any]", header)


def _read_array(
    path: str,
    archive: zipfile.ZipFile,
    members: dict[str, zipfile.ZipInfo],
    name: str,
    spec: tuple[str, int, tuple[int | None, ...]],
) -> NDArray[Any]:
    info = members.get(name + ".npy")
    if info is None:
        raise _bad(path, f"no {name}.npy member")
    dtype_name, ndim, trailing = spec
    with archive.open(info) as member:
        try:
            version = np.lib.format.read_magic(member)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(member)
            elif version == (2, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(member)
            else:
                raise ValueError(f"npy version {version}")
        except ValueError as exc:
            raise _bad(path, f"{name}.npy has no valid npy header ({exc})") from exc
        if dtype != np.dtype(dtype_name) or dtype.hasobject:
            raise _bad(path, f"{name}.npy has dtype {dtype}, expected {np.dtype(dtype_name)}")
        if len(shape) != ndim or tuple(shape[1:]) != trailing:
            raise _bad(path, f"{name}.npy has shape {shape}")
        count = math.prod(int(d) for d in shape)
        nbytes = count * dtype.itemsize
        if nbytes > info.file_size:
            raise _bad(path, f"{name}.npy declares {nbytes} bytes of data in a smaller member")
        data = member.read(nbytes)
    if len(data) != nbytes:
        raise _bad(path, f"{name}.npy is truncated")
    array = np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
    return np.array(array, dtype=dtype)


def _number(path: str, value: Any, what: str, *, optional: bool = False) -> float | None:
    if value is None and optional:
        return None
    if not is_number(value) or not math.isfinite(value):
        raise _bad(path, f"{what} must be a finite number, got {value!r}")
    return float(value)


def _text(path: str, value: Any, what: str, *, optional: bool = False) -> str | None:
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise _bad(path, f"{what} must be a string")
    return value


def _integer(path: str, value: Any, what: str, *, optional: bool = False) -> int | None:
    if value is None and optional:
        return None
    if not is_int(value):
        raise _bad(path, f"{what} must be an integer")
    return value


def _outcome(path: str, data: Any, where: str) -> QueryOutcome | None:
    if data is None:
        return None
    if not isinstance(data, dict):
        raise _bad(path, f"{where}.outcome must be an object")
    clamped = data.get("clamped")
    if not isinstance(clamped, list) or not all(isinstance(c, str) for c in clamped):
        raise _bad(path, f"{where}.outcome.clamped must be a list of strings")
    changed = data.get("structure_changed")
    if not isinstance(changed, bool):
        raise _bad(path, f"{where}.outcome.structure_changed must be true or false")
    return QueryOutcome(
        route=cast(str, _text(path, data.get("route"), f"{where}.route")),
        round_trips=cast(int, _integer(path, data.get("round_trips"), f"{where}.round_trips")),
        llm_calls=cast(int, _integer(path, data.get("llm_calls"), f"{where}.llm_calls")),
        elapsed_s=cast(float, _number(path, data.get("elapsed_s"), f"{where}.elapsed_s")),
        summary=cast(str, _text(path, data.get("summary"), f"{where}.summary")),
        structure_changed=changed,
        clamped=tuple(clamped),
        cost_source=cast(str, _text(path, data.get("cost_source"), f"{where}.cost_source")),
    )


def _queries(path: str, data: Any) -> tuple[QueryRecord, ...]:
    if not isinstance(data, list):
        raise _bad(path, "queries must be a list")
    out = []
    for k, item in enumerate(data):
        where = f"queries[{k}]"
        if not isinstance(item, dict):
            raise _bad(path, f"{where} must be an object")
        status = item.get("status")
        if status not in _STATUSES:
            raise _bad(path, f"{where}.status {status!r} is not a query status")
        out.append(
            QueryRecord(
                text=cast(str, _text(path, item.get("text"), f"{where}.text")),
                issued_at=cast(float, _number(path, item.get("issued_at"), f"{where}.issued_at")),
                status=cast(QueryStatus, status),
                ready_at=_number(path, item.get("ready_at"), f"{where}.ready_at", optional=True),
                applied_at=_number(
                    path, item.get("applied_at"), f"{where}.applied_at", optional=True
                ),
                version=_integer(path, item.get("version"), f"{where}.version", optional=True),
                error=_text(path, item.get("error"), f"{where}.error", optional=True),
                saved_outcome=_outcome(path, item.get("outcome"), where),
            )
        )
    return tuple(out)


def _build_episode(path: str, header: dict[str, Any], a: dict[str, NDArray[Any]]) -> Episode:
    n = cast(int, _integer(path, header.get("n_ticks"), "n_ticks"))
    if n < 0:
        raise _bad(path, "n_ticks must be non-negative")
    for name in (
        "tick_index",
        "time",
        "state",
        "command",
        "solve_time_s",
        "tick_time_s",
        "cost",
        "behavior_version",
        "blending",
        "collision",
        "humans_count",
        "human_ids_count",
        "plan_shape",
    ):
        if len(a[name]) != n:
            raise _bad(path, f"{name}.npy has {len(a[name])} rows for {n} ticks")
    statuses, faults = header.get("tick_status"), header.get("tick_faults")
    if not isinstance(statuses, list) or len(statuses) != n:
        raise _bad(path, "tick_status must list one status per tick")
    if not isinstance(faults, list) or len(faults) != n:
        raise _bad(path, "tick_faults must list the faults of every tick")
    if not np.all(np.isfinite(a["time"])):
        raise _bad(path, "tick times must be finite")
    counts, id_counts, shapes = a["humans_count"], a["human_ids_count"], a["plan_shape"]
    if np.any(counts < 0) or np.any(id_counts < 0) or np.any(shapes < 0):
        raise _bad(path, "negative counts")
    if int(counts.sum()) != len(a["humans"]) or int(counts.sum()) != len(a["human_radii"]):
        raise _bad(path, "the people's rows do not add up to the per-tick counts")
    if int(id_counts.sum()) != len(a["human_ids"]):
        raise _bad(path, "the person ids do not add up to the per-tick counts")
    plan_sizes = shapes[:, 0] * shapes[:, 1] if n else np.zeros(0, dtype=np.int64)
    if int(plan_sizes.sum()) != len(a["plan_states"]):
        raise _bad(path, "the plan states do not add up to the per-tick shapes")
    dt = cast(float, _number(path, header.get("dt"), "dt"))
    radius = cast(float, _number(path, header.get("robot_radius"), "robot_radius"))
    if dt <= 0 or radius < 0:
        raise _bad(path, "dt must be positive and robot_radius non-negative")
    success = header.get("success")
    if success is not None and not isinstance(success, bool):
        raise _bad(path, "success must be true, false or null")
    goal_data = header.get("goal")
    goal: tuple[float, float] | None = None
    if goal_data is not None:
        if not isinstance(goal_data, list) or len(goal_data) != 2:
            raise _bad(path, "goal must be [x, y] or null")
        goal = (
            cast(float, _number(path, goal_data[0], "goal x")),
            cast(float, _number(path, goal_data[1], "goal y")),
        )
    h_end = np.cumsum(counts)
    i_end = np.cumsum(id_counts)
    p_end = np.cumsum(plan_sizes)
    ticks = []
    for k in range(n):
        status = _text(path, statuses[k], f"tick_status[{k}]")
        tick_faults = faults[k]
        if not isinstance(tick_faults, list) or not all(isinstance(f, str) for f in tick_faults):
            raise _bad(path, f"tick_faults[{k}] must be a list of strings")
        h0, h1 = int(h_end[k] - counts[k]), int(h_end[k])
        i0, i1 = int(i_end[k] - id_counts[k]), int(i_end[k])
        p0, p1 = int(p_end[k] - plan_sizes[k]), int(p_end[k])
        x, y, theta, v, omega = (float(c) for c in a["state"][k])
        ticks.append(
            TickRecord(
                index=int(a["tick_index"][k]),
                time=float(a["time"][k]),
                state=RobotState(x=x, y=y, theta=theta, v=v, omega=omega),
                command=Command(a=float(a["command"][k, 0]), omega=float(a["command"][k, 1])),
                status=cast(str, status),
                solve_time_s=float(a["solve_time_s"][k]),
                tick_time_s=float(a["tick_time_s"][k]),
                cost=float(a["cost"][k]),
                behavior_version=int(a["behavior_version"][k]),
                blending=bool(a["blending"][k]),
                humans=a["humans"][h0:h1].copy(),
                human_radii=a["human_radii"][h0:h1].copy(),
                collision=bool(a["collision"][k]),
                plan_states=a["plan_states"][p0:p1].reshape(int(shapes[k, 0]), int(shapes[k, 1])),
                human_ids=tuple(int(i) for i in a["human_ids"][i0:i1]),
                faults=tuple(tick_faults),
            )
        )
    return Episode(
        ticks=tuple(ticks),
        queries=_queries(path, header.get("queries")),
        dt=dt,
        path=a["path"],
        goal=goal,
        robot_radius=radius,
        success=success,
        walls=a["walls"],
    )


def saved_metrics(path: str | os.PathLike[str]) -> dict[str, float | int | bool] | None:
    """The metrics stored in an episode file's header (``None`` for fewer than two ticks).

    Raises:
        ConfigError: As :meth:`Episode.load`.
    """
    target = os.fspath(path)
    Episode.load(target)  # every check, once
    with zipfile.ZipFile(target) as archive:
        header = json.loads(archive.read(_HEADER).decode("utf-8"))
    metrics = header.get("metrics")
    if metrics is None:
        return None
    return {k: (_NON_FINITE[v] if isinstance(v, str) else v) for k, v in metrics.items()}
