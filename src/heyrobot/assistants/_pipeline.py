"""The pipeline: capability routing, then cost generation or perception, then weights."""

from __future__ import annotations

import logging
import os
import re
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import CancelledError, Future
from dataclasses import dataclass
from typing import Any, Literal, TypeVar, get_args

from heyrobot._threads import DaemonPool
from heyrobot._validate import is_int
from heyrobot.assistants._base import DEFAULT_MAX_RETRIES, Asked, check_retries, cost_context
from heyrobot.assistants._camera import CameraAssistant
from heyrobot.assistants._capability import CapabilityAssistant
from heyrobot.assistants._cost_generation import (
    CostGenerationAssistant,
    GeneratedCost,
    TemplateSet,
)
from heyrobot.assistants._models import (
    CameraAnswer,
    CapabilityAnswer,
    CostGenerationAnswer,
    Route,
    WeightAnswer,
)
from heyrobot.assistants._query import interpret_query
from heyrobot.assistants._router import guess_route
from heyrobot.assistants._weight_retrieval import RetrievedWeights, WeightRetrievalAssistant
from heyrobot.costs import DEFAULT_LIMITS, Behavior, CostLimits
from heyrobot.errors import AssistantError, ConfigError, HeyRobotError, ReconfigurationError
from heyrobot.llm import LLMClient

__all__ = ["MAX_QUERY_CHARS", "Pipeline", "Reconfiguration", "summarize_change"]

A = TypeVar("A")

_log = logging.getLogger(__name__)

MAX_QUERY_CHARS = 2000
"""Longest accepted query."""

_TASK_HINT = re.compile(
    r"\b(follow|goal|destination|target|reach|arrive|head\s+to|go\s+to|path|route|track|"
    r"human|person|people|pedestrian|someone|distance|away|apart|space|clearance|"
    r"maximi[sz]e|minimi[sz]e|closest|nearest|approach)\w*",
    re.IGNORECASE,
)
_PERCEPTION_HINT = re.compile(
    r"\b(perceiv|sens|look|see|observ|camera|surround|environment|scen|adapt|adjust|around)\w*",
    re.IGNORECASE,
)


@dataclass(frozen=True, kw_only=True)
class Reconfiguration:
    """What one query did: the route taken, the new behaviour and every assistant's answer."""

    query: str
    """The user's query."""
    route: Route | Literal["manual"]
    """``"update"``, ``"new_cost"`` or ``"perceive"``; ``"manual"`` for a behaviour set by
    hand (:meth:`heyrobot.navigator.Navigator.set_behavior`), which no model was asked
    about."""
    previous: Behavior
    """The behaviour before the query."""
    behavior: Behavior
    """The new behaviour."""
    capability: CapabilityAnswer
    """The capability assistant's answer."""
    generation: CostGenerationAnswer | None
    """The cost generation assistant's answer (route ``"new_cost"``)."""
    camera: CameraAnswer | None
    """The camera assistant's answer (route ``"perceive"``)."""
    weights: WeightAnswer
    """The weight retrieval assistant's answer."""
    round_trips: int
    """Sequential LLM round trips on the critical path (retries included)."""
    llm_calls: int
    """LLM calls made, including speculative ones whose answer was discarded."""
    speculated: tuple[str, ...]
    """Assistants started concurrently with the capability decision."""
    elapsed_s: float
    """Wall-clock time of :meth:`Pipeline.process`."""
    summary: str
    """One paragraph saying what changed."""
    structure_changed: bool
    """Whether the cost's structure changed (the MPC must be rebuilt)."""
    clamped: tuple[str, ...] = ()
    """Parameters whose answered value was clamped to its bounds."""


class Pipeline:
    """Turns a query into a new :class:`~heyrobot.costs.Behavior` with the four assistants.

    The capability assistant routes the query; a new cost is written by the cost generation
    assistant, the camera assistant describes the scene for ``"perceive"``, and the weight
    retrieval assistant always sets the ratings and parameters last. With ``speculative``,
    weight retrieval on the current cost (and cost generation, or the camera, when a cheap
    local guess says the query may need them: keywords, and the offline interpreter's own
    routing) runs concurrently with the capability decision, and what the route does not
    need is discarded: an update costs one sequential round trip, a new cost or perception
    two (three when the guess missed).

    The history of successful queries is kept (newest last) and shown to the assistants.
    Speculative calls run on worker threads in no fixed order: script a
    :class:`~heyrobot.llm.ScriptedClient` per response model (a mapping), not as one sequence.

    Args:
        llm: The language model every assistant uses.
        image_source: Returns the current camera image (PNG or JPEG bytes); needed by the
            ``"perceive"`` route. It is called from a worker thread.
        speculative: Run likely next assistants concurrently with the capability decision.
        max_retries: Retries of each assistant after an invalid answer.
        limits: Bounds of built-in parameters and the validation region of new costs.
        n_humans: Human slots of the MPC context (for validating new costs).
        max_history: Number of earlier queries kept.
        prompt_dir: A directory whose prompt files override the packaged ones.
        templates: The library terms the cost generation assistant offers as templates:
            ``"full"`` (the whole library) or ``"paper"`` (only the paper's base terms, so a
            term about people must be written as an expression, as in the paper's G3-G6).

    Raises:
        ConfigError: For invalid options.
    """

    def __init__(
        self,
        llm: LLMClient,
        *,
        image_source: Callable[[], bytes] | None = None,
        speculative: bool = True,
        max_retries: int = DEFAULT_MAX_RETRIES,
        limits: CostLimits = DEFAULT_LIMITS,
        n_humans: int = 6,
        max_history: int = 10,
        prompt_dir: str | os.PathLike[str] | None = None,
        templates: TemplateSet = "full",
    ) -> None:
        check_retries(max_retries)
        if not isinstance(limits, CostLimits):
            raise ConfigError(f"limits must be a CostLimits, got {type(limits).__name__}")
        if not is_int(max_history) or max_history < 0:
            raise ConfigError(f"max_history must be a non-negative integer, got {max_history!r}")
        if image_source is not None and not callable(image_source):
            raise ConfigError("image_source must be a callable returning PNG/JPEG bytes")
        self.llm = llm
        self.image_source = image_source
        self.speculative = bool(speculative)
        self.limits = limits
        self.capability = CapabilityAssistant(llm, max_retries=max_retries, prompt_dir=prompt_dir)
        self.generation = CostGenerationAssistant(
            llm,
            max_retries=max_retries,
            limits=limits,
            n_humans=n_humans,
            prompt_dir=prompt_dir,
            templates=templates,
        )
        self.camera = CameraAssistant(llm, max_retries=max_retries, prompt_dir=prompt_dir)
        self.weights = WeightRetrievalAssistant(llm, max_retries=max_retries, prompt_dir=prompt_dir)
        self._history: deque[str] = deque(maxlen=max_history)
        self._lock = threading.Lock()
        self._pool_lock = threading.Lock()
        self._pool: DaemonPool | None = None
        self._closed = False

    @property
    def history(self) -> tuple[str, ...]:
        """Earlier successful queries, oldest first."""
        return tuple(self._history)

    def clear_history(self) -> None:
        """Forget earlier queries."""
        self._history.clear()

    def retract(self, query: str) -> bool:
        """Forget the most recent processed ``query`` (its result was discarded).

        The navigator calls this for a query it abandoned, so the conversation the next query
        sees does not contain a request that never took effect.

        Returns:
            Whether the query was found in the history and removed.
        """
        query = query.strip() if isinstance(query, str) else query
        with self._lock:
            for index in range(len(self._history) - 1, -1, -1):
                if self._history[index] == query:
                    del self._history[index]
                    return True
        return False

    def close(self) -> None:
        """Stop the worker threads; a speculative call in flight is not waited for.

        A query still being processed finishes without speculation (a speculative call
        cancelled here is made on its own thread instead), and so does every later one.
        """
        with self._pool_lock:
            self._closed = True
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(cancel_futures=True)

    def __enter__(self) -> Pipeline:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def process(
        self, query: str, behavior: Behavior, *, route: Route | None = None
    ) -> Reconfiguration:
        """Turn ``query`` into a new behaviour, starting from ``behavior``.

        On failure nothing changes (neither ``behavior``, which is immutable, nor the history).

        Args:
            query: The user's request.
            behavior: The current behaviour.
            route: Force this route instead of asking the capability assistant (e.g.
                ``"new_cost"`` to generate the cost from scratch, as the paper does for the
                first query of a run); ``None`` asks the capability assistant.

        Raises:
            ConfigError: If ``query`` is empty or too long, ``behavior`` is not a Behavior or
                ``route`` is unknown.
            ReconfigurationError: If an assistant failed; the ``__cause__`` is the
                :class:`~heyrobot.errors.AssistantError` (no valid answer within the retries,
                or no camera image) or :class:`~heyrobot.errors.LLMError` (transport).
        """
        if not isinstance(query, str) or not query.strip():
            raise ConfigError("the query must be a non-empty string")
        if len(query) > MAX_QUERY_CHARS:
            raise ConfigError(
                f"the query has {len(query)} characters, more than {MAX_QUERY_CHARS}: shorten it"
            )
        if not isinstance(behavior, Behavior):
            raise ConfigError(f"behavior must be a Behavior, got {type(behavior).__name__}")
        if route is not None and route not in get_args(Route):
            raise ConfigError(f"route must be new_cost, perceive, update or None, got {route!r}")
        query = query.strip()
        with self._lock:
            started = time.monotonic()
            history = tuple(self._history)
            calls_before = len(self.llm.calls)
            try:
                result = self._run(query, behavior, history, started, calls_before, route)
            except HeyRobotError as exc:
                raise ReconfigurationError(
                    f"the query {query!r} could not be applied; the behaviour is unchanged: {exc}"
                ) from exc
            except Exception as exc:  # only HeyRobotError subclasses leave a public call
                _log.exception("unexpected failure while processing %r", query)
                raise ReconfigurationError(
                    f"the query {query!r} could not be applied; the behaviour is unchanged: "
                    f"unexpected {type(exc).__name__}"
                ) from exc
            self._history.append(query)
            return result

    # -- internals ---------------------------------------------------------------------------

    def _speculate(self, fn: Callable[..., A], *args: Any, **kwargs: Any) -> Future[A] | None:
        """Start ``fn`` on the pool; ``None`` once the pipeline is closed (no more threads)."""
        with self._pool_lock:  # close() cannot shut the pool between the check and the submit
            if self._closed:
                return None
            if self._pool is None:
                # room for discarded speculative calls still running from earlier queries
                self._pool = DaemonPool(6, "heyrobot-llm")
            return self._pool.submit(fn, *args, **kwargs)

    def _run(
        self,
        query: str,
        behavior: Behavior,
        history: tuple[str, ...],
        started: float,
        calls_before: int,
        forced: Route | None = None,
    ) -> Reconfiguration:
        spec_weights: Future[Asked[RetrievedWeights]] | None = None
        spec_generation: Future[Asked[GeneratedCost]] | None = None
        spec_camera: Future[Asked[CameraAnswer]] | None = None
        speculated: list[str] = []
        if forced is not None:
            decided: Asked[CapabilityAnswer] = Asked(
                value=CapabilityAnswer(
                    reason=f"The route {forced} was fixed by the caller.", route=forced
                ),
                attempts=0,
            )
        elif self.speculative and not self._closed:
            guess = guess_route(query, cost_context(behavior.spec))
            spec_weights = self._speculate(self.weights.ask, query, behavior, history=history)
            speculated.append("weight_retrieval")
            if guess == "new_cost" or _TASK_HINT.search(query):
                spec_generation = self._speculate(
                    self.generation.ask, query, behavior, history=history
                )
                speculated.append("cost_generation")
            if self.image_source is not None and (
                guess == "perceive"
                or (_PERCEPTION_HINT.search(query) and not interpret_query(query).concrete)
            ):
                spec_camera = self._speculate(self._camera_ask, query, behavior, history)
                speculated.append("camera")
        if forced is None:
            try:
                decided = self.capability.ask(query, behavior, history=history)
            except BaseException:
                for future in (spec_weights, spec_generation, spec_camera):
                    _discard(future)
                raise
        route = decided.value.route
        first_stage = decided.attempts
        later = 0

        def settle(future: Future[Asked[A]] | None, call: Callable[[], Asked[A]]) -> A:
            """The speculated answer (its round trips overlapped the capability call), or
            the answer of a call made now (its round trips come after)."""
            nonlocal first_stage, later
            if future is not None:
                try:
                    asked = future.result()
                except CancelledError:  # closed before it started: ask now instead
                    future = None
                else:
                    first_stage = max(first_stage, asked.attempts)
            if future is None:
                asked = call()
                later += asked.attempts
            return asked.value

        generation: GeneratedCost | None = None
        camera: CameraAnswer | None = None
        try:
            if route == "update":
                _discard(spec_generation)
                _discard(spec_camera)
                retrieved = settle(
                    spec_weights, lambda: self.weights.ask(query, behavior, history=history)
                )
            elif route == "new_cost":
                _discard(spec_weights)
                _discard(spec_camera)
                generated = settle(
                    spec_generation,
                    lambda: self.generation.ask(query, behavior, history=history),
                )
                generation = generated
                draft, new_terms = _carry_over(behavior, generated, self.limits)
                retrieved = settle(
                    None,
                    lambda: self.weights.ask(query, draft, history=history, new_terms=new_terms),
                )
            else:
                _discard(spec_weights)
                _discard(spec_generation)
                seen = settle(spec_camera, lambda: self._camera_ask(query, behavior, history))
                camera = seen
                retrieved = settle(
                    None,
                    lambda: self.weights.ask(
                        seen.description, behavior, history=(*history, query), source="camera"
                    ),
                )
        except BaseException:
            for future in (spec_weights, spec_generation, spec_camera):
                _discard(future)
            raise
        new = retrieved.behavior
        structure_changed = new.spec.structure_key() != behavior.spec.structure_key()
        elapsed = time.monotonic() - started
        summary = summarize_change(
            behavior, new, route=route, reason=decided.value.reason, camera=camera
        )
        return Reconfiguration(
            query=query,
            route=route,
            previous=behavior,
            behavior=new,
            capability=decided.value,
            generation=None if generation is None else generation.answer,
            camera=camera,
            weights=retrieved.answer,
            round_trips=first_stage + later,
            llm_calls=max(0, len(self.llm.calls) - calls_before),
            speculated=tuple(speculated),
            elapsed_s=elapsed,
            summary=summary,
            structure_changed=structure_changed,
            clamped=retrieved.clamped,
        )

    def _camera_ask(
        self, query: str, behavior: Behavior, history: Sequence[str]
    ) -> Asked[CameraAnswer]:
        if self.image_source is None:
            raise AssistantError(
                "the query asks to perceive the surroundings, but the pipeline has no "
                "image_source: pass Pipeline(..., image_source=robot.capture_image)"
            )
        try:
            image = self.image_source()
        except HeyRobotError as exc:
            raise AssistantError(f"the camera image could not be captured: {exc}") from exc
        return self.camera.ask(image, query, behavior, history=history)


def _discard(future: Future[Any] | None) -> None:
    """Drop a speculative result: cancel it if it has not started, else ignore its outcome."""
    if future is None or future.cancel():
        return

    def swallow(done: Future[Any]) -> None:
        if not done.cancelled() and done.exception() is not None:
            _log.debug("discarded speculative call failed: %s", done.exception())

    future.add_done_callback(swallow)


def _carry_over(
    behavior: Behavior, generated: GeneratedCost, limits: CostLimits
) -> tuple[Behavior, tuple[str, ...]]:
    """A draft behaviour for a new cost: ratings and values of same-named terms and
    parameters carry over, so earlier requests keep counting; the other terms are new."""
    names = [term.name for term in generated.spec.terms]
    old_terms = {term.name: term for term in behavior.spec.terms}
    ratings: dict[str, int] = {}
    new_terms: list[str] = []
    for term in generated.spec.terms:
        old = old_terms.get(term.name)
        if old is not None and (old.template, old.expr) == (term.template, term.expr):
            ratings[term.name] = behavior.ratings[term.name]
        else:
            new_terms.append(term.name)
    old_params = {p.name: p for p in behavior.spec.params}
    params: dict[str, float] = {}
    for param in generated.spec.params:
        old_param = old_params.get(param.name)
        if old_param is not None and old_param.unit == param.unit:
            params[param.name] = behavior.params[param.name]
    draft = Behavior.from_spec(generated.spec, ratings=ratings, params=params, limits=limits)
    del names
    return draft, tuple(new_terms)


def _fmt(value: float) -> str:
    return f"{value:.3g}" if abs(value) < 100 else f"{value:.1f}"


def summarize_change(
    old: Behavior,
    new: Behavior,
    *,
    route: Route,
    reason: str = "",
    camera: CameraAnswer | None = None,
) -> str:
    """One paragraph saying what changed from ``old`` to ``new``.

    Example: ``"Updated the current cost. v_ref 2.5 -> 1.2 m/s; acceleration weight
    1 -> 1.8."``
    """
    parts: list[str] = []
    if route == "new_cost":
        added = [n for n in new.ratings if n not in old.ratings]
        removed = [n for n in old.ratings if n not in new.ratings]
        head = "New cost with terms " + ", ".join(new.ratings)
        if added:
            head += f" (added {', '.join(added)}"
            head += f"; removed {', '.join(removed)})" if removed else ")"
        elif removed:
            head += f" (removed {', '.join(removed)})"
        parts.append(head + ".")
    elif route == "perceive":
        seen = "; ".join(b.strip().rstrip(".") for b in camera.bullets) if camera else ""
        parts.append(f"Adapted to the camera view ({seen})." if seen else "Adapted to the view.")
    else:
        parts.append("Updated the current cost.")
    if reason:
        parts.append(reason.strip().rstrip(".") + ".")
    changes: list[str] = []
    units = {p.name: p.unit for p in new.spec.params}
    for name, value in new.params.items():
        before = old.params.get(name)
        unit = f" {units[name]}" if units.get(name) and units[name] != "-" else ""
        if before is None:
            changes.append(f"{name} = {_fmt(value)}{unit}")
        elif abs(before - value) > 1e-9:
            changes.append(f"{name} {_fmt(before)} -> {_fmt(value)}{unit}")
    w_old, w_new = old.weights, new.weights
    for name, weight in w_new.items():
        label = name.replace("_", " ")
        if name not in w_old:
            changes.append(f"{label} weight {_fmt(weight)} (new)")
        elif abs(w_old[name] - weight) >= 0.005:
            changes.append(f"{label} weight {_fmt(w_old[name])} -> {_fmt(weight)}")
    if changes:
        parts.append("; ".join(changes) + ".")
    else:
        parts.append("No weight or parameter changed.")
    return " ".join(parts)
