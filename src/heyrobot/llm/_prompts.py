"""Prompt templates shipped in the package, with a user override directory."""

from __future__ import annotations

import logging
import os
import re
import stat
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Protocol

from heyrobot.errors import PromptError

__all__ = [
    "MAX_PROMPT_BYTES",
    "MAX_PROMPT_NAME",
    "PROMPTS_DIR_ENV",
    "PromptTemplate",
    "list_prompts",
    "load_prompt",
]

_log = logging.getLogger(__name__)

PROMPTS_DIR_ENV = "HEYROBOT_PROMPTS_DIR"
"""Environment variable naming a directory whose ``NAME.md`` files override packaged prompts."""

_PLACEHOLDER = re.compile(r"\{\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}\}")
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]*")
_NOT_PROMPTS = frozenset({"readme"})  # compared case-insensitively
MAX_PROMPT_NAME = 64
"""Longest prompt name, in characters."""
MAX_PROMPT_BYTES = 1024 * 1024
"""Largest prompt file read, in bytes."""


@dataclass(frozen=True, kw_only=True)
class PromptTemplate:
    """A prompt with ``{{name}}`` placeholders.

    Rendering is a single pass: placeholder-like text inside a value is left as it is.
    """

    name: str
    """The template name (its file name without ``.md``)."""
    text: str
    """The raw template text."""
    source: str = ""
    """Where the template was read from (a path), for error messages and logs."""
    placeholders: frozenset[str] = field(init=False)
    """The placeholder names that occur in :attr:`text`."""

    def __post_init__(self) -> None:
        names = frozenset(match.group(1) for match in _PLACEHOLDER.finditer(self.text))
        object.__setattr__(self, "placeholders", names)

    def render(self, **values: str) -> str:
        """Fill every placeholder.

        Args:
            **values: One string per placeholder.

        Returns:
            The rendered text.

        Raises:
            PromptError: If a placeholder has no value, a value names no placeholder, or a
                value is not a string.
        """
        missing = sorted(self.placeholders - values.keys())
        unknown = sorted(values.keys() - self.placeholders)
        if missing or unknown:
            parts = []
            if missing:
                parts.append(f"missing value(s) for {', '.join(missing)}")
            if unknown:
                parts.append(f"unknown placeholder(s) {', '.join(unknown)}")
            expected = ", ".join(sorted(self.placeholders)) or "none"
            raise PromptError(
                f"prompt {self.name!r}: {'; '.join(parts)} (its placeholders: {expected})"
            )
        for key, value in values.items():
            if not isinstance(value, str):
                raise PromptError(
                    f"prompt {self.name!r}: the value for {key!r} must be a str, "
                    f"not {type(value).__name__}; format it first"
                )
        return _PLACEHOLDER.sub(lambda match: values[match.group(1)], self.text)


def _check_name(name: object) -> str:
    if not isinstance(name, str):
        raise PromptError(f"invalid prompt name {name!r}: it must be a string")
    if len(name) > MAX_PROMPT_NAME:
        raise PromptError(
            f"invalid prompt name {name[:40]!r}... ({len(name)} characters): use at most "
            f"{MAX_PROMPT_NAME}"
        )
    if not _NAME.fullmatch(name):
        raise PromptError(
            f"invalid prompt name {name!r}: use letters, digits, '_' or '-', no path or dot"
        )
    if name.lower() in _NOT_PROMPTS:
        raise PromptError(f"{name!r} is the prompt folder's description, not a prompt template")
    return name


def _is_prompt_name(name: str) -> bool:
    return (
        len(name) <= MAX_PROMPT_NAME
        and _NAME.fullmatch(name) is not None
        and name.lower() not in _NOT_PROMPTS
    )


def _override_dir(override_dir: str | os.PathLike[str] | None) -> Path | None:
    if override_dir is None:
        env = os.environ.get(PROMPTS_DIR_ENV, "").strip()
        if not env:
            return None  # unset or empty: the packaged prompts only
        origin, raw = f"${PROMPTS_DIR_ENV}", env
    else:
        origin = "override_dir"
        try:
            raw = os.fspath(override_dir)
        except TypeError:
            raise PromptError(
                f"override_dir must be a path, not {type(override_dir).__name__}"
            ) from None
        if not isinstance(raw, str) or not raw.strip():
            # An empty name would mean the current folder; say so instead.
            raise PromptError(
                "override_dir is empty; name a directory, or pass None for the packaged prompts"
            )
    directory = Path(raw)
    try:
        is_dir = directory.is_dir()
    except (OSError, ValueError) as exc:  # a name too long for the file system, a NUL byte
        raise PromptError(f"{origin} {raw[:80]!r} cannot be used: {exc}") from None
    if not is_dir:
        raise PromptError(f"{origin} {raw[:80]!r} is not a directory; create it or unset it")
    return directory


class _File(Protocol):
    """A file in a directory or in the package (a path or an importlib resource)."""

    def is_file(self) -> bool: ...

    def read_bytes(self) -> bytes: ...


def _head(path: _File) -> bytes:
    """The prompt file's bytes; of a file in a directory, at most ``MAX_PROMPT_BYTES + 1``.

    A path is opened without blocking and must still be a regular file once open (it may
    have been swapped for a FIFO since ``is_file``); no more than the limit is ever read or
    held. A packaged prompt (an importlib resource) is the package's own, small file.
    """
    if not isinstance(path, Path):
        return path.read_bytes()
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as handle:
        if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
            raise OSError("not a regular file")
        return handle.read(MAX_PROMPT_BYTES + 1)


def _read(path: _File, name: str) -> str | None:
    """The text of the prompt file at ``path``, or ``None`` when there is no such file."""
    try:
        if not path.is_file():
            return None
        data = _head(path)
    except OSError as exc:
        raise PromptError(f"prompt {name!r} cannot be read from {str(path)!r}: {exc}") from None
    if len(data) > MAX_PROMPT_BYTES:
        raise PromptError(
            f"prompt {name!r} at {str(path)!r} is larger than {MAX_PROMPT_BYTES} bytes"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PromptError(f"prompt {name!r} at {str(path)!r} is not UTF-8 text: {exc}") from None


def load_prompt(name: str, *, override_dir: str | os.PathLike[str] | None = None) -> PromptTemplate:
    """Load the prompt template ``NAME.md``.

    The override directory (``override_dir``, else the ``HEYROBOT_PROMPTS_DIR`` environment
    variable, ignored when empty) wins by file name; otherwise the template shipped in
    ``heyrobot/prompts/`` is used.

    Args:
        name: The template name, without ``.md``.
        override_dir: A directory whose ``NAME.md`` replaces the packaged template.

    Returns:
        The template.

    Raises:
        PromptError: If the name is not a plain name of at most :data:`MAX_PROMPT_NAME`
            letters, digits, ``_`` or ``-`` (``README`` is not a prompt), the override
            directory is empty or does not exist, no template of that name exists, or the file
            cannot be read (larger than :data:`MAX_PROMPT_BYTES`, not UTF-8, ...).
    """
    name = _check_name(name)
    directory = _override_dir(override_dir)
    if directory is not None:
        candidate = directory / f"{name}.md"
        text = _read(candidate, name)
        if text is not None:
            _log.debug("prompt %r loaded from override %s", name, candidate)
            return PromptTemplate(name=name, text=text, source=str(candidate))
    packaged = resources.files("heyrobot") / "prompts" / f"{name}.md"
    text = _read(packaged, name)
    if text is None:
        available = ", ".join(list_prompts(override_dir=directory)) or "none"
        raise PromptError(f"no prompt template named {name!r} (available: {available})")
    return PromptTemplate(name=name, text=text, source=str(packaged))


def list_prompts(*, override_dir: str | os.PathLike[str] | None = None) -> tuple[str, ...]:
    """Return the names of all available prompt templates, sorted.

    Args:
        override_dir: Also list the templates of this directory (default: the
            ``HEYROBOT_PROMPTS_DIR`` environment variable, if set).

    Raises:
        PromptError: If the override directory does not exist.
    """
    names: set[str] = set()
    packaged = resources.files("heyrobot") / "prompts"
    if packaged.is_dir():
        names.update(
            entry.name[:-3]
            for entry in packaged.iterdir()
            if entry.name.endswith(".md") and entry.is_file()
        )
    directory = _override_dir(override_dir)
    if directory is not None:
        try:
            names.update(path.stem for path in directory.glob("*.md") if path.is_file())
        except OSError as exc:
            raise PromptError(f"cannot list the prompts in {str(directory)!r}: {exc}") from None
    return tuple(sorted(name for name in names if _is_prompt_name(name)))
