"""``frozen_heap`` freezes the objects that exist for its body and unfreezes them after it."""

from __future__ import annotations

import gc

import pytest

from heyrobot._heap import frozen_heap


def test_the_heap_is_frozen_inside_and_unfrozen_after_even_on_error() -> None:
    assert gc.get_freeze_count() == 0
    with frozen_heap():
        assert gc.get_freeze_count() > 0
    assert gc.get_freeze_count() == 0
    with pytest.raises(RuntimeError), frozen_heap():
        raise RuntimeError("the loop died")
    assert gc.get_freeze_count() == 0
