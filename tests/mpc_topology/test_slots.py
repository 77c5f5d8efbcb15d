"""Which guided solver keeps its warm start: :func:`heyrobot.mpc._guided.assign_slots`.

A class is named over the nearest people, and that set changes as people move (someone
comes within reach, someone drops out) while the robot's passing side of the others stays.
A guided solver whose warm start is in the class by every person both name keeps it, like the
authors' planners, which keep their solution while the guidance keeps its topology class.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from heyrobot.mpc import MPCConfig
from heyrobot.mpc._guidance import GuidanceCandidate
from heyrobot.mpc._guided import GuidedSolver, Slot, assign_slots

CONFIG = MPCConfig(horizon=10, dt=0.2, n_humans=4)


class _Recorder:
    """Stands in for a guided solver: records the guidance it is started from."""

    def __init__(self) -> None:
        self.guidance: list[Any] = []

    def set_guidance(self, z: Any) -> None:
        self.guidance.append(z)


def _slot(sides: dict[int, int] | None) -> tuple[Slot, _Recorder]:
    recorder = _Recorder()
    return Slot(solver=cast(GuidedSolver, recorder), sides=sides), recorder


def _candidate(humans: tuple[int, ...], sides: tuple[int, ...]) -> GuidanceCandidate:
    n1 = CONFIG.horizon + 1
    positions = np.column_stack([np.linspace(0.0, 5.0, n1), np.zeros(n1)])
    return GuidanceCandidate(
        humans=humans,
        sides=sides,
        positions=positions,
        speeds=np.full(n1, 2.5),
        deviation=0.0,
    )


def _assign(
    slots: list[Slot], candidates: list[GuidanceCandidate]
) -> list[tuple[Slot, GuidanceCandidate]]:
    humans = np.zeros((CONFIG.horizon + 1, 4, 2))
    return assign_slots(
        slots,
        candidates,
        np.array([0.0, 0.0, 0.0, 2.5]),
        humans,
        last_sides=None,
        last_states=None,
        config=CONFIG,
    )


def test_a_warm_start_is_kept_when_a_person_enters_the_class() -> None:
    """Person 2 drops out of the nearest people and person 3 comes in: the solver that
    passed 0 on the left and 1 on the right goes on from its own solution."""
    warm, warm_solver = _slot({0: 1, 1: -1, 2: 1})
    spare, spare_solver = _slot(None)
    pairs = _assign([spare, warm], [_candidate((0, 1, 3), (1, -1, 1))])
    assert len(pairs) == 1
    assert pairs[0][0] is warm
    assert warm_solver.guidance == []  # not restarted from the guidance
    assert spare_solver.guidance == []
    assert warm.sides == {0: 1, 1: -1, 3: 1}  # the class it is in now


def test_a_warm_start_on_the_other_side_of_a_person_starts_again() -> None:
    """The same people, person 1 passed the other way: that is another class, and a free
    solver starts from its guidance."""
    warm, warm_solver = _slot({0: 1, 1: -1})
    pairs = _assign([warm], [_candidate((0, 1), (1, 1))])
    assert len(pairs) == 1
    assert pairs[0][0] is warm
    assert len(warm_solver.guidance) == 1
    guess = warm_solver.guidance[0]
    assert guess.shape == (CONFIG.horizon + 1, 7)
    assert np.all(np.isfinite(guess))
    assert warm.sides == {0: 1, 1: 1}


def test_a_warm_start_with_nobody_in_common_starts_again() -> None:
    warm, warm_solver = _slot({0: 1})
    _assign([warm], [_candidate((2, 3), (1, -1))])
    assert len(warm_solver.guidance) == 1
    assert warm.sides == {2: 1, 3: -1}


def test_each_warm_start_serves_one_class() -> None:
    """Two classes agree with one warm start on the people they share: the better one
    (first) takes it, the other starts from its guidance in the free solver."""
    warm, warm_solver = _slot({0: 1})
    spare, spare_solver = _slot(None)
    first = _candidate((0, 1), (1, 1))
    second = _candidate((0, 1), (1, -1))
    pairs = _assign([warm, spare], [first, second])
    assert [(slot, cand.sides) for slot, cand in pairs] == [(warm, (1, 1)), (spare, (1, -1))]
    assert warm_solver.guidance == []
    assert len(spare_solver.guidance) == 1


def test_the_warm_start_that_agrees_on_more_people_serves_the_class() -> None:
    loose, loose_solver = _slot({0: 1})
    close, close_solver = _slot({0: 1, 1: -1, 2: 1})
    pairs = _assign([loose, close], [_candidate((0, 1, 2), (1, -1, 1))])
    assert [slot for slot, _ in pairs] == [close]
    assert close_solver.guidance == [] and loose_solver.guidance == []
