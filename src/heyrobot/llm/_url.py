"""Base URLs of OpenAI-compatible servers: the endpoints built from one, and its secrets.

A base URL may carry credentials: a user name and password (``https://user:pass@host/v1``,
sent by httpx as HTTP Basic auth) or a key in its query string (``...?api_key=...``).
:class:`BaseURL` builds the endpoints (``/chat/completions`` goes before the query, not
after it), shows the URL with every credential masked (:attr:`BaseURL.shown`), and lists
the texts to take out of anything a server echoes or a library logs
(:attr:`BaseURL.secrets`: the user name, the password, ``user:pass`` and its base64 form as
in an ``Authorization: Basic`` header, every query value). :func:`mask_url` masks any
string that may hold a URL and never raises. Nothing here is public API.
"""

from __future__ import annotations

import base64
import ipaddress
from dataclasses import dataclass
from urllib.parse import unquote, urlsplit

import httpx

from heyrobot.errors import ConfigError

_MASK = "***"
_MIN_SECRET = 4
"""Shorter credential parts are masked in URLs but not searched for in other text (a
one-letter password would otherwise erase that letter from every log line)."""


def _mask_query(query: str) -> str:
    parts = []
    for item in query.split("&"):
        name, sep, _ = item.partition("=")
        parts.append(f"{name}={_MASK}" if sep else (_MASK if item else ""))
    return "&".join(parts)


def mask_url(text: str) -> str:
    """``text`` with a URL's user info, query values and fragment masked, for messages.

    ``https://user:pass@host/v1?api_key=k`` becomes ``https://***@host/v1?api_key=***``.
    Works on the raw text, without a URL parser, so a malformed URL is masked too; never
    raises. Text without ``://`` is returned as it is.
    """
    scheme, sep, rest = text.partition("://")
    if not sep:
        return text
    ends = [index for index in (rest.find(char) for char in "/?#") if index >= 0]
    end = min(ends, default=len(rest))
    netloc, tail = rest[:end], rest[end:]
    if "@" in netloc:
        netloc = f"{_MASK}@{netloc.rpartition('@')[2]}"
    tail, hash_sign, _fragment = tail.partition("#")
    path, question, query = tail.partition("?")
    shown = f"{scheme}://{netloc}{path}"
    if question:
        shown += f"?{_mask_query(query)}"
    if hash_sign:
        shown += f"#{_MASK}"
    return shown


def _secrets_of(userinfo: str, query: str) -> tuple[str, ...]:
    found: list[str] = []
    if userinfo:
        user, _, password = userinfo.partition(":")
        plain = f"{unquote(user)}:{unquote(password)}"
        basic = base64.b64encode(plain.encode("utf-8")).decode("ascii")
        found += [userinfo, plain, basic, user, unquote(user), password, unquote(password)]
    for item in query.split("&"):
        _, _, value = item.partition("=")
        found += [value, unquote(value.replace("+", " "))]
    unique = {text for text in found if len(text) >= _MIN_SECRET}
    return tuple(sorted(unique, key=len, reverse=True))  # longest first: no partial leftovers


@dataclass(frozen=True, repr=False)
class BaseURL:
    """A parsed API root (see the module docstring); its repr masks the credentials."""

    root: str
    """``scheme://netloc/path`` without a trailing slash, query or fragment."""
    query: str
    """The raw query string (without ``?``), sent with every endpoint; may be empty."""
    host: str
    """The host name, lower case (an IPv6 address without brackets)."""
    shown: str
    """The whole base URL with its credentials masked, for messages and reprs."""
    secrets: tuple[str, ...]
    """Texts to redact wherever they show (longest first)."""

    def __repr__(self) -> str:
        return f"BaseURL({self.shown!r})"

    @property
    def url(self) -> str:
        """The base URL itself (credentials included), without a trailing slash."""
        return f"{self.root}?{self.query}" if self.query else self.root

    def endpoint(self, name: str) -> str:
        """The URL of endpoint ``name`` (e.g. ``"models"``), the query kept at the end."""
        path = f"{self.root}/{name}"
        return f"{path}?{self.query}" if self.query else path

    def shown_endpoint(self, name: str) -> str:
        """:meth:`endpoint` with its credentials masked."""
        return mask_url(self.endpoint(name))

    @property
    def is_loopback(self) -> bool:
        """Whether the host is this machine (``localhost``, 127.0.0.0/8, ``::1``)."""
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            return False


def base_url_problem(url: str) -> str | None:
    """What is wrong with ``url`` as a base URL (``"is not ..."``), or ``None`` (never raises)."""
    if any(char.isspace() or ord(char) < 0x20 or ord(char) == 0x7F for char in url):
        return "contains whitespace or control characters"
    try:
        parts = urlsplit(url)
        host = parts.hostname or ""
        _ = parts.port  # raises for a port that is not a number in 0..65535
        httpx.URL(url)  # what the requests will be built from (IDNA host names, ...)
    except (ValueError, httpx.InvalidURL) as exc:
        return f"is not a valid URL ({str(exc)[:200]})"
    if parts.scheme not in ("http", "https") or not host:
        return "is not a URL with an http:// or https:// scheme and a host"
    if "#" in url:
        return "has a #fragment, which is never sent; remove it"
    return None


def parse_base_url(url: str) -> BaseURL:
    """Check and take apart an http(s) base URL.

    Raises:
        ConfigError: If it is not an http(s) URL with a host, has a malformed host or port,
            or has a fragment (``#...``, which is never sent). The message masks the URL's
            credentials.
    """
    problem = base_url_problem(url)
    if problem is not None:
        raise ConfigError(
            f"base_url {mask_url(url)!r} {problem}; use e.g. http://localhost:11434/v1"
        )
    parts = urlsplit(url)
    userinfo = parts.netloc.rpartition("@")[0] if "@" in parts.netloc else ""
    root = f"{parts.scheme}://{parts.netloc}{parts.path}".rstrip("/")
    return BaseURL(
        root=root,
        query=parts.query,
        host=(parts.hostname or "").lower(),
        shown=mask_url(f"{root}?{parts.query}" if parts.query else root),
        secrets=_secrets_of(userinfo, parts.query),
    )
