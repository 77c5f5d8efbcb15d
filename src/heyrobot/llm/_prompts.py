"""Prompt templates shipped in the package, with a user override directory."""

from __future__ import annotations

import logging
import os
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from heyrobot.errors import PromptError

__all__ = ["PROMPTS_DIR_ENV", "PromptTemplate", "list_prompts", "load_prompt"]

_log = logging.getLogger(__name__)

PROMPTS_DIR_ENV = "HEYROBOT_PROMPTS_DIR"
"""Environment variable naming a directory whose ``NAME.md`` files override packaged prompts."""

_PLACEHOLDER = re.compile(r"\{\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}\}")
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")
_NOT_PROMPTS = frozenset({"README"})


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


def _override_dir(override_dir: str | os.PathLike[str] | None) -> Path | None:
    if override_dir is None:
        env = os.environ.get(PROMPTS_DIR_ENV, "").strip()
        if not env:
            return None
        origin, directory = f"${PROMPTS_DIR_ENV}", Path(env)
    else:
        origin, directory = "override_dir", Path(override_dir)
    if not directory.is_dir():
        raise PromptError(f"{origin} {str(directory)!r} is not a directory; create it or unset it")
    return directory


def load_prompt(
    name: str, *, override_dir: str | os.PathLike[str] | None = None
) -> PromptTemplate:
    """Load the prompt template ``NAME.md``.

    The override directory (``override_dir``, else the ``HEYROBOT_PROMPTS_DIR`` environment
    variable) wins by file name; otherwise the template shipped in ``heyrobot/prompts/`` is used.

    Args:
        name: The template name, without ``.md``.
        override_dir: A directory whose ``NAME.md`` replaces the packaged template.

    Returns:
        The template.

    Raises:
        PromptError: If the name is not a plain file name, the override directory does not
            exist, or no template of that name exists.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise PromptError(
            f"invalid prompt name {name!r}: use letters, digits, '_', '-' or '.', no path"
        )
    directory = _override_dir(override_dir)
    if directory is not None:
        candidate = directory / f"{name}.md"
        if candidate.is_file():
            _log.debug("prompt %r loaded from override %s", name, candidate)
            return PromptTemplate(
                name=name, text=candidate.read_text(encoding="utf-8"), source=str(candidate)
            )
    packaged = resources.files("heyrobot") / "prompts" / f"{name}.md"
    if not packaged.is_file():
        available = ", ".join(list_prompts(override_dir=directory)) or "none"
        raise PromptError(f"no prompt template named {name!r} (available: {available})")
    text = packaged.read_text(encoding="utf-8")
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
        names.update(path.stem for path in directory.glob("*.md") if path.is_file())
    return tuple(sorted(names - _NOT_PROMPTS))
