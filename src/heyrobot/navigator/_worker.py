"""The reconfiguration queue: queries in, ready behaviours out, one worker thread.

The :class:`ReconfigurationQueue` owns everything about a query between :meth:`submit` and
the tick that swaps its result in: the record, the future, the worker thread that runs the
assistants and builds a new planner when the cost structure changed, the simulated-clock
wait and the abandonment after ``wait_timeout_s``. The navigator asks it at every tick for
the queries that are :meth:`due` and swaps them in itself.

Rules (see ``docs/architecture.md``): queries are processed one at a time, in order, each on
top of the previous *wanted* result; an abandoned query is cancelled, never the base of
anything; after :meth:`close` every record is final. Whatever a query's processing raises
(a language-model client raising :class:`asyncio.CancelledError`, :class:`SystemExit`, even
:class:`KeyboardInterrupt`) fails that query alone: its record fails, its future raises
:class:`~heyrobot.errors.ReconfigurationError`, and the worker goes on with the next one.
The worker is a daemon thread, so a call in flight never keeps the program alive after
Ctrl-C; the futures' done-callbacks run on their own thread, never on the worker.

A behaviour set by hand (:meth:`Navigator.set_behavior`) takes the same path with the
assistants replaced by :func:`manual_reconfiguration`: it is checked, its planner built on the
worker when the structure changed, and it is swapped in by the same tick logic. A result that
equals the behaviour it builds on (:func:`same_behavior`) is recorded as applied but changes
nothing: no new version, no blend.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, InvalidStateError
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from heyrobot._switch import Priority, lowered
from heyrobot._threads import CallbackFuture, DaemonPool
from heyrobot.costs import Behavior, CostLimits, CostSpec
from heyrobot.episodes import QueryRecord
from heyrobot.errors import ConfigError, HeyRobotError, ReconfigurationError
from heyrobot.navigator._config import NavigatorConfig
from heyrobot.navigator._recorder import QueryEvent

if TYPE_CHECKING:
    from heyrobot.assistants import Pipeline, Reconfiguration
    from heyrobot.mpc import Planner

__all__ = [
    "MANUAL_ROUTE",
    "Pending",
    "ReconfigurationQueue",
    "close_planner",
    "manual_reconfiguration",
    "same_behavior",
]

logger = logging.getLogger(__name__)

BUILD_SWITCH_INTERVAL_S = 5e-4
"""The interpreter's switch interval while the worker builds a planner [s]."""
MANUAL_ROUTE: Literal["manual"] = "manual"
"""The :attr:`~heyrobot.assistants.Reconfiguration.route` of a behaviour set by hand."""
NO_CHANGE_NOTE = "Changed nothing: the requested behaviour is the one already in effect."
"""How the summary of a query that changed nothing starts."""

Manual = Behavior | CostSpec
"""What :meth:`Navigator.set_behavior` accepts."""


@dataclass
class Pending:
    """A query on its way through the worker."""

    record: QueryRecord
    future: Future[Reconfiguration]
    done: threading.Event = field(default_factory=threading.Event)
    result: Reconfiguration | None = None
    solver: Any = None
    """The planner built for a new cost structure, or ``None`` when the current one fits."""
    failed: bool = False
    manual: Manual | None = None
    """The behaviour or spec set by hand, or ``None`` for a language query."""
    unchanged: bool = False
    """Whether the result equals the behaviour it built on (applied without a new version)."""


def same_behavior(a: Behavior, b: Behavior) -> bool:
    """Whether two behaviours drive the same: structure, parameter bounds, weights, values.

    Descriptions do not count; ratings count through their weights (all ratings 5 and all
    ratings 10 are the same behaviour).
    """
    if a.spec.structure_key() != b.spec.structure_key():
        return False
    if _bounds(a) != _bounds(b):
        return False
    wa, wb = a.weights, b.weights
    if set(wa) != set(wb) or set(a.params) != set(b.params):
        return False
    return all(_close(wa[name], wb[name]) for name in wa) and all(
        _close(a.params[name], b.params[name]) for name in a.params
    )


def _close(x: float, y: float) -> bool:
    return math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-12)


def _bounds(behavior: Behavior) -> tuple[tuple[str, float, float], ...]:
    return tuple((p.name, float(p.min), float(p.max)) for p in behavior.spec.params)


def _as_behavior(wanted: Manual, limits: CostLimits) -> tuple[Behavior, dict[str, float]]:
    """The behaviour for ``wanted`` under the navigator's ``limits``, and the values asked."""
    if isinstance(wanted, Behavior):
        asked = dict(wanted.params)
        behavior = Behavior(
            spec=wanted.spec, ratings=dict(wanted.ratings), params=asked, limits=limits
        )
        return behavior, asked
    asked = {param.name: float(param.value) for param in wanted.params}
    return Behavior.from_spec(wanted, limits=limits), asked


def manual_reconfiguration(
    text: str, wanted: Manual, base: Behavior, *, limits: CostLimits
) -> Reconfiguration:
    """The :class:`~heyrobot.assistants.Reconfiguration` of a behaviour set by hand.

    No language model is asked: the route is :data:`MANUAL_ROUTE`, there are no round trips,
    and the answers are those a model would have given for exactly this behaviour. A spec gets
    rating 5 for every term and its own parameter values; both are re-checked with ``limits``
    (built-in parameter bounds from the robot, values clamped).

    Raises:
        CostSpecError: If the spec or the ratings are invalid.
    """
    from heyrobot.assistants import (
        CapabilityAnswer,
        ParamValue,
        Rating,
        Reconfiguration,
        Route,
        WeightAnswer,
        summarize_change,
    )

    started = time.monotonic()
    behavior, asked = _as_behavior(wanted, limits)
    changed = behavior.spec.structure_key() != base.spec.structure_key()
    route: Route = "new_cost" if changed else "update"
    reason = "Set by hand; no language model was asked"
    capability = CapabilityAnswer(reason=f"{reason}.", route=route)
    weights = WeightAnswer(
        reason=f"{reason}.",
        ratings=tuple(Rating(term=name, rating=value) for name, value in behavior.ratings.items()),
        params=tuple(ParamValue(name=name, value=value) for name, value in behavior.params.items()),
    )
    clamped = tuple(
        name
        for name, value in behavior.params.items()
        if name in asked and not _close(asked[name], value)
    )
    summary = summarize_change(base, behavior, route=route, reason=reason)
    return Reconfiguration(
        query=text,
        # The assistants' Route type has no name for "set by hand"; every reader of
        # ``route`` treats it as text (it is saved as text in episodes).
        route="manual",
        previous=base,
        behavior=behavior,
        capability=capability,
        generation=None,
        camera=None,
        weights=weights,
        round_trips=0,
        llm_calls=0,
        speculated=(),
        elapsed_s=time.monotonic() - started,
        summary=summary,
        structure_changed=changed,
        clamped=clamped,
    )


def close_planner(planner: Planner) -> None:
    """Release a planner's resources (the topology-guided planner owns a thread pool)."""
    planner.close()


def resolve(
    future: Future[Reconfiguration],
    *,
    result: Reconfiguration | None = None,
    error: BaseException | None = None,
) -> None:
    """Resolve ``future`` unless it is already done (cancelled by close, abandoned)."""
    try:
        if error is not None:
            future.set_exception(error)
        else:
            future.set_result(result)  # type: ignore[arg-type]
    except InvalidStateError:
        pass


def _describe(exc: BaseException) -> str:
    """``"ValueError: message"`` (the name alone when the message is empty)."""
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class ReconfigurationQueue:
    """Queries, their records and the worker thread that turns them into behaviours.

    Args:
        pipeline: The assistants.
        build_planner: Builds a planner for a new cost structure (called on the worker).
        config: The navigator's configuration (latency model, ``wait_timeout_s``).
        simulated: Whether the loop runs on the simulated clock.
        base: The behaviour the first query builds on.
        clock: The navigator's current time [s] (for event time stamps).
        on_event: Called on every change of a query's state (any thread).
        validate_cost: Checks a behaviour set by hand whose parameter bounds changed but
            whose structure did not (a new structure is checked by ``build_planner``);
            raises :class:`~heyrobot.errors.CostSpecError`. Called on the worker.
        priority: When given, the worker's Python work (assistants, planner builds) yields the
            GIL to the control thread's busy stretches (see :class:`heyrobot._switch.Priority`).
    """

    def __init__(
        self,
        *,
        pipeline: Pipeline,
        build_planner: Callable[[CostSpec], Planner],
        config: NavigatorConfig,
        simulated: bool,
        base: Behavior,
        clock: Callable[[], float],
        on_event: Callable[[float, QueryRecord, QueryEvent], None],
        validate_cost: Callable[[CostSpec], object] | None = None,
        priority: Priority | None = None,
    ) -> None:
        self._pipeline = pipeline
        self._build_planner = build_planner
        self._config = config
        self._simulated = simulated
        self._clock = clock
        self._on_event = on_event
        self._validate_cost = validate_cost
        self._priority = priority
        self._lock = threading.Lock()
        self._closed = False
        self._records: list[QueryRecord] = []
        self._pending: list[Pending] = []
        self._scheduled: list[tuple[float, str, Future[Reconfiguration], Manual | None]] = []
        # Worker-side view: the behaviour and cost structure the next query builds on.
        self._base = base
        self._base_key = base.spec.structure_key()
        self._worker = DaemonPool(1, "heyrobot-reconf")
        # Done-callbacks of the queries' futures: never on the worker, which a callback
        # waiting for a follow-up query would otherwise block.
        self._callbacks = DaemonPool(1, "heyrobot-callbacks")

    # ---- what the navigator reads ---------------------------------------------------------
    @property
    def records(self) -> tuple[QueryRecord, ...]:
        """Every query so far, oldest first."""
        with self._lock:
            return tuple(self._records)

    # ---- asking ---------------------------------------------------------------------------
    def new_future(self) -> Future[Reconfiguration]:
        """A future for a query: its done-callbacks run on the callback thread, in order."""
        return CallbackFuture(self._callbacks)

    def submit(
        self,
        text: str,
        future: Future[Reconfiguration],
        issued_at: float,
        *,
        manual: Manual | None = None,
    ) -> None:
        """Queue ``text`` for the worker (with ``manual``: that behaviour, set by hand).

        Raises:
            ConfigError: If the queue is closed (checked under the lock :meth:`close` takes,
                so a query racing close is either queued and then cancelled, or refused).
        """
        record = QueryRecord(text=text, issued_at=issued_at)
        pending = Pending(record=record, future=future, manual=manual)
        with self._lock:
            if self._closed:
                raise ConfigError("the navigator is closed")
            self._records.append(record)
            self._pending.append(pending)
            self._worker.submit(self._process, pending)
        logger.info("query at t=%.2f s: %r", issued_at, text)
        self._on_event(issued_at, record, "asked")

    def schedule(
        self,
        text: str,
        at: float,
        future: Future[Reconfiguration],
        *,
        manual: Manual | None = None,
    ) -> None:
        """Queue ``text`` (or ``manual``) to be submitted when the robot time reaches ``at``."""
        with self._lock:
            if self._closed:
                raise ConfigError("the navigator is closed")
            self._scheduled.append((at, text, future, manual))
            self._scheduled.sort(key=lambda item: item[0])

    # ---- the worker -----------------------------------------------------------------------
    def _unwanted(self, pending: Pending) -> bool:
        """Whether a query was abandoned or the queue closed (call with the lock held)."""
        return pending.failed or self._closed

    def _process(self, pending: Pending) -> None:
        """Worker thread: assistants, then the planner build when the structure changed.

        Every query ends final here, whatever was raised (a ``BaseException`` included).
        """
        try:
            if self._priority is None:
                self._process_now(pending)
            else:
                with self._priority.yielding():
                    self._process_now(pending)
        except BaseException as exc:  # the worker must never die, whatever failed
            self._fail(pending, exc)

    def _process_now(self, pending: Pending) -> None:
        record = pending.record
        with self._lock:
            if self._unwanted(pending):
                return  # abandoned or closed before the worker reached it
            base, base_key = self._base, self._base_key
        started = time.monotonic()
        try:
            if pending.manual is not None:
                result = manual_reconfiguration(
                    record.text, pending.manual, base, limits=self._pipeline.limits
                )
            else:
                result = self._pipeline.process(record.text, base)
            key = result.behavior.spec.structure_key()
            unchanged = same_behavior(result.behavior, base)
            solver = None
            if key != base_key:
                # Building is hundreds of ms of Python; hand the GIL back to the control
                # thread often so its ticks are not stretched (see heyrobot._switch).
                with lowered(BUILD_SWITCH_INTERVAL_S):
                    solver = self._build_planner(result.behavior.spec)
            elif (
                pending.manual is not None
                and self._validate_cost is not None
                and _bounds(result.behavior) != _bounds(base)
            ):
                # Same structure, other parameter bounds: the planner stays, but the cost
                # was only ever checked over the old bounds.
                with lowered(BUILD_SWITCH_INTERVAL_S):
                    self._validate_cost(result.behavior.spec)
            if unchanged:
                result = dataclasses.replace(
                    result, summary=f"{NO_CHANGE_NOTE} {result.capability.reason}".strip()
                )
            measured = time.monotonic() - started
        except BaseException as exc:  # the worker must never die, whatever failed
            self._fail(pending, exc)
            return
        latency = self._config.latency.latency_s(
            round_trips=result.round_trips, rebuilt=solver is not None, measured_s=measured
        )
        with self._lock:
            discarded = self._unwanted(pending)
            if not discarded:
                # Only a query that is still wanted (and changed something) becomes the
                # base of the next one.
                if not unchanged:
                    self._base, self._base_key = result.behavior, key
                pending.unchanged = unchanged
                pending.result = result
                pending.solver = solver
                record.reconfiguration = result
                record.status = "ready"
                record.ready_at = record.issued_at + (latency if self._simulated else measured)
                pending.done.set()
        if discarded:
            logger.info("query %r finished after it was abandoned; discarded", record.text)
            if pending.manual is None:
                self._pipeline.retract(record.text)
            if solver is not None:
                close_planner(solver)
            return
        logger.info("query %r ready: %s", record.text, result.summary)
        try:
            self._on_event(self._clock(), record, "ready")
        finally:
            resolve(pending.future, result=result)

    def _fail(self, pending: Pending, exc: BaseException) -> None:
        record = pending.record
        with self._lock:
            final = self._unwanted(pending) or pending.done.is_set()
        if final:
            # Abandoned, closed or already ready meanwhile: its record is final already.
            logger.debug("query %r failed after it was final: %r", record.text, exc)
            return
        if isinstance(exc, ReconfigurationError):
            error: ReconfigurationError = exc
        else:
            if not isinstance(exc, Exception):
                # Not a Ctrl-C (Python delivers that to the main thread only): a client
                # raised it. Ending the worker would wedge every later query.
                logger.error(
                    "%s raised while processing %r; the query fails and the worker goes on",
                    type(exc).__name__,
                    record.text,
                    exc_info=exc,
                )
            elif not isinstance(exc, HeyRobotError):
                logger.error("unexpected failure while processing %r", record.text, exc_info=exc)
            reason = str(exc) if isinstance(exc, HeyRobotError) else _describe(exc)
            error = ReconfigurationError(
                f"the query {record.text!r} could not be applied; the behaviour is unchanged: "
                f"{reason}"
            )
            error.__cause__ = exc
        with self._lock:
            if self._unwanted(pending) or pending.done.is_set():
                return  # abandoned or closed meanwhile: its record is final already
            record.status = "failed"
            record.error = str(error)
            pending.failed = True
            pending.done.set()
        logger.warning("%s", error)
        try:
            self._on_event(self._clock(), record, "failed")
        finally:
            resolve(pending.future, error=error)

    # ---- the control thread ---------------------------------------------------------------
    def due(self, now: float) -> list[Pending]:
        """Submit the scheduled queries that are due; return the processed ones to swap in.

        On the simulated clock a query still being processed is waited for (simulated time
        stands still while the assistants think), at most ``wait_timeout_s``; then it is
        abandoned. Failed queries are dropped here; the returned ones are in order.
        """
        with self._lock:
            due = [item for item in self._scheduled if item[0] <= now + 1e-9]
            self._scheduled = self._scheduled[len(due) :]
        for _, text, future, manual in due:
            try:
                self.submit(text, future, now, manual=manual)
            except ConfigError as exc:
                resolve(future, error=exc)
        ready: list[Pending] = []
        while True:
            with self._lock:
                if not self._pending:
                    return ready
                head = self._pending[0]
            if self._simulated and not head.done.is_set():
                if not head.done.wait(self._config.wait_timeout_s):
                    self._abandon(head)
                    continue
            with self._lock:
                if not head.done.is_set():
                    return ready
                if head.failed:
                    self._pending.pop(0)
                    continue
                ready_at = head.record.ready_at
                if ready_at is not None and ready_at > now + 1e-9:
                    return ready
                self._pending.pop(0)
            ready.append(head)

    def _abandon(self, pending: Pending) -> None:
        error = ReconfigurationError(
            f"the query {pending.record.text!r} took longer than "
            f"{self._config.wait_timeout_s:g} s; it was abandoned and the behaviour is unchanged"
        )
        with self._lock:
            if pending.done.is_set():
                return  # it finished just now: the caller swaps it in
            pending.failed = True
            pending.record.status = "failed"
            pending.record.error = str(error)
            self._pending.remove(pending)
            pending.done.set()
        logger.warning("%s", error)
        self._on_event(self._clock(), pending.record, "failed")
        resolve(pending.future, error=error)

    def cancel_pending(self, reason: str) -> tuple[QueryRecord, ...]:
        """Cancel every query still waiting for its answer (status ``"pending"``).

        The worker discards an answer that arrives for one of them (they never become the
        base of a later query); their futures are cancelled. Returns their records.
        """
        with self._lock:
            if self._closed:
                return ()
            cancelled = [p for p in self._pending if not p.done.is_set()]
            for pending in cancelled:
                pending.failed = True  # unwanted: the worker drops its result
                pending.record.status = "cancelled"
                pending.record.error = reason
                self._pending.remove(pending)
                pending.done.set()
        now = self._clock()
        for pending in cancelled:
            logger.info("query %r cancelled: %s", pending.record.text, reason)
            self._on_event(now, pending.record, "cancelled")
            pending.future.cancel()
        return tuple(p.record for p in cancelled)

    def mark_applied(self, pending: Pending, now: float, version: int) -> None:
        """Record that ``pending`` took effect at ``now`` as behaviour ``version``."""
        with self._lock:
            pending.record.status = "applied"
            pending.record.applied_at = now
            pending.record.version = version
        self._on_event(now, pending.record, "applied")

    def restart_times(self, now: float) -> None:
        """The robot was reset: queued queries count from the new episode's start."""
        with self._lock:
            for pending in self._pending:
                pending.record.issued_at = min(pending.record.issued_at, now)
                if pending.record.ready_at is not None:
                    pending.record.ready_at = now

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Wait until every query asked so far is processed (ready or failed)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            with self._lock:
                waiting = [p for p in self._pending if not p.done.is_set()]
            if not waiting:
                return True
            remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
            if not waiting[0].done.wait(remaining) and remaining is not None and remaining <= 0:
                return False

    def close(self) -> None:
        """Cancel every query not yet in effect and stop the worker. Safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            pending, self._pending = self._pending, []
            scheduled, self._scheduled = self._scheduled, []
            cancelled = []
            for record in self._records:
                if record.status in ("pending", "ready"):
                    record.status = "cancelled"
                    record.error = "the navigator was closed before the query took effect"
                    cancelled.append(record)
        self._worker.shutdown(cancel_futures=True)
        now = self._clock()
        for record in cancelled:
            self._on_event(now, record, "cancelled")
        for item in pending:
            item.future.cancel()
            if item.solver is not None:
                close_planner(item.solver)
        for _, _, future, _ in scheduled:
            future.cancel()
        # The callbacks of the futures cancelled here still run (queued before the stop).
        self._callbacks.shutdown(cancel_futures=False)
