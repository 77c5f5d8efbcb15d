"""The exception tree of heyrobot.

Every error raised on purpose by heyrobot derives from :class:`HeyRobotError`, so callers can
catch the whole family at once. Where the meaning matches a built-in exception, the class
also derives from it (a bad cost specification *is* a ``ValueError``)::

    HeyRobotError
    ├── ConfigError(ValueError)          invalid configuration value or option
    ├── CostSpecError(ValueError)        a cost specification or expression was rejected
    ├── SolverError                      the MPC was misused (shapes, names) or failed to build
    ├── RobotError                       a robot backend failed
    │   ├── RobotLinkError               the link to a real robot was lost
    │   └── CdrError(ValueError)         a ROS 2 message could not be encoded or parsed
    ├── ScenarioError(ValueError)        unknown scenario or bad scenario option
    ├── PromptError                      a prompt template is missing or has a missing placeholder
    ├── ImageError(ValueError)           an image could not be read (not a PNG, too large, corrupt)
    ├── LLMError                         a language-model call failed
    │   ├── LLMTimeout                   no complete answer within the timeout
    │   ├── LLMRateLimited               the server kept answering 429 after the retries
    │   ├── LLMConnectionError           the server could not be reached or dropped the connection
    │   ├── LLMAuthError                 the API key was missing or refused (401/403)
    │   ├── LLMHTTPError                 any other non-success HTTP status
    │   ├── LLMRefusal                   the model refused, or a content filter stopped it
    │   └── LLMInvalidResponse           the answer was not valid JSON or did not match the schema
    │       └── LLMTruncated             the answer was cut off (finish_reason "length")
    ├── AssistantError                   an assistant found no valid answer within its retries
    ├── ReconfigurationError             a query could not be turned into a new behaviour
    └── MissingExtraError(ImportError)   an optional dependency is not installed

Foreign exceptions (CasADi's ``RuntimeError``, ``httpx`` errors, ``serial`` errors) are
translated at the boundary with ``raise ... from exc``; they never reach the user raw.
"""

from __future__ import annotations

__all__ = [
    "AssistantError",
    "CdrError",
    "ConfigError",
    "CostSpecError",
    "HeyRobotError",
    "ImageError",
    "LLMAuthError",
    "LLMConnectionError",
    "LLMError",
    "LLMHTTPError",
    "LLMInvalidResponse",
    "LLMRateLimited",
    "LLMRefusal",
    "LLMTimeout",
    "LLMTruncated",
    "MissingExtraError",
    "PromptError",
    "ReconfigurationError",
    "RobotError",
    "RobotLinkError",
    "ScenarioError",
    "SolverError",
]


class HeyRobotError(Exception):
    """Root of every error heyrobot raises on purpose."""


class ConfigError(HeyRobotError, ValueError):
    """A configuration value or option is invalid."""


class CostSpecError(HeyRobotError, ValueError):
    """A cost specification, term or custom expression was rejected.

    The message names the offending piece (term, parameter or expression node) and, for
    expressions, its position in the source.
    """


class SolverError(HeyRobotError):
    """The MPC solver was misused (wrong shapes, unknown names) or could not be built.

    Numerical failures during a solve are *not* errors: they are reported in the plan's
    status (``"fallback"`` or ``"brake"``).
    """


class ImageError(HeyRobotError, ValueError):
    """An image could not be read: not a supported PNG, too large, or corrupt."""


class RobotError(HeyRobotError):
    """A robot backend failed."""


class RobotLinkError(RobotError):
    """The link to a real robot was lost (no feedback within the configured time)."""


class CdrError(RobotError, ValueError):
    """A ROS 2 message (CDR) could not be encoded, or a peer's bytes could not be parsed
    within the bounds (size, sequence and string lengths, encoding)."""


class ScenarioError(HeyRobotError, ValueError):
    """An unknown scenario name or an invalid scenario option."""


class PromptError(HeyRobotError):
    """A prompt template is missing, or rendering it left a placeholder unfilled."""


class LLMError(HeyRobotError):
    """A language-model call failed."""


class LLMTimeout(LLMError):
    """No complete answer arrived within the configured timeout."""


class LLMRateLimited(LLMError):
    """The server kept answering 429 (rate limited) after the configured retries."""


class LLMConnectionError(LLMError):
    """The server could not be reached, or dropped the connection mid-answer."""


class LLMAuthError(LLMError):
    """The API key is missing or was refused (HTTP 401/403)."""


class LLMHTTPError(LLMError):
    """The server answered with a non-success HTTP status not covered by a subclass.

    Attributes:
        status_code: The HTTP status code of the last answer.
    """

    def __init__(self, message: str, *, status_code: int) -> None:
        super().__init__(message)
        self.status_code = status_code


class LLMRefusal(LLMError):
    """The model refused to answer, or a content filter stopped the answer."""


class LLMInvalidResponse(LLMError):
    """The answer was not valid JSON or did not match the requested schema.

    Callers may retry with the validation error fed back to the model.

    Attributes:
        raw_text: The text the model returned.
        validation_error: A human-readable description of what was wrong.
    """

    def __init__(self, message: str, *, raw_text: str, validation_error: str) -> None:
        super().__init__(message)
        self.raw_text = raw_text
        self.validation_error = validation_error


class LLMTruncated(LLMInvalidResponse):
    """The answer was cut off by the token limit (``finish_reason == "length"``)."""


class AssistantError(HeyRobotError):
    """An assistant found no valid answer within its bounded number of attempts."""


class ReconfigurationError(HeyRobotError):
    """A query could not be turned into a new behaviour; the previous one stays active.

    The underlying failure is attached as ``__cause__``.
    """


class MissingExtraError(HeyRobotError, ImportError):
    """An optional dependency is missing; the message names the extra to install."""
