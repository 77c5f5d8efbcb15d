"""The pure-numpy camera, the PNG encoder, the top-view plot and the simulator benchmark."""

from __future__ import annotations

import argparse
import json
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from heyrobot.cli._bench import sim as bench_sim
from heyrobot.errors import ConfigError
from heyrobot.robots import Command
from heyrobot.robots.sim import CameraConfig, encode_png, plot_top_view
from heyrobot.scenarios import make, names


def _decode_png(data: bytes) -> np.ndarray:
    """A minimal decoder for what encode_png writes (8-bit, filter 0, one IDAT)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF
        chunks[kind] = body
        pos += 12 + length
    width, height, depth, color, *_ = struct.unpack(">IIBBBBB", chunks[b"IHDR"])
    channels = {0: 1, 2: 3, 6: 4}[color]
    assert depth == 8 and b"IEND" in chunks
    raw = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), dtype=np.uint8)
    rows = raw.reshape(height, 1 + width * channels)
    assert np.all(rows[:, 0] == 0)
    return rows[:, 1:].reshape(height, width, channels)


@pytest.mark.parametrize("shape", [(5, 7, 3), (4, 3), (2, 9, 4)])
def test_png_round_trip(shape: tuple[int, ...]) -> None:
    image = np.random.default_rng(0).integers(0, 256, size=shape, dtype=np.uint8)
    decoded = _decode_png(encode_png(image))
    np.testing.assert_array_equal(decoded.reshape(image.shape), image)


def test_png_rejects_bad_images() -> None:
    with pytest.raises(ConfigError, match="uint8"):
        encode_png(np.zeros((4, 4, 3), dtype=float))
    with pytest.raises(ConfigError, match="shape"):
        encode_png(np.zeros((4, 4, 2), dtype=np.uint8))


def _wall_fraction(image: np.ndarray) -> float:
    """Pixels of the beige wall colour (any shading): red > green > blue, warm and bright."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return float(np.mean((r > g) & (g > b) & (r - b > 12) & (r - b < 60) & (r > 90)))


def _saturated_fraction(image: np.ndarray) -> float:
    """Strongly coloured pixels (shirts): a large channel spread, not the pale sky."""
    spread = image.max(axis=2).astype(int) - image.min(axis=2).astype(int)
    return float(np.mean((spread > 60) & (image[..., 2] < 200)))


def test_camera_tells_an_empty_corridor_from_a_crowded_open_space() -> None:
    corridor = make("corridor", seed=0, humans=0)
    corridor.reset()
    empty = corridor.capture_image()
    crowd = make("open_crowd", seed=0, humans=30)
    crowd.reset()
    for _ in range(25):
        crowd.step(Command(a=0.5, omega=0.0))
    crowded = crowd.capture_image()
    assert empty.shape == crowded.shape == (120, 160, 3) and empty.dtype == np.uint8
    assert np.mean(np.abs(empty.astype(int) - crowded.astype(int))) > 20
    assert _wall_fraction(empty) > 0.3 > 0.1 > _wall_fraction(crowded)
    assert _saturated_fraction(empty) < 0.001
    assert _saturated_fraction(crowded) > 0.02


def test_people_appear_in_the_image_and_nearer_ones_are_bigger() -> None:
    empty = make("corridor", seed=0, humans=0)
    empty.reset()
    busy = make("corridor", seed=0, humans=14)
    busy.reset()
    for _ in range(20):
        busy.step(Command(a=0.5, omega=0.0))
        empty.step(Command(a=0.5, omega=0.0))
    a, b = empty.capture_image(), busy.capture_image()
    assert np.mean(np.any(a != b, axis=2)) > 0.01


def test_camera_is_deterministic_and_configurable() -> None:
    robot = make("goal", seed=1, camera=CameraConfig(width=64, height=48, fov_deg=60.0))
    robot.reset()
    first = robot.capture_image()
    assert first.shape == (48, 64, 3)
    np.testing.assert_array_equal(first, robot.capture_image())
    with pytest.raises(ConfigError, match="fov_deg"):
        CameraConfig(fov_deg=180.0)


def test_the_camera_looks_where_the_robot_heads() -> None:
    robot = make("corridor", seed=0, humans=0)
    robot.reset()
    along = robot.capture_image()
    for _ in range(11):  # turn about 90 degrees to face the side wall 2.25 m away
        robot.step(Command(a=0.0, omega=1.5))
    facing_wall = robot.capture_image()
    assert _wall_fraction(facing_wall) > _wall_fraction(along) + 0.2


def test_top_view_plot(tmp_path: Path) -> None:
    robot = make("follow", seed=0)
    obs = robot.reset()
    trail = np.array([[obs.robot.x, obs.robot.y], [obs.robot.x + 1.0, obs.robot.y]])
    ax = plot_top_view(robot, robot_trail=trail, human_trails={0: trail + 1.0})
    out = tmp_path / "follow.png"
    from matplotlib.figure import Figure

    figure = ax.figure
    assert isinstance(figure, Figure)
    figure.savefig(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert ax.get_title(loc="left").startswith("follow")


def test_bench_sim_reports_the_step_time(tmp_path: Path) -> None:
    parser = argparse.ArgumentParser()
    bench_sim.add_arguments(parser)
    out = tmp_path / "sim.json"
    args = parser.parse_args(["--humans", "5", "--steps", "60", "--json", str(out)])
    lines: list[str] = []
    assert bench_sim.run(args, write=lines.append) == 0
    report = json.loads(out.read_text())
    assert report["humans"] == 5 and report["steps"] == 60
    assert 0.0 < report["step_ms_min"] <= report["step_ms_median"] <= report["step_ms_p95"]
    assert "step" in lines[0] and "median" in lines[0]


def test_pursuit_command_drives_along_the_path() -> None:
    robot = make("corridor", seed=0, humans=0)
    obs = robot.reset()
    while not robot.done:
        obs = robot.step(bench_sim.pursuit_command(obs, robot.scene.task))
        assert abs(obs.robot.y) < 0.1
    # About 34 m at 1.5 m/s plus the start-up: 23 s.
    assert robot.success and 22.5 < robot.time < 24.5


def test_the_docs_picture_script_runs(tmp_path: Path) -> None:
    script = Path(__file__).resolve().parents[2] / "docs" / "make_simulator_images.py"
    subprocess.run([sys.executable, str(script), str(tmp_path)], check=True, capture_output=True)
    written = sorted(p.name for p in tmp_path.glob("*.png"))
    assert "scenario_corridor.png" in written and "camera_corridor_empty.png" in written
    assert len(written) == 2 * len(names()) + 3
