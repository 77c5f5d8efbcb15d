"""The pipeline: capability routing, then cost generation or perception, then weights; by
default every route in one round trip (the likely routes' work runs beside the capability
call, a new cost or a camera description comes with its weights)."""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import CancelledError, Future
from dataclasses import dataclass
from typing import Any, Literal, get_args

from heyrobot._threads import DaemonPool
from heyrobot._validate import is_int
from heyrobot.assistants._base import DEFAULT_MAX_RETRIES, Asked, check_retries, cost_context
from heyrobot.assistants._camera import CameraAssistant, checked_image
from heyrobot.assistants._capability import CapabilityAssistant
from heyrobot.assistants._cost_generation import (
    CostGenerationAssistant,
    GeneratedCost,
    TemplateSet,
    carry_over,
)
from heyrobot.assistants._models import (
    CameraAnswer,
    CapabilityAnswer,
    CostGenerationAnswer,
    Route,
    WeightAnswer,
)
from heyrobot.assistants._one_trip import OneTrip, new_cost_clamps
from heyrobot.assistants._query import interpret_query
from heyrobot.assistants._router import guess_route
from heyrobot.assistants._weight_retrieval import (
    ClampedParam,
    RetrievedWeights,
    WeightRetrievalAssistant,
    clamp_note,
)
from heyrobot.costs import DEFAULT_LIMITS, Behavior, CostLimits
from heyrobot.errors import AssistantError, ConfigError, HeyRobotError, ReconfigurationError
from heyrobot.llm import LLMClient

__all__ = ["MAX_QUERY_CHARS", "Pipeline", "Reconfiguration", "summarize_change"]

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
    """Parameters whose answered value was clamped to its bounds (names of :attr:`clamps`)."""
    clamps: tuple[ClampedParam, ...] = ()
    """Values a model asked for outside their bounds, and the values used instead; the
    :attr:`summary` says so too."""


class Pipeline:
    """Turns a query into a new :class:`~heyrobot.costs.Behavior` with the four assistants.

    The capability assistant routes the query; a new cost is written by the cost generation
    assistant, the camera assistant describes the scene for ``"perceive"``, and the weight
    retrieval assistant always sets the ratings and parameters.

    With ``speculative`` (the default) every route is live after one round trip to the
    model. While the capability assistant decides, the work of the routes the query may take
    runs beside it (:meth:`speculation`): weight retrieval on the current cost always; a new
    cost *with* its ratings and parameter values in one answer
    (:class:`~heyrobot.assistants.CostAndWeightsAnswer`) when a cheap local guess says the
    query may need a new cost; the camera description *with* the weights it implies
    (:class:`~heyrobot.assistants.SceneAndWeightsAnswer`) when it may ask to look around.
    The capability answer then picks one result and the others are discarded. When it picks
    a route that was not started, that route's one request follows: two round trips. A model
    that gives no valid combined answer within the retries is asked the two assistants'
    questions one after the other.

    Without ``speculative`` the assistants run one after the other, as in the paper: an
    update costs two round trips, a new cost or perception three.

    The history of successful queries is kept (newest last) and shown to the assistants.
    Speculative calls run on worker threads in no fixed order: script a
    :class:`~heyrobot.llm.ScriptedClient` per response model (a mapping), not as one sequence.

    Args:
        llm: The language model every assistant uses.
        image_source: Returns the current camera image (PNG or JPEG bytes); needed by the
            ``"perceive"`` route. It is called from a worker thread.
        speculative: Start the likely routes' work concurrently with the capability
            decision, each route in one request (one round trip); off, the paper's chain.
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
        self.one_trip = OneTrip(
            llm,
            generation=self.generation,
            camera=self.camera,
            weights=self.weights,
            limits=limits,
            max_retries=max_retries,
            prompt_dir=prompt_dir,
        )
        self._max_retries = max_retries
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

    def _speculate(
        self, route: Route, query: str, behavior: Behavior, history: tuple[str, ...]
    ) -> Future[_Outcome] | None:
        """Start ``route``'s answer on the pool; ``None`` once the pipeline is closed."""
        with self._pool_lock:  # close() cannot shut the pool between the check and the submit
            if self._closed:
                return None
            if self._pool is None:
                # room for discarded speculative calls still running from earlier queries
                self._pool = DaemonPool(6, "heyrobot-llm")
            return self._pool.submit(self._answer, route, query, behavior, history, fall_back=False)

    def speculation(self, query: str, behavior: Behavior) -> tuple[Route, ...]:
        """The routes whose work :meth:`process` starts before the Capability answer.

        ``"update"`` (weight retrieval on the current cost) always; ``"new_cost"`` (a new cost
        with its weights) when the local router guesses a new cost or the query names a task
        or a distance; ``"perceive"`` (the camera with its weights) when there is an image
        source and the router guesses perception or the query speaks of looking around
        without saying anything concrete. Empty when ``speculative`` is off. A route the
        Capability answer picks outside this tuple costs a second round trip.
        """
        if not self.speculative:
            return ()
        guess = guess_route(query, cost_context(behavior.spec))
        routes: list[Route] = ["update"]
        if guess == "new_cost" or _TASK_HINT.search(query):
            routes.append("new_cost")
        if self.image_source is not None and (
            guess == "perceive"
            or (_PERCEPTION_HINT.search(query) and not interpret_query(query).concrete)
        ):
            routes.append("perceive")
        return tuple(routes)

    def _run(
        self,
        query: str,
        behavior: Behavior,
        history: tuple[str, ...],
        started: float,
        calls_before: int,
        forced: Route | None = None,
    ) -> Reconfiguration:
        started_early: dict[Route, Future[_Outcome]] = {}
        if forced is not None:
            decided: Asked[CapabilityAnswer] = Asked(
                value=CapabilityAnswer(
                    reason=f"The route {forced} was fixed by the caller.", route=forced
                ),
                attempts=0,
            )
        else:
            for guessed in self.speculation(query, behavior):
                future = self._speculate(guessed, query, behavior, history)
                if future is not None:
                    started_early[guessed] = future
            try:
                decided = self.capability.ask(query, behavior, history=history)
            except BaseException:
                for future in started_early.values():
                    _discard(future)
                raise
        route = decided.value.route
        for guessed, future in started_early.items():
            if guessed != route:
                _discard(future)
        early = started_early.get(route)
        try:
            if early is None:
                outcome = self._answer(route, query, behavior, history)
            else:
                try:
                    outcome = early.result()
                except CancelledError:  # the pipeline closed before it started: ask now
                    early = None
                    outcome = self._answer(route, query, behavior, history)
                except AssistantError as exc:
                    if route == "update":
                        raise
                    outcome = self._one_by_one(exc, route, query, behavior, history)
        except BaseException:
            if early is not None:
                _discard(early)
            raise
        # The capability call and a speculated answer ran side by side: the longer counts.
        if early is not None:
            round_trips = max(decided.attempts, outcome.first_trips) + outcome.later_trips
        else:
            round_trips = decided.attempts + outcome.first_trips + outcome.later_trips
        retrieved = outcome.weights
        new = retrieved.behavior
        summary = summarize_change(
            behavior,
            new,
            route=route,
            reason=decided.value.reason,
            camera=outcome.camera,
            clamps=outcome.clamps,
        )
        return Reconfiguration(
            query=query,
            route=route,
            previous=behavior,
            behavior=new,
            capability=decided.value,
            generation=None if outcome.generation is None else outcome.generation.answer,
            camera=outcome.camera,
            weights=retrieved.answer,
            round_trips=round_trips,
            llm_calls=max(0, len(self.llm.calls) - calls_before),
            speculated=tuple(_SPECULATED_NAMES[r] for r in started_early),
            elapsed_s=time.monotonic() - started,
            summary=summary,
            structure_changed=new.spec.structure_key() != behavior.spec.structure_key(),
            clamped=tuple(c.name for c in outcome.clamps),
            clamps=outcome.clamps,
        )

    def _answer(
        self,
        route: Route,
        query: str,
        behavior: Behavior,
        history: tuple[str, ...],
        *,
        fall_back: bool = True,
    ) -> _Outcome:
        """The work of ``route`` after the Capability decision: one round trip (plus
        retries) when speculative, the paper's chain of assistants otherwise. With
        ``fall_back``, a combined request without a valid answer is followed by the chain
        (a speculated call leaves that to the caller, who knows whether it is still
        wanted)."""
        if route == "update":
            asked = self.weights.ask(query, behavior, history=history)
            return _Outcome(
                weights=asked.value, first_trips=asked.attempts, clamps=asked.value.clamps
            )
        image = self._capture() if route == "perceive" else b""
        if not self.speculative:
            return self._chained(route, query, behavior, history, image)
        try:
            if route == "new_cost":
                cost = self.one_trip.ask_cost(query, behavior, history=history)
                return _Outcome(
                    weights=cost.value.weights,
                    first_trips=cost.attempts,
                    generation=cost.value.generated,
                    clamps=cost.value.clamps,
                )
            scene = self.one_trip.ask_scene(image, query, behavior, history=history)
            return _Outcome(
                weights=scene.value.weights,
                first_trips=scene.attempts,
                camera=scene.value.camera,
                clamps=scene.value.weights.clamps,
            )
        except AssistantError as exc:
            if not fall_back:
                raise
            return self._one_by_one(exc, route, query, behavior, history, image)

    def _one_by_one(
        self,
        failed: AssistantError,
        route: Route,
        query: str,
        behavior: Behavior,
        history: tuple[str, ...],
        image: bytes | None = None,
    ) -> _Outcome:
        """A model that gave no valid answer to both questions at once is asked them one
        after the other, as the paper asks them (after the combined request's attempts)."""
        _log.warning("%s; asking the assistants one after the other", failed)
        if route == "perceive" and image is None:
            image = self._capture()
        chained = self._chained(route, query, behavior, history, image or b"")
        return dataclasses.replace(
            chained,
            first_trips=self._max_retries + 1,
            later_trips=chained.first_trips + chained.later_trips,
        )

    def _chained(
        self,
        route: Route,
        query: str,
        behavior: Behavior,
        history: tuple[str, ...],
        image: bytes,
    ) -> _Outcome:
        """The paper's chain: cost generation, or the camera, then weight retrieval."""
        if route == "new_cost":
            generated = self.generation.ask(query, behavior, history=history)
            draft = carry_over(behavior, generated.value, self.limits)
            weighed = self.weights.ask(
                query, draft.behavior, history=history, new_terms=draft.new_terms
            )
            return _Outcome(
                weights=weighed.value,
                first_trips=generated.attempts,
                later_trips=weighed.attempts,
                generation=generated.value,
                clamps=new_cost_clamps(generated.value, draft, weighed.value),
            )
        seen = self.camera.ask(image, query, behavior, history=history)
        weighed = self.weights.ask(
            seen.value.description, behavior, history=(*history, query), source="camera"
        )
        return _Outcome(
            weights=weighed.value,
            first_trips=seen.attempts,
            later_trips=weighed.attempts,
            camera=seen.value,
            clamps=weighed.value.clamps,
        )

    def _capture(self) -> bytes:
        if self.image_source is None:
            raise AssistantError(
                "the query asks to perceive the surroundings, but the pipeline has no "
                "image_source: pass Pipeline(..., image_source=robot.capture_image)"
            )
        try:
            image = self.image_source()
        except HeyRobotError as exc:
            raise AssistantError(f"the camera image could not be captured: {exc}") from exc
        return checked_image(image)


_SPECULATED_NAMES: dict[Route, str] = {
    "update": "weight_retrieval",
    "new_cost": "cost_generation+weight_retrieval",
    "perceive": "camera+weight_retrieval",
}
"""How :attr:`Reconfiguration.speculated` names the work started for each route."""


@dataclass(frozen=True, kw_only=True)
class _Outcome:
    """The work after the Capability decision, and its round trips."""

    weights: RetrievedWeights
    """The new behaviour and the weight answer."""
    first_trips: int
    """Round trips of the first call (overlapping the Capability call when speculated)."""
    later_trips: int = 0
    """Round trips after the first call (the chained weight retrieval)."""
    generation: GeneratedCost | None = None
    """The new cost (route ``"new_cost"``)."""
    camera: CameraAnswer | None = None
    """The camera description (route ``"perceive"``)."""
    clamps: tuple[ClampedParam, ...] = ()
    """Values asked for outside their bounds."""


def _discard(future: Future[Any] | None) -> None:
    """Drop a speculative result: cancel it if it has not started, else ignore its outcome."""
    if future is None or future.cancel():
        return

    def swallow(done: Future[Any]) -> None:
        if not done.cancelled() and done.exception() is not None:
            _log.debug("discarded speculative call failed: %s", done.exception())

    future.add_done_callback(swallow)


def _fmt(value: float) -> str:
    return f"{value:.3g}" if abs(value) < 100 else f"{value:.1f}"


def summarize_change(
    old: Behavior,
    new: Behavior,
    *,
    route: Route,
    reason: str = "",
    camera: CameraAnswer | None = None,
    clamps: Sequence[ClampedParam] = (),
) -> str:
    """One paragraph saying what changed from ``old`` to ``new``, and what was asked for
    but not done.

    Args:
        old: The behaviour before.
        new: The behaviour after.
        route: The route taken.
        reason: The capability assistant's reason, quoted.
        camera: The camera description (route ``"perceive"``).
        clamps: Values asked for outside their bounds; each is named at the end.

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
    note = clamp_note(clamps)
    if note:
        parts.append(note)
    return " ".join(parts)
