"""The map-to-walls conversion and the parameter file."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.robots.ros2 import _msgs as m
from heyrobot.robots.ros2 import load_params
from heyrobot.robots.ros2._convert import quaternion
from heyrobot.robots.ros2._map import SegmentIndex, grid_segments


def _grid(cells: np.ndarray, *, resolution=0.1, x=0.0, y=0.0, theta=0.0) -> m.OccupancyGrid:
    height, width = cells.shape
    info = m.MapMetaData(
        resolution=resolution,
        width=width,
        height=height,
        origin=m.Pose(position=m.Point(x=x, y=y), orientation=quaternion(theta)),
    )
    return m.OccupancyGrid(info=info, data=cells.astype(np.int8).reshape(-1))


def test_a_block_of_cells_is_its_outline_in_four_segments() -> None:
    cells = np.zeros((10, 20))
    cells[2:5, 3:9] = 100  # rows 2..4 (y 0.2..0.5), columns 3..8 (x 0.3..0.9)
    segments = grid_segments(_grid(cells))
    assert segments.shape == (4, 2, 2)
    xs, ys = segments[..., 0], segments[..., 1]
    assert xs.min() == pytest.approx(0.3) and xs.max() == pytest.approx(0.9)
    assert ys.min() == pytest.approx(0.2) and ys.max() == pytest.approx(0.5)


def test_origin_and_rotation_place_the_walls() -> None:
    cells = np.zeros((5, 5))
    cells[0, 0] = 100
    segments = grid_segments(_grid(cells, resolution=1.0, x=10.0, y=-2.0, theta=math.pi / 2))
    # The cell (0..1, 0..1) rotated by 90 degrees about the origin lies at x 9..10, y -2..-1.
    np.testing.assert_allclose(segments[..., 0].min(), 9.0, atol=1e-9)
    np.testing.assert_allclose(segments[..., 1].max(), -1.0, atol=1e-9)


def test_thresholds_and_unknown_cells() -> None:
    cells = np.array([[50, 65, -1, 0]])  # 0.1 m cells

    def span(segments: np.ndarray) -> tuple[float, float]:
        assert len(segments) == 4  # one block: its outline
        return round(segments[..., 0].min(), 6), round(segments[..., 0].max(), 6)

    assert span(grid_segments(_grid(cells))) == (0.1, 0.2)  # the 65 cell alone
    assert span(grid_segments(_grid(cells), occupied_threshold=50)) == (0.0, 0.2)
    assert span(grid_segments(_grid(cells), unknown_is_obstacle=True)) == (0.1, 0.3)


@pytest.mark.parametrize(
    ("grid", "match"),
    [
        (_grid(np.zeros((3, 3)), resolution=0.0), "resolution"),
        (_grid(np.zeros((3, 3)), x=math.inf), "origin"),
        (m.OccupancyGrid(info=m.MapMetaData(resolution=0.1, width=5, height=5)), "announced"),
    ],
)
def test_bad_maps_are_refused(grid: m.OccupancyGrid, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        grid_segments(grid)


def test_a_map_larger_than_allowed_is_refused() -> None:
    with pytest.raises(ConfigError, match="larger than"):
        grid_segments(_grid(np.zeros((100, 100))), max_cells=9999)


def test_the_index_returns_the_nearest_segments_within_the_radius() -> None:
    walls = np.array([[[x, 0.0], [x, 1.0]] for x in range(0, 100, 2)], dtype=float)
    index = SegmentIndex(walls, tile_m=2.0)
    near = index.near(10.2, 0.5, 3.0, 2)
    np.testing.assert_allclose(near[:, 0, 0], [10.0, 12.0])
    assert len(index.near(10.2, 0.5, 3.0, 100)) == 3
    assert len(index.near(500.0, 0.0, 3.0, 100)) == 0


PARAMS = """\
heyrobot:
  ros__parameters:
    fixed_frame: map
    controller_frequency: 20
    enable_stamped_cmd_vel: true
    people_type: geometry_msgs/msg/PoseArray
    topics:
      odom: /odometry/filtered
      people: /tracked_people
    limits:
      v_max: 1.2
      omega_max: 1.0
"""


def test_a_nav2_style_parameter_file(tmp_path) -> None:
    path = tmp_path / "params.yaml"
    path.write_text(PARAMS, encoding="utf-8")
    settings = load_params(path)
    assert settings.fixed_frame == "map" and settings.control_rate_hz == 20.0
    assert settings.cmd_vel_stamped and settings.people_type == "geometry_msgs/msg/PoseArray"
    assert settings.topics.odom == "/odometry/filtered" and settings.topics.goal == "/goal_pose"
    assert settings.limits.v_max == 1.2 and settings.limits.a_max == 0.5


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("heyrobot:\n  ros__parameters:\n    speed: 3\n", "unknown parameter 'speed'"),
        ("heyrobot:\n  ros__parameters:\n    topics: {odm: /odom}\n", "unknown topic"),
        ("heyrobot:\n  ros__parameters:\n    control_rate_hz: fast\n", "expected float"),
        ("heyrobot:\n  ros__parameters:\n    limits: {v_max: -1.0}\n", "limits"),
        ("a: &x [1]\nb: *x\n", "alias"),
        ("- 1\n- 2\n", "mapping"),
        ("heyrobot: [\n", "not a YAML"),
    ],
)
def test_bad_parameter_files_are_one_clear_error(tmp_path, text: str, match: str) -> None:
    path = tmp_path / "params.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=match):
        load_params(path)


def test_an_oversized_parameter_file_is_refused_unread(tmp_path) -> None:
    path = tmp_path / "params.yaml"
    path.write_text("# " + "x" * 70_000 + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="larger than"):
        load_params(path)


def test_heyrobot_ros2_refuses_a_bad_parameter_file_before_any_dds(tmp_path, capsys) -> None:
    from heyrobot.cli import main

    path = tmp_path / "params.yaml"
    path.write_text("heyrobot:\n  ros__parameters:\n    speed: 3\n", encoding="utf-8")
    assert main(["ros2", "--params", str(path)]) == 2
    assert "unknown parameter 'speed'" in capsys.readouterr().err
