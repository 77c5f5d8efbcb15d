"""MCAP recordings of ROS 2 messages, read back with mcap + mcap-ros2-support and rosbags."""

from __future__ import annotations

import collections
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from heyrobot import scenarios
from heyrobot.cli import main
from heyrobot.errors import ConfigError
from heyrobot.mpc import MPCConfig
from heyrobot.navigator import Episode, Navigator
from heyrobot.robots.ros2 import McapRecorder, episode_to_mcap

TICK_TOPICS = (
    "/odom",
    "/tf",
    "/cmd_vel",
    "/people",
    "/heyrobot/plan",
    "/heyrobot/markers",
    "/heyrobot/status",
)


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[Episode, Path]:
    """A 3 s corridor run with one request, recorded live; and its episode."""
    live = tmp_path_factory.mktemp("mcap") / "live.mcap"
    robot = scenarios.make("corridor", seed=0)
    recorder = McapRecorder(live)
    with Navigator(
        robot, mpc=MPCConfig(limits=robot.model.limits), recorder=recorder, seed=0
    ) as nav:
        nav.schedule("Drive slowly.", at=0.5)
        episode = nav.run(max_time=3.0)
    assert recorder.dropped == 0 and recorder.errors == 0
    return episode, live


class _Item:
    def __init__(self, channel, message, ros_msg) -> None:
        self.channel, self.log_time_ns, self.ros_msg = channel, message.log_time, ros_msg


def _read(path: Path) -> dict[str, list[_Item]]:
    """Every message, decoded by mcap-ros2-support from the file's own schemas."""
    by_topic: dict[str, list[_Item]] = collections.defaultdict(list)
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, ros_msg in reader.iter_decoded_messages():
            by_topic[channel.topic].append(_Item(channel, message, ros_msg))
    return by_topic


def test_an_episode_reads_back_with_mcap_ros2(run, tmp_path) -> None:
    episode, _ = run
    path = tmp_path / "episode.mcap"
    count = episode_to_mcap(episode, path)
    topics = _read(path)
    assert sum(len(v) for v in topics.values()) == count
    for topic in TICK_TOPICS:
        assert len(topics[topic]) == len(episode.ticks), topic
    first = episode.ticks[5]
    cmd = topics["/cmd_vel"][5].ros_msg
    assert cmd.linear.x == pytest.approx(first.state.v + first.command.a * episode.dt)
    assert cmd.angular.z == pytest.approx(first.command.omega)
    odom = topics["/odom"][5].ros_msg
    assert odom.header.frame_id == "odom" and odom.pose.pose.position.x == first.state.x
    assert topics["/tf"][5].ros_msg.transforms[0].child_frame_id == "base_link"
    assert topics["/heyrobot/query"][0].ros_msg.data == "Drive slowly."
    assert '"status": "applied"' in topics["/heyrobot/query_result"][0].ros_msg.data
    assert len(topics["/heyrobot/walls"]) == 1
    assert [p.name for p in topics["/people"][5].ros_msg.people] == [
        str(i) for i in episode.ticks[5].human_ids
    ]
    stamps = [item.log_time_ns for item in topics["/odom"]]
    assert stamps == sorted(stamps) and stamps[1] - stamps[0] == pytest.approx(1e8, abs=1e3)


def test_an_episode_reads_back_with_rosbags(run, tmp_path) -> None:
    episode, _ = run
    path = tmp_path / "episode.mcap"
    count = episode_to_mcap(episode, path)
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([path], default_typestore=store) as reader:
        kinds = {c.topic: c.msgtype for c in reader.connections}
        qos = {c.topic: getattr(c.ext, "offered_qos_profiles", []) for c in reader.connections}
        messages = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    assert len(messages) == count
    assert kinds["/cmd_vel"] == "geometry_msgs/msg/Twist"
    assert kinds["/people"] == "people_msgs/msg/People"
    assert kinds["/heyrobot/markers"] == "visualization_msgs/msg/MarkerArray"
    assert qos["/heyrobot/walls"][0].durability.name == "TRANSIENT_LOCAL"
    assert qos["/odom"][0].reliability.name == "RELIABLE" and qos["/odom"][0].depth == 10


def test_the_live_recording_has_the_same_topics(run) -> None:
    episode, live = run
    topics = _read(live)
    for topic in TICK_TOPICS:
        assert len(topics[topic]) == len(episode.ticks), topic
    markers = topics["/heyrobot/markers"][10].ros_msg.markers
    assert markers[0].action == 3  # DELETEALL, then this tick's markers
    assert any(mk.type == 4 and mk.ns == "heyrobot" for mk in markers[1:])  # line strips


def test_an_empty_episode_is_refused(run, tmp_path) -> None:
    import dataclasses

    episode, _ = run
    with pytest.raises(ConfigError, match="no ticks"):
        episode_to_mcap(dataclasses.replace(episode, ticks=()), tmp_path / "x.mcap")


def test_demo_and_replay_write_mcap_without_cyclonedds(tmp_path) -> None:
    out, saved, replayed = tmp_path / "demo.mcap", tmp_path / "demo.npz", tmp_path / "replay.mcap"
    code = (
        "import sys; sys.modules['cyclonedds'] = None\n"  # as if the package were not installed
        "from heyrobot.cli import main\n"
        f"sys.exit(main(['demo', '--max-time', '3', '--mcap', {str(out)!r},"
        f" '--episode', {str(saved)!r}, '--query', 'Drive slowly.', '--at', '0.5']))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    assert "ROS 2 messages written to" in done.stdout
    assert main(["replay", str(saved), "--mcap", str(replayed)]) == 0
    assert {k: len(v) for k, v in _read(out).items()} == {
        k: len(v) for k, v in _read(replayed).items()
    }
