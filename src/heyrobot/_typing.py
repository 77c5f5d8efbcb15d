"""Type aliases shared by the whole package (one definition each)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["FloatArray"]

FloatArray = NDArray[np.float64]
"""A numpy array of 64-bit floats (any shape)."""
