"""Hostile episode files: each is one ConfigError, or loads at the cost of what it holds.

Every file is written here, member by member (zip tricks, huge or wrapping shapes, NaN,
missing keys, wrong dtypes, object arrays); none is ever unpickled. Time and memory are
checked as properties with a wide margin: a refusal costs next to nothing, and a load costs
about what decompressing its members costs (``tracemalloc`` sees numpy's allocations).
"""

from __future__ import annotations

import io
import json
import pickle
import re
import time
import tracemalloc
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from heyrobot.episodes import Episode, TickRecord, saved_metrics
from heyrobot.episodes import _columns as columns_module
from heyrobot.episodes import _file as file_module
from heyrobot.errors import ConfigError
from heyrobot.robots import Command, RobotState

MiB = 1 << 20


def _npy_header(dtype: str, shape: tuple[int, ...]) -> bytes:
    buffer = io.BytesIO()
    header = {"descr": np.dtype(dtype).str, "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(buffer, header)
    return buffer.getvalue()


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def _episode_members(n: int, *, people: int = 0, plan: tuple[int, int] = (0, 0)) -> dict[str, Any]:
    """The header (a dict) and arrays of a valid zero-filled episode of ``n`` ticks."""
    header = {
        "format": "heyrobot.episode",
        "version": 1,
        "written_by": "test",
        "dt": 0.1,
        "robot_radius": 0.3,
        "success": None,
        "goal": None,
        "n_ticks": n,
        "tick_status": ["optimal"] * n,
        "tick_faults": [[] for _ in range(n)],
        "queries": [],
        "metrics": None,
    }
    rows, cols = plan
    return {
        "header.json": header,
        "path": np.zeros((0, 2)),
        "walls": np.zeros((0, 2, 2)),
        "tick_index": np.arange(n, dtype="<i8"),
        "time": 0.1 * np.arange(n),
        "state": np.zeros((n, 5)),
        "command": np.zeros((n, 2)),
        "solve_time_s": np.zeros(n),
        "tick_time_s": np.zeros(n),
        "cost": np.zeros(n),
        "behavior_version": np.zeros(n, dtype="<i8"),
        "blending": np.zeros(n, dtype="|b1"),
        "collision": np.zeros(n, dtype="|b1"),
        "humans_count": np.full(n, people, dtype="<i8"),
        "humans": np.ones((n * people, 2)),
        "human_radii": np.full(n * people, 0.3),
        "human_ids_count": np.full(n, people, dtype="<i8"),
        "human_ids": np.tile(np.arange(people, dtype="<i8"), n),
        "plan_shape": np.tile(np.array([rows, cols], dtype="<i8"), (n, 1)),
        "plan_states": np.zeros(n * rows * cols),
    }


def _write(path: Path, members: dict[str, Any], *, zeros: dict[str, Any] | None = None) -> Path:
    """Write ``members`` (a header dict, arrays or raw bytes) and ``zeros`` (name -> (dtype,
    shape) streamed as zeros, never held in memory) as a deflated zip."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        for name, value in members.items():
            if name == "header.json":
                data = value if isinstance(value, bytes) else json.dumps(value).encode()
                z.writestr(name, data)
            else:
                data = value if isinstance(value, bytes) else _npy(np.ascontiguousarray(value))
                z.writestr(name + ".npy", data)
        for name, (dtype, shape) in (zeros or {}).items():
            with z.open(name + ".npy", "w", force_zip64=True) as member:
                member.write(_npy_header(dtype, shape))
                left = int(np.prod(shape, dtype=object)) * np.dtype(dtype).itemsize
                block = bytes(MiB)
                while left > 0:
                    member.write(block[: min(left, MiB)])
                    left -= MiB
    return path


def _cost(call: Callable[[], Any]) -> tuple[float, int, Any]:
    """Seconds, peak traced bytes and the result (or the exception) of ``call()``."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    start = time.perf_counter()
    try:
        result: Any = call()
    except Exception as exc:  # the caller asserts what it expected
        result = exc
    elapsed = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return elapsed, peak, result


def _refused(path: Path, match: str, *, call: Callable[[Path], Any] = Episode.load) -> None:
    """``call(path)`` is one ConfigError matching ``match``, at almost no cost."""
    elapsed, peak, result = _cost(lambda: call(path))
    assert isinstance(result, ConfigError), repr(result)
    assert re.search(match, str(result)), str(result)
    assert elapsed < 5.0  # a refusal reads headers only (a scheduler hiccup of margin)
    assert peak < 8 * MiB, f"refusing {path.name} took {peak / MiB:.1f} MiB"


def _declared(path: Path) -> int:
    with zipfile.ZipFile(path) as z:
        return sum(info.file_size for info in z.infolist())


def _decompress_only(path: Path) -> float:
    start = time.perf_counter()
    with zipfile.ZipFile(path) as z:
        for info in z.infolist():
            with z.open(info) as member:
                while member.read(MiB):
                    pass
    return time.perf_counter() - start


def test_a_long_episode_loads_in_time_and_memory_proportional_to_its_arrays(
    tmp_path: Path,
) -> None:
    # 200,000 zero-filled ticks: a 0.3 MB file. Decoding used to build every tick record at
    # once (seconds, and a few hundred MB of Python objects); now the columns are read
    # once and records are built when read.
    path = _write(tmp_path / "long.npz", _episode_members(200_000))
    declared = _declared(path)
    decompress_s = _decompress_only(path)
    elapsed, peak, episode = _cost(lambda: Episode.load(path))
    assert isinstance(episode, Episode), repr(episode)
    assert len(episode.ticks) == 200_000
    assert peak < 3 * declared + 8 * MiB, f"{peak / MiB:.0f} MiB for {declared / MiB:.0f} MiB"
    assert elapsed < 4 * decompress_s + 1.5, f"{elapsed:.2f} s, decompressing {decompress_s:.2f} s"
    last = episode.ticks[-1]
    assert isinstance(last, TickRecord) and last.index == 199_999
    assert last.time == pytest.approx(19999.9)
    assert episode.times.shape == (200_000,) and episode.states.shape == (200_000, 4)


def test_a_huge_plan_of_zeros_is_refused_before_it_is_decompressed(tmp_path: Path) -> None:
    # 32 MB of zeros in one tick's plan: a 0.15 MB file that used to cost three copies.
    members = _episode_members(1)
    members["plan_shape"] = np.array([[4_000_000, 1]], dtype="<i8")
    del members["plan_states"]
    path = _write(tmp_path / "plan.npz", members, zeros={"plan_states": ("<f8", (4_000_000,))})
    assert path.stat().st_size < 200_000
    _refused(path, r"plan shape is outside \(0\.\.4097, 0\.\.16\)")


def test_shapes_that_wrap_in_64_bits_are_refused(tmp_path: Path) -> None:
    members = _episode_members(1)
    members["plan_shape"] = np.array([[2**32, 2**32]], dtype="<i8")  # product 2**64 == 0
    _refused(_write(tmp_path / "plan.npz", members), "plan shape is outside")
    # Counts adding up to 2**64 + 3 == 3 rows in int64: they used to load, sliced wrongly.
    members = _episode_members(5)
    members["humans_count"] = np.array([2**62] * 4 + [3], dtype="<i8")
    members["human_ids_count"] = np.zeros(5, dtype="<i8")
    members["humans"] = np.ones((3, 2))
    members["human_radii"] = np.full(3, 0.3)
    _refused(_write(tmp_path / "people.npz", members), "people count outside 0..1024")
    members["humans_count"] = np.array([-1, 0, 0, 0, 4], dtype="<i8")
    _refused(_write(tmp_path / "negative.npz", members), "people count outside")


def test_an_npy_header_larger_than_the_ticks_is_refused(tmp_path: Path) -> None:
    members = _episode_members(3)
    members["time"] = _npy_header("<f8", (2**40,))
    _refused(_write(tmp_path / "rows.npz", members), r"time\.npy has 1099511627776 rows for 3")
    members = _episode_members(3, people=1)
    members["humans"] = _npy_header("<f8", (2**40, 2))
    _refused(_write(tmp_path / "people.npz", members), r"humans\.npy has 1099511627776 rows")


def test_a_nan_state_loads_only_on_a_tick_that_says_why(tmp_path: Path) -> None:
    members = _episode_members(3, people=1)
    members["state"][1, 0] = np.nan
    _refused(_write(tmp_path / "nan.npz", members), "tick 1 has a non-finite robot state")
    members["header.json"]["tick_faults"][1] = ["the robot state is not finite (test)"]
    back = Episode.load(_write(tmp_path / "faulty.npz", members))
    assert np.isnan(back.ticks[1].state.x) and back.ticks[1].faults
    members = _episode_members(3, people=1)
    members["humans"][2, 0] = np.inf
    _refused(_write(tmp_path / "person.npz", members), "tick 2 has a person")
    for name in ("command", "solve_time_s", "time"):
        members = _episode_members(3)
        members[name][0] = np.nan
        _refused(_write(tmp_path / f"{name}.npz", members), "finite")


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda m: m["header.json"].pop("tick_faults"), "tick_faults must list"),
        (lambda m: m["header.json"].pop("queries"), "queries must be a list"),
        (lambda m: m["header.json"].pop("n_ticks"), "n_ticks must be a non-negative integer"),
        (lambda m: m["header.json"].update(n_ticks=True), "n_ticks must be"),
        (lambda m: m["header.json"].update(tick_status=[7, 7, 7]), "tick_status must be"),
        (lambda m: m["header.json"].update(tick_faults=[[], [1], []]), "tick_faults must be"),
        (lambda m: m.pop("cost"), r"no cost\.npy member"),
        (lambda m: m.pop("header.json"), "no header.json"),
        (lambda m: m.update(time=np.zeros(3, dtype=">f8")), r"time\.npy has dtype >f8"),
        (lambda m: m.update(time=np.zeros(3, dtype="<f4")), r"time\.npy has dtype float32"),
        (lambda m: m.update(blending=np.zeros(3, dtype="<i8")), r"blending\.npy has dtype"),
        (lambda m: m.update(state=np.zeros((3, 4))), r"state\.npy has shape"),
        (lambda m: m.update(time=b"\x93NUMPY\x03\x00"), "no valid npy header"),
    ],
)
def test_missing_keys_and_wrong_dtypes_are_one_clear_error(
    tmp_path: Path, change: Callable[[dict[str, Any]], Any], match: str
) -> None:
    members = _episode_members(3)
    change(members)
    _refused(_write(tmp_path / "bad.npz", members), match)


class _Touch:
    """Unpickling this creates a file: proof that nothing was unpickled if it is absent."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        return (open, (str(self.path), "w"))


def test_an_object_array_is_refused_and_never_unpickled(tmp_path: Path) -> None:
    marker = tmp_path / "unpickled"
    payload = np.empty(3, dtype=object)
    payload[:] = [_Touch(marker)] * 3
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, payload, allow_pickle=True)
    assert pickle.dumps(_Touch(marker))  # the payload really is a pickle that would run
    members = _episode_members(3)
    members["time"] = buffer.getvalue()
    _refused(_write(tmp_path / "pickle.npz", members), r"time\.npy has dtype object")
    assert not marker.exists()


def test_saved_metrics_that_are_not_numbers_are_one_clear_error(tmp_path: Path) -> None:
    for metrics, match in (
        ([], "metrics must be an object"),
        ({"collisions": "bogus"}, "metric 'collisions' is 'bogus'"),
        ({"collisions": [1]}, "not a number"),
        ({"collisions": None}, "not a number"),
    ):
        members = _episode_members(3)
        members["header.json"]["metrics"] = metrics
        _refused(_write(tmp_path / "metrics.npz", members), match, call=saved_metrics)
    members = _episode_members(3)
    members["header.json"]["metrics"] = {"collisions": 0, "min_gap": "inf", "ok": True}
    assert saved_metrics(_write(tmp_path / "good.npz", members)) == {
        "collisions": 0,
        "min_gap": float("inf"),
        "ok": True,
    }


def _directory_bomb(path: Path, entries: int) -> Path:
    """A zip64 archive whose central directory repeats one entry ``entries`` times."""
    name = b"header.json"
    local = b"PK\x03\x04" + bytes(22) + len(name).to_bytes(2, "little") + bytes(2) + name
    entry = b"PK\x01\x02" + bytes(24) + len(name).to_bytes(2, "little") + bytes(16) + name
    directory = entry * entries
    offset = len(local)
    zip64 = (
        b"PK\x06\x06"
        + (44).to_bytes(8, "little")
        + bytes(12)
        + entries.to_bytes(8, "little") * 2
        + len(directory).to_bytes(8, "little")
        + offset.to_bytes(8, "little")
    )
    at = (offset + len(directory)).to_bytes(8, "little")
    locator = b"PK\x06\x07" + bytes(4) + at + (1).to_bytes(4, "little")
    end = b"PK\x05\x06" + bytes(4) + b"\xff" * 12 + bytes(2)
    path.write_bytes(local + directory + zip64 + locator + end)
    return path


def test_zip_tricks_are_refused_before_zipfile_parses_them(tmp_path: Path) -> None:
    # A directory of 200,000 entries: zipfile would build an object for each first.
    _refused(_directory_bomb(tmp_path / "directory.npz", 200_000), "200000 members")
    # The same member twice (a reader could see one copy, a checker the other).
    good = _episode_members(3)
    path = _write(tmp_path / "twice.npz", good)
    with zipfile.ZipFile(path, "a") as z, pytest.warns(UserWarning, match="Duplicate name"):
        z.writestr("time.npy", _npy(np.zeros(3)))
    _refused(path, r"'time\.npy' appears twice")
    # Data after the array in an npy member.
    members = _episode_members(3)
    members["time"] = _npy(np.zeros(3)) + b"\0" * 64
    _refused(_write(tmp_path / "trailing.npz", members), "data after its array")
    # A member whose declared size is shorter than its data: the CRC check catches it.
    path = _write(tmp_path / "short.npz", _episode_members(3))
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo("cost.npy")
    central = raw.rfind(b"PK\x01\x02", 0, raw.rfind(b"cost.npy"))
    raw[central + 24 : central + 28] = (info.file_size - 8).to_bytes(4, "little")
    path.write_bytes(bytes(raw))
    _refused(path, "cost.npy")
    # A compression method zipfile does not know.
    path = _write(tmp_path / "method.npz", _episode_members(3))
    raw = bytearray(path.read_bytes())
    for at in (raw.find(b"PK\x03\x04"), raw.find(b"PK\x01\x02")):
        offset = 8 if raw[at + 2] == 3 else 10
        raw[at + offset : at + offset + 2] = (99).to_bytes(2, "little")
    path.write_bytes(bytes(raw))
    _refused(path, "compression|NotImplementedError|not supported")
    # Not a zip at all, and an end record that points nowhere.
    (tmp_path / "junk.npz").write_bytes(b"PK\x05\x06" + bytes(18))
    _refused(tmp_path / "junk.npz", "no header.json member")


def test_counts_beyond_what_an_episode_holds_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(file_module, "MAX_EPISODE_TICKS", 10)
    _refused(_write(tmp_path / "ticks.npz", _episode_members(11)), "11 ticks, more than the 10")
    members = _episode_members(2)
    members["header.json"]["queries"] = [{"status": "applied"}] * 10_001
    _refused(_write(tmp_path / "queries.npz", members), "10001 queries")
    monkeypatch.setattr(file_module, "MAX_PATH_POINTS", 4)
    members = _episode_members(2)
    members["path"] = np.zeros((5, 2))
    _refused(_write(tmp_path / "path.npz", members), "path points")
    monkeypatch.setattr(columns_module, "MAX_PEOPLE_PER_TICK", 2)
    _refused(_write(tmp_path / "people.npz", _episode_members(2, people=3)), "outside 0..2")
    members = _episode_members(2, people=2)
    members["human_ids_count"] = np.array([2, 1], dtype="<i8")
    members["human_ids"] = np.zeros(3, dtype="<i8")
    _refused(_write(tmp_path / "ids.npz", members), "number of ids other than 0")


def _tick(k: int, **change: Any) -> TickRecord:
    fields: dict[str, Any] = {
        "index": k,
        "time": 0.1 * k,
        "state": RobotState(x=0.0, y=0.0, theta=0.0, v=0.0),
        "command": Command(a=0.0, omega=0.0),
        "status": "optimal",
        "solve_time_s": 0.001,
        "tick_time_s": 0.002,
        "cost": 1.0,
        "behavior_version": 0,
        "blending": False,
        "humans": np.zeros((0, 2)),
        "human_radii": np.zeros(0),
        "collision": False,
        "plan_states": np.zeros((3, 4)),
    }
    fields.update(change)
    return TickRecord(**fields)


def test_save_refuses_what_load_would_refuse(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def episode(*ticks: TickRecord) -> Episode:
        return Episode(
            ticks=ticks, queries=(), dt=0.1, path=np.zeros((0, 2)), goal=None, robot_radius=0.3
        )

    unknown = RobotState(x=float("nan"), y=0.0, theta=0.0, v=0.0)
    with pytest.raises(ConfigError, match="tick 1 has a non-finite robot state but no fault"):
        episode(_tick(0), _tick(1, state=unknown)).save(tmp_path / "a.npz")
    faulty = episode(_tick(0), _tick(1, state=unknown, faults=("the state is NaN (test)",)))
    faulty.save(tmp_path / "b.npz")
    assert np.isnan(Episode.load(tmp_path / "b.npz").ticks[1].state.x)
    with pytest.raises(ConfigError, match="commands must be finite"):
        episode(_tick(0, command=Command(a=float("inf"), omega=0.0))).save(tmp_path / "c.npz")
    with pytest.raises(ConfigError, match="plan shape"):
        episode(_tick(0, plan_states=np.zeros((5000, 4)))).save(tmp_path / "d.npz")
    monkeypatch.setattr(file_module, "MAX_EPISODE_TICKS", 2)
    with pytest.raises(ConfigError, match="3 ticks, more than the 2"):
        episode(_tick(0), _tick(1), _tick(2)).save(tmp_path / "e.npz")


def test_a_loaded_episode_reads_like_a_live_one_and_saves_again(tmp_path: Path) -> None:
    ticks = tuple(
        _tick(
            k,
            humans=np.array([[1.0 + k, 2.0], [3.0, 4.0 - k]]),
            human_radii=np.array([0.3, 0.4]),
            human_ids=(7, 8),
        )
        for k in range(4)
    )
    live = Episode(
        ticks=ticks, queries=(), dt=0.1, path=np.zeros((0, 2)), goal=None, robot_radius=0.3
    )
    live.save(tmp_path / "live.npz")
    back = Episode.load(tmp_path / "live.npz")
    assert len(back.ticks) == 4 and back.ticks[-1].index == 3 and back.ticks[-4].index == 0
    assert [t.index for t in back.ticks[1:3]] == [1, 2]
    with pytest.raises(IndexError):
        back.ticks[4]
    with pytest.raises(TypeError):
        back.ticks["1"]  # type: ignore[call-overload]
    for got, want in zip(back.ticks, live.ticks, strict=True):
        assert np.array_equal(got.humans, want.humans) and got.human_ids == want.human_ids
        assert not got.humans.flags.writeable  # a view of the file's columns
    for name in ("times", "states", "commands", "solve_times_s", "collisions"):
        assert np.array_equal(getattr(back, name), getattr(live, name)), name
    for got_a, want_a in zip(back.humans_padded(), live.humans_padded(), strict=True):
        assert np.array_equal(got_a, want_a)
    for got_p, want_p in zip(back.people(), live.people(), strict=True):
        assert np.array_equal(got_p, want_p)
    assert back.metrics() == live.metrics()
    back.save(tmp_path / "again.npz")
    again = Episode.load(tmp_path / "again.npz")
    assert np.array_equal(again.states, live.states) and again.ticks[2].human_ids == (7, 8)
