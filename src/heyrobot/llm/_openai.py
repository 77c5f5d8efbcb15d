"""A client for OpenAI's chat-completions API and every server that speaks it.

Works unchanged against OpenAI, Ollama (``/v1``), vLLM, llama.cpp's server and LM Studio.
httpx only, no vendor SDK. See ``docs/llm.md`` for base URLs and known differences.
"""

from __future__ import annotations

import logging
import math
import os
import random
import threading
import time
from collections.abc import Mapping, Sequence
from types import TracebackType
from typing import Any, Literal

import httpx

from heyrobot._validate import is_int
from heyrobot.errors import (
    ConfigError,
    HeyRobotError,
    LLMAuthError,
    LLMConnectionError,
    LLMError,
    LLMHTTPError,
    LLMInvalidResponse,
    LLMTimeout,
)
from heyrobot.llm._http import (
    _CURRENT_DEADLINE,
    _LOG_FILTER,
    _BodyTooLarge,
    _Deadline,
    _DeadlineTransport,
    _install_log_filter,
    _read_body,
    _Undecodable,
    parse_retry_after,
)
from heyrobot.llm._openai_secret import _Secret
from heyrobot.llm._openai_wire import (
    _MAX_ERROR_TEXT,
    _SCHEMA_REJECTED_HINTS,
    ResponseFormat,
    _Answer,
    _Transient,
    build_payload,
    error_text,
    read_answer,
    should_downgrade,
    status_error,
)
from heyrobot.llm._schema import bounded_text, load_json
from heyrobot.llm._types import CallLog, CallStats, Message, T
from heyrobot.llm._url import parse_base_url

__all__ = [
    "DEFAULT_BASE_URL",
    "MAX_RESPONSE_BYTES",
    "OpenAIClient",
    "ResponseFormat",
    "parse_retry_after",
]

_log = logging.getLogger("heyrobot.llm.openai")  # a stable name for logging configs

DEFAULT_BASE_URL = "https://api.openai.com/v1"
"""OpenAI's public endpoint, used when neither ``base_url`` nor ``OPENAI_BASE_URL`` is set."""

_OPENAI_HOST = "api.openai.com"
_MAX_ERROR_BODY = 64 * 1024
_CHAT = "chat/completions"
_MODELS = "models"

MAX_RESPONSE_BYTES = 1024 * 1024
"""Largest HTTP answer body read, in bytes after decoding (gzip, deflate); checked while the
body streams in, so a compressed bomb is cut off after this many bytes."""


class OpenAIClient:
    """Structured completions from any OpenAI-compatible ``/chat/completions`` endpoint.

    The answer's structure is requested as a strict ``json_schema`` response format derived
    from the pydantic response model (:func:`~heyrobot.llm.strict_json_schema`). Servers
    without ``json_schema`` support get ``json_object`` mode with the schema written into the
    system message: either set ``response_format="json_object"``, or let the client switch
    by itself the first time the server answers 400/422 with an error that mentions
    ``response_format`` or ``json_schema`` (the switch sticks for the client's lifetime,
    unless the error says that this particular schema was invalid: then only the call is
    downgraded).

    ``timeout`` is the total budget of one :meth:`complete` call, retries and back-off sleeps
    included: a call ends, successfully or with a typed error, within about ``timeout``
    seconds (a server that stops sending mid-answer is cut off when the budget runs out).
    ``attempt_timeout`` optionally bounds each HTTP attempt, so a stalled attempt is retried
    while budget is left.

    Retries (at most ``max_retries`` after the first attempt) happen on HTTP 408, 409, 429 and
    5xx, on per-attempt timeouts, on connection errors and on a cut-off chat envelope, with
    exponential back-off ``backoff_base_s * 2**n`` (capped at ``max_backoff_s``) times a
    random factor in [0.5, 1]. A ``retry-after-ms`` or ``retry-after`` header replaces the
    back-off, capped at ``max_retry_after_s``. A retry that would not fit in the remaining
    budget is not attempted: the call fails at once with the error of the last attempt.

    The API key is sent as a bearer token and never appears in logs, reprs or error messages.

    The client is thread-safe: one thread may call :meth:`complete` while others read
    :attr:`calls`. Close it with :meth:`close` or use it as a context manager.

    Args:
        model: The model name the server knows (``"gpt-4o-mini"``, ``"llama3.1:8b"``, ...).
        base_url: The API root ending in ``/v1``; default ``OPENAI_BASE_URL``, else OpenAI's.
        api_key: The API key; default ``OPENAI_API_KEY``. Local servers need none.
        timeout: Total seconds per :meth:`complete` call, retries included.
        attempt_timeout: Seconds per HTTP attempt (default: the whole remaining budget).
        max_retries: Retries after the first attempt.
        temperature: Sampling temperature; ``None`` leaves it to the server (needed by
            models that reject the parameter).
        max_tokens: Completion token limit sent as ``max_tokens``; ``None`` sends none.
        response_format: ``"json_schema"`` (strict structured outputs) or ``"json_object"``.
        auto_downgrade: Switch to ``json_object`` when the server rejects ``json_schema``.
        image_detail: OpenAI's image ``detail`` (``"low"``, ``"high"``, ``"auto"``); ``None``
            sends none.
        backoff_base_s: First back-off delay in seconds.
        max_backoff_s: Cap of the exponential back-off.
        max_retry_after_s: Cap of a server-requested ``Retry-After`` wait.
        extra_body: Extra top-level request fields (e.g. ``{"seed": 1}``); must not override
            ``model``, ``messages`` or ``response_format``.
        transport: An httpx transport, e.g. ``httpx.MockTransport`` in tests.

    Raises:
        ConfigError: On an invalid option or base URL.
    """

    def __init__(
        self,
        model: str = "gpt-4o-mini",
        *,
        base_url: str | None = None,
        api_key: str | None = None,
        timeout: float = 60.0,
        attempt_timeout: float | None = None,
        max_retries: int = 2,
        temperature: float | None = 0.0,
        max_tokens: int | None = None,
        response_format: ResponseFormat = "json_schema",
        auto_downgrade: bool = True,
        image_detail: Literal["auto", "low", "high"] | None = None,
        backoff_base_s: float = 0.5,
        max_backoff_s: float = 8.0,
        max_retry_after_s: float = 30.0,
        extra_body: Mapping[str, Any] | None = None,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        if not isinstance(model, str) or not model.strip():
            raise ConfigError("model must be a non-empty string such as 'gpt-4o-mini'")
        _positive("timeout", timeout)
        if attempt_timeout is not None:
            _positive("attempt_timeout", attempt_timeout)
        if not is_int(max_retries) or max_retries < 0:
            raise ConfigError(f"max_retries must be an integer >= 0, got {max_retries!r}")
        if temperature is not None and not (0.0 <= temperature <= 2.0):
            raise ConfigError(f"temperature must be in [0, 2] or None, got {temperature!r}")
        if max_tokens is not None and (isinstance(max_tokens, bool) or max_tokens < 1):
            raise ConfigError(f"max_tokens must be a positive integer or None, got {max_tokens!r}")
        if response_format not in ("json_schema", "json_object"):
            raise ConfigError(
                f"response_format must be 'json_schema' or 'json_object', got {response_format!r}"
            )
        if image_detail not in (None, "auto", "low", "high"):
            raise ConfigError(
                f"image_detail must be 'auto', 'low', 'high' or None, got {image_detail!r}"
            )
        for name, value in (
            ("backoff_base_s", backoff_base_s),
            ("max_backoff_s", max_backoff_s),
            ("max_retry_after_s", max_retry_after_s),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
        body = dict(extra_body or {})
        clash = sorted({"model", "messages", "response_format"} & body.keys())
        if clash:
            raise ConfigError(f"extra_body must not set {', '.join(clash)}; use the options")

        url = (base_url or os.environ.get("OPENAI_BASE_URL") or DEFAULT_BASE_URL).strip()
        base = parse_base_url(url)
        key = api_key if api_key is not None else os.environ.get("OPENAI_API_KEY")
        key = key.strip() if key else None

        self._model = model.strip()
        self._base = base
        self._base_url = base.url
        self._endpoint = base.endpoint(_CHAT)
        self._shown_endpoint = base.shown_endpoint(_CHAT)
        self._secret = _Secret(key or "", others=base.secrets)
        self._needs_key = base.host == _OPENAI_HOST
        self._timeout = float(timeout)
        self._attempt_timeout = None if attempt_timeout is None else float(attempt_timeout)
        self._max_retries = max_retries
        self._temperature = temperature
        self._max_tokens = max_tokens
        self._format: ResponseFormat = response_format
        self._auto_downgrade = auto_downgrade
        self._image_detail = image_detail
        self._backoff_base_s = float(backoff_base_s)
        self._max_backoff_s = float(max_backoff_s)
        self._max_retry_after_s = float(max_retry_after_s)
        self._extra_body = body
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._random = random.Random()
        self._calls = CallLog()
        self._registered = False
        headers = {
            "Accept": "application/json",
            "Accept-Encoding": "gzip, deflate",
            "User-Agent": "heyrobot",
        }
        if key:
            headers["Authorization"] = f"Bearer {key}"
        if self._secret.texts():
            _install_log_filter()
            for text in self._secret.texts():
                _LOG_FILTER.register(text)
            self._registered = True
        trust_env = not base.is_loopback
        if transport is None:
            # Our own transport bounds every socket operation by the attempt's deadline; it
            # reads proxies from the environment itself.
            transport = _DeadlineTransport(base.root, trust_env=trust_env)
            trust_env = False
        self._http = httpx.Client(
            transport=transport,
            headers=headers,
            follow_redirects=False,
            trust_env=trust_env,
        )

    # -- public surface ---------------------------------------------------------------------

    @property
    def model(self) -> str:
        """The model name sent to the server."""
        return self._model

    @property
    def base_url(self) -> str:
        """The API root, without a trailing slash (credentials in it included: messages and
        ``repr`` show it masked)."""
        return self._base_url

    @property
    def response_format(self) -> ResponseFormat:
        """The response format in use (``"json_object"`` after an automatic downgrade)."""
        with self._lock:
            return self._format

    @property
    def calls(self) -> tuple[CallStats, ...]:
        """Per-call statistics, oldest first (failed calls included, with ``error`` set)."""
        return self._calls.snapshot()

    def __repr__(self) -> str:
        key = "set" if self._secret else "unset"
        return (
            f"OpenAIClient(model={self._model!r}, base_url={self._base.shown!r}, "
            f"response_format={self.response_format!r}, timeout={self._timeout}, "
            f"max_retries={self._max_retries}, api_key=<{key}>)"
        )

    def close(self) -> None:
        """Close the connection pool; a back-off sleep in progress ends with an error."""
        self._closed.set()
        self._http.close()
        with self._lock:
            registered, self._registered = self._registered, False
        if registered:
            for text in self._secret.texts():
                _LOG_FILTER.unregister(text)

    def __enter__(self) -> OpenAIClient:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def complete(self, messages: Sequence[Message], response_model: type[T]) -> T:
        """Ask the model and return its answer validated against ``response_model``.

        Args:
            messages: The conversation, oldest first.
            response_model: The pydantic model of the answer.

        Returns:
            A validated instance of ``response_model``.

        Raises:
            LLMTimeout: The budget ran out before a complete answer arrived.
            LLMRateLimited: Still HTTP 429 after the retries.
            LLMConnectionError: The server was unreachable or dropped the connection.
            LLMAuthError: The key is missing (OpenAI's endpoint) or was refused (401/403).
            LLMHTTPError: Any other non-success status (``status_code`` says which).
            LLMRefusal: The model refused, or a content filter stopped the answer.
            LLMTruncated: The answer hit the token limit (``finish_reason == "length"``).
            LLMInvalidResponse: The answer was not JSON, did not match the schema, or was
                larger than :data:`MAX_RESPONSE_BYTES`.
            ConfigError: A message or the response model cannot be sent.
            LLMError: Anything unexpected, with the cause chained. No other exception leaves
                this method, and none shows the API key.
        """
        started = time.monotonic()
        stats: dict[str, Any] = {"attempts": 0, "usage": None, "server_model": None}
        error: BaseException | None = None
        try:
            try:
                return self._complete(messages, response_model, started, stats)
            except Exception as exc:
                error = self._safe_error(exc)
            except BaseException as exc:
                error = exc
                raise
            # Raised here, outside the handler, so the raw exception is not its __context__.
            raise error
        finally:
            usage = stats["usage"] if isinstance(stats["usage"], dict) else {}
            self._calls.append(
                CallStats(
                    model=self._model,
                    response_model=getattr(response_model, "__name__", str(response_model)),
                    latency_s=time.monotonic() - started,
                    attempts=stats["attempts"],
                    prompt_tokens=_int_or_none(usage.get("prompt_tokens")),
                    completion_tokens=_int_or_none(usage.get("completion_tokens")),
                    server_model=stats["server_model"],
                    error=None if error is None else type(error).__name__,
                )
            )

    # -- request building -------------------------------------------------------------------

    def _payload(
        self, messages: Sequence[Message], response_model: type[T], mode: ResponseFormat
    ) -> bytes:
        return build_payload(
            messages,
            response_model,
            mode,
            model=self._model,
            extra_body=self._extra_body,
            temperature=self._temperature,
            max_tokens=self._max_tokens,
            image_detail=self._image_detail,
        )

    def check(self, *, timeout: float = 10.0) -> tuple[str, ...]:
        """Make a few cheap requests, none of which runs the model, so a misconfiguration
        shows before use.

        ``GET /models`` first: a missing key, a refused connection, a refused key or a model
        the server does not list each raise at once, instead of at the first query while the
        robot drives. Then the key itself: where ``GET /models`` is not how the server checks
        keys (it also accepts a made-up key, or the server has no model list, 404/405/501),
        one ``POST /chat/completions`` with an empty JSON object, which every server refuses
        without running a model, tells whether the server accepts the key there: a refusal
        (401/403) raises, a rejected body (400/422) means the key passed. If neither request
        can tell, a warning on the ``heyrobot.llm.openai`` logger says plainly that the key
        could not be verified. OpenAI's own endpoint checks keys on ``GET /models``, so it
        gets that one request.

        Args:
            timeout: Total seconds for all the requests.

        Returns:
            The model names the server lists (empty if it lists none).

        Raises:
            LLMAuthError: No key for OpenAI's endpoint, or the key was refused.
            LLMConnectionError: The server cannot be reached.
            LLMTimeout: No answer within ``timeout``.
            LLMHTTPError: Any other error status of ``GET /models``, or no chat-completions
                endpoint at the base URL.
            ConfigError: The server lists its models and ``model`` is not among them.
        """
        _positive("timeout", timeout)
        self._check_usable()
        deadline = time.monotonic() + float(timeout)
        try:
            names = self._check_models(deadline, float(timeout))
            if names is not None and names and self._model not in names:
                listed = ", ".join(names[:10]) + (", ..." if len(names) > 10 else "")
                raise ConfigError(
                    f"{self._base.shown} does not serve the model {self._model!r}; "
                    f"it lists: {listed}"
                )
            if not self._needs_key:
                self._check_key(deadline, float(timeout), models_listed=names is not None)
        except Exception as exc:  # only HeyRobotError leaves, and never the key
            raise self._safe_error(exc) from None
        return names or ()

    def _check_usable(self) -> None:
        """Fail at once, without a request, for a closed client or a missing OpenAI key."""
        if self._closed.is_set():
            raise LLMConnectionError("the client is closed; create a new OpenAIClient")
        if self._needs_key and not self._secret:
            raise LLMAuthError(
                "no API key for OpenAI's endpoint: set OPENAI_API_KEY or pass api_key=, "
                "or point base_url at a local server"
            )

    def _check_models(self, deadline: float, total: float) -> tuple[str, ...] | None:
        """The names ``GET /models`` lists, or ``None`` if the server has no model list."""
        answer = self._attempt(b"", deadline, 1, method="GET", path=_MODELS, total=total)
        if isinstance(answer, _Transient):
            raise answer.error
        if answer.status in (404, 405, 501):
            return None
        if answer.status >= 300:
            raise self._check_failed(answer, "GET", _MODELS)
        try:
            data = load_json(self._redact(answer.body.decode("utf-8", errors="replace")))
        except ValueError:
            return ()
        listed = data.get("data") if isinstance(data, dict) else None
        return tuple(
            str(item["id"])[:200]
            for item in (listed if isinstance(listed, list) else [])[:10_000]
            if isinstance(item, dict) and isinstance(item.get("id"), str)
        )

    def _check_key(self, deadline: float, total: float, *, models_listed: bool) -> None:
        """Make sure the server had a chance to refuse the key (see :meth:`check`)."""
        if models_listed:
            decoy = self._attempt(
                b"",
                deadline,
                2,
                method="GET",
                path=_MODELS,
                headers={"Authorization": _DECOY},
                total=total,
            )
            if isinstance(decoy, _Answer) and _refuses_credentials(decoy.status):
                return  # GET /models checks keys, and it accepted this one
        chat = f"POST {self._shown_endpoint}"
        try:
            probe = self._attempt(b"{}", deadline, 3, total=total)
        except LLMTimeout as exc:
            probe = _Transient(exc)
        if isinstance(probe, _Transient):
            _log.warning(
                "could not verify the API key: %s; a wrong key will show at the first request",
                probe.error,
            )
            return
        status, detail = probe.status, error_text(probe, self._redact)
        if status < 300 or status in (400, 422):
            return  # the server looked at the body, so the key got past its check
        if status in (401, 403):
            raise LLMAuthError(
                f"{chat} answered HTTP {status}: {detail}; "
                + (
                    "the server refused the key from OPENAI_API_KEY / api_key"
                    if self._secret
                    else "the server wants an API key: set OPENAI_API_KEY"
                )
            )
        if status in (404, 405):
            raise LLMHTTPError(
                f"{chat} answered HTTP {status}: {detail}; the base URL must be the API root "
                "that serves /chat/completions (for most servers it ends in /v1)",
                status_code=status,
            )
        _log.warning(
            "could not verify the API key: %s answered HTTP %d (%s); a wrong key will show "
            "at the first request",
            chat,
            status,
            detail,
        )

    def _check_failed(self, answer: _Answer, method: str, path: str) -> LLMError:
        """The error of a failed request of :meth:`check`, naming that request."""
        sent = (
            "with the key from OPENAI_API_KEY / api_key"
            if self._secret
            else "without an API key (OPENAI_API_KEY is not set)"
        )
        text = (
            f"{method} {self._base.shown_endpoint(path)} answered HTTP {answer.status}: "
            f"{error_text(answer, self._redact)} (sent {sent}; check the key and the base URL)"
        )
        if answer.status in (401, 403):
            return LLMAuthError(text)
        return LLMHTTPError(text, status_code=answer.status)

    # -- the retry loop ---------------------------------------------------------------------

    def _complete(
        self,
        messages: Sequence[Message],
        response_model: type[T],
        started: float,
        stats: dict[str, Any],
    ) -> T:
        self._check_usable()
        deadline = started + self._timeout
        mode = self.response_format
        payload = self._payload(messages, response_model, mode)
        retries_used = 0
        while True:
            stats["attempts"] += 1
            outcome = self._attempt(payload, deadline, stats["attempts"])
            if isinstance(outcome, _Answer):
                if outcome.status < 300:
                    result = read_answer(
                        outcome, response_model, stats, self._shown_endpoint, self._redact
                    )
                    if isinstance(result, _Transient):
                        outcome_error = result
                    else:
                        return result
                elif should_downgrade(outcome, mode, self._auto_downgrade):
                    detail = error_text(outcome, self._redact)
                    sticky = not any(hint in detail.lower() for hint in _SCHEMA_REJECTED_HINTS)
                    _log.warning(
                        "%s rejected response_format json_schema (HTTP %d: %s); using "
                        "json_object mode %s",
                        self._base.shown,
                        outcome.status,
                        detail,
                        "for this client from now on" if sticky else "for this call",
                    )
                    mode = "json_object"
                    if sticky:
                        with self._lock:
                            self._format = mode
                    payload = self._payload(messages, response_model, mode)
                    continue
                else:
                    outcome_error = status_error(outcome, self._shown_endpoint, self._redact)
            else:
                outcome_error = outcome
            if retries_used >= self._max_retries:
                raise outcome_error.error
            delay = self._delay(retries_used, outcome_error.retry_after_s)
            if time.monotonic() + delay >= deadline:
                _log.warning(
                    "not retrying %s: the %.1f s budget would run out",
                    self._shown_endpoint,
                    self._timeout,
                )
                raise outcome_error.error
            retries_used += 1
            _log.warning(
                "attempt %d failed (%s); retrying in %.2f s",
                stats["attempts"],
                outcome_error.error,
                delay,
            )
            if self._closed.wait(delay):
                raise LLMConnectionError("the client was closed while waiting to retry")

    def _delay(self, retries_used: int, retry_after_s: float | None) -> float:
        if retry_after_s is not None:
            return min(retry_after_s, self._max_retry_after_s)
        backoff = min(self._max_backoff_s, self._backoff_base_s * (2.0**retries_used))
        with self._lock:
            factor = 0.5 + 0.5 * self._random.random()
        return backoff * factor

    def _attempt(
        self,
        payload: bytes,
        deadline: float,
        number: int,
        *,
        method: str = "POST",
        path: str = _CHAT,
        headers: Mapping[str, str] | None = None,
        total: float | None = None,
    ) -> _Answer | _Transient:
        shown = self._base.shown_endpoint(path)
        total = self._timeout if total is None else total
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            raise LLMTimeout(f"no answer from {shown} within {total:g} s")
        budget = remaining
        if self._attempt_timeout is not None:
            budget = min(remaining, self._attempt_timeout)
        target = self._base.endpoint(path)
        _log.debug("%s %s (attempt %d, %.2f s left)", method, shown, number, remaining)
        sent = dict(headers or {})
        if method == "POST":
            sent["Content-Type"] = "application/json"
        guard = _Deadline(budget)
        token = _CURRENT_DEADLINE.set(guard)
        guard.start()
        try:
            request = self._http.build_request(
                method,
                target,
                content=payload if method == "POST" else None,
                headers=sent or None,
                timeout=httpx.Timeout(budget),
            )
            response = self._http.send(request, stream=True)
            try:
                # Other transports: at least the body obeys the deadline.
                stream = response.extensions.get("network_stream")
                get_extra = getattr(stream, "get_extra_info", None)
                guard.bind(get_extra("socket") if callable(get_extra) else None)
                status = response.status_code
                limit = MAX_RESPONSE_BYTES if status < 300 else _MAX_ERROR_BODY
                try:
                    body = _read_body(response, limit)
                except _BodyTooLarge:
                    if status < 300:
                        raise LLMInvalidResponse(
                            f"{shown} sent an answer of more than "
                            f"{MAX_RESPONSE_BYTES} bytes; reading stopped at the limit",
                            raw_text="",
                            validation_error=(
                                "the answer is far too long; give one short JSON object"
                            ),
                        ) from None
                    body = b""  # an error status: its text is not needed to report it
                guard.finish()  # before the connection goes back to the pool
            finally:
                response.close()
        except httpx.TimeoutException as exc:
            return self._timed_out(exc, deadline, shown, total)
        except (httpx.RequestError, _Undecodable) as exc:  # transport errors, bad encodings
            if time.monotonic() >= guard.end - 1e-3:
                return self._timed_out(exc, deadline, shown, total)
            kind = type(exc).__name__
            return _Transient(
                LLMConnectionError(
                    f"connection to {shown} failed ({kind}): "
                    f"{bounded_text(self._redact(str(exc)), _MAX_ERROR_TEXT)}"
                )
            )
        except RuntimeError as exc:
            if self._closed.is_set():
                raise LLMConnectionError("the client was closed during the request") from exc
            raise
        finally:
            guard.finish()
            _CURRENT_DEADLINE.reset(token)
        return _Answer(status, response.headers, body)

    def _timed_out(self, exc: Exception, deadline: float, shown: str, total: float) -> _Transient:
        if time.monotonic() >= deadline - 1e-3:
            raise LLMTimeout(
                f"no complete answer from {shown} within the {total:g} s budget"
            ) from exc
        return _Transient(
            LLMTimeout(
                f"no complete answer from {shown} within the {self._attempt_timeout} s "
                "attempt timeout"
            )
        )

    # -- keeping the key out of errors -------------------------------------------------------

    def _redact(self, text: str) -> str:
        return self._secret.redact(text)

    def _safe_error(self, exc: Exception) -> HeyRobotError:
        """The exception to raise for ``exc``: a HeyRobotError, never showing the key."""
        return self._secret.safe_error(exc, self._shown_endpoint)


_DECOY = "Bearer heyrobot-made-up-key-to-see-whether-keys-are-checked"
"""The key :meth:`OpenAIClient.check` sends to learn whether ``GET /models`` checks keys."""


def _refuses_credentials(status: int) -> bool:
    """Whether a status answering a made-up key says that the server checked the key."""
    return 400 <= status < 500 and status not in (404, 405, 408, 429)


def _int_or_none(value: object) -> int | None:
    if isinstance(value, bool):
        return None
    return value if isinstance(value, int) else None


def _positive(name: str, value: object) -> None:
    if not (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and value > 0
    ):
        raise ConfigError(f"{name} must be a positive number of seconds, got {value!r}")
