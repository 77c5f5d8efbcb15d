"""The episode file: :meth:`Episode.save` writes it, :meth:`Episode.load` reads it back.

The format (a zip archive of one ``header.json`` and one ``.npy`` member per column, see
``docs/viz.md``) is read with every size known before it is allocated:

- the zip's central directory is bounded before :mod:`zipfile` parses it (entry count and
  directory size, read from its end record);
- each member's declared size is bounded, alone and together;
- the header is read first; it says how many ticks there are (at most
  :data:`MAX_EPISODE_TICKS`), and every array's length is then *derived* from that count and
  the per-tick counts (people, ids, plan shapes, each bounded per tick) and checked, with
  Python integers, against the npy header before a byte of its data is read;
- data are decompressed straight into one preallocated array per member (peak memory: the
  arrays, once, plus a chunk);
- the ticks are not turned into Python objects: a loaded episode's :attr:`Episode.ticks` is a
  :class:`SavedTicks` sequence that builds each :class:`TickRecord` when it is read, and the
  episode's array properties read the columns directly.

What :meth:`Episode.save` would refuse is refused when loading, and the other way round:
values an episode cannot hold (a non-finite robot state or person on a tick without a fault,
a non-finite command, negative or non-finite times) are :class:`~heyrobot.errors.ConfigError`
either way, so nothing is written that cannot be read.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import struct
import zipfile
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from heyrobot._validate import is_int, is_number
from heyrobot.episodes._columns import (
    FLAT_ARRAYS,
    MAX_PEOPLE_PER_TICK,
    MAX_PLAN_COLUMNS,
    MAX_PLAN_ROWS,
    PER_TICK_ARRAYS,
    SavedTicks,
    check_counts,
    check_values,
    columns_of,
    saved_columns,
)
from heyrobot.episodes._records import QueryOutcome, QueryRecord, QueryStatus, TickRecord
from heyrobot.errors import ConfigError, HeyRobotError
from heyrobot.task import MAX_PATH_POINTS

if TYPE_CHECKING:
    from heyrobot.episodes._records import Episode

__all__ = [
    "EPISODE_FORMAT",
    "EPISODE_FORMAT_VERSION",
    "MAX_EPISODE_QUERIES",
    "MAX_EPISODE_TICKS",
    "MAX_PEOPLE_PER_TICK",
    "MAX_PLAN_COLUMNS",
    "MAX_PLAN_ROWS",
    "read_episode",
    "read_saved_metrics",
    "write_episode",
]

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
MAX_EPISODE_DIRECTORY_BYTES = 64 * 1024
"""Largest zip central directory [bytes] (an episode file's is about 2 KiB)."""
MAX_EPISODE_TICKS = 1_000_000
"""Most ticks an episode file may hold (more than a day at 10 Hz)."""
MAX_EPISODE_QUERIES = 10_000
"""Most queries an episode file may hold (a request every 10 s for a day is 8,640)."""
MAX_WALLS = 100_000
"""Most wall segments of the scene."""

_HEADER = "header.json"
_STATUSES = ("pending", "ready", "applied", "failed", "cancelled")
_NON_FINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}
_CHUNK = 1 << 20


def _bad(path: str, why: str) -> ConfigError:
    return ConfigError(f"{path} is not a readable heyrobot episode file: {why}")


# ---- writing --------------------------------------------------------------------------------


def _json_float(value: float) -> float | str:
    if math.isfinite(value):
        return value
    return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")


def _encode(episode: Episode) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    ticks = episode.ticks
    n = len(ticks)
    saved = saved_columns(ticks)
    if saved is not None:  # a loaded episode saved again: its columns are checked already
        arrays = dict(saved.arrays)
        statuses: Sequence[str] = saved.statuses
        faults: Sequence[Sequence[str]] = saved.faults
    else:
        arrays, statuses, faults = _encode_ticks(ticks)
    if n > MAX_EPISODE_TICKS:
        raise ConfigError(
            f"the episode has {n} ticks, more than the {MAX_EPISODE_TICKS} a file holds"
        )
    arrays["path"] = np.asarray(episode.path, dtype="<f8").reshape(-1, 2)
    arrays["walls"] = np.asarray(episode.walls, dtype="<f8").reshape(-1, 2, 2)
    if len(episode.queries) > MAX_EPISODE_QUERIES:
        raise ConfigError(
            f"the episode has {len(episode.queries)} queries, more than the "
            f"{MAX_EPISODE_QUERIES} a file holds"
        )
    if len(arrays["path"]) > MAX_PATH_POINTS or len(arrays["walls"]) > MAX_WALLS:
        raise ConfigError(
            f"the episode's path or walls exceed {MAX_PATH_POINTS} points or {MAX_WALLS} segments"
        )

    def refuse(why: str) -> ConfigError:
        return ConfigError(f"cannot save the episode: {why}")

    if saved is None:
        columns_of(arrays, statuses, faults, refuse)
    else:
        check_values(arrays, faults, refuse)
    metrics: dict[str, Any] | None = None
    if n >= 2:
        try:
            with np.errstate(all="ignore"):
                values = dataclasses.asdict(episode.metrics())
            metrics = {
                k: (_json_float(float(v)) if isinstance(v, float) else v) for k, v in values.items()
            }
        except (HeyRobotError, ValueError, FloatingPointError, MemoryError):
            metrics = None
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
        "tick_status": list(statuses),
        "tick_faults": [list(f) for f in faults],
        "queries": [_encode_query(q) for q in episode.queries],
        "metrics": metrics,
    }
    try:
        json.dumps(header, allow_nan=False)
    except ValueError as exc:
        raise ConfigError(
            f"the episode has a non-finite scalar (dt, radius, goal or a query time): {exc}"
        ) from exc
    return header, arrays


def _encode_ticks(
    ticks: Sequence[TickRecord],
) -> tuple[dict[str, NDArray[Any]], list[str], list[tuple[str, ...]]]:
    n = len(ticks)
    humans = [np.asarray(t.humans, dtype=float).reshape(-1, 2) for t in ticks]
    radii = [np.asarray(t.human_radii, dtype=float).reshape(-1) for t in ticks]
    for k, (h, r) in enumerate(zip(humans, radii, strict=True)):
        if len(h) != len(r):
            raise ConfigError(f"tick {k}: {len(h)} people but {len(r)} radii")
    plans = [np.asarray(t.plan_states, dtype=float) for t in ticks]
    plans = [p.reshape(p.shape[0], -1) if p.ndim != 2 else p for p in plans]
    arrays: dict[str, NDArray[Any]] = {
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
    statuses = [str(t.status) for t in ticks]
    faults = [tuple(str(f) for f in t.faults) for t in ticks]
    return arrays, statuses, faults


def _encode_query(q: QueryRecord) -> dict[str, Any]:
    outcome = q.outcome
    return {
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


def _write_member(archive: zipfile.ZipFile, name: str, data: bytes) -> None:
    # A fixed timestamp keeps the file a function of the episode alone.
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    archive.writestr(info, data)


def write_episode(episode: Episode, path: str | os.PathLike[str]) -> None:
    """Write ``episode`` to ``path`` (see :meth:`Episode.save`)."""
    header, arrays = _encode(episode)
    target = os.fspath(path)
    try:
        with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            _write_member(archive, _HEADER, json.dumps(header, allow_nan=False).encode())
            for name in (*FLAT_ARRAYS, *PER_TICK_ARRAYS):
                buffer = io.BytesIO()
                array = np.ascontiguousarray(arrays[name])
                np.lib.format.write_array(buffer, array, allow_pickle=False)
                _write_member(archive, name + ".npy", buffer.getvalue())
    except OSError as exc:
        raise ConfigError(f"cannot write the episode to {target}: {exc}") from exc


# ---- reading --------------------------------------------------------------------------------


def _check_directory(path: str, size: int) -> None:
    """Bound the zip's central directory from its end record, before zipfile parses it."""
    tail_size = min(size, 22 + 65535 + 20)
    try:
        with open(path, "rb") as file:
            file.seek(size - tail_size)
            tail = file.read(tail_size)
    except OSError as exc:
        raise ConfigError(f"cannot read the episode file {path}: {exc}") from exc
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < 22:
        raise _bad(path, "not a valid zip/npz archive (no end of central directory)")
    entries, directory = struct.unpack("<HI", tail[at + 10 : at + 16])
    if at >= 20 and tail[at - 20 : at - 16] == b"PK\x06\x07":
        entries = directory = -1  # a zip64 archive: its true counts are in the zip64 record
        zip64_at = struct.unpack("<Q", tail[at - 12 : at - 4])[0]
        try:
            with open(path, "rb") as file:
                file.seek(zip64_at)
                record = file.read(56)
        except (OSError, ValueError) as exc:
            raise _bad(path, f"unreadable zip64 record ({exc})") from exc
        if len(record) == 56 and record[:4] == b"PK\x06\x06":
            entries, directory = struct.unpack("<QQ", record[32:48])
    if not 0 <= entries <= MAX_EPISODE_MEMBERS:
        raise _bad(path, f"{entries} members (at most {MAX_EPISODE_MEMBERS})")
    if not 0 <= directory <= MAX_EPISODE_DIRECTORY_BYTES:
        raise _bad(path, f"a central directory of {directory} bytes")


def _members(path: str, archive: zipfile.ZipFile) -> dict[str, zipfile.ZipInfo]:
    infos = archive.infolist()
    if len(infos) > MAX_EPISODE_MEMBERS:
        raise _bad(path, f"{len(infos)} members (at most {MAX_EPISODE_MEMBERS})")
    total = 0
    members: dict[str, zipfile.ZipInfo] = {}
    for info in infos:
        if info.filename in members:
            raise _bad(path, f"member {info.filename!r} appears twice")
        if info.file_size > MAX_EPISODE_MEMBER_BYTES:
            raise _bad(path, f"member {info.filename!r} declares {info.file_size} bytes")
        total += info.file_size
        members[info.filename] = info
    if total > MAX_EPISODE_TOTAL_BYTES:
        raise _bad(path, f"members declare {total} bytes in total")
    return members


def _read_header(path: str, archive: zipfile.ZipFile, members: dict[str, zipfile.ZipInfo]) -> Any:
    head = members.get(_HEADER)
    if head is None:
        raise _bad(path, "no header.json member")
    if head.file_size > MAX_EPISODE_HEADER_BYTES:
        raise _bad(path, f"header.json declares {head.file_size} bytes")
    with archive.open(head) as member:
        raw = member.read(head.file_size + 1)
    if len(raw) > head.file_size:
        raise _bad(path, "header.json is longer than it declares")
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
        raise ConfigError(
            f"{path} is an episode file of format version {version}; this heyrobot reads "
            f"versions up to {EPISODE_FORMAT_VERSION}: upgrade heyrobot to read it"
        )
    return header


def _read_array(
    path: str,
    archive: zipfile.ZipFile,
    members: dict[str, zipfile.ZipInfo],
    name: str,
    spec: tuple[str, tuple[int, ...]],
    rows: int,
    source: str,
) -> NDArray[Any]:
    """Read ``name`` with exactly ``rows`` rows (what ``source`` gives), checked before any
    data is read."""
    info = members.get(name + ".npy")
    if info is None:
        raise _bad(path, f"no {name}.npy member")
    dtype_name, trailing = spec
    with archive.open(info) as member:
        try:
            version = np.lib.format.read_magic(member)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(member)
            elif version == (2, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(member)
            else:
                raise ValueError(f"npy version {version}")
        except (ValueError, SyntaxError, TypeError) as exc:
            raise _bad(path, f"{name}.npy has no valid npy header ({exc})") from exc
        if dtype.hasobject or dtype != np.dtype(dtype_name):
            raise _bad(path, f"{name}.npy has dtype {dtype}, expected {np.dtype(dtype_name)}")
        if len(shape) != 1 + len(trailing) or tuple(shape[1:]) != trailing:
            raise _bad(path, f"{name}.npy has shape {shape}")
        if shape[0] != rows:
            raise _bad(path, f"{name}.npy has {shape[0]} rows for {rows} {source}")
        nbytes = math.prod((rows, *trailing)) * dtype.itemsize  # Python integers
        if nbytes > info.file_size:
            raise _bad(path, f"{name}.npy declares {nbytes} bytes of data in a smaller member")
        flat = np.empty(nbytes // dtype.itemsize, dtype=dtype)
        view = flat.view(np.uint8).data
        done = 0
        while done < nbytes:
            chunk = member.read(min(_CHUNK, nbytes - done))
            if not chunk:
                break
            view[done : done + len(chunk)] = chunk
            done += len(chunk)
        # Reading on to the end checks the member's CRC; an npy has nothing after its data.
        extra = member.read(1) if done == nbytes else b""
    if done != nbytes:
        raise _bad(path, f"{name}.npy is truncated")
    if extra:
        raise _bad(path, f"{name}.npy has data after its array")
    return flat.reshape((rows, *trailing), order="F" if fortran else "C")


def _npy_rows(
    path: str, archive: zipfile.ZipFile, members: dict[str, zipfile.ZipInfo], name: str
) -> int:
    """The row count an npy member declares (its header only)."""
    info = members.get(name + ".npy")
    if info is None:
        raise _bad(path, f"no {name}.npy member")
    with archive.open(info) as member:
        try:
            version = np.lib.format.read_magic(member)
            read = (
                np.lib.format.read_array_header_1_0
                if version == (1, 0)
                else np.lib.format.read_array_header_2_0
            )
            shape = read(member)[0]
        except (ValueError, SyntaxError, TypeError) as exc:
            raise _bad(path, f"{name}.npy has no valid npy header ({exc})") from exc
    if len(shape) < 1 or not is_int(shape[0]) or shape[0] < 0:
        raise _bad(path, f"{name}.npy has shape {shape}")
    return int(shape[0])


def _ticks_header(path: str, header: dict[str, Any]) -> tuple[int, list[str], list[list[str]]]:
    n = header.get("n_ticks")
    if not is_int(n) or n < 0:
        raise _bad(path, "n_ticks must be a non-negative integer")
    if n > MAX_EPISODE_TICKS:
        raise _bad(path, f"{n} ticks, more than the {MAX_EPISODE_TICKS} allowed")
    statuses, faults = header.get("tick_status"), header.get("tick_faults")
    if not isinstance(statuses, list) or len(statuses) != n:
        raise _bad(path, "tick_status must list one status per tick")
    if not set(map(type, statuses)) <= {str}:
        raise _bad(path, "tick_status must be strings")
    if not isinstance(faults, list) or len(faults) != n:
        raise _bad(path, "tick_faults must list the faults of every tick")
    if not set(map(type, faults)) <= {list} or not all(
        set(map(type, tick_faults)) <= {str} for tick_faults in filter(None, faults)
    ):
        raise _bad(path, "tick_faults must be lists of strings, one per tick")
    return n, statuses, faults


def read_episode(path: str | os.PathLike[str]) -> Episode:
    """Read an episode file (see :meth:`Episode.load`)."""
    return _load(os.fspath(path))[0]


def _load(target: str) -> tuple[Episode, dict[str, Any]]:
    from heyrobot.episodes._records import Episode

    header, arrays, statuses, faults = _read(target)

    def fail(why: str) -> ConfigError:
        return _bad(target, why)

    columns = columns_of(arrays, statuses, faults, fail)
    dt = _number(target, header.get("dt"), "dt")
    radius = _number(target, header.get("robot_radius"), "robot_radius")
    if dt <= 0 or radius < 0:
        raise _bad(target, "dt must be positive and robot_radius non-negative")
    success = header.get("success")
    if success is not None and not isinstance(success, bool):
        raise _bad(target, "success must be true, false or null")
    goal_data = header.get("goal")
    goal: tuple[float, float] | None = None
    if goal_data is not None:
        if not isinstance(goal_data, list) or len(goal_data) != 2:
            raise _bad(target, "goal must be [x, y] or null")
        goal = (_number(target, goal_data[0], "goal x"), _number(target, goal_data[1], "goal y"))
    episode = Episode(
        ticks=SavedTicks(columns),
        queries=_queries(target, header.get("queries")),
        dt=dt,
        path=arrays["path"],
        goal=goal,
        robot_radius=radius,
        success=success,
        walls=arrays["walls"],
    )
    return episode, header


def _read(
    path: str,
) -> tuple[dict[str, Any], dict[str, NDArray[Any]], list[str], list[list[str]]]:
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise ConfigError(f"cannot read the episode file {path}: {exc}") from exc
    if size > MAX_EPISODE_FILE_BYTES:
        raise _bad(path, f"{size} bytes, more than the {MAX_EPISODE_FILE_BYTES} allowed")
    _check_directory(path, size)
    try:
        with zipfile.ZipFile(path) as archive:
            members = _members(path, archive)
            header = _read_header(path, archive, members)
            n, statuses, faults = _ticks_header(path, header)
            arrays = {
                name: _read_array(path, archive, members, name, spec, n, "ticks")
                for name, spec in PER_TICK_ARRAYS.items()
            }
            lengths = check_counts(arrays, n, lambda why: _bad(path, why))
            lengths["path"] = min(_npy_rows(path, archive, members, "path"), MAX_PATH_POINTS + 1)
            lengths["walls"] = min(_npy_rows(path, archive, members, "walls"), MAX_WALLS + 1)
            if lengths["path"] > MAX_PATH_POINTS or lengths["walls"] > MAX_WALLS:
                raise _bad(path, f"more than {MAX_PATH_POINTS} path points or {MAX_WALLS} walls")
            for name, spec in FLAT_ARRAYS.items():
                source = "rows in the file" if name in ("path", "walls") else "in the tick counts"
                arrays[name] = _read_array(
                    path, archive, members, name, spec, lengths[name], source
                )
    except zipfile.BadZipFile as exc:
        raise _bad(path, f"not a valid zip/npz archive ({exc})") from exc
    except (OSError, EOFError, RuntimeError, NotImplementedError, zipfile.LargeZipFile) as exc:
        raise _bad(path, f"{type(exc).__name__}: {exc}") from exc
    return header, arrays, statuses, faults


def _number(path: str, value: Any, what: str) -> float:
    if not is_number(value) or not math.isfinite(value):
        raise _bad(path, f"{what} must be a finite number, got {value!r:.40}")
    return float(value)


def _optional_number(path: str, value: Any, what: str) -> float | None:
    return None if value is None else _number(path, value, what)


def _text(path: str, value: Any, what: str) -> str:
    if not isinstance(value, str):
        raise _bad(path, f"{what} must be a string")
    return value


def _integer(path: str, value: Any, what: str) -> int:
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
        route=_text(path, data.get("route"), f"{where}.route"),
        round_trips=_integer(path, data.get("round_trips"), f"{where}.round_trips"),
        llm_calls=_integer(path, data.get("llm_calls"), f"{where}.llm_calls"),
        elapsed_s=_number(path, data.get("elapsed_s"), f"{where}.elapsed_s"),
        summary=_text(path, data.get("summary"), f"{where}.summary"),
        structure_changed=changed,
        clamped=tuple(clamped),
        cost_source=_text(path, data.get("cost_source"), f"{where}.cost_source"),
    )


def _queries(path: str, data: Any) -> tuple[QueryRecord, ...]:
    if not isinstance(data, list):
        raise _bad(path, "queries must be a list")
    if len(data) > MAX_EPISODE_QUERIES:
        raise _bad(path, f"{len(data)} queries, more than the {MAX_EPISODE_QUERIES} allowed")
    out = []
    for k, item in enumerate(data):
        where = f"queries[{k}]"
        if not isinstance(item, dict):
            raise _bad(path, f"{where} must be an object")
        status = item.get("status")
        if status not in _STATUSES:
            raise _bad(path, f"{where}.status {status!r:.40} is not a query status")
        version = item.get("version")
        error = item.get("error")
        out.append(
            QueryRecord(
                text=_text(path, item.get("text"), f"{where}.text"),
                issued_at=_number(path, item.get("issued_at"), f"{where}.issued_at"),
                status=cast(QueryStatus, status),
                ready_at=_optional_number(path, item.get("ready_at"), f"{where}.ready_at"),
                applied_at=_optional_number(path, item.get("applied_at"), f"{where}.applied_at"),
                version=None if version is None else _integer(path, version, f"{where}.version"),
                error=None if error is None else _text(path, error, f"{where}.error"),
                saved_outcome=_outcome(path, item.get("outcome"), where),
            )
        )
    return tuple(out)


def read_saved_metrics(path: str | os.PathLike[str]) -> dict[str, float | int | bool] | None:
    """The metrics in an episode file's header, checked (see :func:`saved_metrics`)."""
    target = os.fspath(path)
    _, header = _load(target)  # every check of the file
    metrics = header.get("metrics")
    if metrics is None:
        return None
    if not isinstance(metrics, dict):
        raise _bad(target, "metrics must be an object or null")
    out: dict[str, float | int | bool] = {}
    for key, value in metrics.items():
        if isinstance(value, str) and value in _NON_FINITE:
            out[key] = _NON_FINITE[value]
        elif isinstance(value, bool) or (is_number(value) and math.isfinite(value)):
            out[key] = value
        else:
            raise _bad(target, f"metric {key!r:.40} is {value!r:.40}, not a number")
    return out
