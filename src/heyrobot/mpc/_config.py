"""Configuration of the MPC solver and of the topology-guided planner."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from heyrobot._validate import is_int, is_real
from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ConfigError

__all__ = ["ClassConstraints", "MPCConfig", "NLPSolverName", "TopologySettings"]

_INTEGER_FIELDS = (
    "horizon",
    "n_humans",
    "n_halfspaces",
    "max_iter",
    "rti_iterations",
    "qp_max_iter",
)
_REAL_FIELDS = (
    "dt",
    "robot_radius",
    "human_radius",
    "safety_margin",
    "tol",
    "max_wall_time",
    "constraint_tol",
    "park_distance",
    "human_deviation_speed",
    "human_deviation_acceleration",
    "human_deviation_lateral",
    "human_deviation_ahead",
    "yield_time",
    "qp_min_step",
)
_OPTIONAL_REAL_FIELDS = ("brake_deceleration",)

NLPSolverName = Literal["rti", "fatrop", "ipopt"]
"""Names of the NLP solvers an MPC can run on (:attr:`MPCConfig.nlp_solver`)."""
ClassConstraints = Literal["tangent", "linearized"]
"""How a guided MPC is kept in its homotopy class (:attr:`TopologySettings.class_constraints`)."""


@dataclass(frozen=True, kw_only=True)
class MPCConfig:
    """The problem an MPC planner solves (size, robot geometry, limits, safety) and the NLP
    solver it runs on.

    Which planner solves it is a separate value (:class:`~heyrobot.mpc.MPCSolver`,
    :class:`~heyrobot.mpc.TopologyPlanner` or one of your own, see
    :func:`~heyrobot.mpc.make_planner`). Everything here is fixed when a planner is built;
    changing a field needs a new planner.
    The defaults suit a Jackal-like base driving among pedestrians at up to 3 m/s.
    """

    horizon: int = 20
    """Number of shooting intervals N (the plan has N + 1 stages)."""
    dt: float = 0.1
    """Length of one shooting interval [s]."""
    limits: UnicycleLimits = field(default_factory=UnicycleLimits)
    """Speed and actuator bounds, enforced as hard constraints."""
    robot_radius: float = 0.3
    """Radius of the disc that covers the robot [m]."""
    human_radius: float = 0.3
    """Radius of a person [m], used when a context gives no per-person radii."""
    safety_margin: float = 0.05
    """Extra clearance [m] kept from people (added to ``robot_radius + human_radius``) and
    from static obstacles (added to ``robot_radius``): it absorbs the difference between a
    planned node and where the robot really gets to."""
    n_humans: int = 6
    """Number of human slots K. Unused slots are parked far away and marked inactive."""
    n_halfspaces: int = 8
    """Number of static-obstacle halfspaces per stage (safe flight corridor rows)."""
    nlp_solver: NLPSolverName = "rti"
    """The NLP solver each tick's optimisation runs on: ``"rti"`` (real-time iteration: one
    Gauss-Newton SQP step with hpipm per tick, the fastest), ``"fatrop"``
    (structure-exploiting interior point, solved to convergence every tick) or ``"ipopt"``
    (interior point, slowest)."""
    fallback_nlp_solver: Literal["fatrop", "ipopt"] | None = "fatrop"
    """NLP solver used to converge when the primary one fails or has no warm start (the first
    tick, after :meth:`~heyrobot.mpc.MPCSolver.reset_warm_start`). ``None`` disables it."""
    tol: float = 1e-4
    """Convergence tolerance of fatrop and ipopt."""
    max_iter: int = 50
    """Iteration cap of fatrop and ipopt (fatrop has no time limit of its own: this cap, and
    the solver never starting fatrop from a point where the cost or its derivatives are not
    finite, bound its calls)."""
    max_wall_time: float = 0.5
    """The tick's deadline [s]: a planner returns within about this long of being called.
    RTI steps stop when the next one would end past it, a converging solver is only started
    when its previous runs say it can finish in time (ipopt also stops after this long, its
    ``max_wall_time``), the topology-guided planner starts no candidate after it; whatever
    did not finish leaves the tick's best safe plan (an accepted plan, the shifted previous
    plan or the braking manoeuvre)."""
    rti_iterations: int = 1
    """RTI steps a warm tick takes at most in ``"rti"`` mode: one, and further ones while the
    plan still changes by more than 5 cm (or 0.05 rad, 0.05 m/s) per step and the deadline
    allows. More steps converge the plan further (the authors'
    acados planner iterates up to 10 per tick within its time budget); one is the classic
    real-time iteration."""
    qp_max_iter: int = 50
    """Iteration cap of the hpipm QP solver inside the RTI step."""
    qp_min_step: float = 1e-12
    """Smallest step length of hpipm's interior-point iterations inside the RTI step (its
    ``alpha_min``; 1e-12 is hpipm's own default): a QP whose steps fall below it stops there.
    A QP that cannot be solved (the linearised collision constraints leave no room) does
    not converge and its steps shrink; with the default it runs on to :attr:`qp_max_iter`,
    and one RTI step then costs several times a feasible one. ``1e-3`` stops such a QP after
    a few iterations (the paper preset; docs/mpc.md). The default keeps 1e-12: with 1e-3
    the default problem had 1331 ticks not optimal over the safety matrix against 751 (its
    QPs are stopped while still converging, docs/mpc.md). Either way the iterate is judged by
    the same checks: a plan that violates a collision constraint is never accepted."""
    constraint_tol: float = 1e-3
    """Largest accepted violation of a collision constraint by a plan (normalised units:
    metres for halfspaces, ``1 - d^2/r^2`` for humans)."""
    park_distance: float = 50.0
    """Distance from the robot at which unused human slots are parked [m]."""
    human_deviation_speed: float = 1.0
    """How fast a person may depart from their predicted motion [m/s] (see
    :meth:`stop_clearance`)."""
    human_deviation_acceleration: float = 1.5
    """How hard a person may accelerate away from their predicted motion [m/s^2] (see
    :meth:`stop_clearance`; people in the simulator turn round at up to about 5 m/s^2)."""
    inflate_between_nodes: bool = True
    """Whether each node's clearance from a person grows with the chord the robot and the
    person travel to the next node, so their discs cannot overlap between nodes (see
    docs/mpc.md). ``False`` keeps the clearance at the nodes only, as the authors' planner
    does."""
    terminal_stop: bool = True
    """Whether every plan must end in a collision-free straight stop (the terminal
    constraints of passive motion safety, docs/safety.md). ``False`` drops them, as the
    authors' planner has none."""
    brake_deceleration: float | None = None
    """Deceleration [m/s^2] of the braking plan used when no plan is accepted; ``None``:
    ``|a_min|``. The authors' robot brakes at 3 m/s^2, beyond its planner's bound
    (``deceleration_at_infeasible``); the base must be able to follow it."""
    brake_turns: bool = True
    """Whether that braking plan may turn (the clearest of five braking manoeuvres) or goes
    straight (as the authors' robot does)."""
    human_deviation_lateral: float = 0.3
    """Share, from 0 to 1, of that clearance kept across the direction a walking person is
    predicted to move (the full clearance stays along it, and around someone standing): a
    walker can stop or turn back at once but departs sideways from their line only by
    turning (docs/safety.md). 1 keeps a disc around everyone."""
    human_deviation_ahead: float = 0.3
    """Share, from 0 to 1, of that clearance kept in front of a walking person (where they
    are predicted to go: they can hardly speed up; behind them, where they get when they
    stop or turn back, the full clearance stays). 1 keeps the full clearance there too."""
    yield_time: float = 3.0
    """How long after the robot would come to rest its rest point must stay out of the
    predicted path of everyone [s]: a robot that stops, or is about to, moves out of the
    way of people walking at it (sidesteps, backs off) when it can. 0 turns it off."""

    def __post_init__(self) -> None:
        for name in _INTEGER_FIELDS:
            value = getattr(self, name)
            if not is_int(value):
                raise ConfigError(f"{name} must be an integer, got {value!r}")
        for name in _REAL_FIELDS:
            value = getattr(self, name)
            if not is_real(value):
                raise ConfigError(f"{name} must be a number, got {value!r}")
        for name in _OPTIONAL_REAL_FIELDS:
            value = getattr(self, name)
            if value is not None and not is_real(value):
                raise ConfigError(f"{name} must be a number or None, got {value!r}")
        for name in ("inflate_between_nodes", "terminal_stop", "brake_turns"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be a bool, got {getattr(self, name)!r}")
        if not isinstance(self.limits, UnicycleLimits):
            raise ConfigError(f"limits must be a UnicycleLimits, got {type(self.limits).__name__}")
        if self.horizon < 2:
            raise ConfigError(f"horizon must be an integer >= 2, got {self.horizon!r}")
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise ConfigError(f"dt must be a positive number of seconds, got {self.dt!r}")
        for name in ("robot_radius", "human_radius"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{name} must be a positive length in metres, got {value!r}")
        if not (math.isfinite(self.safety_margin) and self.safety_margin >= 0.0):
            raise ConfigError(f"safety_margin must be >= 0, got {self.safety_margin!r}")
        if self.n_humans < 0:
            raise ConfigError(f"n_humans must be an integer >= 0, got {self.n_humans!r}")
        if self.n_halfspaces < 0:
            raise ConfigError(f"n_halfspaces must be an integer >= 0, got {self.n_halfspaces!r}")
        if self.nlp_solver not in ("rti", "fatrop", "ipopt"):
            raise ConfigError(
                f"nlp_solver must be 'rti', 'fatrop' or 'ipopt', got {self.nlp_solver!r}"
            )
        if self.fallback_nlp_solver not in ("fatrop", "ipopt", None):
            raise ConfigError(
                "fallback_nlp_solver must be 'fatrop', 'ipopt' or None, got "
                f"{self.fallback_nlp_solver!r}"
            )
        if not (math.isfinite(self.tol) and self.tol > 0.0):
            raise ConfigError(f"tol must be positive, got {self.tol!r}")
        if not (math.isfinite(self.max_wall_time) and 0.0 < self.max_wall_time <= 60.0):
            raise ConfigError(
                f"max_wall_time must be a positive number of seconds (at most 60), got "
                f"{self.max_wall_time!r}"
            )
        for name, most in (("max_iter", 1000), ("rti_iterations", 100), ("qp_max_iter", 1000)):
            value = getattr(self, name)
            if not 1 <= value <= most:
                raise ConfigError(f"{name} must be an integer from 1 to {most}, got {value!r}")
        if not (math.isfinite(self.qp_min_step) and 0.0 < self.qp_min_step < 1.0):
            raise ConfigError(
                f"qp_min_step must be a step length between 0 and 1, got {self.qp_min_step!r}"
            )
        if not (math.isfinite(self.constraint_tol) and self.constraint_tol > 0.0):
            raise ConfigError(f"constraint_tol must be positive, got {self.constraint_tol!r}")
        if not (math.isfinite(self.park_distance) and self.park_distance >= 10.0):
            raise ConfigError(
                f"park_distance must be at least 10 m (and below ~200 m), got "
                f"{self.park_distance!r}"
            )
        if self.park_distance > 200.0:
            raise ConfigError(
                "park_distance above 200 m makes parked constraints numerically huge; "
                f"use 10-200 m, got {self.park_distance!r}"
            )
        for name, unit in (
            ("human_deviation_speed", "m/s"),
            ("human_deviation_acceleration", "m/s^2"),
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 20.0):
                raise ConfigError(f"{name} must be from 0 to 20 {unit}, got {value!r}")
        brake = self.brake_deceleration
        if brake is not None and not (math.isfinite(brake) and 0.0 < brake <= 20.0):
            raise ConfigError(
                f"brake_deceleration must be from 0 to 20 m/s^2 (or None), got {brake!r}"
            )
        for name in ("human_deviation_lateral", "human_deviation_ahead"):
            share = getattr(self, name)
            if not (math.isfinite(share) and 0.0 <= share <= 1.0):
                raise ConfigError(f"{name} must be from 0 to 1, got {share!r}")
        if not (math.isfinite(self.yield_time) and 0.0 <= self.yield_time <= 10.0):
            raise ConfigError(f"yield_time must be from 0 to 10 s, got {self.yield_time!r}")

    @property
    def plan_v_max(self) -> float:
        """The highest speed a plan may have [m/s]: ``v_max``, capped so that a stop at
        ``a_min`` takes at most the horizon's time ``N dt`` (``|a_min| N dt``): every plan
        must be able to end in a stop (docs/safety.md), and the people's predictions are
        extrapolated beyond the horizon for at most that long."""
        return min(self.limits.v_max, -self.limits.a_min * self.horizon * self.dt)

    @property
    def plan_v_min(self) -> float:
        """The lowest speed a plan may have [m/s]: ``v_min``, capped likewise by ``a_max``."""
        return max(self.limits.v_min, -self.limits.a_max * self.horizon * self.dt)

    @property
    def stop_clearance_coefficients(self) -> tuple[float, float]:
        """``(c1, c2)`` of :meth:`stop_clearance`: ``c1 |v| + c2 v^2`` [m]."""
        brake = -self.limits.a_min
        return (
            self.human_deviation_speed / brake,
            0.5 * self.human_deviation_acceleration / (brake * brake),
        )

    def stop_clearance(self, speed: float) -> float:
        """Extra clearance [m] the MPC keeps from every person at robot speed ``|v|``.

        A stop from ``|v|`` at ``a_min`` takes ``tau = |v| / |a_min|``; in that time a person
        who departs from their prediction at up to :attr:`human_deviation_speed` and
        :attr:`human_deviation_acceleration` gets ``w tau + a_h tau^2 / 2`` closer. Keeping
        that much more room means the stop the robot can always make (docs/safety.md) still
        ends before such a person reaches it: if they touch it, it is standing.
        """
        c1, c2 = self.stop_clearance_coefficients
        magnitude = abs(speed)
        return c1 * magnitude + c2 * magnitude * magnitude

    @property
    def braking(self) -> float:
        """The deceleration of the braking plan [m/s^2]: :attr:`brake_deceleration`, else
        ``|a_min|``."""
        if self.brake_deceleration is not None:
            return float(self.brake_deceleration)
        return -self.limits.a_min

    @property
    def wall_clearance(self) -> float:
        """Distance the robot's centre keeps from static-obstacle planes [m]."""
        return self.robot_radius + self.safety_margin

    @property
    def min_distance(self) -> float:
        """Centre distance the human constraint keeps for the default human radius [m]."""
        return self.robot_radius + self.human_radius + self.safety_margin


def _is_real(value: object) -> bool:
    return is_real(value)


@dataclass(frozen=True, kw_only=True)
class TopologySettings:
    """Options of the topology-guided planner (:class:`~heyrobot.mpc.TopologyPlanner`).

    Everything here is fixed when a planner is built (with the :class:`MPCConfig`), and a
    rebuilt planner keeps it. Validated when made.

    Raises:
        ConfigError: For a value out of range or of the wrong type.
    """

    n_guided: int = 4
    """Number of guided MPCs G (0 makes the planner the single solver plus overhead)."""
    class_rows: int = 2
    """Number of people (nearest first) whose class is enforced with halfspaces; the
    guided solvers get this many extra rows per stage."""
    max_humans: int = 5
    """At most this many people define the classes (``2^M`` examined, ``M <= 8``)."""
    consistency_bonus: float = 0.1
    """Fraction of its cost that the class executed at the previous tick is credited when
    comparing candidates, in ``[0, 1)``."""
    workers: int | None = None
    """Threads that solve candidates (the calling thread is one of them); ``None``: the
    number of CPUs. At most ``n_guided + 1`` are used."""
    guidance_margin: float = 0.1
    """Extra clearance the guidance keeps from people [m]."""
    switch_interval: float | None = 2e-4
    """While candidates are solved in parallel, the interpreter's thread switch interval
    (``sys.setswitchinterval``, process-wide) is lowered to this [s] and restored
    afterwards, so a thread whose solver finished gets the GIL back at once instead of after
    up to 5 ms; ``None`` leaves it alone."""
    avoid_dead_ends: bool = True
    """Rank the unguided plan after every other optimal candidate when it passes the people
    in a combination for which the guidance found no feasible way (it heads into a squeeze
    the horizon does not reach yet, e.g. between people walking abreast). This trusts the
    predictions beyond the horizon: it helps against groups that keep walking, and costs
    time among people who make way."""
    overlap_guidance: bool = False
    """With worker threads, compute the guidance while a worker already solves the
    unguided MPC. Off by default: the hand-over costs more than it saves (closed-loop
    median step 2.25 ms against 1.86 ms here); the guidance then runs first and the
    threads are only used from three solves per tick."""
    class_constraints: ClassConstraints = "tangent"
    """How a guided MPC is kept in its class, with ``class_rows`` halfspace rows per stage:
    ``"tangent"``: one for each of the class's nearest people, the tangent of the person's
    disc facing the guidance, where the guidance comes within 2 m of the disc;
    ``"linearized"`` (the authors' T-MPC): one for every person (nearest the guidance
    first), the plane ``robot_radius + 1 mm`` from the person's centre facing the guidance
    trajectory, at every stage (the collision constraint keeps the clearance)."""
    consistency_unguided: bool = True
    """Whether the unguided plan is credited the consistency bonus too when it passes the
    people as the plan executed last tick did. ``False`` (the authors'): only the guided
    candidate of the class executed last tick gets it, and only after a guided plan was
    executed."""
    guided_iterations: int | None = None
    """RTI steps a guided MPC takes per tick at most, from its guidance or warm (``None``:
    as the unguided MPC, up to 10 from a guidance, ``MPCConfig.rti_iterations`` warm). A
    candidate not usable yet within them goes on from its iterate at the next tick (up to
    two ticks, then from its guidance again): the work of a tick stays bounded."""
    give_up_after: int | None = None
    """Once the unguided MPC has an optimal plan, a guided MPC whose iterate is not usable
    yet after this many RTI steps of the tick takes no more (it goes on from its iterate at
    the next tick, as when it reaches ``guided_iterations``). Such a candidate is mostly one
    whose QPs cannot be solved: hpipm then runs to its iteration cap, and one RTI step costs
    3-7 ms instead of about 1. ``None``: every candidate takes all its steps. Only the
    unguided MPC's outcome decides, so the plans do not depend on thread timing; a guided
    candidate may wait for it (never past the tick's deadline)."""
    cold_starts: int | None = None
    """Guided MPCs started from their guidance (a new class, the costliest solves of a tick)
    per tick at most; the other new classes wait for a later tick. ``None``: no limit."""
    slack: float = 0.0
    """When no candidate is optimal, execute the one whose RTI iterate violates the
    collision constraints least, if by at most this much (in ``constraint_tol``'s units:
    ``1 - d^2 / r^2`` for people, metres for halfspaces), as status ``"fallback"``, instead
    of the shifted previous plan or a brake. ``0``: never. A plan keeping ``sqrt(1 - slack)``
    of the clearance (0.05: 97.5 %) still keeps most of the safety margin, while braking in
    front of people who do not make way lets them walk into the robot."""
    corridor_constraints: bool = True
    """Whether the MPCs keep the robot inside the corridor's halfspaces. ``False`` (the
    authors' T-MPC, whose solvers have no static constraints): the corridor only bounds the
    guidance."""

    def __post_init__(self) -> None:
        for name, low in (("n_guided", 0), ("class_rows", 0), ("max_humans", 1)):
            value = getattr(self, name)
            if not is_int(value) or value < low:
                raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
        if self.max_humans > 8:
            raise ConfigError(
                f"max_humans above 8 examines too many classes, got {self.max_humans}"
            )
        bonus = self.consistency_bonus
        if not (_is_real(bonus) and math.isfinite(bonus) and 0.0 <= bonus < 1.0):
            raise ConfigError(f"consistency_bonus must be in [0, 1), got {bonus!r}")
        margin = self.guidance_margin
        if not (_is_real(margin) and math.isfinite(margin) and margin >= 0.0):
            raise ConfigError(f"guidance_margin must be >= 0, got {margin!r}")
        workers = self.workers
        if workers is not None and (not isinstance(workers, int) or workers < 1):
            raise ConfigError(f"workers must be a positive integer or None, got {workers!r}")
        interval = self.switch_interval
        if interval is not None and not (
            _is_real(interval) and math.isfinite(interval) and interval > 0.0
        ):
            raise ConfigError(f"switch_interval must be positive or None, got {interval!r}")
        starts = self.cold_starts
        if starts is not None and (not is_int(starts) or starts < 0):
            raise ConfigError(f"cold_starts must be an integer >= 0 or None, got {starts!r}")
        slack = self.slack
        if not (_is_real(slack) and math.isfinite(slack) and 0.0 <= slack <= 0.5):
            raise ConfigError(f"slack must be from 0 to 0.5, got {slack!r}")
        steps = self.guided_iterations
        if steps is not None and (not is_int(steps) or not 1 <= steps <= 100):
            raise ConfigError(f"guided_iterations must be from 1 to 100 or None, got {steps!r}")
        after = self.give_up_after
        if after is not None and (not is_int(after) or not 1 <= after <= 100):
            raise ConfigError(f"give_up_after must be from 1 to 100 or None, got {after!r}")
        if self.class_constraints not in ("tangent", "linearized"):
            raise ConfigError(
                "class_constraints must be 'tangent' or 'linearized', got "
                f"{self.class_constraints!r}"
            )
        for name in (
            "avoid_dead_ends",
            "overlap_guidance",
            "consistency_unguided",
            "corridor_constraints",
        ):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be a bool, got {getattr(self, name)!r}")
