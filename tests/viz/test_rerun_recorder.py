"""RerunRecorder with real parts: a navigator run written to .rrd and read back with Rerun."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from heyrobot.errors import ConfigError, MissingExtraError

rerun = pytest.importorskip("rerun", reason="the viz tests need rerun-sdk (extra viz)")
from rerun.chunk import RrdReader  # noqa: E402

from heyrobot.viz import RerunRecorder, bench_recorder, replay  # noqa: E402


def read_rrd(path: Path) -> dict[str, list]:
    """Every chunk of the recording, by entity path (Rerun's own reader)."""
    chunks: dict[str, list] = {}
    for chunk in RrdReader(path).stream().collect().stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk)
    return chunks


def column(chunks: list, name: str) -> list:
    values: list = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if name in batch.schema.names:
            values.extend(batch.column(name).to_pylist())
    return values


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory):
    from heyrobot import Navigator, scenarios
    from heyrobot.mpc import MPCConfig, TopologyPlanner

    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    recorder = RerunRecorder(save=path)
    robot = scenarios.make("corridor", seed=1, length=14.0, path_length=10.0, humans=3)
    mpc = MPCConfig(limits=robot.model.limits)
    with Navigator(robot, seed=1, recorder=recorder, mpc=mpc, planner=TopologyPlanner) as nav:
        nav.schedule("Drive carefully.", at=0.3)
        nav.schedule("What do you see in front of you?", at=0.6)
        episode = nav.run(max_time=4.0)
    return episode, path, recorder


def test_the_recording_has_the_scene_people_plan_tmpc_scalars_and_events(recorded) -> None:
    episode, path, recorder = recorded
    chunks = read_rrd(path)
    ids = {i for t in episode.ticks for i in t.human_ids}
    weights = set(episode.queries[0].reconfiguration.behavior.weights)
    expected = {
        "/world",
        "/world/grid",
        "/world/grid/scale",
        "/world/walls",
        "/world/path",
        "/world/goal",
        "/world/robot",
        "/world/people",
        "/world/plan",
        "/world/tmpc/candidates",
        "/world/corridor",
        "/timeseries/robot",
        "/timeseries/cost",
        "/events/queries",
        "/behavior/cost",
        "/camera/image",
    }
    assert expected <= set(chunks), expected - set(chunks)
    assert all(c.is_static for c in chunks["/world/walls"])
    walls = column(chunks["/world/walls"], "LineStrips2D:strips")[0]  # one row: every wall
    assert len(walls) == len(episode.walls)
    # One robot row per tick, on both timelines, at the ticks' robot times.
    ticks = [t for t in column(chunks["/world/robot"], "tick") if t is not None]
    times = [t.total_seconds() for t in column(chunks["/world/robot"], "sim_time") if t is not None]
    assert sorted(ticks) == list(range(len(episode.ticks)))
    assert times == pytest.approx([t.time for t in episode.ticks])
    series = column(chunks["/timeseries/robot"], "Scalars:scalars")
    assert len(series) == len(episode.ticks)
    assert [row[0] for row in series] == pytest.approx([t.state.v for t in episode.ticks])
    # The people: one batch per tick, a disc of each person's radius, the track id as the
    # class id; the heading is an arrow of the robot's own entity (one chunk per send).
    people = column(chunks["/world/people"], "Points2D:class_ids")
    assert {i for row in people if row for i in row} == ids
    assert len(column(chunks["/world/people"], "LineStrips2D:strips")) == len(episode.ticks)
    assert len(column(chunks["/world/robot"], "Arrows2D:vectors")) == len(episode.ticks)
    names = [n for n in column(chunks["/timeseries/cost"], "SeriesLines:names") if n][0]
    assert {f"{w} weight" for w in weights} <= set(names)
    # Few chunks: one per entity and send, not one per entity and tick.
    assert len(chunks["/world/people"]) < len(episode.ticks) / 4
    assert recorder.dropped == 0 and recorder.errors == 0
    assert recorder.logged_ticks == len(episode.ticks)


def test_every_query_event_is_a_text_log_with_route_and_cost_source(recorded) -> None:
    episode, path, _ = recorded
    chunks = read_rrd(path)
    texts = [t[0] for t in column(chunks["/events/queries"], "TextLog:text")]
    first = episode.queries[0]
    assert first.status == "applied"
    asked = [t for t in texts if t.startswith("asked:")]
    assert asked == ["asked: 'Drive carefully.'", "asked: 'What do you see in front of you?'"]
    assert any(t.startswith("ready: 'Drive carefully.' -> route update") for t in texts)
    applied = [t for t in texts if t.startswith("applied")]
    assert applied and "route update" in applied[0]
    assert first.reconfiguration.behavior.to_source().strip() in applied[0]
    times = [t.total_seconds() for t in column(chunks["/events/queries"], "sim_time")]
    assert min(abs(t - first.issued_at) for t in times) < 1e-6
    assert min(abs(t - first.applied_at) for t in times) < 1e-6
    images = column(chunks["/camera/image"], "EncodedImage:blob")
    blob = images[0][0] if images and isinstance(images[0][0], list) else images[0]
    assert bytes(blob[:8]) == b"\x89PNG\r\n\x1a\n"


def test_tick_never_blocks_and_drops_the_oldest_when_full(tmp_path: Path) -> None:
    recorder = RerunRecorder(save=tmp_path / "x.rrd", queue_size=4)
    release = threading.Event()
    handled: list[int] = []

    def slow(kind: str, payload: object) -> None:
        release.wait(10)
        handled.append(payload)  # type: ignore[arg-type]

    recorder._handle = slow  # type: ignore[method-assign]  # the logging thread stalls (a viewer that does not keep up)
    started = time.perf_counter()
    for k in range(50):
        recorder._put("data", k)
    elapsed = time.perf_counter() - started
    assert elapsed < 1.0  # 50 calls; each only appends to the bounded queue
    assert recorder.dropped >= 45
    release.set()
    recorder.close()
    assert handled[-4:] == [46, 47, 48, 49]  # the newest survived


def test_a_frame_that_cannot_be_logged_is_counted_not_raised(tmp_path: Path) -> None:
    recorder = RerunRecorder(save=tmp_path / "x.rrd")
    recorder.tick(object())  # type: ignore[arg-type]  # not a TickFrame: the thread fails on it
    recorder.close()
    assert recorder.errors == 1


def test_make_recorder_follows_the_command_line_options(tmp_path: Path) -> None:
    from heyrobot.viz import make_recorder

    assert make_recorder() is None
    recorder = make_recorder(save=tmp_path / "cli.rrd")
    assert isinstance(recorder, RerunRecorder)
    recorder.close()
    assert (tmp_path / "cli.rrd").stat().st_size > 0
    with pytest.raises(ConfigError, match="does not exist"):
        make_recorder(save=tmp_path / "missing" / "x.rrd")


def test_spawn_without_a_display_is_a_clear_error(monkeypatch) -> None:
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(ConfigError, match="needs a display.*--rerun-serve"):
        RerunRecorder(spawn=True)


def test_options_are_checked(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="needs an output"):
        RerunRecorder()
    with pytest.raises(ConfigError, match="does not exist"):
        RerunRecorder(save=tmp_path / "nope" / "x.rrd")
    with pytest.raises(ConfigError, match="queue_size"):
        RerunRecorder(save=tmp_path / "x.rrd", queue_size=0)
    with pytest.raises(ConfigError, match="web_port"):
        RerunRecorder(serve=True, web_port=70000)


def test_replay_of_a_saved_episode_to_an_rrd(recorded, tmp_path: Path) -> None:
    episode, _, _ = recorded
    saved = tmp_path / "run.episode.npz"
    episode.save(saved)
    target = tmp_path / "replay.rrd"
    replay(saved, rerun=RerunRecorder(save=target))
    chunks = read_rrd(target)
    assert sorted(column(chunks["/world/robot"], "tick")) == list(range(len(episode.ticks)))
    texts = [t[0] for t in column(chunks["/events/queries"], "TextLog:text")]
    assert "asked: 'Drive carefully.'" in texts
    assert any(t.startswith("applied (behaviour v1): 'Drive carefully.'") for t in texts)
    with pytest.raises(ConfigError, match="needs an output"):
        replay(saved)


def test_importing_heyrobot_does_not_import_rerun() -> None:
    code = (
        "import sys, heyrobot, heyrobot.viz, heyrobot.plotting, heyrobot.navigator\n"
        "from heyrobot.viz import RerunRecorder\n"
        "assert 'rerun' not in sys.modules, 'rerun was imported'\n"
        "print('ok')\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr


def test_a_missing_extra_names_the_install_command(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun -> ImportError
    with pytest.raises(MissingExtraError, match=r'pip install "heyrobot\[viz\]"'):
        RerunRecorder(save="x.rrd")


def test_the_benchmark_prints_the_control_thread_cost() -> None:
    bench = bench_recorder(max_time=1.5)
    assert bench.ticks == 15 and bench.dropped == 0
    # Generous bound (a loaded 2-core machine): the call only enqueues.
    assert 0 < bench.tick_call_median_ms < 5.0
    assert "median" in bench.format() and np.isfinite(bench.step_median_recorded_ms)


def test_open_browser_opens_the_address_with_heyrobots_settings(monkeypatch) -> None:
    import webbrowser

    opened: list[str] = []
    monkeypatch.setattr(webbrowser, "open", opened.append)
    recorder = RerunRecorder(serve=True, open_browser=True)
    try:
        assert opened == [recorder.viewer_url]
        assert "analytics=off" in opened[0] and "manifest_url=data" in opened[0]
    finally:
        recorder.shutdown()
