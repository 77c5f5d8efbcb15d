"""A language model named by a spec string: one line of configuration (``--llm``,
``HEYROBOT_LLM``, an experiment's job) that names a client.

It sits above both the transport layer (:mod:`heyrobot.llm`) and the assistants, whose
offline model (:mod:`heyrobot.assistants.offline`) is the ``"stub"`` backend. To add a
backend, write its client (an :class:`~heyrobot.llm.LLMClient`) and give its scheme a branch
in :func:`from_spec` (see ``docs/extending.md``).
"""

from __future__ import annotations

from typing import Any

from heyrobot.errors import ConfigError
from heyrobot.llm import LLMClient, mask_url

__all__ = ["SPEC_FORMS", "from_spec", "mask_spec"]

SPEC_FORMS = ("stub", "openai:MODEL", "openai:MODEL@BASE_URL")
"""The accepted forms of a backend spec string."""


_MAX_SPEC = 2000


def _bad(spec: object, why: str) -> ConfigError:
    forms = ", ".join(repr(form) for form in SPEC_FORMS)
    shown = repr(mask_spec(spec) if isinstance(spec, str) else spec)
    if len(shown) > 100:
        shown = shown[:100] + "..."
    return ConfigError(
        f"invalid LLM backend spec {shown}: {why}; use one of {forms}, "
        "e.g. 'openai:gpt-4o-mini' or 'openai:llama3.1@http://localhost:11434/v1'"
    )


def mask_spec(spec: str) -> str:
    """``spec`` as it may be shown: the credentials of its base URL masked (never raises).

    A base URL's user info and query values (``openai:m@https://user:pass@host/v1?key=...``)
    become ``***`` (``openai:m@https://***@host/v1?key=***``), as in every message of the
    client (see :func:`heyrobot.llm.mask_url`). Use it wherever a spec is printed or saved.
    """
    for scheme in ("@http://", "@https://"):
        index = spec.find(scheme)
        if index >= 0:
            return spec[: index + 1] + mask_url(spec[index + 1 :])
    return spec


def from_spec(spec: str, **options: Any) -> LLMClient:
    """Build a language-model client from a backend spec string.

    Forms:

    * ``"stub"``: the offline, deterministic :class:`~heyrobot.assistants.offline.StubClient`.
    * ``"openai:MODEL"``: :class:`~heyrobot.llm.OpenAIClient` for ``MODEL``; the base URL comes
      from ``OPENAI_BASE_URL`` or defaults to OpenAI's public endpoint.
    * ``"openai:MODEL@BASE_URL"``: the same against any OpenAI-compatible server, e.g.
      ``"openai:llama3.1:8b@http://localhost:11434/v1"`` (Ollama). The model name may contain
      ``:``; the base URL starts at the ``@`` followed by ``http://`` or ``https://``.

    The API key always comes from ``OPENAI_API_KEY``; it is never part of a spec. Whatever
    credentials a base URL carries (``user:pass@``, a ``?key=`` query) are masked in every
    message and repr (:func:`mask_spec`).

    Args:
        spec: The spec string (surrounding whitespace is ignored).
        **options: Keyword options for :class:`~heyrobot.llm.OpenAIClient` (``timeout``,
            ``max_retries``, ``response_format``, ...); not accepted for ``"stub"``.

    Returns:
        A client implementing :class:`~heyrobot.llm.LLMClient`.

    Raises:
        ConfigError: If the spec has none of the forms above, or options are given for
            ``"stub"`` or clash with the spec (``base_url``).
    """
    if not isinstance(spec, str):
        raise _bad(spec, "a spec must be a string")
    if len(spec) > _MAX_SPEC:
        raise _bad(spec, f"a spec has at most {_MAX_SPEC} characters")
    text = spec.strip()
    if text == "stub":
        if options:
            raise ConfigError(
                f"the 'stub' backend takes no options, got {', '.join(sorted(options))}"
            )
        from heyrobot.assistants import offline_client

        return offline_client()
    backend, sep, rest = text.partition(":")
    if not sep or backend != "openai":
        raise _bad(spec, f"unknown backend {backend!r}")
    model, base_url = rest, None
    for scheme in ("@http://", "@https://"):
        index = rest.find(scheme)
        if index >= 0:
            model, base_url = rest[:index], rest[index + 1 :]
            break
    else:
        if "@" in rest:
            raise _bad(spec, "the base URL after '@' must start with http:// or https://")
    model = model.strip()
    if not model or any(ch.isspace() for ch in model):
        raise _bad(spec, "the model name is empty or contains whitespace")
    if base_url is not None and (len(base_url.split("://", 1)[1]) == 0 or " " in base_url):
        raise _bad(spec, f"the base URL {mask_url(base_url)!r} is not a URL")
    if "base_url" in options or "model" in options:
        raise ConfigError("put the model and base URL into the spec, not into the options")
    from heyrobot.llm import OpenAIClient

    return OpenAIClient(model, base_url=base_url, **options)
