"""Plots: a colour and legend entry per episode, walls by default, tracks broken at re-entry,
query markers; the sim top view breaks trails; navigation figures per instruction."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="plots need matplotlib (extra plot)")
import matplotlib

matplotlib.use("Agg")
from matplotlib.figure import Figure

from heyrobot import plotting
from heyrobot.navigator import Episode, QueryRecord, TickRecord
from heyrobot.plotting import (
    draw_traces,
    person_tracks,
    plot_episodes,
    trace_of_episode,
    tracks_from_padded,
)
from heyrobot.robots import Command, RobotState

DATA = Path(__file__).parent / "data"


def _tick(k: int, people: list[tuple[int, float, float]]) -> TickRecord:
    return TickRecord(
        index=k,
        time=0.1 * k,
        state=RobotState(x=0.1 * k, y=0.0, theta=0.0, v=1.0),
        command=Command(a=0.0, omega=0.0),
        status="optimal",
        solve_time_s=0.001,
        tick_time_s=0.002,
        cost=1.0,
        behavior_version=0,
        blending=False,
        humans=np.array([(x, y) for _, x, y in people], dtype=float).reshape(-1, 2),
        human_radii=np.full(len(people), 0.3),
        collision=False,
        plan_states=np.zeros((3, 4)),
        human_ids=tuple(i for i, _, _ in people),
    )


def reentry_episode() -> Episode:
    """Person 5 walks at x = 0..0.4, leaves for two ticks, comes back at x = 30 (same id);
    person 7 teleports 10 m between two ticks (a tracker swap)."""
    ticks = []
    for k in range(10):
        people = []
        if k < 5:
            people.append((5, 0.1 * k, 1.0))
        elif k >= 7:
            people.append((5, 30.0 + 0.1 * k, 1.0))
        people.append((7, 2.0 + (10.0 if k >= 4 else 0.0) + 0.05 * k, -1.0))
        ticks.append(_tick(k, people))
    return Episode(
        ticks=tuple(ticks),
        queries=(
            QueryRecord(
                text="Drive carefully.", issued_at=0.2, status="applied", applied_at=0.5, version=1
            ),
        ),
        dt=0.1,
        path=np.array([[0.0, 0.0], [40.0, 0.0]]),
        goal=(40.0, 0.0),
        robot_radius=0.3,
        walls=np.array([[[0.0, -2.0], [40.0, -2.0]], [[0.0, 2.0], [40.0, 2.0]]]),
    )


def test_tracks_are_broken_where_a_person_leaves_or_jumps() -> None:
    tracks = person_tracks(reentry_episode())
    by_id: dict[int, list[np.ndarray]] = {}
    for pid, segment in tracks:
        by_id.setdefault(pid, []).append(segment)
    assert len(by_id[5]) == 2 and len(by_id[7]) == 2
    for segments in by_id.values():
        for segment in segments:
            steps = np.hypot(*np.diff(segment, axis=0).T)
            assert steps.max() <= plotting.BREAK_DISTANCE  # never a line across the room
    padded = np.full((4, 1, 2), np.nan)
    padded[:, 0] = [[0, 0], [0.1, 0], [20, 0], [20.1, 0]]
    assert [len(s) for s in tracks_from_padded(padded)] == [2, 2]


def test_each_episode_has_its_colour_legend_entry_and_query_markers() -> None:
    episode = reentry_episode()
    traces = [trace_of_episode(episode, "calm"), trace_of_episode(episode, "quick")]
    ((asked_at, *asked_rest),) = traces[0].asked
    assert asked_at == pytest.approx(0.2) and asked_rest == [0.0, "1"]
    ((applied_at, *applied_rest),) = traces[0].applied
    assert applied_at == pytest.approx(0.5) and applied_rest == [0.0, "1"]
    ax = Figure().add_subplot()
    draw_traces(ax, traces, walls=episode.walls, path=episode.path)
    handles, labels = ax.get_legend_handles_labels()
    assert {"calm", "quick", "query asked", "query applied", "reference path"} <= set(labels)
    robots = {
        line.get_label(): line.get_color()
        for line in ax.lines
        if line.get_label() in ("calm", "quick")
    }
    assert robots["calm"] != robots["quick"]
    walls = [
        line
        for line in ax.lines
        if len(np.asarray(line.get_xdata())) == 2
        and np.asarray(line.get_ydata()).tolist() in ([-2.0, -2.0], [2.0, 2.0])
    ]
    assert len(walls) == 2


def test_plot_episodes_draws_the_episode_walls_by_default(tmp_path: Path, monkeypatch) -> None:
    seen: dict = {}
    real = plotting.plot_traces

    def spy(traces, out, **kwargs):
        seen.update(kwargs, labels=[t.label for t in traces])
        real(traces, out, **kwargs)

    monkeypatch.setattr(plotting, "plot_traces", spy)
    episode = reentry_episode()
    plot_episodes([episode, episode], tmp_path / "two.png")
    assert seen["walls"] is not None and np.array_equal(seen["walls"], episode.walls)
    assert seen["labels"] == ["episode 1", "episode 2"]
    assert (tmp_path / "two.png").stat().st_size > 5000
    plot_episodes([episode], tmp_path / "none.png", draw_walls=False)
    assert seen["walls"] is None
    with pytest.raises(ValueError, match="labels"):
        plot_episodes([episode], tmp_path / "x.png", labels=["a", "b"])


def test_a_saved_episode_plots(tmp_path: Path) -> None:
    episode = Episode.load(DATA / "episode_v1.npz")
    plot_episodes([episode], tmp_path / "saved.png", title="saved")
    from PIL import Image

    with Image.open(tmp_path / "saved.png") as picture:
        assert picture.size[0] > 600


def test_sim_top_view_breaks_a_trail_at_a_jump() -> None:
    from heyrobot import scenarios
    from heyrobot.robots.sim import plot_top_view

    robot = scenarios.make("corridor", seed=0)
    robot.reset(seed=0)
    trail = np.array([[1.0, 0.0], [1.1, 0.0], [1.2, 0.0], [25.0, 0.5], [25.1, 0.5]])
    ax = plot_top_view(robot, human_trails={3: trail})
    drawn = [
        line
        for line in ax.lines
        if len(np.asarray(line.get_xdata())) in (2, 3)
        and np.asarray(line.get_xdata())[0] in (1.0, 25.0)
    ]
    assert sorted(len(np.asarray(line.get_xdata())) for line in drawn) == [2, 3]


def test_navigation_writes_a_trajectory_figure_per_instruction(tmp_path: Path) -> None:
    from heyrobot.experiments import NavigationSetup, navigation_jobs, run_navigation

    setup = NavigationSetup(
        runs=2,
        labels=("a", "c"),
        max_time=2.0,
        scenario="corridor",
        options=(("length", 14.0), ("path_length", 10.0), ("humans", 3)),
    )
    assert all(job.trajectory for job in navigation_jobs(setup))
    result = run_navigation(setup)
    before = result.to_json()
    written = result.write_figures(tmp_path)
    assert sorted(p.name for p in written) == [
        "navigation_a.png",
        "navigation_c.png",
        "navigation_trajectories.png",
    ]
    traces = result.figure_traces("c")
    assert [t.label for t in traces] == ["seed 0", "seed 1"] and traces[0].people
    assert traces[0].applied and traces[0].asked
    from PIL import Image

    for path in written:
        with Image.open(path) as picture:
            assert picture.size[0] > 600
    assert result.to_json() == before  # navigation.json keeps its shape
