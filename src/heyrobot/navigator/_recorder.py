"""What the navigator hands a recorder: the scene once, a frame per tick, query events.

A recorder (a live view, a file writer, a test probe) implements :class:`Recorder` and is
passed as ``Navigator(..., recorder=...)``. The navigator calls it from the control thread
(:meth:`Recorder.start`, :meth:`Recorder.tick`) and from the reconfiguration worker
(:meth:`Recorder.query` for ``"ready"``/``"failed"``, :meth:`Recorder.image`), so an
implementation must be thread-safe and cheap: the control loop's period includes
:meth:`Recorder.tick`. The recommended shape is to enqueue the frame and do the work on a
thread of the recorder's own. A recorder that raises is disabled with one warning; it never
stops the robot.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol, runtime_checkable

import numpy as np

from heyrobot._typing import FloatArray

if TYPE_CHECKING:
    from heyrobot.costs import WeightedCost
    from heyrobot.episodes import QueryRecord, TickRecord
    from heyrobot.mpc import MPCContext, Plan, Planner, TopologyChoice
    from heyrobot.robots import Observation

__all__ = ["QueryEvent", "Recorder", "RecorderLink", "SceneInfo", "TickFrame"]


QueryEvent = Literal["asked", "ready", "applied", "failed", "cancelled"]
"""What happened to a query: asked, processed (ready), in effect, failed, cancelled."""


@dataclass(frozen=True, kw_only=True)
class SceneInfo:
    """The static part of the world, sent once per episode (at start and after a reset)."""

    walls: FloatArray
    """Wall segments ``(M, 2, 2)`` (start, end) [m]."""
    path: FloatArray
    """The reference path ``(P, 2)`` [m] (may be empty)."""
    goal: tuple[float, float] | None
    """The goal [m], if any."""
    robot_radius: float
    """Radius of the robot's disc [m]."""
    dt: float
    """Control period [s]."""
    planner: str
    """``"single"`` or ``"tmpc"``."""
    cost_source: str
    """The source text of the cost in effect (:meth:`~heyrobot.costs.Behavior.to_source`)."""


@dataclass(frozen=True, kw_only=True)
class TickFrame:
    """Everything about one tick that a view may want to draw."""

    record: TickRecord
    """The tick's record (time, state, command, status, faults, ...)."""
    observation: Observation
    """The observation the tick planned from (people with their track ids)."""
    plan: Plan
    """The plan the tick chose (its states are the drawn MPC plan)."""
    behavior: WeightedCost
    """The behaviour the solver used (blended weights while blending)."""
    weights: dict[str, float]
    """Weight per cost term in effect this tick."""
    predictions: FloatArray = field(default_factory=lambda: np.zeros((0, 0, 2)))
    """Predicted positions of each person over the horizon ``(K, N + 1, 2)`` [m]."""
    topology: TopologyChoice | None = None
    """T-MPC: every candidate of this tick (guidance and plan) and which one was executed;
    ``None`` for the single MPC or when the tick did not plan."""
    context: MPCContext | None = None
    """The solver's context (predictions, corridor half-spaces, path), when planned."""


@runtime_checkable
class Recorder(Protocol):
    """Receives what the navigator does; see the module docs for the threading rules."""

    def start(self, scene: SceneInfo) -> None:
        """A new episode begins (the navigator was built or reset)."""
        ...

    def tick(self, frame: TickFrame) -> None:
        """One control tick happened (control thread; keep it cheap)."""
        ...

    def query(self, time: float, record: QueryRecord, event: QueryEvent) -> None:
        """A query changed state at robot time ``time`` [s] (any thread)."""
        ...

    def image(self, time: float, png: bytes) -> None:
        """The camera assistant captured this image at robot time ``time`` (worker thread)."""
        ...

    def close(self) -> None:
        """The navigator is closing: flush and release resources."""
        ...


_log = logging.getLogger("heyrobot.navigator")


class RecorderLink:
    """The navigator's side of a :class:`Recorder`: builds what it is sent and turns it off,
    with one warning, the first time it raises (a recorder never stops the robot)."""

    def __init__(self, recorder: Recorder | None) -> None:
        self._recorder = recorder

    @property
    def active(self) -> bool:
        """Whether there is a recorder to send to."""
        return self._recorder is not None

    def call(self, method: str, *args: Any) -> None:
        """Send ``method(*args)`` to the recorder; a failure turns recording off."""
        recorder = self._recorder
        if recorder is None:
            return
        try:
            getattr(recorder, method)(*args)
        except Exception:
            self._recorder = None
            _log.warning(
                "the recorder %r failed in %s(); recording is off for the rest of the run",
                recorder,
                method,
                exc_info=True,
            )

    def tick(
        self,
        record: TickRecord,
        obs: Observation,
        plan: Plan,
        behavior: WeightedCost,
        context: MPCContext | None,
        planner: Planner,
    ) -> None:
        """Send one tick: its record, observation, plan, predictions and the T-MPC's choice."""
        if self._recorder is None:
            return
        from heyrobot.mpc import TopologyChoice

        predictions = np.zeros((0, 0, 2)) if context is None else np.swapaxes(context.humans, 0, 1)
        diagnostics = planner.diagnostics if context is not None else None
        topology = diagnostics if isinstance(diagnostics, TopologyChoice) else None
        frame = TickFrame(
            record=record,
            observation=obs,
            plan=plan,
            behavior=behavior,
            weights=dict(behavior.weights),
            predictions=predictions,
            topology=topology,
            context=context,
        )
        self.call("tick", frame)
