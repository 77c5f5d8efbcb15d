"""What is in effect: the behaviour, the planner built for its cost, a blend in progress.

:class:`ActiveBehavior` is the one place a new behaviour is swapped in, for the Navigator
(between two ticks, from its reconfiguration worker) and the gym ``MPCPolicy`` (after
``ask``): a new cost structure switches planner at once, continuing from the old planner's
warm start; new weights or parameter values of the same structure are blended over
``blend_time_s``.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from heyrobot.control._blend import Blend
from heyrobot.costs import Behavior, WeightedCost

if TYPE_CHECKING:
    from heyrobot.mpc import Planner

__all__ = ["ActiveBehavior", "close_quietly"]

logger = logging.getLogger(__name__)


class ActiveBehavior:
    """The behaviour in effect and the planner that solves it.

    Args:
        behavior: The starting behaviour.
        planner: A planner built for ``behavior``'s cost structure (owned from here on:
            :meth:`swap` and :meth:`close` close the planners it replaces or holds).
        blend_time_s: How long a change of weights or parameters is blended [s] (0: at once).
    """

    def __init__(self, behavior: Behavior, planner: Planner, *, blend_time_s: float) -> None:
        self._behavior = behavior
        self._planner = planner
        self._blend_time = float(blend_time_s)
        self._blend: Blend | None = None
        self._version = 0

    @property
    def behavior(self) -> Behavior:
        """The behaviour in effect (the target, while a blend is in progress)."""
        return self._behavior

    @property
    def planner(self) -> Planner:
        """The planner built for the behaviour's cost structure."""
        return self._planner

    @property
    def version(self) -> int:
        """0 at start, +1 per behaviour swapped in that changed something."""
        return self._version

    @property
    def blending(self) -> bool:
        """Whether a blend towards :attr:`behavior` is in progress."""
        return self._blend is not None

    def effective(self, now: float) -> WeightedCost:
        """What the planner solves at ``now``: the behaviour, or the blend towards it."""
        blend = self._blend
        if blend is None:
            return self._behavior
        if blend.finished(now):
            self._blend = None
            return self._behavior
        return blend.at(now)

    def swap(self, target: Behavior, planner: Planner | None, now: float) -> None:
        """Put ``target`` in effect at ``now``.

        With ``planner`` (built for ``target``'s new cost structure) the planner switches at
        once: it continues from the current planner's warm start, which is then closed.
        Without, ``target`` has the current structure and its weights and parameter values
        are blended in from those in effect over ``blend_time_s``.
        """
        if planner is not None:
            planner.set_warm_start(self._planner.warm_start())
            old, self._planner = self._planner, planner
            if old is not planner:
                close_quietly(old)
            self._blend = None
        elif self._blend_time > 0.0:
            current = self.effective(now)
            self._blend = Blend(
                start=now,
                duration=self._blend_time,
                weights=dict(current.weights),
                params=dict(current.params),
                target=target,
            )
        else:
            self._blend = None
        self._behavior = target
        self._version += 1

    def close(self) -> None:
        """Close the planner in effect."""
        close_quietly(self._planner)


def close_quietly(planner: Planner) -> None:
    """Close ``planner``; a planner that fails to close is logged, never raised from (the
    control loop must not die of a planner's cleanup)."""
    try:
        planner.close()
    except Exception:
        logger.warning("closing the planner %r failed", planner, exc_info=True)
