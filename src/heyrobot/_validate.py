"""Checks every validator in the package shares (one definition each).

``bool`` is a subclass of ``int`` in Python, so ``isinstance(True, int)`` holds; a count, an
index or a number that is given as ``True`` is a mistake the checks here refuse.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import TypeGuard

from heyrobot.errors import ConfigError

__all__ = ["check_signs", "is_int", "is_number", "is_real"]


def is_int(value: object) -> TypeGuard[int]:
    """Whether ``value`` is an ``int`` and not a ``bool``."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value: object) -> TypeGuard[int | float]:
    """Whether ``value`` is an ``int`` or a ``float`` (numpy floats included), not a ``bool``."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def is_real(value: object) -> TypeGuard[numbers.Real]:
    """Whether ``value`` is a real number (any :class:`numbers.Real`, numpy scalars
    included) and not a ``bool``."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_signs(
    owner: str, *, positive: Mapping[str, float], non_negative: Mapping[str, float]
) -> None:
    """Check that each named value of ``owner`` (a class name, for the message) is finite and
    positive, or finite and at least 0.

    Raises:
        ConfigError: For the first value that is not.
    """
    for name, value in positive.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(f"{owner}.{name} must be positive, got {value!r}")
    for name, value in non_negative.items():
        if not (math.isfinite(value) and value >= 0.0):
            raise ConfigError(f"{owner}.{name} must be >= 0, got {value!r}")
