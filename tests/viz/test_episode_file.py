"""Episode.save / Episode.load: exact round trip, a kept file of format 1, bounded reader."""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from heyrobot.episodes import _file as records
from heyrobot.episodes._records import QueryOutcome, saved_metrics
from heyrobot.errors import ConfigError
from heyrobot.navigator import Episode, QueryRecord, TickRecord
from heyrobot.robots import Command, RobotState

DATA = Path(__file__).parent / "data"

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
anyfloat = st.floats(allow_nan=True, allow_infinity=True, width=64)
duration = st.floats(min_value=0.0, max_value=1e6)
text = st.text(max_size=30)


@st.composite
def ticks(draw: st.DrawFn, index: int, time: float) -> TickRecord:
    n = draw(st.integers(0, 3))
    with_ids = draw(st.booleans())
    rows = draw(st.integers(0, 4))
    cols = draw(st.integers(0, 5))
    state = RobotState(
        x=draw(anyfloat),
        y=draw(anyfloat),
        theta=draw(anyfloat),
        v=draw(anyfloat),
        omega=draw(anyfloat),
    )
    humans = np.array(
        draw(st.lists(st.tuples(anyfloat, anyfloat), min_size=n, max_size=n)), dtype=float
    ).reshape(n, 2)
    radii = np.array(draw(st.lists(anyfloat, min_size=n, max_size=n)), dtype=float)
    faults = tuple(draw(st.lists(text, max_size=2)))
    trusted = (
        np.all(np.isfinite(state_values(state)))
        and np.all(np.isfinite(humans))
        and np.all(np.isfinite(radii) & (radii > 0))
    )
    if not trusted and not faults:
        # What an episode can hold: an unknown state or person only on a tick that says why.
        faults = ("a fault (test)",)
    return TickRecord(
        index=index,
        time=time,
        state=state,
        command=Command(a=draw(finite), omega=draw(finite)),
        status=draw(st.sampled_from(["optimal", "fallback", "brake"])),
        solve_time_s=draw(duration),
        tick_time_s=draw(duration),
        cost=draw(anyfloat),
        behavior_version=draw(st.integers(0, 2**40)),
        blending=draw(st.booleans()),
        humans=humans,
        human_radii=radii,
        collision=draw(st.booleans()),
        plan_states=np.array(
            draw(st.lists(anyfloat, min_size=rows * cols, max_size=rows * cols)), dtype=float
        ).reshape(rows, cols),
        human_ids=tuple(draw(st.lists(st.integers(-1, 2**40), min_size=n, max_size=n)))
        if with_ids
        else (),
        faults=faults,
    )


def state_values(state: RobotState) -> list[float]:
    return [state.x, state.y, state.theta, state.v, state.omega]


outcomes = st.builds(
    QueryOutcome,
    route=st.sampled_from(["update", "new_cost", "perceive"]),
    round_trips=st.integers(0, 10),
    llm_calls=st.integers(0, 10),
    elapsed_s=finite,
    summary=text,
    structure_changed=st.booleans(),
    clamped=st.lists(text, max_size=2).map(tuple),
    cost_source=text,
)
queries = st.builds(
    QueryRecord,
    text=text,
    issued_at=finite,
    status=st.sampled_from(["pending", "ready", "applied", "failed", "cancelled"]),
    ready_at=st.none() | finite,
    applied_at=st.none() | finite,
    version=st.none() | st.integers(0, 100),
    error=st.none() | text,
    saved_outcome=st.none() | outcomes,
)


@st.composite
def episodes(draw: st.DrawFn) -> Episode:
    n = draw(st.integers(0, 5))
    times = sorted(draw(st.lists(finite, min_size=n, max_size=n)))
    goal = draw(st.none() | st.tuples(finite, finite))
    p = draw(st.integers(0, 3))
    m = draw(st.integers(0, 3))
    return Episode(
        ticks=tuple(draw(ticks(k, t)) for k, t in enumerate(times)),
        queries=tuple(draw(st.lists(queries, max_size=3))),
        dt=draw(st.floats(min_value=1e-3, max_value=10.0)),
        path=np.array(
            draw(st.lists(st.tuples(finite, finite), min_size=p, max_size=p)), dtype=float
        ).reshape(p, 2),
        goal=goal,
        robot_radius=draw(st.floats(min_value=0.0, max_value=5.0)),
        success=draw(st.none() | st.booleans()),
        walls=np.array(draw(st.lists(finite, min_size=4 * m, max_size=4 * m)), dtype=float).reshape(
            m, 2, 2
        ),
    )


def same_array(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit-exact equality (NaN payloads and signed zeros included)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def same_float(a: float, b: float) -> bool:
    return np.float64(a).tobytes() == np.float64(b).tobytes()


def assert_same_episode(back: Episode, ep: Episode) -> None:
    assert back.dt == ep.dt and back.robot_radius == ep.robot_radius
    assert back.goal == ep.goal and back.success == ep.success
    assert same_array(back.path, np.asarray(ep.path, dtype=float).reshape(-1, 2))
    assert same_array(back.walls, np.asarray(ep.walls, dtype=float).reshape(-1, 2, 2))
    assert len(back.ticks) == len(ep.ticks)
    for got, want in zip(back.ticks, ep.ticks, strict=True):
        assert got.index == want.index and same_float(got.time, want.time)
        for name in ("x", "y", "theta", "v", "omega"):
            assert same_float(getattr(got.state, name), getattr(want.state, name))
        assert same_float(got.command.a, want.command.a)
        assert same_float(got.command.omega, want.command.omega)
        for name in ("solve_time_s", "tick_time_s", "cost"):
            assert same_float(getattr(got, name), getattr(want, name))
        assert (got.status, got.behavior_version, got.blending, got.collision) == (
            want.status,
            want.behavior_version,
            want.blending,
            want.collision,
        )
        assert same_array(got.humans, np.asarray(want.humans, dtype=float).reshape(-1, 2))
        assert same_array(got.human_radii, np.asarray(want.human_radii, dtype=float))
        assert same_array(got.plan_states, np.asarray(want.plan_states, dtype=float))
        assert got.human_ids == want.human_ids and got.faults == want.faults
    assert len(back.queries) == len(ep.queries)
    for got_q, want_q in zip(back.queries, ep.queries, strict=True):
        for name in ("text", "issued_at", "status", "ready_at", "applied_at", "version", "error"):
            assert getattr(got_q, name) == getattr(want_q, name), name
        assert got_q.outcome == want_q.outcome
        assert got_q.reconfiguration is None


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(episodes())
def test_round_trip_is_exact_for_every_saved_field(tmp_path_factory, ep: Episode) -> None:
    path = tmp_path_factory.mktemp("ep") / "random.episode.npz"
    ep.save(path)
    assert_same_episode(Episode.load(path), ep)


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> tuple[Episode, Path]:
    from heyrobot import Navigator, scenarios

    robot = scenarios.make("corridor", seed=2, length=14.0, path_length=10.0, humans=3)
    with Navigator(robot, seed=2) as nav:
        nav.schedule("Drive carefully.", at=0.2)
        nav.schedule("Follow the closest human.", at=0.4)
        episode = nav.run(max_time=3.0)
    path = tmp_path_factory.mktemp("live") / "run.episode.npz"
    episode.save(path)
    return episode, path


def test_a_navigator_episode_round_trips_with_ids_queries_and_metrics(live) -> None:
    episode, path = live
    back = Episode.load(path)
    assert_same_episode(back, episode)
    assert back.ticks[0].human_ids == (0, 1, 2)
    assert len(back.walls) > 0 and len(back.path) >= 2 and back.goal is not None
    first = back.queries[0]
    assert first.status == "applied" and first.outcome is not None
    assert first.outcome.route == episode.queries[0].reconfiguration.route
    assert first.outcome.cost_source == episode.queries[0].reconfiguration.behavior.to_source()
    assert "w_" in first.outcome.cost_source
    assert first.to_dict() == episode.queries[0].to_dict()
    metrics = saved_metrics(path)
    assert metrics == pytest.approx(
        {k: v for k, v in __import__("dataclasses").asdict(episode.metrics()).items()}
    )
    assert back.metrics() == episode.metrics()


def test_the_kept_format_1_file_still_loads() -> None:
    back = Episode.load(DATA / "episode_v1.npz")
    assert len(back.ticks) == 30 and back.dt == 0.1 and back.goal == (12.0, 0.0)
    assert back.ticks[5].human_ids == (0, 1, 2)
    assert back.ticks[-1].time == pytest.approx(2.9)
    assert back.ticks[12].state.x == pytest.approx(3.197097724485494, abs=0)
    query = back.queries[0]
    assert (query.text, query.status, query.version) == ("Drive carefully.", "applied", 1)
    assert query.applied_at == pytest.approx(1.7)
    assert query.outcome is not None and query.outcome.route == "update"
    metrics = saved_metrics(DATA / "episode_v1.npz")
    assert metrics is not None and metrics["collisions"] == 0


def _rewrite(source: Path, target: Path, *, header=None, members=None) -> None:
    """Copy an episode file, replacing the header (a function of it) and/or members."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "header.json" and header is not None:
                data = json.dumps(header(json.loads(data))).encode()
            if members and info.filename in members:
                data = members[info.filename]
            dst.writestr(info.filename, data, compress_type=zipfile.ZIP_DEFLATED)


def test_a_newer_format_version_is_refused_clearly(tmp_path: Path) -> None:
    target = tmp_path / "newer.npz"
    _rewrite(DATA / "episode_v1.npz", target, header=lambda h: {**h, "version": 2})
    with pytest.raises(ConfigError, match="format version 2.*up to 1.*upgrade"):
        Episode.load(target)
    _rewrite(DATA / "episode_v1.npz", target, header=lambda h: {**h, "version": "1"})
    with pytest.raises(ConfigError, match="unknown format version"):
        Episode.load(target)
    _rewrite(DATA / "episode_v1.npz", target, header=lambda h: {**h, "format": "other"})
    with pytest.raises(ConfigError, match="does not declare format"):
        Episode.load(target)


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def test_a_huge_declared_array_is_refused_before_allocating(tmp_path: Path) -> None:
    # A valid npy header claiming 10^12 float64 (8 TB) in a member of a few bytes.
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(buffer, header)
    target = tmp_path / "huge.npz"
    _rewrite(DATA / "episode_v1.npz", target, members={"time.npy": buffer.getvalue()})
    with pytest.raises(ConfigError, match="time.npy has 1000000000000 rows for 30 ticks"):
        Episode.load(target)
    # The right number of rows, but no data behind the npy header.
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(buffer, {**header, "shape": (30,)})
    _rewrite(DATA / "episode_v1.npz", target, members={"time.npy": buffer.getvalue()})
    with pytest.raises(ConfigError, match="time.npy declares 240 bytes of data in a smaller"):
        Episode.load(target)


@pytest.mark.parametrize(
    ("members", "header", "match"),
    [
        ({"time.npy": _npy(np.array(["a"] * 30))}, None, "time.npy has dtype"),
        ({"time.npy": _npy(np.zeros((30, 2)))}, None, "time.npy has shape"),
        ({"time.npy": _npy(np.zeros(29))}, None, "29 rows for 30 ticks"),
        ({"time.npy": _npy(np.full(30, np.inf))}, None, "tick times must be finite"),
        ({"human_ids.npy": _npy(np.zeros(3, dtype="<i8"))}, None, "human_ids.npy has 3 rows"),
        ({"time.npy": b"not an npy file"}, None, "no valid npy header"),
        ({"header.json": b"[" * 200_000}, None, "not valid JSON"),
        ({"header.json": b"\xff\xfe"}, None, "not valid JSON"),
        (None, lambda h: {**h, "dt": -1.0}, "dt must be positive"),
        (None, lambda h: {**h, "goal": [1.0, "x"]}, "goal y must be a finite number"),
        (None, lambda h: {**h, "queries": [{"status": "done"}]}, "not a query status"),
        (None, lambda h: {**h, "tick_status": []}, "one status per tick"),
        (None, lambda h: {**h, "n_ticks": 31}, "one status per tick"),
    ],
)
def test_a_malformed_file_is_one_clear_error(tmp_path: Path, members, header, match) -> None:
    target = tmp_path / "bad.npz"
    _rewrite(DATA / "episode_v1.npz", target, header=header, members=members)
    with pytest.raises(ConfigError, match=match):
        Episode.load(target)


def test_size_limits_are_checked_before_reading(tmp_path: Path, monkeypatch) -> None:
    source = DATA / "episode_v1.npz"
    with pytest.raises(ConfigError, match="not a valid zip"):
        (tmp_path / "x.npz").write_bytes(b"PK\x03\x04 garbage")
        Episode.load(tmp_path / "x.npz")
    with pytest.raises(ConfigError, match="cannot read"):
        Episode.load(tmp_path / "missing.npz")
    monkeypatch.setattr(records, "MAX_EPISODE_FILE_BYTES", 1000)
    with pytest.raises(ConfigError, match="more than the 1000 allowed"):
        Episode.load(source)
    monkeypatch.setattr(records, "MAX_EPISODE_FILE_BYTES", 10**9)
    monkeypatch.setattr(records, "MAX_EPISODE_MEMBER_BYTES", 2000)
    with pytest.raises(ConfigError, match="declares .* bytes"):
        Episode.load(source)
    monkeypatch.setattr(records, "MAX_EPISODE_MEMBER_BYTES", 10**9)
    monkeypatch.setattr(records, "MAX_EPISODE_TOTAL_BYTES", 20_000)
    with pytest.raises(ConfigError, match="in total"):
        Episode.load(source)
    monkeypatch.setattr(records, "MAX_EPISODE_TOTAL_BYTES", 10**9)
    monkeypatch.setattr(records, "MAX_EPISODE_MEMBERS", 5)
    with pytest.raises(ConfigError, match="members"):
        Episode.load(source)


def test_a_zip_bomb_member_is_refused_by_its_declared_size(tmp_path: Path) -> None:
    target = tmp_path / "bomb.npz"
    with zipfile.ZipFile(DATA / "episode_v1.npz") as src, zipfile.ZipFile(target, "w") as dst:
        for info in src.infolist():
            dst.writestr(info.filename, src.read(info), compress_type=zipfile.ZIP_DEFLATED)
        # 600 MB of zeros compress to about 600 kB.
        info = zipfile.ZipInfo("padding.bin")
        info.compress_type = zipfile.ZIP_DEFLATED
        with dst.open(info, "w", force_zip64=True) as member:
            block = bytes(1 << 20)
            for _ in range(600):
                member.write(block)
    assert target.stat().st_size < 5_000_000
    with pytest.raises(ConfigError, match="padding.bin"):
        Episode.load(target)


def test_save_refuses_what_it_cannot_write(tmp_path: Path) -> None:
    episode = Episode.load(DATA / "episode_v1.npz")
    with pytest.raises(ConfigError, match="cannot write"):
        episode.save(tmp_path / "no" / "such" / "folder.npz")
    bad = Episode(
        ticks=(), queries=(), dt=math.nan, path=np.zeros((0, 2)), goal=None, robot_radius=0.3
    )
    with pytest.raises(ConfigError, match="non-finite scalar"):
        bad.save(tmp_path / "nan.npz")


def test_the_file_is_an_npz_numpy_opens_without_pickle(tmp_path: Path) -> None:
    with np.load(DATA / "episode_v1.npz", allow_pickle=False) as data:
        header = json.loads(bytes(data["header.json"]))
        assert header["format"] == "heyrobot.episode" and header["version"] == 1
        assert data["time"].shape == (30,) and data["state"].shape == (30, 5)
