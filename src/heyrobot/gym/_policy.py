"""``MPCPolicy``: the MPC and the language assistants as a policy on a heyrobot environment."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import TracebackType
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import ClipAction, RescaleAction
from numpy.typing import NDArray

from heyrobot.control import (
    ActiveBehavior,
    TickPlanner,
    close_quietly,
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

Bounds = tuple[NDArray[np.float64], NDArray[np.float64]]


def _unwrap(env: Any) -> tuple[HeyRobotEnv, Bounds]:
    """The heyrobot environment under ``env`` and the bounds of ``env``'s action space.

    Actions map linearly from the actuator limits onto these bounds: the environment's own
    (physical, or ``[-1, 1]`` with ``normalize_actions``), then every ``RescaleAction`` on the
    way out. A wrapper that keeps the action space passes actions through (``ClipAction``
    too); any other change of the action space is refused.
    """
    chain: list[gymnasium.Wrapper[Any, Any, Any, Any]] = []
    inner = env
    while isinstance(inner, gymnasium.Wrapper):
        chain.append(inner)
        inner = inner.env
    if not isinstance(inner, HeyRobotEnv):
        raise ConfigError(
            f"MPCPolicy needs a heyrobot environment (HeyRobotEnv), got {type(inner).__name__}"
        )
    if inner.normalized_actions:
        low, high = np.full(2, -1.0), np.full(2, 1.0)
    else:
        low, high = (bound.astype(float) for bound in inner.action_bounds)
    for wrapper in reversed(chain):  # from the inside out
        space = wrapper.action_space
        if isinstance(wrapper, ClipAction) or space == wrapper.env.action_space:
            continue
        finite = (
            isinstance(space, spaces.Box)
            and space.shape == (2,)
            and bool(np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)))
        )
        if not (isinstance(wrapper, RescaleAction) and finite):
            raise ConfigError(
                f"MPCPolicy cannot map its actions through {type(wrapper).__name__}, which "
                "changes the action space (RescaleAction and ClipAction are understood)"
            )
        low, high = space.low.astype(float), space.high.astype(float)
    return inner, (low, high)


def _physical(env: HeyRobotEnv) -> Bounds:
    low, high = env.action_bounds
    return low.astype(float), high.astype(float)


def _sub_envs(env: Any) -> list[Any] | None:
    """The sub-environments of a vector environment (``None`` for a single environment)."""
    if not (isinstance(env, gymnasium.vector.VectorEnv) or hasattr(env, "num_envs")):
        return None
    inner = env
    while isinstance(inner, gymnasium.vector.VectorWrapper):
        if inner.single_action_space != inner.env.single_action_space:
            raise ConfigError(
                f"MPCPolicy cannot map its actions through {type(inner).__name__}, which "
                "changes the action space: wrap the sub-environments instead"
            )
        inner = inner.env
    envs = getattr(inner, "envs", None)
    if not isinstance(envs, Sequence) or not envs:
        raise ConfigError(
            f"MPCPolicy needs the sub-environments in this process ({type(inner).__name__} "
            "does not hold them): use gymnasium.vector.SyncVectorEnv"
        )
    return list(envs)


@dataclass(eq=False)
class _Lane:
    """One environment the policy drives: its MPC and what carries over between actions."""

    env: HeyRobotEnv
    active: ActiveBehavior
    tick: TickPlanner
    physical: Bounds
    out: Bounds
    last_time: float | None = field(default=None)

    def act(self, obs: Observation) -> NDArray[np.float32]:
        if self.last_time is not None and obs.time < self.last_time - 1e-9:
            self.reset()  # a new episode: the previous plan is no warm start
        self.last_time = obs.time
        faults = (*obs.faults, *observation_faults(obs))
        task = self.env.robot.scene.task
        plan = self.tick.plan(
            obs, self.active.behavior, self.active.planner, task=task, faults=faults
        ).plan
        command = np.array([plan.command.a, plan.command.omega], dtype=float)
        p_low, p_high = self.physical
        o_low, o_high = self.out
        command = np.clip(command, p_low, p_high)
        mapped = o_low + (command - p_low) / (p_high - p_low) * (o_high - o_low)
        action: NDArray[np.float32] = np.clip(mapped, o_low, o_high).astype(np.float32)
        return action

    def reset(self) -> None:
        self.active.planner.reset_warm_start()
        self.tick.reset()
        self.last_time = None


class MPCPolicy:
    """The library's controller as a policy: the MPC, steered by the language assistants.

    Each action is planned with the MPC the way :class:`~heyrobot.navigator.Navigator` does
    (people predicted at constant velocity, the safe flight corridor seeded with the previous
    plan, the task's path and goal) and is the plan's first command. The MPC plans from the
    full simulator observation (every person, the walls, the task), which the flat vector only
    summarises: :meth:`predict` takes the flat observations the environment returned and
    plans from the simulator observation behind each
    (:meth:`HeyRobotEnv.observation_for`).

    ``env`` may be wrapped (actions are mapped onto the wrapped action space: ``[-1, 1]``
    under ``RescaleAction(env, -1, 1)`` or with ``normalize_actions=True``) or a
    ``gymnasium.vector.SyncVectorEnv`` of heyrobot environments: one MPC per
    sub-environment, batched observations in, batched actions out.

    :meth:`ask` changes the behaviour with a request in plain words through the assistants
    (:class:`~heyrobot.assistants.Pipeline`; the offline :class:`~heyrobot.assistants.StubClient`
    by default). It runs synchronously: the new behaviour is used from the next action, in
    every sub-environment.

    Example:
        >>> import gymnasium, heyrobot.gym
        >>> env = gymnasium.make("heyrobot/Corridor-v0")
        >>> with heyrobot.gym.MPCPolicy(env) as policy:
        ...     obs, info = env.reset(seed=1)
        ...     action, _ = policy.predict(obs)

    Args:
        env: A heyrobot environment, possibly wrapped, or a vector environment of them whose
            sub-environments live in this process (``SyncVectorEnv``).
        mpc: The MPC configuration; by default :class:`~heyrobot.mpc.MPCConfig` with the
            simulator's actuator limits and radii.
        behavior: The starting behaviour; by default the task's (path following, goal
            reaching or following a person), as the Navigator chooses it.
        llm: The language model of :meth:`ask`; ``None`` uses the offline stub.
        predictor: Human motion prediction; constant velocity by default (shared by the
            sub-environments).
        planner: The planner, as for the Navigator: a prototype
            (:class:`~heyrobot.mpc.Planner`, rebuilt here for the policy's cost) or a
            :class:`~heyrobot.mpc.PlannerFactory`; ``None``: the single
            :class:`~heyrobot.mpc.MPCSolver`.
        prompt_dir: A directory whose prompt files override the packaged ones.

    Raises:
        ConfigError: If ``env`` is not a heyrobot environment (or a vector environment of
            them in this process), has an action wrapper other than ``RescaleAction`` or
            ``ClipAction``, or for an invalid argument.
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
        from heyrobot.mpc import Planner as PlannerProtocol
        from heyrobot.perception import ConstantVelocityPredictor

        subs = _sub_envs(env)
        self._vector = subs is not None
        wrapped = [_unwrap(sub) for sub in (subs if subs is not None else [env])]
        base = wrapped[0][0]
        config = base.robot.config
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
        self._predictor: HumanPredictor = (
            predictor if predictor is not None else ConstantVelocityPredictor()
        )
        self._lanes: list[_Lane] = []
        try:
            for sub, out in wrapped:
                self._lanes.append(
                    _Lane(
                        env=sub,
                        active=ActiveBehavior(
                            start,
                            make_planner(mpc, start.spec, cost_limits=limits, planner=planner),
                            blend_time_s=0.0,
                        ),
                        tick=TickPlanner(mpc, self._predictor, float(sub.robot.dt)),
                        physical=_physical(sub),
                        out=out,
                    )
                )
        except BaseException:
            for lane in self._lanes:
                lane.active.close()
            raise
        self._llm = llm
        self._prompt_dir = prompt_dir
        self._pipeline: Pipeline | None = None
        self._closed = False

    # --- properties -----------------------------------------------------------------------
    @property
    def behavior(self) -> Behavior:
        """The behaviour the MPC uses (changed by :meth:`ask`)."""
        return self._lanes[0].active.behavior

    @property
    def last_plan(self) -> Plan | None:
        """The plan of the latest action (of the first sub-environment; ``None`` before the
        first)."""
        return self._lanes[0].tick.last_plan

    @property
    def last_plans(self) -> tuple[Plan | None, ...]:
        """The latest plan of each (sub-)environment."""
        return tuple(lane.tick.last_plan for lane in self._lanes)

    @property
    def num_envs(self) -> int:
        """How many environments the policy drives (1, or the vector environment's)."""
        return len(self._lanes)

    @property
    def mpc_config(self) -> MPCConfig:
        """The MPC configuration."""
        return self._mpc

    # --- acting ---------------------------------------------------------------------------
    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """The action for a flat observation, as Stable-Baselines3 policies are called.

        Args:
            observation: The environment's latest observation: one vector for a single
                environment (a batch of one works too), a batch of one per sub-environment
                for a vector environment.
            state: Ignored (the MPC's state lives in the policy); ``None`` is returned.
            episode_start: Per sub-environment, whether an episode starts here (a bool or a
                sequence of them): those MPCs forget their previous plan. A clock that goes
                back does the same.
            deterministic: Ignored: the MPC is deterministic.

        Returns:
            ``(action, None)``: the action in the action space of the environment the policy
            was built on (batched like ``observation``).

        Raises:
            ConfigError: If the policy is closed, for an observation of the wrong shape, or
                one that is not the environment's latest (:meth:`HeyRobotEnv.observation_for`).
        """
        del state, deterministic
        self._check_open()
        try:
            batch = np.asarray(observation, dtype=np.float32)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"the observation must be an array of numbers: {exc}") from None
        single = batch.ndim == 1 and not self._vector
        rows = batch.reshape(1, -1) if single else batch
        if rows.ndim != 2 or rows.shape[0] != len(self._lanes):
            expected = "(n_obs,)" if not self._vector else f"({len(self._lanes)}, n_obs)"
            raise ConfigError(
                f"the observation must have shape {expected} for this policy, got {batch.shape}"
            )
        if episode_start is not None:
            starts = np.broadcast_to(np.asarray(episode_start, dtype=bool), (len(self._lanes),))
            for lane, begins in zip(self._lanes, starts.tolist(), strict=True):
                if begins:
                    lane.reset()
        observations = [
            lane.env.observation_for(row) for lane, row in zip(self._lanes, rows, strict=True)
        ]
        actions = np.stack(
            [lane.act(obs) for lane, obs in zip(self._lanes, observations, strict=True)]
        )
        return (actions[0] if single else actions), None

    def __call__(self, observation: object = None) -> NDArray[np.float32]:
        """The action for ``observation``: :meth:`predict` for a flat observation,
        :meth:`act` for a :class:`~heyrobot.robots.Observation` or ``None``."""
        if observation is None or isinstance(observation, Observation):
            return self.act(observation)
        return self.predict(observation)[0]

    def act(self, observation: Observation | None = None) -> NDArray[np.float32]:
        """Plan and return the action (``float32``, in the environment's action space).

        Args:
            observation: A simulator observation to plan from (single environment only); by
                default each environment's latest (:attr:`HeyRobotEnv.observation`), the
                actions batched for a vector environment.

        Raises:
            ConfigError: If the policy is closed, an environment was not reset, or for an
                observation given to a policy of a vector environment.
        """
        self._check_open()
        if observation is not None:
            if self._vector:
                raise ConfigError(
                    "a policy of a vector environment plans from each sub-environment's "
                    "observation: call act() or predict(observations)"
                )
            return self._lanes[0].act(observation)
        actions = [lane.act(lane.env.observation) for lane in self._lanes]
        return np.stack(actions) if self._vector else actions[0]

    def reset(self) -> None:
        """Forget the previous plans (done by :meth:`act` when the episode's clock restarts,
        and by :meth:`predict` for ``episode_start``)."""
        for lane in self._lanes:
            lane.reset()

    # --- language -------------------------------------------------------------------------
    def ask(self, text: str) -> Reconfiguration:
        """Change the behaviour with a request in plain words (e.g. ``"drive carefully"``).

        The assistants turn ``text`` into a new behaviour (a new cost when needed, built
        here); it is used from the next action, in every sub-environment. On failure the
        behaviour is unchanged.

        Returns:
            What the query did (route, new behaviour, the assistants' answers).

        Raises:
            ConfigError: For an empty or too long query, or a closed policy.
            ReconfigurationError: If the assistants found no valid answer.
            SolverError: If the new cost's MPC cannot be built.
        """
        self._check_open()
        current = self.behavior
        result = self._assistants().process(text, current)
        target = result.behavior
        planners: list[Planner | None] = [None] * len(self._lanes)
        if target.spec.structure_key() != current.spec.structure_key():
            try:
                for i, lane in enumerate(self._lanes):
                    planners[i] = lane.active.planner.rebuild(target.spec, cost_limits=self._limits)
            except BaseException:
                for built in planners:
                    if built is not None:
                        close_quietly(built)
                raise
        for lane, planner in zip(self._lanes, planners, strict=True):
            lane.active.swap(target, planner, lane.last_time or 0.0)
        logger.info("behaviour changed by %r: %s", result.query, result.summary)
        return result

    # --- lifecycle ------------------------------------------------------------------------
    def close(self) -> None:
        """Release the MPCs and the assistants (not the environment). Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        for lane in self._lanes:
            lane.active.close()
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

        return encode_png(self._lanes[0].env.robot.capture_image())
