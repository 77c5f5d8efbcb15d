"""``MPCPolicy``: the MPC and the language assistants as a policy on a heyrobot environment."""

from __future__ import annotations

import logging
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from heyrobot.control import (
    ActiveBehavior,
    TickPlanner,
    initial_behavior,
    observation_faults,
    scene_limits,
)
from heyrobot.errors import ConfigError
from heyrobot.gym._env import HeyRobotEnv
from heyrobot.robots import Observation, robot_metadata

if TYPE_CHECKING:
    from heyrobot.assistants import Pipeline, Reconfiguration
    from heyrobot.costs import Behavior
    from heyrobot.llm import LLMClient
    from heyrobot.mpc import MPCConfig, Plan, Planner, PlannerFactory
    from heyrobot.perception import HumanPredictor

__all__ = ["MPCPolicy"]

logger = logging.getLogger(__name__)


class MPCPolicy:
    """The library's controller as a policy: the MPC, steered by the language assistants.

    Each call plans with the MPC the way :class:`~heyrobot.navigator.Navigator` does (people
    predicted at constant velocity, the safe flight corridor seeded with the previous plan,
    the task's path and goal) and returns the first command as an action. The MPC needs the
    full simulator observation, not the flat vector: the policy reads the environment's
    :attr:`HeyRobotEnv.observation` (``env.unwrapped.observation``).

    :meth:`ask` changes the behaviour with a request in plain words through the assistants
    (:class:`~heyrobot.assistants.Pipeline`; the offline :class:`~heyrobot.assistants.StubClient`
    by default). It runs synchronously: the new behaviour is used from the next action.

    Actions are in the environment's own units (``a`` [m/s^2], ``omega`` [rad/s]): step the
    environment the policy was built on, not one wrapped in ``RescaleAction``.

    Example:
        >>> import gymnasium, heyrobot.gym
        >>> env = gymnasium.make("heyrobot/Corridor-v0")
        >>> with heyrobot.gym.MPCPolicy(env) as policy:
        ...     obs, info = env.reset(seed=1)
        ...     action = policy(obs)

    Args:
        env: A heyrobot environment (wrappers are looked through with ``env.unwrapped``).
        mpc: The MPC configuration; by default :class:`~heyrobot.mpc.MPCConfig` with the
            simulator's actuator limits and radii.
        behavior: The starting behaviour; by default the task's (path following, goal
            reaching or following a person), as the Navigator chooses it.
        llm: The language model of :meth:`ask`; ``None`` uses the offline stub.
        predictor: Human motion prediction; constant velocity by default.
        planner: The planner, as for the Navigator: a prototype
            (:class:`~heyrobot.mpc.Planner`, rebuilt here for the policy's cost) or a
            :class:`~heyrobot.mpc.PlannerFactory`; ``None``: the single
            :class:`~heyrobot.mpc.MPCSolver`.
        prompt_dir: A directory whose prompt files override the packaged ones.

    Raises:
        ConfigError: If ``env`` is not a heyrobot environment, or for an invalid argument.
        SolverError: If the MPC cannot be built.
    """

    def __init__(
        self,
        env: Any,
        *,
        mpc: MPCConfig | None = None,
        behavior: Behavior | None = None,
        llm: LLMClient | None = None,
        predictor: HumanPredictor | None = None,
        planner: Planner | PlannerFactory | None = None,
        prompt_dir: str | None = None,
    ) -> None:
        from heyrobot.costs import Behavior, CostLimits
        from heyrobot.mpc import MPCConfig, make_planner
        from heyrobot.perception import ConstantVelocityPredictor

        base = getattr(env, "unwrapped", env)
        if not isinstance(base, HeyRobotEnv):
            raise ConfigError(
                f"MPCPolicy needs a heyrobot environment (HeyRobotEnv), got {type(base).__name__}"
            )
        self._env = base
        config = base.robot.config
        from heyrobot.mpc import Planner as PlannerProtocol

        if mpc is None and isinstance(planner, PlannerProtocol):
            mpc = planner.config
        if mpc is None:
            mpc = MPCConfig(
                limits=config.limits,
                robot_radius=config.robot_radius,
                human_radius=config.human_radius,
            )
        if not isinstance(mpc, MPCConfig):
            raise ConfigError(f"mpc must be an MPCConfig, got {type(mpc).__name__}")
        self._mpc = mpc
        limits = CostLimits.from_unicycle(mpc.limits, clearance=mpc.robot_radius + mpc.human_radius)
        # The same workspace and starting behaviour as the Navigator's (the sim declares its
        # whole world in its metadata).
        limits = scene_limits(limits, None, robot_metadata(base.robot).extent)
        self._limits = limits
        start = (
            behavior if behavior is not None else initial_behavior(base.robot.scene.task, limits)
        )
        if not isinstance(start, Behavior):
            raise ConfigError(f"behavior must be a Behavior, got {type(start).__name__}")
        self._task = base.robot.scene.task
        self._active = ActiveBehavior(
            start,
            make_planner(mpc, start.spec, cost_limits=limits, planner=planner),
            blend_time_s=0.0,
        )
        self._predictor: HumanPredictor = (
            predictor if predictor is not None else ConstantVelocityPredictor()
        )
        self._tick = TickPlanner(mpc, self._predictor, float(base.robot.dt))
        self._llm = llm
        self._prompt_dir = prompt_dir
        self._pipeline: Pipeline | None = None
        self._last_time: float | None = None
        self._closed = False

    # --- properties -----------------------------------------------------------------------
    @property
    def behavior(self) -> Behavior:
        """The behaviour the MPC uses (changed by :meth:`ask`)."""
        return self._active.behavior

    @property
    def last_plan(self) -> Plan | None:
        """The plan of the latest action (``None`` before the first)."""
        return self._tick.last_plan

    @property
    def mpc_config(self) -> MPCConfig:
        """The MPC configuration."""
        return self._mpc

    # --- acting ---------------------------------------------------------------------------
    def __call__(self, observation: object = None) -> NDArray[np.float32]:
        """The action for the environment's latest observation.

        Args:
            observation: Ignored unless it is a :class:`~heyrobot.robots.Observation` (the
                flat vector is not enough for the MPC); lets the policy be called as
                ``policy(obs)``.
        """
        return self.act(observation if isinstance(observation, Observation) else None)

    def act(self, observation: Observation | None = None) -> NDArray[np.float32]:
        """Plan and return the action ``(a, omega)`` (``float32``, within the action space).

        Args:
            observation: The simulator observation to plan from; by default the
                environment's latest (:attr:`HeyRobotEnv.observation`).

        Raises:
            ConfigError: If the policy is closed or the environment was not reset.
        """
        self._check_open()
        obs = observation if observation is not None else self._env.observation
        if self._last_time is not None and obs.time < self._last_time - 1e-9:
            self.reset()  # a new episode: the previous plan is no warm start
        self._last_time = obs.time
        faults = (*obs.faults, *observation_faults(obs))
        plan = self._tick.plan(
            obs, self._active.behavior, self._active.planner, task=self._task, faults=faults
        ).plan
        low, high = self._env.action_bounds
        action = np.array([plan.command.a, plan.command.omega], dtype=np.float32)
        clipped: NDArray[np.float32] = np.clip(action, low, high).astype(np.float32)
        return clipped

    def reset(self) -> None:
        """Forget the previous plan (done by :meth:`act` when the episode's clock restarts)."""
        self._active.planner.reset_warm_start()
        self._tick.reset()
        self._last_time = None

    # --- language -------------------------------------------------------------------------
    def ask(self, text: str) -> Reconfiguration:
        """Change the behaviour with a request in plain words (e.g. ``"drive carefully"``).

        The assistants turn ``text`` into a new behaviour (a new cost when needed, built
        here); it is used from the next action. On failure the behaviour is unchanged.

        Returns:
            What the query did (route, new behaviour, the assistants' answers).

        Raises:
            ConfigError: For an empty or too long query, or a closed policy.
            ReconfigurationError: If the assistants found no valid answer.
            SolverError: If the new cost's MPC cannot be built.
        """
        self._check_open()
        active = self._active
        result = self._assistants().process(text, active.behavior)
        target = result.behavior
        planner = None
        if target.spec.structure_key() != active.behavior.spec.structure_key():
            planner = active.planner.rebuild(target.spec, cost_limits=self._limits)
        active.swap(target, planner, self._last_time or 0.0)
        logger.info("behaviour changed by %r: %s", result.query, result.summary)
        return result

    # --- lifecycle ------------------------------------------------------------------------
    def close(self) -> None:
        """Release the MPC and the assistants (not the environment). Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._active.close()
        if self._pipeline is not None:
            self._pipeline.close()

    def __enter__(self) -> MPCPolicy:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # --- internals ------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise ConfigError("this MPCPolicy is closed")

    def _assistants(self) -> Pipeline:
        if self._pipeline is None:
            from heyrobot.assistants import Pipeline, offline_client

            self._pipeline = Pipeline(
                self._llm if self._llm is not None else offline_client(),
                image_source=self._camera_png,
                limits=self._limits,
                n_humans=self._mpc.n_humans,
                prompt_dir=self._prompt_dir,
            )
        return self._pipeline

    def _camera_png(self) -> bytes:
        from heyrobot.robots.sim import encode_png

        return encode_png(self._env.robot.capture_image())
