"""Ranking the candidates of a topology-guided tick, and what the choice reports.

Each tick, :class:`~heyrobot.mpc.TopologyPlanner` compares its unguided plan with the guided
ones: the cheapest optimal plan wins, the class executed at the previous tick is credited a
consistency bonus, and (optionally) an unguided plan heading into a squeeze the guidance
found no way through is ranked last. Classes are ``{person index: side}`` dicts (``+1``
left, ``-1`` right); the people are those the guidance considered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from heyrobot._typing import FloatArray
from heyrobot.mpc._guidance import GuidanceCandidate, winding_angles
from heyrobot.mpc._plan import Plan

__all__ = [
    "CandidateResult",
    "TopologyChoice",
    "consistent",
    "rank_candidates",
    "same_class",
    "sides_of",
    "warm_sides",
]


@dataclass(frozen=True, kw_only=True)
class CandidateResult:
    """One optimisation of a tick."""

    label: str
    """The class name (see :func:`~heyrobot.mpc._guidance.class_label`, e.g. ``"0L.3R"``);
    ``"unguided"`` for the unguided MPC (``"unguided (no way through)"`` when it heads for
    a combination of sides the guidance found infeasible)."""
    guided: bool
    """Whether the candidate was guided (else the unguided MPC)."""
    status: str
    """The plan's status (``"optimal"``, ``"fallback"`` or ``"brake"``)."""
    cost: float
    """The plan's objective (``nan`` unless optimal)."""
    score: float
    """The selection score: the cost, lowered by the consistency bonus for the class
    executed last tick (``inf`` unless optimal)."""
    plan: Plan
    """The candidate's plan."""


@dataclass(frozen=True, kw_only=True)
class TopologyChoice:
    """What :meth:`TopologyPlanner.solve` compared and chose at the last tick."""

    label: str
    """The executed class: a guided candidate's label, or ``"unguided"`` followed by the
    sides the unguided plan passes the people on (e.g. ``"unguided (2L.1L)"``) when the
    unguided MPC won or nothing was optimal."""
    sides: tuple[tuple[int, int], ...]
    """``(person index, side)`` pairs of the executed plan (``+1`` left, ``-1`` right) for
    the people the classes were built from."""
    chosen: int
    """Index into :attr:`candidates` of the executed plan."""
    n_feasible: int
    """Number of optimal candidates."""
    candidates: tuple[CandidateResult, ...]
    """Every optimisation of the tick; index 0 is the unguided MPC."""
    phases: tuple[tuple[str, float], ...] = ()
    """Wall time of the tick's phases [s], in order: ``"guidance"`` (classes, guidance
    trajectories, solver assignment, class rows), ``"solve"`` (the candidates, in
    parallel), ``"fallback"`` (the deferred converging solver or the fallback plan, when no
    candidate succeeded), ``"rank"`` (choosing and bookkeeping)."""


def same_class(a: dict[int, int], b: dict[int, int]) -> bool:
    """Whether two classes agree on every person both decide."""
    common = a.keys() & b.keys()
    return bool(common) and all(a[j] == b[j] for j in common)


def consistent(candidate: GuidanceCandidate, last: dict[int, int]) -> bool:
    """Whether a guidance candidate is in the class ``last``."""
    return same_class(dict(zip(candidate.humans, candidate.sides, strict=True)), last)


def sides_of(states: FloatArray, considered: tuple[int, ...], humans: FloatArray) -> dict[int, int]:
    """Passing sides of a trajectory ``(S, >= 2)`` w.r.t. the considered people
    (predictions ``humans`` ``(S, n, 2)``); undecided ones are left out."""
    if not considered:
        return {}
    idx = list(considered)
    w = winding_angles(states[:, :2], humans[:, idx])
    return {j: (1 if a < 0 else -1) for j, a in zip(idx, w, strict=True) if abs(a) > 0.3}


def warm_sides(
    last_states: FloatArray | None, considered: tuple[int, ...], humans: FloatArray
) -> dict[int, int] | None:
    """Passing sides of the executed plan shifted by one stage (the unguided MPC's warm
    start) w.r.t. this tick's predictions; ``None`` without a previous plan."""
    if last_states is None or last_states.shape[0] != humans.shape[0]:
        return None
    if not considered:
        return {}
    warm = np.vstack([last_states[1:, :2], last_states[-1:, :2]])
    return sides_of(warm, considered, humans)


def rank_candidates(
    plans: list[Plan],
    job_sides: list[dict[int, int] | None],
    labels: list[str],
    candidates: list[GuidanceCandidate],
    humans: FloatArray,
    *,
    last_sides: dict[int, int] | None,
    bonus: float,
    avoid_dead_ends: bool,
    unguided_bonus: bool = True,
) -> tuple[int, list[CandidateResult]]:
    """The index of the plan to execute, and every candidate's result.

    Args:
        plans: The unguided plan first, then the guided ones.
        job_sides: The class of each plan (``None`` for the unguided one).
        labels: The class labels of the guided plans.
        candidates: Every feasible guidance candidate of the tick.
        humans: This tick's predictions ``(N + 1, n, 2)``.
        last_sides: The class executed at the previous tick, if any.
        bonus: The consistency bonus (a fraction of the cost).
        avoid_dead_ends: Rank an unguided plan into a class without guidance last.
        unguided_bonus: Whether the unguided plan may get the bonus too (else only the
            guided candidates).
    """
    considered = candidates[0].humans if candidates else ()
    results: list[CandidateResult] = []
    best, best_key = 0, (1, math.inf)
    for i, plan in enumerate(plans):
        sides = job_sides[i]
        dead_end = False
        if i == 0:
            label = "unguided"
            if plan.status == "optimal" and considered:
                sides = sides_of(plan.states, considered, humans)
                # A plan heading for a class the guidance found no way through (between
                # people walking abreast, say) only looks cheap because the horizon ends
                # before the squeeze.
                dead_end = (
                    avoid_dead_ends
                    and bool(sides)
                    and not any(
                        all(c.side_of(j) in (0, side) for j, side in sides.items())
                        for c in candidates
                    )
                )
                if dead_end:
                    label = "unguided (no way through)"
        else:
            label = labels[i - 1]
        score = math.inf
        if plan.status == "optimal" and math.isfinite(plan.cost):
            score = plan.cost
            credited = i > 0 or unguided_bonus
            if credited and last_sides is not None and sides is not None:
                if same_class(sides, last_sides):
                    score -= bonus * abs(plan.cost)
        results.append(
            CandidateResult(
                label=label,
                guided=i > 0,
                status=plan.status,
                cost=plan.cost if plan.status == "optimal" else math.nan,
                score=score,
                plan=plan,
            )
        )
        key = (int(dead_end), score)
        if key < best_key:
            best, best_key = i, key
    return best, results
