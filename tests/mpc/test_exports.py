"""The public surface of heyrobot.mpc is explicit, sorted and complete."""

from __future__ import annotations

import heyrobot.mpc as mpc


def test_all_is_sorted_and_complete() -> None:
    assert list(mpc.__all__) == sorted(mpc.__all__)
    public = {name for name in vars(mpc) if not name.startswith("_")}
    public -= {"corridor", "topology"}  # the submodules themselves
    assert public == set(mpc.__all__)
