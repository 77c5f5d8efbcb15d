"""Types every robot backend speaks: observations, states, commands and the interface.

:class:`RobotState` and :class:`Command` live in :mod:`heyrobot.state` (the planner uses them
too) and are re-exported here.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from types import TracebackType
from typing import TYPE_CHECKING, Literal, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot._validate import is_number
from heyrobot.errors import ConfigError
from heyrobot.state import Command, RobotState
from heyrobot.task import Task, TaskCheck

if TYPE_CHECKING:
    from heyrobot.dynamics import UnicycleLimits

__all__ = [
    "Command",
    "HumanState",
    "Observation",
    "Robot",
    "RobotInterface",
    "RobotMetadata",
    "RobotState",
    "robot_metadata",
]


def _frozen_array(values: object, shape_tail: tuple[int, ...], what: str) -> FloatArray:
    array = np.array(values, dtype=float, copy=True)
    if array.size == 0:
        array = array.reshape((0, *shape_tail))
    if array.ndim != 1 + len(shape_tail) or array.shape[1:] != shape_tail:
        tail = ", ".join(map(str, shape_tail))
        raise ConfigError(f"{what} must have shape (n, {tail}), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{what} must be finite")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, kw_only=True)
class HumanState:
    """A tracked person: position, velocity and radius."""

    id: int
    """Track identifier, stable while the person is tracked."""
    x: float
    """Position x [m]."""
    y: float
    """Position y [m]."""
    vx: float = 0.0
    """Velocity x [m/s]."""
    vy: float = 0.0
    """Velocity y [m/s]."""
    radius: float = 0.3
    """Radius of the disc the person occupies [m]."""


@dataclass(frozen=True, kw_only=True)
class Observation:
    """Everything a controller needs from one step of a robot backend."""

    time: float
    """Time [s] since reset (simulated time for the simulator, wall time for real robots)."""
    robot: RobotState
    """The robot's state estimate."""
    humans: tuple[HumanState, ...] = ()
    """Tracked people near the robot."""
    obstacles: FloatArray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    """Static obstacles near the robot as wall segments, shape ``(M, 2, 2)`` (start, end)."""
    collision: bool = False
    """Whether the robot touched a person or a wall during the last step (simulators)."""
    stopped: str | None = None
    """Why the base stopped itself (bumper, cliff, command timeout, ...), or ``None``."""
    faults: tuple[str, ...] = ()
    """Sensor faults the backend detected this step, one line each (e.g. stale people
    tracking). A controller must not trust a faulty observation: the Navigator brakes and
    reports while any fault is present."""

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "obstacles", _frozen_array(self.obstacles, (2, 2), "Observation.obstacles")
        )


@dataclass(frozen=True, kw_only=True)
class RobotMetadata:
    """What a backend declares about itself, the way a Gymnasium ``Env`` declares metadata.

    A controller reads this instead of probing the backend: which clock it runs on, whether
    :meth:`RobotInterface.step` waits for the period itself, its actuator limits, whether it
    has a camera, and, for a world that comes with a task (a simulated scenario), that task
    and how to tell it is over. A backend publishes it as a ``metadata`` attribute or
    property (:class:`Robot` has the defaults); one without gets the defaults (a real robot
    on the wall clock that paces nothing, reports no limits and brings no task).
    """

    clock: Literal["simulated", "wall"] = "wall"
    """``"simulated"``: robot time advances only with ``step`` (a simulator; a controller
    may let it wait for slow work). ``"wall"``: robot time is real time."""
    self_paced: bool = False
    """Whether ``step`` itself waits until the control period has elapsed (a controller must
    then not sleep on top of it)."""
    limits: UnicycleLimits | None = None
    """The actuator limits commands are clipped to, or ``None`` if the backend does not say."""
    camera: bool = False
    """Whether ``capture_image`` returns real camera frames (not a placeholder)."""
    task: Task | None = None
    """The task this world comes with (a simulated scenario's path, goal or person to
    follow), or ``None``. A controller uses it when it is given no task of its own."""
    check: TaskCheck | None = None
    """How this world tells that its task is over and whether it succeeded (a scenario's
    success rule), or ``None``. A controller uses it when it is given no check of its own."""
    extent: tuple[float, float, float, float] | None = None
    """``(x_min, y_min, x_max, y_max)`` [m]: the region of the world the robot works in (a
    simulator's walls, path, goal and start), or ``None`` if unknown. A controller validates
    costs over it; without it, only over what the first observation shows."""

    def __post_init__(self) -> None:
        if self.extent is not None:
            box = self.extent
            if (
                not isinstance(box, tuple)
                or len(box) != 4
                or not all(is_number(v) and math.isfinite(v) for v in box)
                or not (box[0] <= box[2] and box[1] <= box[3])
            ):
                raise ConfigError(
                    "extent must be finite (x_min, y_min, x_max, y_max) with min <= max, "
                    f"got {box!r}"
                )

        if self.clock not in ("simulated", "wall"):
            raise ConfigError(f"clock must be 'simulated' or 'wall', got {self.clock!r}")
        for name in ("self_paced", "camera"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be a bool, got {getattr(self, name)!r}")
        if self.limits is not None:
            from heyrobot.dynamics import UnicycleLimits  # only when there are limits to check

            if not isinstance(self.limits, UnicycleLimits):
                raise ConfigError(f"limits must be UnicycleLimits or None, got {self.limits!r}")
        if self.task is not None and not isinstance(self.task, Task):
            raise ConfigError(f"task must be a Task or None, got {self.task!r}")
        if self.check is not None and not isinstance(self.check, TaskCheck):
            raise ConfigError(
                f"check must be a TaskCheck (done, succeeded) or None, got {self.check!r}"
            )


def robot_metadata(robot: object) -> RobotMetadata:
    """The metadata ``robot`` declares, or the defaults when it declares none.

    Raises:
        ConfigError: If the backend's ``metadata`` is not a :class:`RobotMetadata`.
    """
    metadata = getattr(robot, "metadata", None)
    if metadata is None:
        return RobotMetadata()
    if not isinstance(metadata, RobotMetadata):
        raise ConfigError(
            f"{type(robot).__name__}.metadata must be a RobotMetadata, got {metadata!r}"
        )
    return metadata


@runtime_checkable
class RobotInterface(Protocol):
    """A robot the controller drives: simulated or real.

    The lifecycle follows Gymnasium: ``reset`` before the first ``step``; ``close`` releases
    the hardware (and stops a real base). Backends are context managers.

    Optional: a ``metadata`` attribute (:class:`RobotMetadata`) that declares the clock,
    pacing, limits, camera and a world's own task; read it with :func:`robot_metadata`.
    :class:`Robot` is a base class that writes the metadata default, the lifecycle and the
    context manager once. ``heyrobot.testing.check_robot`` checks the contract.
    """

    @property
    def dt(self) -> float:
        """Control period [s]: the time one ``step`` advances."""
        ...

    def reset(self, *, seed: int | None = None) -> Observation:
        """Start a new episode and return the first observation."""
        ...

    def step(self, command: Command) -> Observation:
        """Apply ``command`` for one control period and return the next observation."""
        ...

    def capture_image(self) -> NDArray[np.uint8]:
        """An RGB image ``(H, W, 3)`` of the robot's forward view."""
        ...

    def close(self) -> None:
        """Stop the robot and release its resources. Safe to call twice."""
        ...

    def __enter__(self) -> RobotInterface: ...

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...


_DEFAULT_METADATA = RobotMetadata()
_RobotT = TypeVar("_RobotT", bound="Robot")


class Robot(ABC):
    """A base class for robot backends: the :class:`RobotInterface` with the lifecycle and
    the context manager written once, as Gymnasium's ``Env`` is for environments.

    A backend implements :attr:`dt`, :meth:`reset`, :meth:`step` and, if it holds hardware,
    threads or processes, :meth:`_release`; it may override :attr:`metadata` (a class
    attribute or a property) and :meth:`capture_image`. :meth:`close` is idempotent and
    calls :meth:`_release` once; :meth:`_check_open` raises after it.
    """

    _closed: bool = False

    @property
    def metadata(self) -> RobotMetadata:
        """What the backend declares about itself; here the defaults (wall clock, no
        pacing, no limits, no camera, no task). Override it as a property or attribute."""
        return _DEFAULT_METADATA

    @property
    @abstractmethod
    def dt(self) -> float:
        """Control period [s]: the time one ``step`` advances."""

    @abstractmethod
    def reset(self, *, seed: int | None = None) -> Observation:
        """Start a new episode and return the first observation."""

    @abstractmethod
    def step(self, command: Command) -> Observation:
        """Apply ``command`` for one control period and return the next observation."""

    def capture_image(self) -> NDArray[np.uint8]:
        """An RGB image ``(H, W, 3)`` of the robot's forward view: a black placeholder of
        ``(240, 320, 3)`` for a backend without a camera (``metadata.camera`` is ``False``)."""
        return np.zeros((240, 320, 3), dtype=np.uint8)

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed

    def close(self) -> None:
        """Stop the robot and release its resources (:meth:`_release`). Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._release()

    def _release(self) -> None:  # noqa: B027 - optional hook: a backend may hold nothing
        """Release what the backend holds (stop the base, end threads); called once."""

    def _check_open(self) -> None:
        """Raise :class:`~heyrobot.errors.ConfigError` if the robot is closed."""
        if self._closed:
            raise ConfigError(f"this {type(self).__name__} is closed")

    def __enter__(self: _RobotT) -> _RobotT:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
