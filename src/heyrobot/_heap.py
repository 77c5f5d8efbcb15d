"""Keep what a long-running loop was built from out of the garbage collector's sight.

A collection of the oldest generation scans every tracked object: after the solvers, CasADi
and the DDS binding are loaded that is a pause of 20 ms or more (140 ms on a loaded machine),
and it falls on whatever tick is running. Frozen (``gc.freeze``), the objects that exist when
the loop starts are skipped; a collection then scans only what the ticks create.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["frozen_heap"]


@contextmanager
def frozen_heap() -> Iterator[None]:
    """Run the body with the objects that exist now frozen out of the collector's scans
    (unfrozen afterwards, even if the body raises)."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
