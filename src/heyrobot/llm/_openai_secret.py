"""The API key of an :class:`~heyrobot.llm.OpenAIClient`, and how it is kept out of sight.

:class:`_Secret` holds the key: it never shows itself in a repr, takes itself out of any
text (:meth:`_Secret.redact`) and out of a whole exception chain
(:meth:`_Secret.safe_error`), so no error leaving the client shows the key. Log records are
cleaned separately, by the filter in ``_http``. Nothing here is public API.
"""

from __future__ import annotations

from heyrobot.errors import HeyRobotError, LLMError
from heyrobot.llm._http import _RedactedError
from heyrobot.llm._openai_wire import _MAX_ERROR_TEXT
from heyrobot.llm._schema import bounded_text

_REDACTED = "***"
_MAX_CHAIN = 64
"""Most exceptions of one chain that are cleaned; the rest of a longer chain is dropped."""


class _Secret:
    """A key (and other texts to hide, such as a URL's password) that never shows in a repr.

    Truth is whether the key itself is set; every other method covers all the texts.
    """

    __slots__ = ("_all", "_value")

    def __init__(self, value: str, *, others: tuple[str, ...] = ()) -> None:
        self._value = value
        texts = {text for text in (value, *others) if text}
        self._all = tuple(sorted(texts, key=len, reverse=True))  # longest first

    def __bool__(self) -> bool:
        return bool(self._value)

    def __repr__(self) -> str:
        return "<secret>" if self._value else "<no secret>"

    def reveal(self) -> str:
        return self._value

    def texts(self) -> tuple[str, ...]:
        """Every text to hide, longest first (for the logging filter)."""
        return self._all

    def redact(self, text: str) -> str:
        """``text`` with every occurrence of a secret replaced by ``***``."""
        for secret in self._all:
            if secret in text:
                text = text.replace(secret, _REDACTED)
        return text

    def shows_in(self, exc: BaseException) -> bool:
        """Whether ``exc``'s message, arguments or notes show a secret."""
        if not self._all:
            return False
        try:
            shown = [str(exc), repr(exc.args), *map(str, getattr(exc, "__notes__", ()))]
        except Exception:  # an exception that cannot show itself: do not show it
            return True
        return any(secret in text for text in shown for secret in self._all)

    def clean_chain(self, exc: BaseException | None, seen: set[int]) -> BaseException | None:
        """``exc`` and its causes and contexts with the key removed from every message."""
        if exc is None or id(exc) in seen:
            return exc
        seen.add(id(exc))
        if len(seen) > _MAX_CHAIN:
            return None
        target = exc
        if isinstance(exc, HeyRobotError):
            exc.args = tuple(self.redact(a) if isinstance(a, str) else a for a in exc.args)
            for name in ("raw_text", "validation_error"):
                value = getattr(exc, name, None)
                if isinstance(value, str):
                    setattr(exc, name, self.redact(value))
        elif self.shows_in(exc):
            try:
                text = self.redact(str(exc))
            except Exception:
                text = "(the message cannot be shown)"
            kind = f"{type(exc).__module__}.{type(exc).__qualname__}"
            target = _RedactedError(f"{kind}: {text}").with_traceback(exc.__traceback__)
        suppress = exc.__suppress_context__
        cause = self.clean_chain(exc.__cause__, seen)
        context = self.clean_chain(exc.__context__, seen)
        target.__cause__ = cause
        target.__context__ = context
        target.__suppress_context__ = suppress
        return target

    def safe_error(self, exc: Exception, endpoint: str) -> HeyRobotError:
        """The exception to raise for ``exc``: a HeyRobotError, never showing the key."""
        cleaned = self.clean_chain(exc, set())
        if isinstance(cleaned, HeyRobotError):
            return cleaned
        try:
            text = bounded_text(self.redact(str(exc)), _MAX_ERROR_TEXT)
        except Exception:
            text = "(the message cannot be shown)"
        wrapped = LLMError(
            f"the request to {endpoint} failed unexpectedly ({type(exc).__name__}: {text})"
        )
        wrapped.__cause__ = cleaned
        return wrapped
