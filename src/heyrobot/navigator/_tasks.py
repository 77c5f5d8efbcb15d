"""The task in effect, and a new one handed in from another thread (``Navigator.set_task``)."""

from __future__ import annotations

import logging
import threading

from heyrobot.costs import CostLimits
from heyrobot.errors import ConfigError
from heyrobot.robots import RobotMetadata
from heyrobot.task import Task

__all__ = ["TaskSlot"]

logger = logging.getLogger("heyrobot.navigator")

_HOLD = Task()
"""The task planned for while held: nothing to do, so the tick brakes to a stop and holds."""


class TaskSlot:
    """The task in effect (read by the control thread) and the next one (written by any).

    Args:
        task: The task given to the navigator, or ``None`` for the world's own
            (``metadata.task``), else an empty task.
        metadata: The robot's declarations.

    Raises:
        ConfigError: If ``task`` is not a :class:`~heyrobot.task.Task`.
    """

    def __init__(self, task: Task | None, metadata: RobotMetadata) -> None:
        if task is not None and not isinstance(task, Task):
            raise ConfigError(f"task must be a heyrobot.task.Task, got {task!r}")
        declared = metadata.task
        self.task: Task = task if task is not None else declared if declared is not None else Task()
        """The task in effect."""
        self._next: Task | None = None
        self._lock = threading.Lock()
        self.held = False
        """Whether the robot is held (``Navigator.hold``): it plans as with no task."""

    @property
    def active(self) -> Task:
        """The task a tick plans for: the one in effect, or none while held."""
        return _HOLD if self.held else self.task

    def offer(self, task: Task) -> Task:
        """Hand in the next task (any thread); returns the task it replaces (the one in
        effect, or one offered before and not yet taken).

        Raises:
            ConfigError: If ``task`` is not a :class:`~heyrobot.task.Task`.
        """
        if not isinstance(task, Task):
            raise ConfigError(f"set_task takes a heyrobot.task.Task, got {type(task).__name__}")
        with self._lock:
            previous = self._next if self._next is not None else self.task
            self._next = task
        return previous

    def take(self, now: float, limits: CostLimits) -> None:
        """Control thread: put a task handed in with :meth:`offer` in effect."""
        if self._next is None:
            return
        with self._lock:
            task, self._next = self._next, None
        if task is None or task == self.task:
            return
        self.task = task
        logger.info("t=%.2f s: new task (%s)", now, task.kind)
        target = task.target
        x_min, x_max, y_min, y_max = limits.workspace
        if target is not None and not (x_min <= target[0] <= x_max and y_min <= target[1] <= y_max):
            logger.warning(
                "the task's target %s lies outside the workspace costs were checked over "
                "(x %.1f..%.1f, y %.1f..%.1f m)",
                target,
                x_min,
                x_max,
                y_min,
                y_max,
            )
