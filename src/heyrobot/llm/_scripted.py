"""A client that answers from a script: for tests and for replaying recorded sessions."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple, TypeAlias, cast

from pydantic import BaseModel

from heyrobot.errors import ConfigError, HeyRobotError, LLMError, LLMInvalidResponse
from heyrobot.llm._schema import parse_answer
from heyrobot.llm._types import CallLog, CallStats, Message, T

__all__ = ["ScriptedClient", "ScriptedRequest", "ScriptedResponse"]

ScriptedResponse: TypeAlias = (
    BaseModel
    | str
    | BaseException
    | type[BaseException]
    | Callable[[Sequence[Message], type[BaseModel]], BaseModel | str]
)
"""One scripted answer: a model instance, raw JSON text, an exception to raise, or a callable
``(messages, response_model) -> model instance or JSON text``."""


class ScriptedRequest(NamedTuple):
    """One request a :class:`ScriptedClient` received."""

    messages: tuple[Message, ...]
    """The messages, as passed."""
    response_model: type[BaseModel]
    """The requested response model."""


class ScriptedClient:
    """Answers ``complete()`` calls from a script, in order, and records every request.

    Answers are handled like a server's: a model instance of another type, or raw text, is
    validated against the requested response model (a mismatch raises
    :class:`~heyrobot.errors.LLMInvalidResponse`, with the limits of
    :func:`~heyrobot.llm.parse_answer`). Exceptions in the script are raised as they are; an
    exception a scripted callable raises that is not a
    :class:`~heyrobot.errors.HeyRobotError` becomes an :class:`~heyrobot.errors.LLMError`.

    Args:
        responses: Either a sequence of answers used in order, or a mapping from response model
            class to the answers for that model, each list used in order.
        delay_s: Seconds to sleep before each answer, to imitate a slow model.
        model: The model name recorded in :attr:`calls`.

    Raises:
        ConfigError: If ``delay_s`` is negative or a mapping key is not a pydantic model class.

    Example:
        >>> from pydantic import BaseModel
        >>> class Route(BaseModel):
        ...     action: str
        >>> client = ScriptedClient([Route(action="retune"), '{"action": "perceive"}'])
        >>> client.complete([Message(role="user", text="hi")], Route).action
        'retune'
    """

    def __init__(
        self,
        responses: Sequence[ScriptedResponse]
        | Mapping[type[BaseModel], Sequence[ScriptedResponse]],
        *,
        delay_s: float = 0.0,
        model: str = "scripted",
    ) -> None:
        if not delay_s >= 0.0:
            raise ConfigError(f"delay_s must be >= 0, got {delay_s!r}")
        self._lock = threading.Lock()
        self._delay_s = float(delay_s)
        self._model = model
        self._queue: deque[ScriptedResponse] | None = None
        self._by_model: dict[type[BaseModel], deque[ScriptedResponse]] | None = None
        if isinstance(responses, Mapping):
            self._by_model = {}
            for key, answers in responses.items():
                if not (isinstance(key, type) and issubclass(key, BaseModel)):
                    raise ConfigError(
                        f"scripted response keys must be pydantic model classes, got {key!r}"
                    )
                self._by_model[key] = deque(answers)
        else:
            if isinstance(responses, (str, bytes)):
                raise ConfigError("responses must be a sequence of answers, not a single string")
            self._queue = deque(responses)
        self._requests: list[ScriptedRequest] = []
        self._calls = CallLog()

    def __repr__(self) -> str:
        return f"ScriptedClient(remaining={self.remaining}, delay_s={self._delay_s})"

    @property
    def calls(self) -> tuple[CallStats, ...]:
        """Per-call statistics, oldest first."""
        return self._calls.snapshot()

    @property
    def requests(self) -> tuple[ScriptedRequest, ...]:
        """Every request received, oldest first, as ``(messages, response_model)`` pairs."""
        with self._lock:
            return tuple(self._requests)

    @property
    def remaining(self) -> int:
        """How many scripted answers have not been used yet."""
        with self._lock:
            if self._queue is not None:
                return len(self._queue)
            return sum(len(answers) for answers in (self._by_model or {}).values())

    def _next(self, response_model: type[BaseModel]) -> ScriptedResponse:
        with self._lock:
            if self._queue is not None:
                queue = self._queue
            else:
                queue = (self._by_model or {}).get(response_model, deque())
            if not queue:
                raise LLMError(
                    f"the script has no answer left for {response_model.__name__} "
                    f"(request {len(self._requests)}); add more responses"
                )
            return queue.popleft()

    def complete(self, messages: Sequence[Message], response_model: type[T]) -> T:
        """Return the next scripted answer for ``response_model``.

        Raises:
            LLMError: If the script has no answer left, or a scripted callable failed.
            LLMInvalidResponse: If the scripted answer does not validate.
            BaseException: A scripted exception, as it is.
        """
        started = time.monotonic()
        with self._lock:
            self._requests.append(ScriptedRequest(tuple(messages), response_model))
        error: BaseException | None = None
        try:
            answer = self._next(response_model)
            if self._delay_s:
                time.sleep(self._delay_s)
            return self._resolve(answer, messages, response_model)
        except BaseException as exc:
            error = exc
            raise
        finally:
            self._calls.record_local(
                model=self._model, response_model=response_model, started=started, error=error
            )

    @staticmethod
    def _resolve(
        answer: ScriptedResponse, messages: Sequence[Message], response_model: type[T]
    ) -> T:
        if isinstance(answer, BaseException):
            raise answer
        if isinstance(answer, type) and issubclass(answer, BaseException):
            raise answer()
        if not isinstance(answer, (BaseModel, str)) and callable(answer):
            produce = cast(Callable[[Sequence[Message], type[BaseModel]], object], answer)
            try:
                produced = produce(messages, response_model)
            except HeyRobotError:
                raise
            except Exception as exc:
                raise LLMError(
                    f"the scripted callable raised {type(exc).__name__}: {str(exc)[:200]}"
                ) from exc
        else:
            produced = answer
        return ScriptedClient._validate(produced, response_model)

    @staticmethod
    def _validate(answer: object, response_model: type[T]) -> T:
        if isinstance(answer, response_model):
            return answer
        if isinstance(answer, BaseModel):
            try:
                text = answer.model_dump_json(by_alias=True)
            except Exception as exc:  # a value pydantic cannot write as JSON
                problem = f"the scripted answer cannot be written as JSON: {str(exc)[:200]}"
                raise LLMInvalidResponse(
                    problem, raw_text=repr(answer)[:2000], validation_error=problem
                ) from exc
            return parse_answer(text, response_model)
        if isinstance(answer, str):
            return parse_answer(answer, response_model)
        raise ConfigError(
            f"unsupported scripted answer {answer!r}: use a model instance, JSON text, an "
            "exception or a callable"
        )
