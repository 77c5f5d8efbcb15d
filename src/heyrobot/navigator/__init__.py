"""The navigator: the facade that ties robot, MPC and assistants together."""

from heyrobot.episodes import Episode, QueryRecord, QueryStatus, TickRecord
from heyrobot.navigator._config import (
    Clock,
    FixedLatency,
    LatencyModel,
    MeasuredLatency,
    NavigatorConfig,
    RoundTripLatency,
)
from heyrobot.navigator._navigator import Navigator
from heyrobot.navigator._recorder import QueryEvent, Recorder, SceneInfo, TickFrame

__all__ = [
    "Clock",
    "Episode",
    "FixedLatency",
    "LatencyModel",
    "MeasuredLatency",
    "Navigator",
    "NavigatorConfig",
    "QueryEvent",
    "QueryRecord",
    "QueryStatus",
    "Recorder",
    "RoundTripLatency",
    "SceneInfo",
    "TickFrame",
    "TickRecord",
]
