"""Checks every validator in the package shares (one definition each).

``bool`` is a subclass of ``int`` in Python, so ``isinstance(True, int)`` holds; a count, an
index or a number that is given as ``True`` is a mistake the checks here refuse.
"""

from __future__ import annotations

import numbers
from typing import TypeGuard

__all__ = ["is_int", "is_number", "is_real"]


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
