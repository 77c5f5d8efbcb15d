"""The public surface of heyrobot.experiments."""

from __future__ import annotations

import heyrobot.experiments as experiments


def test_all_is_sorted_complete_and_importable() -> None:
    names = experiments.__all__
    assert list(names) == sorted(names)
    assert len(set(names)) == len(names)
    for name in names:
        assert getattr(experiments, name) is not None
    public = {n for n in dir(experiments) if not n.startswith("_")}
    public -= {"annotations"}
    assert public == set(names)
