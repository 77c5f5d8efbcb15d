"""``heyrobot bench episode``: what saving and loading an episode file costs.

A synthetic episode shaped like a Navigator's (six tracked people with ids per tick, a
21-stage plan, a few queries) of ``--ticks`` ticks is saved to a temporary folder and loaded
``--repeat`` times. The report gives the file's size and the bytes its arrays hold, the load
time (median and worst), the peak memory of one load (``tracemalloc``, which sees numpy's
allocations) as a multiple of those bytes, and what reading every tick record and the
metrics cost afterwards. The target: a 10,000-tick episode loads in at most 0.5 s.

``--hostile`` also writes files made to cost as much as the format allows (zero-filled, so a
few megabytes of file declare the most data the limits admit; a zip whose directory claims a
million members; per-tick counts that wrap when multiplied in 64 bits) and reports, for each,
whether it loads or is refused, how long that takes and its peak memory.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
import tempfile
import time
import tracemalloc
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from heyrobot.errors import ConfigError

__all__ = ["add_arguments", "measure", "run", "synthetic_episode"]

TARGET_TICKS = 10_000
"""The tick count of the target."""
TARGET_LOAD_S = 0.5
"""The target: a :data:`TARGET_TICKS`-tick episode loads within this [s]."""
MAX_TICKS = 1_000_000
"""Most ticks ``--ticks`` accepts (the file format's own limit)."""


def synthetic_episode(ticks: int, *, people: int = 6, seed: int = 0) -> Any:
    """An episode shaped like a Navigator's: people with ids, 21-stage plans, queries."""
    from heyrobot.episodes import Episode, QueryOutcome, QueryRecord, TickRecord
    from heyrobot.robots import Command, RobotState

    rng = np.random.default_rng(seed)
    states = rng.normal(size=(ticks, 5))
    humans = rng.normal(size=(ticks, people, 2)) * 5.0
    plans = rng.normal(size=(ticks, 21, 4))
    records = tuple(
        TickRecord(
            index=k,
            time=0.1 * k,
            state=RobotState(
                x=float(states[k, 0]),
                y=float(states[k, 1]),
                theta=float(states[k, 2]),
                v=float(states[k, 3]),
                omega=float(states[k, 4]),
            ),
            command=Command(a=float(states[k, 0]), omega=float(states[k, 1])),
            status="optimal",
            solve_time_s=0.004,
            tick_time_s=0.006,
            cost=float(states[k, 2]),
            behavior_version=k // 1000,
            blending=False,
            humans=humans[k],
            human_radii=np.full(people, 0.3),
            collision=False,
            plan_states=plans[k],
            human_ids=tuple(range(people)),
        )
        for k in range(ticks)
    )
    outcome = QueryOutcome(
        route="update",
        round_trips=2,
        llm_calls=2,
        elapsed_s=0.5,
        summary="slower",
        structure_changed=False,
        clamped=(),
        cost_source="w_speed * (v - v_ref) ** 2",
    )
    queries = tuple(
        QueryRecord(
            text=f"Drive carefully ({q}).",
            issued_at=float(q),
            status="applied",
            ready_at=float(q) + 1.5,
            applied_at=float(q) + 1.5,
            version=q + 1,
            saved_outcome=outcome,
        )
        for q in range(5)
    )
    return Episode(
        ticks=records,
        queries=queries,
        dt=0.1,
        path=np.array([[0.0, 0.0], [40.0, 0.0]]),
        goal=(40.0, 0.0),
        robot_radius=0.3,
        success=True,
        walls=np.array([[[0.0, -2.0], [40.0, -2.0]], [[0.0, 2.0], [40.0, 2.0]]]),
    )


def _declared_bytes(path: Path) -> int:
    with zipfile.ZipFile(path) as archive:
        return sum(info.file_size for info in archive.infolist())


def _load_once(path: Path) -> tuple[float, int, str]:
    """Load ``path`` once under tracemalloc: seconds, peak bytes, outcome."""
    from heyrobot.episodes import Episode

    tracemalloc.start()
    start = time.perf_counter()
    try:
        episode = Episode.load(path)
        outcome = f"loaded, {len(episode.ticks)} ticks"
    except ConfigError as exc:
        outcome = f"refused: {str(exc).split(': ', 1)[-1][:90]}"
    elapsed = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return elapsed, peak, outcome


def measure(*, ticks: int = TARGET_TICKS, repeat: int = 5, hostile: bool = False) -> dict[str, Any]:
    """Save a synthetic episode of ``ticks`` ticks, load it ``repeat`` times; the figures.

    Raises:
        ConfigError: If ``ticks`` or ``repeat`` is out of range.
    """
    from heyrobot.episodes import Episode

    if not 1 <= ticks <= MAX_TICKS or not 1 <= repeat <= 100:
        raise ConfigError(f"ticks must be in 1..{MAX_TICKS} and repeat in 1..100")
    episode = synthetic_episode(ticks)
    with tempfile.TemporaryDirectory(prefix="heyrobot-bench-") as folder:
        path = Path(folder) / "bench.episode.npz"
        start = time.perf_counter()
        episode.save(path)
        save_s = time.perf_counter() - start
        loads = []
        for _ in range(repeat):
            start = time.perf_counter()
            loaded = Episode.load(path)
            loads.append(time.perf_counter() - start)
        start = time.perf_counter()
        for _ in loaded.ticks:
            pass
        records_s = time.perf_counter() - start
        start = time.perf_counter()
        loaded.metrics()
        metrics_s = time.perf_counter() - start
        _, peak, _ = _load_once(path)
        declared = _declared_bytes(path)
        result: dict[str, Any] = {
            "ticks": ticks,
            "file_bytes": path.stat().st_size,
            "declared_bytes": declared,
            "save_s": save_s,
            "load_s_median": float(np.median(loads)),
            "load_s_max": float(np.max(loads)),
            "load_peak_bytes": peak,
            "records_s": records_s,
            "metrics_s": metrics_s,
            "hostile": _hostile(Path(folder)) if hostile else [],
        }
    return result


def _npy_header(dtype: str, shape: tuple[int, ...]) -> bytes:
    buffer = io.BytesIO()
    header = {"descr": np.dtype(dtype).str, "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(buffer, header)
    return buffer.getvalue()


def _zero_episode(path: Path, ticks: int, *, counts: list[int] | None = None) -> None:
    """An episode file of ``ticks`` zero-filled ticks (no plans), streamed, never in memory.

    With ``counts``, the people counts of the ticks (which may wrap when summed in 64 bits).
    """
    per_tick = {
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
        "human_ids_count": ("<i8", ()),
        "plan_shape": ("<i8", (2,)),
    }
    header = {
        "format": "heyrobot.episode",
        "version": 1,
        "written_by": "heyrobot bench episode --hostile",
        "dt": 0.1,
        "robot_radius": 0.3,
        "success": None,
        "goal": None,
        "n_ticks": ticks,
        "tick_status": ["optimal"] * ticks,
        "tick_faults": [[]] * ticks,
        "queries": [],
        "metrics": None,
    }
    people = np.zeros(ticks, dtype="<i8") if counts is None else np.array(counts, dtype="<i8")
    total = int(people.astype(np.int64).sum())  # wraps on purpose for a wrapped count
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as out:
        out.writestr("header.json", json.dumps(header))
        for name, (dtype, tail) in per_tick.items():
            shape = (ticks, *tail)
            with out.open(name + ".npy", "w", force_zip64=True) as member:
                member.write(_npy_header(dtype, shape))
                left = math.prod(shape) * np.dtype(dtype).itemsize
                block = bytes(min(left, 1 << 20))
                while left > 0:
                    member.write(block[: min(left, len(block))])
                    left -= len(block)
        small = {
            "humans_count": people,
            "humans": np.zeros((max(total, 0), 2)),
            "human_radii": np.full(max(total, 0), 0.3),
            "human_ids": np.zeros(0, dtype="<i8"),
            "plan_states": np.zeros(0),
            "path": np.zeros((0, 2)),
            "walls": np.zeros((0, 2, 2)),
        }
        for name, array in small.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, array, allow_pickle=False)
            out.writestr(name + ".npy", buffer.getvalue())


def _directory_bomb(path: Path, entries: int) -> None:
    """A zip whose end record claims ``entries`` members (a zip64 directory of copies)."""
    name = b"header.json"
    local = b"PK\x03\x04" + bytes(22) + len(name).to_bytes(2, "little") + bytes(2) + name
    entry = (
        b"PK\x01\x02"
        + bytes(24)
        + len(name).to_bytes(2, "little")
        + bytes(12)
        + (0).to_bytes(4, "little")
        + name
    )
    directory = entry * entries
    offset = len(local)
    zip64 = (
        b"PK\x06\x06"
        + (44).to_bytes(8, "little")
        + bytes(4)
        + bytes(8)
        + entries.to_bytes(8, "little") * 2
        + len(directory).to_bytes(8, "little")
        + offset.to_bytes(8, "little")
    )
    locator = (
        b"PK\x06\x07" + bytes(4) + (offset + len(directory)).to_bytes(8, "little") + b"\1\0\0\0"
    )
    end = b"PK\x05\x06" + bytes(4) + b"\xff\xff" * 2 + b"\xff" * 8 + bytes(2)
    path.write_bytes(local + directory + zip64 + locator + end)


def _hostile(folder: Path) -> list[dict[str, Any]]:
    from heyrobot.episodes import MAX_EPISODE_TICKS

    cases: list[tuple[str, Callable[[Path], None]]] = [
        (
            "most ticks the format admits, zero-filled",
            lambda p: _zero_episode(p, MAX_EPISODE_TICKS),
        ),
        ("one tick more than that", lambda p: _zero_episode(p, MAX_EPISODE_TICKS + 1)),
        (
            "people counts that wrap in 64 bits",
            lambda p: _zero_episode(p, 5, counts=[2**62] * 4 + [3]),
        ),
        ("a directory claiming 1,000,000 members", lambda p: _directory_bomb(p, 1_000_000)),
    ]
    results = []
    for label, write in cases:
        path = folder / "hostile.npz"
        write(path)
        elapsed, peak, outcome = _load_once(path)
        results.append(
            {
                "file": label,
                "file_bytes": path.stat().st_size,
                "load_s": elapsed,
                "peak_bytes": peak,
                "outcome": outcome,
            }
        )
        path.unlink()
    return results


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``heyrobot bench episode`` to ``parser``."""
    from heyrobot.cli._args import add_json_option, positive_int

    parser.add_argument(
        "--ticks",
        type=positive_int(MAX_TICKS),
        default=TARGET_TICKS,
        help=f"ticks of the synthetic episode, 1..{MAX_TICKS} ({TARGET_TICKS})",
    )
    parser.add_argument(
        "--repeat", type=positive_int(100), default=5, help="timed loads, 1..100 (5)"
    )
    parser.add_argument(
        "--hostile",
        action="store_true",
        help="also load files made to cost the most the format admits (a few seconds)",
    )
    add_json_option(parser)


def _mib(n: float) -> str:
    return f"{n / 2**20:.1f} MiB"


def run(args: argparse.Namespace, write: Callable[[str], Any] | None = None) -> int:
    """Run the benchmark described by ``args`` and report it.

    Returns:
        The exit status, 0.
    """
    out = write if write is not None else sys.stdout.write
    r = measure(ticks=args.ticks, repeat=args.repeat, hostile=args.hostile)
    declared = max(r["declared_bytes"], 1)
    lines = [
        f"episode file, {r['ticks']} ticks: {_mib(r['file_bytes'])} on disk, "
        f"{_mib(r['declared_bytes'])} of members",
        f"  save {r['save_s']:.3f} s",
        f"  load median {r['load_s_median']:.3f} s, worst {r['load_s_max']:.3f} s "
        f"(of {args.repeat}); peak memory {_mib(r['load_peak_bytes'])} "
        f"({r['load_peak_bytes'] / declared:.2f}x the members)",
        f"  then: every tick record {r['records_s']:.3f} s, metrics {r['metrics_s']:.3f} s",
    ]
    if r["ticks"] == TARGET_TICKS:
        met = "met" if r["load_s_median"] <= TARGET_LOAD_S else "NOT met"
        lines.append(
            f"  target: a {TARGET_TICKS}-tick episode loads in <= {TARGET_LOAD_S} s: {met}"
        )
    for case in r["hostile"]:
        lines.append(
            f"  hostile: {case['file']} ({_mib(case['file_bytes'])}): {case['load_s']:.2f} s, "
            f"peak {_mib(case['peak_bytes'])}, {case['outcome']}"
        )
    out("\n".join(lines) + "\n")
    if args.json is not None:
        args.json.write_text(json.dumps(r, indent=2) + "\n", encoding="utf-8")
        out(f"wrote {args.json}\n")
    return 0
