"""What users of Gymnasium expect of the environments: copies, a normalised action space,
plain zeros in the reward terms, video-friendly frames."""

from __future__ import annotations

import copy
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym tests need heyrobot[gym]")

from gymnasium.spaces import Box  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from heyrobot.errors import ConfigError  # noqa: E402
from heyrobot.gym import HeyRobotEnv, env_ids  # noqa: E402

FORWARD = np.array([1.0, 0.2], dtype=np.float32)


def test_deepcopy_continues_independently() -> None:
    env = gymnasium.make("heyrobot/Corridor-v0")
    env.reset(seed=0)
    for _ in range(5):
        env.step(FORWARD)
    twin = copy.deepcopy(env)
    assert twin.unwrapped.robot is not env.unwrapped.robot
    ours = [env.step(FORWARD) for _ in range(20)]
    theirs = [twin.step(FORWARD) for _ in range(20)]
    for (obs, reward, *_), (obs2, reward2, *_) in zip(ours, theirs, strict=True):
        np.testing.assert_array_equal(obs, obs2)
        assert reward == reward2
    twin.step(FORWARD)  # the copy moves on alone
    assert twin.unwrapped.robot.time > env.unwrapped.robot.time
    assert copy.deepcopy(env.unwrapped.layout) == env.unwrapped.layout
    env.close()
    twin.close()


def test_normalize_actions_gives_a_unit_box_check_env_accepts() -> None:
    made = gymnasium.make("heyrobot/Corridor-v0", normalize_actions=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(made)
    said = [str(w.message) for w in caught]
    # Only the note that it was handed gymnasium.make's wrapped env: nothing on the actions.
    assert all("different from the unwrapped version" in message for message in said), said
    made.close()
    env = HeyRobotEnv("corridor", normalize_actions=True)
    assert env.normalized_actions
    box = env.action_space
    assert isinstance(box, Box)
    assert box.low.tolist() == [-1.0, -1.0] and box.high.tolist() == [1.0, 1.0]
    limits = env.robot.config.limits
    env.reset(seed=0)
    env.step(np.array([1.0, -1.0], dtype=np.float32))
    assert env.robot.state.v == pytest.approx(limits.a_max * env.robot.dt)
    assert env.robot.state.omega == pytest.approx(-limits.omega_max)
    env.step(np.array([-1.0, 0.0], dtype=np.float32))  # a_min: brakes, then reverses
    assert env.robot.state.v == pytest.approx((limits.a_max + limits.a_min) * env.robot.dt)
    assert env.robot.state.v < 0.0 and limits.v_min < 0.0
    env.close()
    with pytest.raises(ConfigError, match="normalize_actions"):
        HeyRobotEnv("corridor", normalize_actions=1)  # type: ignore[arg-type]


def test_reward_terms_are_never_negative_zero() -> None:
    env = gymnasium.make("heyrobot/Corridor-v0")
    _, info = env.reset(seed=0)
    infos = [info]
    for _ in range(5):
        *_, info = env.step(FORWARD)
        infos.append(info)
    for info in infos:
        for name, value in info["reward_terms"].items():
            assert math.copysign(1.0, value) > 0.0 or value < 0.0, (name, value)
    assert infos[-1]["reward_terms"]["contact_at_fault"] == 0.0
    env.close()


def test_reset_takes_no_options() -> None:
    env = HeyRobotEnv("corridor")
    env.reset(seed=0, options=None)
    env.reset(seed=0, options={})
    with pytest.raises(ConfigError, match="unknown reset option"):
        env.reset(options={"seed": 3})
    env.close()


# --- frames a video player shows well ---------------------------------------------------------


@pytest.mark.parametrize("gym_id", sorted(env_ids()))
def test_frames_are_16_pixel_blocks_at_a_video_aspect(gym_id: str) -> None:
    env = gymnasium.make(gym_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    height, width = frame.shape[:2]
    assert height % 16 == 0 and width % 16 == 0
    assert max(height, width) == 480
    assert max(height, width) / min(height, width) <= 16.0 / 9.0 + 1e-9
    env.close()


def test_render_size_as_width_and_height() -> None:
    env = gymnasium.make("heyrobot/Corridor-v0", render_mode="rgb_array", render_size=(640, 480))
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 640, 3)
    # The scene is centred: the robot (black) is drawn on the middle rows.
    state = env.unwrapped.robot.state
    col, row = env.unwrapped._view._pixel(state.x - 0.15, state.y)
    assert frame[int(row), int(col)].tolist() == [20, 20, 20]
    assert abs(row - 240) < 40
    env.close()
    for bad in ((500, 300), (640,), (32, 32), "640x480", (640.0, 480.0), 30):
        with pytest.raises(ConfigError, match="render size"):
            HeyRobotEnv("corridor", render_mode="rgb_array", render_size=bad)  # type: ignore[arg-type]


def test_record_video_writes_frames_as_rendered(tmp_path: Path) -> None:
    moviepy = pytest.importorskip("moviepy", reason="RecordVideo needs moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gymnasium.make(
            "heyrobot/Corridor-v0", render_mode="rgb_array", scenario_options={"max_time": 1.0}
        ),
        str(tmp_path / "videos"),  # a folder that does not exist yet, as RecordVideo wants
        episode_trigger=lambda episode: episode == 0,
        disable_logger=True,
    )
    env.reset(seed=0)
    while True:
        *_, terminated, truncated, _ = env.step(FORWARD)
        if terminated or truncated:
            break
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    with moviepy.VideoFileClip(str(video)) as clip:
        assert tuple(clip.size) == (480, 272)  # as rendered: no resize by the encoder
        assert clip.duration == pytest.approx(1.0, abs=0.25)
